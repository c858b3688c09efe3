"""The modelling choices hypotheses are made of: friction laws, the C21 coefficient, and how a choice is recorded."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence

from scara_cosim.model import nominal_parameters
from scara_cosim.study import EXPERIMENTS
from scara_cosim.study.probe_runs import SMOOTH_FRICTION_EPS

from .hypotheses import FreeParameter, Hypothesis
from .runs import ForensicRun

__all__ = ["FRICTIONS", "friction_values", "friction_law_of", "friction_label", "c21_skew",
           "describe", "Setting", "hypothesis", "with_gains", "with_values"]

#: Friction laws a run can use, in the plant or in what a controller compensates.
FRICTIONS = ("sign", "smooth", "viscous", "none")


def friction_values(kind: str, eps: float | None = None) -> dict[str, float]:
    """Parameter values (FMU names, also :class:`PlantParameters` fields) of a friction law.

    ``sign``: fc sign(qd) with exact stiction (the defaults); ``smooth``: fc tanh(qd/eps);
    ``viscous``: the paper's word for f taken literally, fc qd, added to the viscous
    diagonal of C; ``none``: no Coulomb term. A smooth law with fc = 0 is used for
    "viscous" and "none" so that the FMU has no stiction modes to switch.

    Raises
    ------
    ValueError
        For an unknown kind, or ``smooth`` without a positive eps.
    """
    p = nominal_parameters()
    if kind == "sign":
        return {}
    if kind == "smooth":
        if eps is None or not eps > 0.0:
            raise ValueError(f"smooth friction needs eps > 0, got {eps!r}")
        return {"friction_eps": float(eps)}
    if kind == "viscous":
        return {"fc1": 0.0, "fc2": 0.0, "friction_eps": 1.0,
                "C11_0": p.C11_0 + p.fc1, "C22_0": p.C22_0 + p.fc2}
    if kind == "none":
        return {"fc1": 0.0, "fc2": 0.0, "friction_eps": 1.0}
    raise ValueError(f"friction {kind!r} is not one of {FRICTIONS}")


def friction_law_of(plant: Mapping[str, float]) -> str:
    """Which of :data:`FRICTIONS` a run's plant changes (``ForensicRun.plant``) amount to:
    the inverse of :func:`friction_values`, whatever eps a smooth law has."""
    p = nominal_parameters()
    if plant.get("fc1", p.fc1) == 0.0 and plant.get("fc2", p.fc2) == 0.0:
        viscous = plant.get("C11_0", p.C11_0) != p.C11_0 or plant.get("C22_0", p.C22_0) != p.C22_0
        return "viscous" if viscous else "none"
    return "smooth" if plant.get("friction_eps", p.friction_eps) > 0.0 else "sign"


def friction_label(kind: str, eps: float | None = None) -> str:
    """Plain words for a friction law."""
    p = nominal_parameters()
    return {
        "sign": "fc sign(qd) with exact stiction",
        "smooth": f"fc tanh(qd / eps), eps = {eps:g} rad/s" if eps else "fc tanh(qd / eps)",
        "viscous": (f"viscous fc qd (fc = {p.fc1:g}, {p.fc2:g} N.m.s/rad added to the "
                    "diagonal of C)"),
        "none": "no Coulomb friction",
    }[kind]


def c21_skew() -> dict[str, float]:
    """C21 at the value skew-symmetry of Mdot - 2C needs (C12's), instead of the printed one."""
    return {"C21_s2": nominal_parameters().C12_s2}


def _plain(value):
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def describe(config: ForensicRun) -> dict:
    """The fixed part of a configuration, in JSON-ready form, for the record."""
    out = {"controller": config.controller, "loop": config.loop, "t_end": config.t_end,
           "q0": list(config.q0)}
    if config.loop == "sampled":
        out["dt"] = config.dt
        out["sums"] = config.rule
    else:
        out["sums"] = "exact (ODE quadrature states)"
    out["gains"] = {k: _plain(v) for k, v in config.gains} or "the paper's / the defaults"
    out["plant"] = {k: v for k, v in config.plant} or "as printed"
    out["controller_model"] = {k: v for k, v in config.model} or "as printed"
    return out


@dataclasses.dataclass(frozen=True)
class Setting:
    """What every hypothesis of one forensics run shares.

    Attributes
    ----------
    t_end : float
        Run length (experiment 1's as in the paper; shorter for ``--quick``).
    fmu : str or None
        FMU path for the workers.
    friction_eps : float
        Width of the smooth friction of the rows' fixed smooth-friction hypothesis (the
        reproduction's friction probe; the "-fit" hypotheses free it).
    """

    t_end: float = EXPERIMENTS[1].t_end
    fmu: str | None = None
    friction_eps: float = SMOOTH_FRICTION_EPS

    def base(self, controller: str, **fields) -> ForensicRun:
        """A run of ``controller`` as printed (sampled at 1 ms, sign friction, q0 = 0)."""
        return ForensicRun(controller, t_end=self.t_end, fmu=self.fmu, **fields)


def hypothesis(row: str, name: str, description: str, base: ForensicRun,
               free: Sequence[FreeParameter] = (),
               apply: Callable[[ForensicRun, Mapping[str, float]], ForensicRun] | None = None,
               notes: Callable[[Mapping[str, float]], dict] | None = None,
               local_fits: int = 1, **fixed_words) -> Hypothesis:
    """A hypothesis whose runs are ``base`` changed by ``apply(base, values)``.

    The record of the fixed choices is derived from ``base`` itself (so it is what ran),
    plus ``fixed_words`` in plain words.
    """
    if free and apply is None:
        raise ValueError(f"hypothesis {name!r} has free parameters but no way to apply them")

    def configure(values: Mapping[str, float]) -> ForensicRun:
        return apply(base, values) if free else base

    fixed = describe(base)
    fixed.update(fixed_words)
    return Hypothesis(row=row, name=name, description=description, free=tuple(free),
                      fixed=fixed, configure=configure, notes=notes, local_fits=local_fits)


def with_gains(mapping: Mapping[str, str | tuple[str, str]]):
    """An ``apply`` that sets gains from free values.

    ``{"kp": "kp"}`` sets gain kp to the free value kp (both joints);
    ``{"kp": ("kp1", "kp2")}`` sets it per joint.
    """
    def apply(base: ForensicRun, values: Mapping[str, float]) -> ForensicRun:
        gains = dict(base.gains)
        for gain, source in mapping.items():
            if isinstance(source, tuple):
                gains[gain] = tuple(float(values[s]) for s in source)
            else:
                gains[gain] = float(values[source])
        return base.replace(gains=gains)
    return apply


def with_values(plant: Mapping[str, str] = (), model: Mapping[str, str] = (),
                fields: Mapping[str, str] = ()):
    """An ``apply`` that sets plant parameters, controller-model parameters or run fields.

    Each mapping is target name to free-parameter name, e.g. ``plant={"friction_eps":
    "eps"}`` or ``fields={"dt": "dt"}``.
    """
    plant, model, fields = dict(plant), dict(model), dict(fields)

    def apply(base: ForensicRun, values: Mapping[str, float]) -> ForensicRun:
        p = dict(base.plant) | {k: float(values[v]) for k, v in plant.items()}
        m = dict(base.model) | {k: float(values[v]) for k, v in model.items()}
        f = {k: float(values[v]) for k, v in fields.items()}
        return base.replace(plant=p, model=m, **f)
    return apply
