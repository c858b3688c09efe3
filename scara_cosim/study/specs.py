"""The reproduction study: the paper's controllers, our named variants, and the probe runs."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Iterable, Mapping

from scara_cosim.control.registry import is_import_path, make_controller
from scara_cosim.control.surface_design import design_surface
from scara_cosim.model.kinematics import inverse_kinematics
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.trajectory import FlowerTrajectory

from .experiments import ControllerSpec, RunTask, as_spec, experiment
from .paper import PAPER_LABELS

__all__ = ["DESIGNED_ZETA", "SMOOTH_FRICTION_EPS", "designed_smcd_gains", "study_specs",
           "study_labels", "short_label", "Difference", "Probe", "probes", "apply_gain_changes"]

#: Damping ratio of the variant SMCD surface: > 1, so lp^2 > 4 ld li holds (paper eq. 18).
DESIGNED_ZETA = 1.2


def designed_smcd_gains(zeta: float = DESIGNED_ZETA) -> dict[str, float]:
    """(lp, li) of an SMCD surface with the paper's ld and natural frequency and damping zeta.

    Uses :func:`scara_cosim.control.surface_design.design_surface`; zeta > 1 meets the
    paper's own condition lp^2 > 4 ld li for distinct real roots.
    """
    g = make_controller("smcd").gains()
    ld, li = g["ld"][0], g["li"][0]
    lp_d, li_d = design_surface(ld, zeta, math.sqrt(li / ld))
    return {"lp": float(lp_d), "li": float(li_d)}


def study_specs(keys: Iterable[str] | None = None,
                gain_changes: Mapping[str, Mapping[str, object]] | None = None
                ) -> tuple[ControllerSpec, ...]:
    """The controllers of the reproduction, in report order.

    The paper's four with the paper's values, then two variants that are not the paper's:
    ``smcd-task`` (the SMCD on the Cartesian error) and ``smcd-designed`` (the SMCD with a
    surface that meets lp^2 > 4 ld li, from :func:`designed_smcd_gains`). A key may also
    be an import path ``package.module:ClassName``: a law of your own with its class's
    defaults, labelled by its class, with no paper value (see
    :func:`~scara_cosim.study.experiments.as_spec`).

    Parameters
    ----------
    keys : iterable of str, optional
        Keep only these, in this order.
    gain_changes : mapping, optional
        Key to gain changes (``{"pd": {"kp": 60}}``); a changed paper controller is no
        longer labelled as the paper's.

    Raises
    ------
    ValueError
        For an unknown key, an import path that does not resolve or a bad gain (the
        message names it; a :class:`~scara_cosim.control.registry.ControllerError` for the
        last two).
    """
    specs = [ControllerSpec(k, k, (), PAPER_LABELS[k], paper=True) for k in PAPER_LABELS]
    specs.append(ControllerSpec("smcd-task", "smcd-task", (), "SMCD, task space (not the paper's)"))
    specs.append(ControllerSpec(
        "smcd-designed", "smcd", tuple(designed_smcd_gains().items()),
        f"SMCD, surface with zeta = {DESIGNED_ZETA:g} (not the paper's)"))
    by_key = {s.key: s for s in specs}
    chosen = list(by_key) if keys is None else list(keys)
    unknown = [k for k in chosen if k not in by_key and not is_import_path(k)]
    if unknown:
        raise ValueError(f"unknown controller key(s) {unknown}; choose from {list(by_key)} "
                         "or give an import path 'package.module:ClassName'")
    return tuple(apply_gain_changes([by_key[k] if k in by_key else as_spec(k) for k in chosen],
                                    gain_changes or {}))


def study_labels() -> dict[str, str]:
    """Key to label of every controller of the study, as tables and figures name them."""
    return {spec.key: spec.label for spec in study_specs()}


def short_label(label: str) -> str:
    """A label without its parenthesised remark, for axes and prose.

    ``"SMCD, task space (not the paper's)"`` becomes ``"SMCD, task space"``; a label
    without one is returned as it is.
    """
    return label.split(" (")[0]


def apply_gain_changes(specs: Iterable[ControllerSpec],
                       changes: Mapping[str, Mapping[str, object]]) -> list[ControllerSpec]:
    """Specs with the gain changes of their key applied (and relabelled when changed)."""
    out = []
    keys = set()
    for spec in specs:
        keys.add(spec.key)
        change = dict(changes.get(spec.key, {}))
        if change:
            text = ", ".join(f"{k}={v}" for k, v in change.items())
            # Drop only our own suffix: a label of your own may hold parentheses.
            base = spec.label.removesuffix(" (not the paper's)")
            spec = dataclasses.replace(spec.with_gains(**change), label=f"{base} with {text}")
        out.append(spec)
    missing = set(changes) - keys
    if missing:
        raise ValueError(f"gain changes for {sorted(missing)}, which is not in the study")
    return out


class Difference(enum.Enum):
    """A difference from the paper that a probe run measures."""

    C21_COEFFICIENT = "the printed C21 coefficient"
    INITIAL_POSE = "the unstated initial pose"
    FRICTION_LAW = "the friction law"


@dataclasses.dataclass(frozen=True)
class Probe:
    """One extra run that backs a "where we differ from the paper" entry with a number.

    Attributes
    ----------
    key : str
        Name of the result.
    baseline : str
        Key of the experiment-1 result it is compared with.
    what : str
        What differs from the baseline run.
    task : RunTask
    difference : Difference
        The difference from the paper it measures (the report's entry it backs).
    """

    key: str
    baseline: str
    what: str
    task: RunTask
    difference: Difference


#: Width of the smooth friction fc tanh(qd / eps) of the friction probe, in rad/s.
SMOOTH_FRICTION_EPS = 1e-3


def probes(specs: Iterable[ControllerSpec], quick: bool = False,
           fmu: str | None = None) -> tuple[Probe, ...]:
    """Experiment-1 runs that change one thing the paper prints or leaves open.

    With PD as printed in the study: the C21 coefficient at its skew-symmetric value, and
    the start pose on the trajectory instead of stretched. With PD+G as printed: smooth
    friction fc tanh(qd/eps) in the plant and in the compensation (the paper writes
    ``sig(qd)``) instead of fc sign(qd) with stiction.
    """
    paper = {s.key for s in specs if s.paper}
    exp = experiment(1, quick)
    params = nominal_parameters()
    out = []
    if "pd" in paper:
        p0 = FlowerTrajectory().task_space(0.0)[0]
        q_start = tuple(float(v) for v in inverse_kinematics(p0[0], p0[1], params))
        base = RunTask("pd", exp.t_end, fmu=fmu)
        out.append(Probe("pd-c21-skew", "pd",
                         f"plant C21 coefficient {params.C12_s2:g} (skew-symmetric) instead "
                         f"of the printed {params.C21_s2:g}",
                         dataclasses.replace(base, overrides=(("C21_s2", params.C12_s2),)),
                         Difference.C21_COEFFICIENT))
        out.append(Probe("pd-start-on-path", "pd",
                         f"start at rest on the flower, q = ({q_start[0]:.4f}, "
                         f"{q_start[1]:.4f}) rad, instead of stretched along x",
                         dataclasses.replace(base, q0=q_start), Difference.INITIAL_POSE))
    if "pdg" in paper:
        smooth = dataclasses.replace(params, friction_eps=SMOOTH_FRICTION_EPS)
        out.append(Probe("pdg-smooth-friction", "pdg",
                         f"friction fc tanh(qd / {SMOOTH_FRICTION_EPS:g} rad/s) in the plant "
                         "and in the compensation instead of fc sign(qd) with stiction",
                         RunTask("pdg", exp.t_end, fmu=fmu, gains={"params": smooth},
                                 overrides=(("friction_eps", SMOOTH_FRICTION_EPS),)),
                         Difference.FRICTION_LAW))
    return tuple(out)
