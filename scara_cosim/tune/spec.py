"""The tuning specification: a TOML file naming controllers, the gains to tune with their bounds, the objective, the constraints and the budget, checked before any run."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from ..study import ControllerSpec, study_specs
from ..sweep import STUDIES_DIR

__all__ = ["TuneSpecError", "GainRange", "TuneSpec", "OBJECTIVES", "SAMPLERS", "SCALES",
           "TUNING_DIR", "law_gains", "parse_tune_spec", "load_tune_spec"]

#: The shipped tuning specs, beside the sweeps' studies but not among them.
TUNING_DIR = STUDIES_DIR / "tuning"

#: What a trial minimises: experiment 1's ISE_x + ISE_y, or its ITSE_x + ITSE_y; the median
#: ISE over the success constraint's uncertainty runs (a run that did not complete counts
#: as infinite, as in the sweeps' ECDF); or, with no run, the relative squared distance of
#: a sliding-mode law's surface (joint 1) from ``[target]``'s zeta and omega_n, whose
#: optimum ``design_surface`` gives in closed form.
OBJECTIVES = ("ise", "itse", "surface", "median_ise")
#: Optuna's samplers for a few continuous gains; "nsga2" searches tracking against
#: robustness (two objectives) and gives the Pareto front.
SAMPLERS = ("tpe", "cmaes", "nsga2")
#: How a gain is sampled between its bounds.
SCALES = ("linear", "log")

TOP_KEYS = ("name", "controllers", "budget", "seed", "batch", "quick", "objective",
            "sampler", "target", "constraints", "gains")
_REQUIRED = ("name", "controllers", "budget", "seed", "gains")
_GAIN_KEYS = ("low", "high", "scale", "per_joint")
_CONSTRAINT_KEYS = ("fp_tolerated", "tau", "success")


class TuneSpecError(ValueError):
    """A tuning spec that cannot run; the message names the offending key or value."""


@dataclasses.dataclass(frozen=True)
class GainRange:
    """One tuned gain: a constructor argument of the law, between ``low`` and ``high``;
    ``per_joint``: one value per joint, each in the bounds, instead of one for both."""

    name: str
    low: float
    high: float
    scale: str = "linear"
    per_joint: bool = False

    @property
    def sampled(self) -> tuple[str, ...]:
        """The optimiser's parameter names of this gain: ``kp``, or ``kp[1]`` and ``kp[2]``."""
        return (f"{self.name}[1]", f"{self.name}[2]") if self.per_joint else (self.name,)


def law_gains(gains: tuple[GainRange, ...], params: Mapping[str, float]) -> dict:
    """The law's gains of a trial from the optimiser's parameters: a per-joint gain
    becomes the pair (joint 1, joint 2)."""
    return {g.name: tuple(params[n] for n in g.sampled) if g.per_joint else params[g.name]
            for g in gains}


@dataclasses.dataclass(frozen=True)
class TuneSpec:
    """A validated tuning study (docs/tuning.md).

    Attributes
    ----------
    name : str
    controllers : tuple of ControllerSpec
        The study's controllers, in order.
    gains : dict
        Controller key to its tuned gains (:class:`GainRange`), in the file's order.
    budget : int
        Trials per controller, the same for every controller.
    seed : int
        The samplers' seed.
    batch : int
        Trials asked for at once and evaluated side by side.
    quick : bool
        Experiment 1 at its quick length.
    objective : str
        One of :data:`OBJECTIVES`.
    tau : tuple of 2 floats or None
        Torque limits (N.m): every trial's runs clip their torques to them.
    fp_tolerated : float or None
        Each trial's gains must tolerate experiment 2 at this FP (the FP search's
        criterion); None for no such constraint.
    success : (SweepSpec, float) or None
        Each trial's gains must succeed in at least this fraction of the uncertainty
        spec's runs (its quick variant when ``quick``).
    sampler : str
        One of :data:`SAMPLERS`.
    target : tuple of (zeta, omega_n) or None
        The surface objective's target.
    """

    name: str
    controllers: tuple[ControllerSpec, ...]
    gains: Mapping[str, tuple[GainRange, ...]]
    budget: int
    seed: int
    batch: int = 4
    quick: bool = False
    objective: str = "ise"
    tau: tuple[float, float] | None = None
    sampler: str = "tpe"
    target: tuple[float, float] | None = None
    fp_tolerated: float | None = None
    success: tuple[object, float] | None = None   # (the uncertainty SweepSpec, p)


