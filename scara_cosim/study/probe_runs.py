"""The probe runs: experiment-1 runs that each change one thing the paper prints or leaves open."""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Iterable

from scara_cosim.model import FlowerTrajectory, inverse_kinematics, nominal_parameters

from .experiments import ExperimentRun, experiment
from .specs import ControllerSpec

__all__ = ["Difference", "Probe", "SMOOTH_FRICTION_EPS", "probes"]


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
    task : ExperimentRun
    difference : Difference
        The difference from the paper it measures (the report's entry it backs).
    """

    key: str
    baseline: str
    what: str
    task: ExperimentRun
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
        base = ExperimentRun("pd", exp.t_end, fmu=fmu)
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
                         ExperimentRun("pdg", exp.t_end, fmu=fmu, gains={"params": smooth},
                                       overrides=(("friction_eps", SMOOTH_FRICTION_EPS),)),
                         Difference.FRICTION_LAW))
    return tuple(out)
