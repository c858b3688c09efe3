"""The sweep specification: a TOML study file parsed, checked before any run, and hashed."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

from ..control import is_fmu_path, is_import_path
from ..model import ParameterError
from ..model.parameters import check_parameter, parameter_variables
from ..sim import DEFAULT_DIVERGENCE_BOUND, DEFAULT_DT
from ..study import EXPERIMENTS, study_specs
from ..study.experiments import TOLERATED_ERROR
from ..study.spec_file import SpecChecks, SpecFileError
from ..study.specs import apply_gain_changes
from .sampling import DISTRIBUTIONS, factor_bounds

__all__ = ["SpecError", "Uncertain", "SweepSpec", "parse_spec", "load_spec", "ENGINE_VERSION",
           "TOP_KEYS", "STUDIES_DIR", "shipped_studies", "find_spec"]

#: The study specs shipped with the package (package data, so installed from a wheel too):
#: uncertainty.toml (the reproduction's) and friction_modes.toml (the stick/slip check).
STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"

#: Part of every spec hash: bump it when a run's definition changes, so that --resume
#: refuses to mix rows computed under two definitions.
ENGINE_VERSION = 1

TOP_KEYS = ("name", "controllers", "samples", "seed", "t_end", "dt", "divergence_bound", "gains",
            "perturbation", "uncertain", "noise", "limits", "grid", "success", "quick", "map")
_REQUIRED = ("name", "controllers", "samples", "seed")
# a sweep run is as long as the paper's experiment 1 unless the spec says otherwise
_DEFAULT_T_END = EXPERIMENTS[1].t_end
_TABLE_KEYS = {"perturbation": ("fp", "t_perturb"), "noise": ("q", "qd"), "limits": ("tau",),
               "success": ("max_error", "after"), "grid": ("dt", "gains"),
               "quick": ("samples", "t_end")}


class SpecError(SpecFileError):
    """A spec that cannot run; the message names the offending key or value."""


#: The shared checks of a spec file (scara_cosim/study/spec_file.py), raising SpecError.
_CHECK = SpecChecks(SpecError)
_number, _integer, _unknown = _CHECK.number, _CHECK.integer, _CHECK.unknown


@lru_cache(maxsize=1)
def _study() -> dict:
    return {s.key: s for s in study_specs()}


@dataclasses.dataclass(frozen=True)
class Uncertain:
    """One uncertain plant parameter: its distribution of factors of the nominal value."""

    name: str
    distribution: str
    params: tuple[tuple[str, object], ...]
    nominal: float

    def param_dict(self) -> dict:
        """The distribution's parameters as a dict."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.params}


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (see docs/sweep.md for the file format).

    Attributes
    ----------
    name : str
    controllers : tuple of str
        Study keys, in run order.
    samples, seed : int
    t_end : float
    dts : tuple of float
        Communication steps; more than one when ``dt_gridded``.
    dt_gridded : bool
        True when ``[grid] dt`` gave the steps (dt is then a column of the results).
    divergence_bound : float
        Tracking-error norm (m) at which the master stops a run as diverged.
    perturbation : tuple (fp, t_perturb) or None
    uncertain : tuple of Uncertain
    noise : tuple (std_q, std_qd) or None
    limits : tuple (tau1_max, tau2_max) or None
    gains : tuple of (key, ((name, value), ...))
        Fixed gain changes per controller key.
    gain_grid : tuple of (key, ((name, (value, ...)), ...))
        Gridded gains per controller key.
    max_error, after : float
        Success: the run completes and its error norm stays below ``max_error`` from
        ``after`` to the end.
    maps : tuple of (key, VariableMap)
        The controller FMUs' variable maps (``[map."ctrl.fmu"]``).
    quick : bool
        True when the ``[quick]`` table's values replaced the top-level ones.
    source : str
        The TOML text it was parsed from (not part of the hash).
    """

    name: str
    controllers: tuple[str, ...]
    samples: int
    seed: int
    t_end: float
    dts: tuple[float, ...]
    dt_gridded: bool
    divergence_bound: float
    perturbation: tuple[float, float] | None
    uncertain: tuple[Uncertain, ...]
    noise: tuple[float, float] | None
    limits: tuple[float, float] | None
    gains: tuple
    gain_grid: tuple
    max_error: float
    after: float
    maps: tuple = ()
    quick: bool = False
    source: str = dataclasses.field(default="", compare=False, repr=False)

    def controller_spec(self, key: str):
        """The study's ControllerSpec of ``key`` with this spec's fixed gain changes
        (labelled with them, as ``--gain`` labels a changed controller)."""
        changes = dict(dict(self.gains).get(key, ()))
        return apply_gain_changes(study_specs([key], variable_maps=_maps_of(dict(self.maps), key)),
                                  {key: changes} if changes else {})[0]

    def grid_of(self, key: str) -> list[dict]:
        """The grid points of controller ``key``: dicts with "dt" and gridded gains."""
        names_values = dict(self.gain_grid).get(key, ())
        names = [n for n, _ in names_values]
        combos = itertools.product(self.dts, *(vals for _, vals in names_values))
        return [{"dt": c[0], **dict(zip(names, c[1:]))} for c in combos]

    def canonical(self) -> dict:
        """The spec with every default filled in, as plain JSON data (hashed, and kept)."""
        data = dataclasses.asdict(self)
        del data["source"]
        data["uncertain"] = [{"name": u.name, "distribution": u.distribution,
                              "nominal": u.nominal, **u.param_dict()} for u in self.uncertain]
        data["gains"] = {k: dict(v) for k, v in self.gains}
        data["gain_grid"] = {k: {n: list(vals) for n, vals in v} for k, v in self.gain_grid}
        if self.maps:  # a spec without maps keeps the hash it always had
            data["maps"] = {k: m.text for k, m in self.maps}
        else:
            del data["maps"]
        data["engine_version"] = ENGINE_VERSION
        return json.loads(json.dumps(data))

    def hash(self) -> str:
        """SHA-256 of :meth:`canonical`: equal for specs that define the same runs."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @property
    def n_runs(self) -> int:
        """Number of runs: samples times grid points, summed over controllers."""
        return sum(len(self.grid_of(k)) for k in self.controllers) * self.samples