def _refuse_unknown(table: Mapping, allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise TuneSpecError(f"{where}: unknown key {unknown[0]!r}; the keys are "
                            f"{', '.join(allowed)}")


def _table(data: Mapping, key: str, allowed: tuple[str, ...], where: str) -> Mapping:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise TuneSpecError(f"{where}{key} must be a table, not {value!r}")
    _refuse_unknown(value, allowed, f"{where}{key}")
    return value


def _integer(data: Mapping, key: str, minimum: int, default: int | None = None) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise TuneSpecError(f"{key} = {value!r} must be an integer >= {minimum}")
    return value


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TuneSpecError(f"{where} = {value!r} must be a finite number")
    return float(value)


def _gain_range(spec: ControllerSpec, name: str, entry) -> GainRange:
    where = f"gains.{spec.key}.{name}"
    if not isinstance(entry, Mapping):
        raise TuneSpecError(f"{where} must be a table with low, high and scale, not {entry!r}")
    _refuse_unknown(entry, _GAIN_KEYS, where)
    for bound in ("low", "high"):
        if bound not in entry:
            raise TuneSpecError(f"{where}: {bound} is missing")
    low, high = _number(entry["low"], f"{where}.low"), _number(entry["high"], f"{where}.high")
    scale = entry.get("scale", "linear")
    if scale not in SCALES:
        raise TuneSpecError(f"{where}.scale = {scale!r} is not one of {', '.join(SCALES)}")
    if not low < high:
        raise TuneSpecError(f"{where}: low = {low:g} must be below high = {high:g}")
    if scale == "log" and not low > 0.0:
        raise TuneSpecError(f"{where}: a log scale needs low > 0, not {low:g}")
    per_joint = entry.get("per_joint", False)
    if not isinstance(per_joint, bool):
        raise TuneSpecError(f"{where}.per_joint = {per_joint!r} must be true or false")
    for value in (low, high):
        try:
            built = spec.with_gains(**{name: value}).build()
        except (TypeError, ValueError) as exc:
            raise TuneSpecError(f"{where}: {exc}") from None
    if per_joint and not _is_pair(built.gains().get(name)):
        raise TuneSpecError(f"{where}: per_joint = true needs a gain with a value per joint; "
                            f"{spec.key!r} has {name} = {built.gains().get(name)!r}")
    return GainRange(name, low, high, scale, per_joint)


def _is_pair(value) -> bool:
    return isinstance(value, (tuple, list)) and len(value) == 2


def _controllers(data: Mapping) -> tuple[ControllerSpec, ...]:
    keys = data["controllers"]
    if not (isinstance(keys, list) and keys and all(isinstance(k, str) for k in keys)):
        raise TuneSpecError(f"controllers = {keys!r} must be a non-empty list of study keys")
    try:
        return tuple(study_specs(keys))
    except ValueError as exc:
        raise TuneSpecError(f"controllers: {exc}") from None


def _gains(data: Mapping, controllers) -> dict[str, tuple[GainRange, ...]]:
    table = _table(data, "gains", tuple(s.key for s in controllers), "")
    found = {}
    for spec in controllers:
        entries = table.get(spec.key)
        if not entries:
            raise TuneSpecError(f"gains.{spec.key}: no gain to tune for {spec.key!r}")
        found[spec.key] = tuple(_gain_range(spec, n, e) for n, e in entries.items())
    return found


def _tau(data: Mapping) -> tuple[float, float] | None:
    constraints = _table(data, "constraints", _CONSTRAINT_KEYS, "")
    if "tau" not in constraints:
        return None
    tau = constraints["tau"]
    if not (isinstance(tau, list) and len(tau) == 2):
        raise TuneSpecError(f"constraints.tau = {tau!r} must be two torque limits [joint 1, "
                            "joint 2] in N.m")
    values = tuple(_number(v, "constraints.tau") for v in tau)
    if not all(v > 0.0 for v in values):
        raise TuneSpecError(f"constraints.tau = {tau!r}: each limit must be > 0")
    return values


def _target(data: Mapping, objective: str, controllers) -> tuple[float, float] | None:
    table = _table(data, "target", ("zeta", "omega_n"), "")
    if objective != "surface":
        if table:
            raise TuneSpecError(f"target is only for objective = 'surface', not {objective!r}")
        return None
    for key in ("zeta", "omega_n"):
        if key not in table:
            raise TuneSpecError(f"target.{key} is missing (objective = 'surface')")
    values = tuple(_number(table[k], f"target.{k}") for k in ("zeta", "omega_n"))
    if not all(v > 0.0 for v in values):
        raise TuneSpecError(f"target = {dict(table)!r}: zeta and omega_n must be > 0")
    plain = [s.key for s in controllers if "lp" not in getattr(s.build(), "gains", dict)()]
    if plain:
        raise TuneSpecError(f"objective = 'surface' needs sliding-mode laws; {plain[0]!r} has "
                            "no surface")
    return values


def _fp_tolerated(data: Mapping) -> float | None:
    from ..model import fp_ceiling

    constraints = _table(data, "constraints", _CONSTRAINT_KEYS, "")
    if "fp_tolerated" not in constraints:
        return None
    fp = _number(constraints["fp_tolerated"], "constraints.fp_tolerated")
    ceiling = fp_ceiling()
    if not 1.0 <= fp < ceiling:
        raise TuneSpecError(f"constraints.fp_tolerated = {fp:g} is impossible: FP must lie in "
                            f"[1, {ceiling:.2f}), below the ceiling where M stops being "
                            "positive definite (docs/model.md)")
    return fp


def _success(data: Mapping, quick: bool):
    from ..sweep import SpecError, find_spec, load_spec

    constraints = _table(data, "constraints", _CONSTRAINT_KEYS, "")
    if "success" not in constraints:
        return None
    table = _table(constraints, "success", ("spec", "p"), "constraints.")
    for key in ("spec", "p"):
        if key not in table:
            raise TuneSpecError(f"constraints.success.{key} is missing")
    p = _number(table["p"], "constraints.success.p")
    if not 0.0 < p <= 1.0:
        raise TuneSpecError(f"constraints.success.p = {p:g} is impossible: a probability of "
                            "success lies in (0, 1]")
    try:
        sweep = load_spec(find_spec(table["spec"]), quick)
    except SpecError as exc:
        raise TuneSpecError(f"constraints.success.spec: {exc}") from None
    return sweep, p


def parse_tune_spec(text: str, source: str = "spec") -> TuneSpec:
    """Parse and check a tuning spec given as TOML text; nothing runs.

    Raises
    ------
    TuneSpecError
        For a TOML syntax error, an unknown or missing key, an unknown controller or gain,
        inverted bounds, or a bad value; the message names it.

    See Also
    --------
    load_tune_spec : the same from a file (or a shipped spec's name).
    run_tuning : runs a spec.

    Examples
    --------
    >>> from scara_cosim.tune import parse_tune_spec
    >>> spec = parse_tune_spec('''
    ... name = "pd only"
    ... controllers = ["pd"]
    ... budget = 4
    ... seed = 1
    ... [gains.pd.kp]
    ... low = 5.0
    ... high = 400.0
    ... scale = "log"
    ... ''')
    >>> spec.budget, spec.sampler, spec.objective, [g.name for g in spec.gains["pd"]]
    (4, 'tpe', 'ise', ['kp'])
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TuneSpecError(f"{source} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise TuneSpecError(f"{source}: unknown key {unknown[0]!r}; the keys are "
                            f"{', '.join(TOP_KEYS)}")
    for key in _REQUIRED:
        if key not in data:
            raise TuneSpecError(f"{source}: {key} is missing")
    controllers = _controllers(data)
    objective = data.get("objective", "ise")
    if objective not in OBJECTIVES:
        raise TuneSpecError(f"objective = {objective!r} is not one of {', '.join(OBJECTIVES)}")
    quick = data.get("quick", False)
    if not isinstance(quick, bool):
        raise TuneSpecError(f"quick = {quick!r} must be true or false")
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise TuneSpecError(f"sampler = {sampler!r} is not one of {', '.join(SAMPLERS)}")
    fp_tolerated = _fp_tolerated(data)
    success = _success(data, quick)
    if objective == "median_ise" and success is None:
        raise TuneSpecError("objective = 'median_ise' needs constraints.success: the median "
                            "is over its uncertainty spec's runs")
    if sampler == "nsga2" and (fp_tolerated is None or objective == "surface"):
        raise TuneSpecError("sampler = 'nsga2' needs constraints.fp_tolerated and a run "
                            "objective: its second objective is experiment 2's error after "
                            "the perturbation at that FP")
    return TuneSpec(name=str(data["name"]), controllers=controllers,
                    gains=_gains(data, controllers), budget=_integer(data, "budget", 1),
                    seed=_integer(data, "seed", 0), batch=_integer(data, "batch", 1, 4),
                    quick=quick, objective=objective, tau=_tau(data), sampler=sampler,
                    target=_target(data, objective, controllers),
                    fp_tolerated=fp_tolerated, success=success)


def load_tune_spec(path: str | Path) -> TuneSpec:
    """Read and check the tuning spec file ``path``, or the shipped one of that name
    (``fair_comparison``, in :data:`TUNING_DIR`); see :func:`parse_tune_spec`."""
    from ..sweep import SpecError, find_spec

    try:
        path = find_spec(path, TUNING_DIR)
    except SpecError as exc:
        raise TuneSpecError(str(exc)) from None
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TuneSpecError(f"cannot read the spec {str(path)!r}: {exc.strerror or exc}") from None
    return parse_tune_spec(text, str(path))
