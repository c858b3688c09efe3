"""Drives the FMU's model exchange with fmpy's CVode, inputs set at every evaluation time."""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from fmpy.sundials import CVodeSolver

from support import fmu_util

__all__ = ["MeEvent", "MeRun", "run_me", "cosim_midpoint"]

TorqueFn = Callable[[float], Sequence[float]]


@dataclasses.dataclass(frozen=True)
class MeEvent:
    """One event: its time, which indicators had a root, the indicators right after it."""

    time: float
    roots: tuple[int, ...]
    indicators_after: tuple[float, ...]
    states_changed: bool


@dataclasses.dataclass
class MeRun:
    """States (q1, q2, qd1, qd2) at the output times, and every event on the way."""

    t: np.ndarray
    states: np.ndarray
    events: list[MeEvent]


class _NoInput:
    """fmpy's solver applies an input in its root function; ours goes in through set_time."""

    def apply(self, time, **_):
        pass


def _event_iteration(fmu):
    changed, defined, next_time = False, False, np.inf
    needed = True
    while needed:
        needed, terminate, _, values_changed, defined, next_time = fmu.newDiscreteStates()
        changed |= bool(values_changed)
        assert not terminate
    return changed, bool(defined), next_time if defined else np.inf


def _cvode(fmu, set_time, t_out, rtol):
    # the step limit is fmpy's own choice for simulate_fmu
    return CVodeSolver(nx=4, nz=2, get_x=fmu.getContinuousStates,
                       set_x=fmu.setContinuousStates, get_dx=fmu.getDerivatives,
                       get_z=fmu.getEventIndicators,
                       get_nominals=fmu.getNominalsOfContinuousStates, set_time=set_time,
                       input=_NoInput(), startTime=float(t_out[0]),
                       maxStep=float(t_out[-1] - t_out[0]) / 50.0, relativeTolerance=rtol,
                       maxNumSteps=100000)


def run_me(files, torque_fn: TorqueFn, t_out: Sequence[float],
           start_values: Mapping[str, float] | None = None, rtol: float = 1e-10,
           reinit: str = "always", parameters_after_init: Mapping[str, float] | None = None,
           fmu_logging: fmu_util.Recorder | None = None) -> MeRun:
    """Integrate the FMU's model exchange with CVode (BDF, fmpy's binding) over ``t_out``.

    The torques ``torque_fn(t)`` are set at every time the solver evaluates the model, so
    an interpolated or smooth input is followed exactly. After every event the solver is
    restarted when ``reinit == "always"`` (as fmpy does) or only when the FMU reports
    changed state values (``"when_changed"``, as the Reference-FMUs' fmusim does).
    ``parameters_after_init`` are set in the first event mode, after initialisation.
    """
    t_out = np.asarray(t_out, dtype=float)
    fmu = fmu_util.instantiate(files, "me", start_values, recorder=fmu_logging,
                               initialize=False)
    tau_vr = [files.vr["tau1"], files.vr["tau2"]]
    state_vr = [files.vr[n] for n in fmu_util.STATE_NAMES]

    def set_time(t):
        fmu.setTime(t)
        fmu.setReal(tau_vr, [float(v) for v in torque_fn(t)])

    z = (ctypes.c_double * 2)()
    events: list[MeEvent] = []

    def after_event(time, roots, changed):
        fmu.getEventIndicators(z, 2)
        events.append(MeEvent(time, roots, tuple(z), changed))

    fmu.setupExperiment(startTime=float(t_out[0]))
    fmu.enterInitializationMode()
    fmu.setReal(tau_vr, [float(v) for v in torque_fn(float(t_out[0]))])
    fmu.exitInitializationMode()
    if parameters_after_init:
        fmu.setReal([files.vr[k] for k in parameters_after_init],
                    [float(v) for v in parameters_after_init.values()])
    changed, defined, next_event = _event_iteration(fmu)
    fmu.enterContinuousTimeMode()
    after_event(float(t_out[0]), (), changed)
    solver = _cvode(fmu, set_time, t_out, rtol)
    states = np.empty((len(t_out), 4))
    states[0] = fmu.getReal(state_vr)
    time = float(t_out[0])
    for k in range(1, len(t_out)):
        # an event at an output point may land an ulp short of it: that counts as there
        while time < t_out[k] - 1e-12 * max(1.0, abs(t_out[k])):
            target = min(float(t_out[k]), next_event)
            state_event, roots, time = solver.step(time, target)
            set_time(time)
            step_event, terminate = fmu.completedIntegratorStep()
            assert not terminate
            time_event = time >= next_event
            if state_event or time_event or step_event:
                fmu.enterEventMode()
                changed, defined, next_event = _event_iteration(fmu)
                fmu.enterContinuousTimeMode()
                after_event(time, tuple(int(i) for i in np.flatnonzero(roots)), changed)
                if reinit == "always" or changed:
                    solver.reset(time)
        states[k] = fmu.getReal(state_vr)
    fmu.terminate()
    fmu.freeInstance()
    return MeRun(t_out, states, events)


def cosim_midpoint(files, torque_fn: TorqueFn, t_end: float, h: float, every: int,
                   start_values: Mapping[str, float] | None = None) -> np.ndarray:
    """Co-simulation at step ``h`` holding each step's midpoint torque, sampled every
    ``every`` steps: the reference for a continuous input, its error O(h^2)."""
    n = round(t_end / h)
    fmu = fmu_util.instantiate(files, "cs", start_values)
    tau_vr = [files.vr["tau1"], files.vr["tau2"]]
    state_vr = [files.vr[s] for s in fmu_util.STATE_NAMES]
    set_real, do_step, comp = fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.component
    vr = (ctypes.c_uint * 2)(*tau_vr)
    tau = (ctypes.c_double * 2)()
    out = [fmu.getReal(state_vr)]
    for j in range(n):
        tau[0], tau[1] = torque_fn((j + 0.5) * h)
        set_real(comp, vr, 2, tau)
        do_step(comp, j * h, h, 0)
        if (j + 1) % every == 0:
            out.append(fmu.getReal(state_vr))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(out)