# -- checking values (the rest is the shared SpecChecks) ----------------------------------

def _pair(value, where: str) -> tuple[float, float]:
    if isinstance(value, list):
        if len(value) != 2:
            raise SpecError(f"{where} = {value!r} must be one number or two")
        return (_number(value[0], f"{where}[0]", low=0.0, low_open=True),
                _number(value[1], f"{where}[1]", low=0.0, low_open=True))
    v = _number(value, where, low=0.0, low_open=True)
    return v, v


def _gain_value(value, where: str, fmu: bool = False):
    """A gain as TOML gives it: a number or a list of two numbers (checked by the law);
    for a controller FMU (``fmu``) also a boolean or a string (an enumeration item),
    which its parameter's type checks."""
    if fmu and isinstance(value, (bool, str)):
        return value
    if isinstance(value, list):
        if len(value) != 2:
            raise SpecError(f"{where} = {value!r} must be one number or two")
        return tuple(_number(v, f"{where}[{i}]") for i, v in enumerate(value))
    return _number(value, where)


# -- sections ----------------------------------------------------------------------------

def _maps_of(maps: Mapping, key: str) -> dict:
    return {key: maps[key]} if key in maps else {}


def _controllers(data: Mapping, maps: Mapping) -> tuple[str, ...]:
    keys = data["controllers"]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) for k in keys):
        raise SpecError(f"controllers = {keys!r} must be a non-empty list of study keys")
    accepted = list(_study())
    for k in keys:
        if is_fmu_path(k) or is_import_path(k):
            try:  # built here, as every command checks a name before any run
                study_specs([k], variable_maps=_maps_of(maps, k))
            except ValueError as exc:  # no such module or class, or an FMU off the interface
                raise SpecError(f"controllers: {exc}") from None
        elif k not in accepted:
            raise SpecError(f"unknown controller {k!r} in controllers; accepted: "
                            f"{', '.join(accepted)}, an import path 'package.module:ClassName' "
                            "or the path of a controller FMU")
    if len(set(keys)) != len(keys):
        raise SpecError(f"controllers = {keys!r} lists a key twice")
    return tuple(keys)


