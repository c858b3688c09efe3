"""The tuning specification: a TOML file naming controllers, the gains to tune with their bounds, the objective, the constraints and the budget, checked before any run."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from ..study import ControllerSpec, study_specs
from ..study.spec_file import SpecChecks, SpecFileError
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
            "sampler", "target", "constraints", "gains", "map")
_REQUIRED = ("name", "controllers", "budget", "seed", "gains")
_GAIN_KEYS = ("low", "high", "scale", "per_joint")
_CONSTRAINT_KEYS = ("fp_tolerated", "tau", "success")


class TuneSpecError(SpecFileError):
    """A tuning spec that cannot run; the message names the offending key or value."""


#: The shared checks of a spec file (scara_cosim/study/spec_file.py), raising TuneSpecError.
_CHECK = SpecChecks(TuneSpecError)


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


def _integer(data: Mapping, key: str, minimum: int, default: int | None = None) -> int:
    return _CHECK.integer(data.get(key, default), key, minimum)


def _gain_range(spec: ControllerSpec, name: str, entry) -> GainRange:
    where = f"gains.{spec.key}.{name}"
    if not isinstance(entry, Mapping):
        raise TuneSpecError(f"{where} must be a table with low, high and scale, not {entry!r}")
    _CHECK.unknown(entry, _GAIN_KEYS, f"[{where}]")
    _CHECK.required(entry, ("low", "high"), f"[{where}]")
    low = _CHECK.number(entry["low"], f"{where}.low")
    high = _CHECK.number(entry["high"], f"{where}.high")
    scale = _CHECK.one_of(entry.get("scale", "linear"), f"{where}.scale", SCALES)
    if not low < high:
        raise TuneSpecError(f"{where}: low = {low:g} must be below high = {high:g}")
    if scale == "log" and not low > 0.0:
        raise TuneSpecError(f"{where}: a log scale needs low > 0, not {low:g}")
    per_joint = _CHECK.boolean(entry.get("per_joint", False), f"{where}.per_joint")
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
    maps = _CHECK.variable_maps(data, keys)
    try:
        return tuple(study_specs(keys, variable_maps=maps))
    except ValueError as exc:
        raise TuneSpecError(f"controllers: {exc}") from None


def _gains(data: Mapping, controllers) -> dict[str, tuple[GainRange, ...]]:
    table = _CHECK.table(data, "gains", tuple(s.key for s in controllers))
    found = {}
    for spec in controllers:
        entries = _CHECK.table(table, spec.key, within="gains.")
        if not entries:
            raise TuneSpecError(f"gains.{spec.key}: no gain to tune for {spec.key!r}")
        found[spec.key] = tuple(_gain_range(spec, n, e) for n, e in entries.items())
    return found


def _tau(data: Mapping) -> tuple[float, float] | None:
    constraints = _CHECK.table(data, "constraints", _CONSTRAINT_KEYS)
    if "tau" not in constraints:
        return None
    tau = constraints["tau"]
    if not (isinstance(tau, list) and len(tau) == 2):
        raise TuneSpecError(f"constraints.tau = {tau!r} must be two torque limits [joint 1, "
                            "joint 2] in N.m")
    values = tuple(_CHECK.number(v, f"constraints.tau[{i}]") for i, v in enumerate(tau))
    if not all(v > 0.0 for v in values):
        raise TuneSpecError(f"constraints.tau = {tau!r}: each limit must be > 0")
    return values


def _target(data: Mapping, objective: str, controllers) -> tuple[float, float] | None:
    table = _CHECK.table(data, "target", ("zeta", "omega_n"))
    if objective != "surface":
        if table:
            raise TuneSpecError(f"target is only for objective = 'surface', not {objective!r}")
        return None
    _CHECK.required(table, ("zeta", "omega_n"), "[target]", " (objective = 'surface')")
    values = tuple(_CHECK.number(table[k], f"target.{k}") for k in ("zeta", "omega_n"))
    if not all(v > 0.0 for v in values):
        raise TuneSpecError(f"target = {dict(table)!r}: zeta and omega_n must be > 0")
    plain = [s.key for s in controllers if "lp" not in getattr(s.build(), "gains", dict)()]
    if plain:
        raise TuneSpecError(f"objective = 'surface' needs sliding-mode laws; {plain[0]!r} has "
                            "no surface")
    return values


def _fp_tolerated(data: Mapping) -> float | None:
    from ..model import fp_ceiling

    constraints = _CHECK.table(data, "constraints", _CONSTRAINT_KEYS)
    if "fp_tolerated" not in constraints:
        return None
    fp = _CHECK.number(constraints["fp_tolerated"], "constraints.fp_tolerated")
    ceiling = fp_ceiling()
    if not 1.0 <= fp < ceiling:
        raise TuneSpecError(f"constraints.fp_tolerated = {fp:g} is impossible: FP must lie in "
                            f"[1, {ceiling:.2f}), below the ceiling where M stops being "
                            "positive definite (docs/model.md)")
    return fp


def _success(data: Mapping, quick: bool):
    from ..sweep import SpecError, find_spec, load_spec

    constraints = _CHECK.table(data, "constraints", _CONSTRAINT_KEYS)
    if "success" not in constraints:
        return None
    table = _CHECK.table(constraints, "success", ("spec", "p"), within="constraints.")
    _CHECK.required(table, ("spec", "p"), "[constraints.success]")
    p = _CHECK.number(table["p"], "constraints.success.p")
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
    data = _CHECK.parse(text, source)
    _CHECK.unknown(data, TOP_KEYS, f"the top level of {source}")
    _CHECK.required(data, _REQUIRED, source, f" (required: {', '.join(_REQUIRED)})")
    controllers = _controllers(data)
    objective = _CHECK.one_of(data.get("objective", "ise"), "objective", OBJECTIVES)
    quick = _CHECK.boolean(data.get("quick", False), "quick")
    sampler = _CHECK.one_of(data.get("sampler", "tpe"), "sampler", SAMPLERS)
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
    return parse_tune_spec(_CHECK.read(path), str(path))
