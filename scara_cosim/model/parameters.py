"""The plant's variables and nominal parameters, read from the one source plant_variables.toml."""

from __future__ import annotations

import dataclasses
import tomllib
from functools import lru_cache
from importlib import resources

__all__ = [
    "Variable",
    "PlantParameters",
    "plant_variables",
    "nominal_parameters",
    "model_info",
]

_SOURCE = "plant_variables.toml"


@dataclasses.dataclass(frozen=True)
class Variable:
    """One FMU variable as written in ``plant_variables.toml``.

    Attributes
    ----------
    name, causality, variability, unit, description : str
        As in the FMI 2.0 modelDescription.
    value_reference : int
        Position of the variable in the source file (the FMI value reference).
    start : float or None
        Default value; ``None`` for calculated variables.
    state : bool
        True for the four continuous states.
    derivative_of : str or None
        For ``der(...)`` variables, the state they are the derivative of.
    min, min_exclusive : float or None
        Lower bound (inclusive) or strict lower bound checked by the FMU.
    """

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    value_reference: int
    start: float | None = None
    state: bool = False
    derivative_of: str | None = None
    min: float | None = None
    min_exclusive: float | None = None


@lru_cache(maxsize=1)
def _load() -> dict:
    text = resources.files("scara_cosim").joinpath(_SOURCE).read_text(encoding="utf-8")
    return tomllib.loads(text)


def model_info() -> dict:
    """Return the ``[model]`` table (name, description, version) of the source file."""
    return dict(_load()["model"])


@lru_cache(maxsize=1)
def plant_variables() -> tuple[Variable, ...]:
    """Return every FMU variable, in value-reference order."""
    out = []
    for vr, entry in enumerate(_load()["variable"]):
        fields = dict(entry)
        out.append(Variable(value_reference=vr, **fields))
    return tuple(out)


_PARAMETER_NAMES = (
    "FP", "t_perturb", "l1", "l2",
    "M11_0", "M11_c2", "M12_0", "M12_c2", "M22_0",
    "C11_0", "C11_s2", "C12_s2", "C21_s2", "C22_0",
    "fc1", "fc2", "friction_eps", "h_internal",
)


@dataclasses.dataclass(frozen=True)
class PlantParameters:
    """Coefficients of the SR-800 model (docs/model.md), defaults from the single source.

    Use :func:`nominal_parameters` to get the defaults; ``dataclasses.replace`` to vary one.
    """

    FP: float
    t_perturb: float
    l1: float
    l2: float
    M11_0: float
    M11_c2: float
    M12_0: float
    M12_c2: float
    M22_0: float
    C11_0: float
    C11_s2: float
    C12_s2: float
    C21_s2: float
    C22_0: float
    fc1: float
    fc2: float
    friction_eps: float
    h_internal: float

    def as_start_values(self) -> dict[str, float]:
        """Return the parameters as an FMU ``start_values`` mapping."""
        return dataclasses.asdict(self)


@lru_cache(maxsize=1)
def nominal_parameters() -> PlantParameters:
    """Return the nominal plant parameters (FP = 1) from ``plant_variables.toml``."""
    starts = {v.name: v.start for v in plant_variables() if v.causality == "parameter"}
    missing = set(_PARAMETER_NAMES) - set(starts)
    if missing:
        raise KeyError(f"{_SOURCE} lacks parameters {sorted(missing)}")
    return PlantParameters(**{name: float(starts[name]) for name in _PARAMETER_NAMES})