def _check_gains(key: str, gains: Mapping, where: str, maps: Mapping) -> None:
    spec = study_specs([key], variable_maps=_maps_of(maps, key))[0]
    try:
        spec.with_gains(**gains)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{where}: {exc}") from None


def _fmu_values(key: str, name: str, values, maps: Mapping) -> list:
    """A controller FMU's gridded parameter values as its type has them (an enumeration's
    item by its value, a Boolean as a bool), so that the grid's column holds numbers."""
    description = study_specs([key], variable_maps=_maps_of(maps, key))[0].description
    return [description.checked_gains({name: v})[name] for v in values]


def _fixed_gains(data: Mapping, controllers, maps: Mapping) -> tuple:
    table = _CHECK.table(data, "gains")
    _unknown(table, controllers, "[gains] (controller keys of this spec)")
    out = []
    for key, gains in table.items():
        if not isinstance(gains, dict):
            raise SpecError(f"gains.{key} must be a table of gains, not {gains!r}")
        values = {n: _gain_value(v, f"gains.{key}.{n}", is_fmu_path(key))
                  for n, v in gains.items()}
        _check_gains(key, values, f"[gains.{key}]", maps)
        out.append((key, tuple(values.items())))
    return tuple(out)


def _gain_grid(grid: Mapping, controllers, fixed: tuple, maps: Mapping) -> tuple:
    table = _CHECK.table(grid, "gains", within="grid.")
    _unknown(table, controllers, "[grid.gains] (controller keys of this spec)")
    fixed = {k: dict(v) for k, v in fixed}
    out = []
    for key, gains in table.items():
        if not isinstance(gains, dict) or not gains:
            raise SpecError(f"grid.gains.{key} must be a table of gain lists, not {gains!r}")
        entries = []
        for name, values in gains.items():
            where = f"grid.gains.{key}.{name}"
            if name in fixed.get(key, {}):
                raise SpecError(f"{where} is also fixed in [gains.{key}]; give it once")
            if not isinstance(values, list) or not values:
                raise SpecError(f"{where} = {values!r} must be a non-empty list of values")
            vals = tuple(_gain_value(v, f"{where}[{i}]", is_fmu_path(key))
                         for i, v in enumerate(values))
            for v in vals:
                _check_gains(key, {**fixed.get(key, {}), name: v}, where, maps)
            if is_fmu_path(key):  # the values of their types: a column of numbers
                vals = tuple(_fmu_values(key, name, vals, maps))
            entries.append((name, vals))
        out.append((key, tuple(entries)))
    return tuple(out)


def _timing(data: Mapping, grid: Mapping) -> tuple[float, tuple[float, ...], bool]:
    t_end = _number(data.get("t_end", _DEFAULT_T_END), "t_end", low=0.0, low_open=True)
    if "dt" in grid and "dt" in data:
        raise SpecError("dt is given at the top level and in [grid]; give one of them")
    if "dt" in grid:
        if not isinstance(grid["dt"], list) or not grid["dt"]:
            raise SpecError(f"grid.dt = {grid['dt']!r} must be a non-empty list of steps")
        dts = tuple(_number(v, f"grid.dt[{i}]", low=0.0, low_open=True)
                    for i, v in enumerate(grid["dt"]))
        if len(set(dts)) != len(dts):
            raise SpecError(f"grid.dt = {list(dts)!r} lists a step twice")
    else:
        dts = (_number(data.get("dt", DEFAULT_DT), "dt", low=0.0, low_open=True),)
    for dt in dts:
        steps = t_end / dt
        if dt > t_end or abs(steps - round(steps)) > 1e-9 * steps:
            raise SpecError(f"dt = {dt!r} does not divide t_end = {t_end!r} into whole steps")
    return t_end, dts, "dt" in grid


def _perturbation(data: Mapping, t_end: float) -> tuple[float, float] | None:
    table = _CHECK.table(data, "perturbation", _TABLE_KEYS["perturbation"])
    if not table:
        return None
    _CHECK.required(table, ("fp", "t_perturb"), "[perturbation]")
    return (_number(table["fp"], "perturbation.fp", low=0.0, low_open=True),
            _number(table["t_perturb"], "perturbation.t_perturb", low=0.0, high=t_end))


def _one_uncertain(name: str, entry, perturbed: bool) -> Uncertain:
    where = f"[uncertain.{name}]"
    params = parameter_variables()
    if name not in params:
        raise SpecError(f"unknown FMU parameter {name!r} in [uncertain]; accepted: "
                        f"{', '.join(params)}")
    if not isinstance(entry, dict):
        raise SpecError(f"{where} must be a table with a distribution, not {entry!r}")
    if name == "FP" and perturbed:
        raise SpecError("FP is both uncertain and set by [perturbation]; give it once")
    var = params[name]
    if not var.start:
        raise SpecError(f"{where}: the nominal value of {name} is {var.start!r}, so factors "
                        "of it cannot vary it")
    dist = entry.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise SpecError(f"unknown distribution {dist!r} in {where}; accepted: "
                        f"{', '.join(DISTRIBUTIONS)}")
    required, optional = DISTRIBUTIONS[dist]
    _unknown(entry, ("distribution", *required, *optional), f"{where} ({dist})")
    _CHECK.required(entry, required, f"{where} ({dist})")
    values = _distribution_params(dist, entry, where)
    _check_bounds(var, dist, values, where)
    return Uncertain(name, dist, tuple(values.items()), float(var.start))


def _distribution_params(dist: str, entry: Mapping, where: str) -> dict:
    if dist == "choice":
        vals = entry["values"]
        if not isinstance(vals, list) or not vals:
            raise SpecError(f"{where}: values = {vals!r} must be a non-empty list of factors")
        return {"values": tuple(_number(v, f"{where} values[{i}]") for i, v in enumerate(vals))}
    out = {k: _number(entry[k], f"{where} {k}") for k in entry if k != "distribution"}
    if dist == "uniform" and not out["low"] < out["high"]:
        raise SpecError(f"{where}: low = {out['low']!r} must be < high = {out['high']!r}")
    for key in ("std", "sigma"):
        if key in out and not out[key] > 0.0:
            raise SpecError(f"{where}: {key} = {out[key]!r} must be > 0")
    if dist == "lognormal":
        out.setdefault("mu", 0.0)
    return out


def _check_bounds(var, dist: str, values: Mapping, where: str) -> None:
    """Refuse a bounded distribution that reaches values the FMU rejects (min, min_exclusive)."""
    lo, hi = factor_bounds(dist, values)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return  # unbounded: a rare draw out of range becomes a "rejected" row
    smallest = min(lo * var.start, hi * var.start)
    try:
        check_parameter(var.name, smallest)
    except ParameterError as exc:
        raise SpecError(f"{where}: the distribution reaches {exc}") from None


def _noise_limits(data: Mapping):
    noise = _CHECK.table(data, "noise", _TABLE_KEYS["noise"])
    std = tuple(_number(noise.get(k, 0.0), f"noise.{k}", low=0.0) for k in ("q", "qd"))
    limits = _CHECK.table(data, "limits", _TABLE_KEYS["limits"])
    if limits and "tau" not in limits:
        raise SpecError("[limits] needs tau = [tau1_max, tau2_max] (N.m)")
    tau = _pair(limits["tau"], "limits.tau") if limits else None
    return (std if any(std) else None), tau


def _success(data: Mapping, t_end: float, perturbation) -> tuple[float, float]:
    table = _CHECK.table(data, "success", _TABLE_KEYS["success"])
    max_error = _number(table.get("max_error", TOLERATED_ERROR), "success.max_error", low=0.0,
                        low_open=True)
    default_after = perturbation[1] if perturbation else 0.5 * t_end
    after = _number(table.get("after", default_after), "success.after", low=0.0, high=t_end)
    return max_error, after


def _apply_quick(data: dict, quick: bool) -> None:
    """Check ``[quick]`` and, for the quick variant, let its values replace the top level's."""
    table = _CHECK.table(data, "quick", _TABLE_KEYS["quick"])
    del data["quick"]
    if quick:
        data.update(table)


def parse_spec(text: str, source: str = "spec", quick: bool = False) -> SweepSpec:
    """Parse and check a spec given as TOML text; nothing runs.

    With ``quick``, the values of the optional ``[quick]`` table (``samples``, ``t_end``)
    replace the top-level ones: a small variant of the same study.

    Raises
    ------
    SpecError
        For a TOML syntax error, an unknown key, parameter or distribution (the message
        names it and the accepted ones), or a bad value.

    See Also
    --------
    load_spec, find_spec, scara_cosim.sweep.run_sweep

    Examples
    --------
    >>> from scara_cosim.sweep import parse_spec
    >>> spec = parse_spec('''name = "pd"
    ... controllers = ["pd"]
    ... samples = 4
    ... seed = 1
    ... t_end = 0.5''')
    >>> spec.name, spec.controllers, spec.samples, spec.t_end
    ('pd', ('pd',), 4, 0.5)
    """
    data = _CHECK.parse(text, source)
    _unknown(data, TOP_KEYS, f"the top level of {source}")
    if "quick" in data:
        _apply_quick(data, quick)
    _CHECK.required(data, _REQUIRED, source, f" (required: {', '.join(_REQUIRED)})")
    if not isinstance(data["name"], str) or not data["name"].strip():
        raise SpecError(f"name = {data['name']!r} must be a non-empty string")
    raw = data["controllers"] if isinstance(data["controllers"], list) else []
    maps = _CHECK.variable_maps(data, raw)
    controllers = _controllers(data, maps)
    grid = _CHECK.table(data, "grid", _TABLE_KEYS["grid"])
    t_end, dts, gridded = _timing(data, grid)
    perturbation = _perturbation(data, t_end)
    uncertain = _CHECK.table(data, "uncertain")
    noise, limits = _noise_limits(data)
    fixed = _fixed_gains(data, controllers, maps)
    max_error, after = _success(data, t_end, perturbation)
    return SweepSpec(
        name=data["name"].strip(), controllers=controllers,
        samples=_integer(data["samples"], "samples", 1), seed=_integer(data["seed"], "seed", 0),
        t_end=t_end, dts=dts, dt_gridded=gridded,
        divergence_bound=_number(data.get("divergence_bound", DEFAULT_DIVERGENCE_BOUND),
                                 "divergence_bound", low=0.0, low_open=True),
        perturbation=perturbation,
        uncertain=tuple(_one_uncertain(n, e, perturbation is not None)
                        for n, e in uncertain.items()),
        noise=noise, limits=limits, gains=fixed,
        gain_grid=_gain_grid(grid, controllers, fixed, maps), max_error=max_error, after=after,
        maps=tuple(maps.items()), quick=quick, source=text)


def shipped_studies(folder: Path = STUDIES_DIR) -> list[str]:
    """The names of the study specs shipped with the package (``folder/NAME.toml``; the
    tuning specs are in their own folder, ``STUDIES_DIR/tuning``)."""
    return sorted(p.stem for p in folder.glob("*.toml"))


def find_spec(spec: str | Path, folder: Path = STUDIES_DIR) -> Path:
    """The spec file ``spec`` names: the file itself when it exists, else the shipped study
    of that name in ``folder`` (``uncertainty``), so that an installed package's studies
    need no path.

    Raises
    ------
    SpecError
        If there is no such file and no shipped study of that name (the message lists them).
    """
    path = Path(spec)
    try:
        exists = path.exists()
    except OSError:  # a name too long for the system: no such file
        exists = False
    if exists or path.suffix or len(path.parts) > 1:
        return path
    if str(spec) in shipped_studies(folder):
        return folder / f"{spec}.toml"
    raise SpecError(f"no spec file {str(spec)!r}, and no shipped study of that name; the "
                    f"shipped studies are {', '.join(shipped_studies(folder))}")


def load_spec(path: str | Path, quick: bool = False) -> SweepSpec:
    """Read and check the spec file ``path`` (see :func:`parse_spec`)."""
    return parse_spec(_CHECK.read(path), str(path), quick)
