"""The master's step engines (steppers), one object each, and the one choice among them made when a run is set up."""

from __future__ import annotations

import math
import sys
import warnings

from scara_cosim.fmi import Coupling, FmiStatus
from scara_cosim.model import OUTPUT_NAMES
from scara_cosim.model.trajectory import XD, YD

__all__ = ["STEPPERS", "AUTO_COMPILED_STEPS", "Stepper", "choose_stepper"]

#: How a run's steps are made: "python" (:class:`PythonStepper`), "compiled" (numba,
#: :mod:`scara_cosim.sim.compiled`) or "auto" (compiled when the controller has a compiled
#: law and loading numba pays: see :data:`AUTO_COMPILED_STEPS`).
STEPPERS = ("auto", "compiled", "python")
#: Under "auto", runs of fewer steps stay in Python unless numba is loaded already: loading
#: it costs about a second, what the Python loop needs for some 10,000 steps.
AUTO_COMPILED_STEPS = 10_000
_X, _Y = OUTPUT_NAMES.index("x"), OUTPUT_NAMES.index("y")


class Stepper:
    """How a :class:`~.master.Master` makes the steps [k0, k1) of its run.

    The master owns the run's state (plant, logs, controller state, the held torque) and
    passes itself to each call; a stepper keeps only what its engine needs. The hooks for
    a controller FMU's own instance do nothing here.

    Attributes
    ----------
    name : str
        What the run's result says made the steps: "python" or "compiled".
    coupling : Coupling or str
        When a torque reaches the plant (a controller FMU's per-torque text when its
        torques differ).
    """

    name = "python"
    coupling: Coupling | str = Coupling.DIRECT
    can_snapshot = True

    def steps(self, m, k0: int, k1: int) -> int:
        """The steps [k0, k1); returns the next k (k1 unless the run failed)."""
        raise NotImplementedError

    def final_torque(self, m, n: int, y: list[float], r: list[float]):
        """The torque the controller would hold after the last step (None: it raised, and
        the run failed)."""
        try:
            return m.controller.torque(n * m.dt, m._xc, y, r)
        except Exception as exc:
            m._controller_raised(n, exc)
            return None

    def start(self) -> str:
        """Prepare a run; "" or why it cannot start."""
        return ""

    def logged(self, n: int) -> tuple[tuple[str, ...], object]:
        """The names and first ``n`` rows of a controller FMU's variables the run logged;
        a law logs none."""
        return (), None

    def snapshot(self) -> object:
        return None

    def restore(self, state) -> None:
        pass

    def free_state(self, state) -> None:
        pass

    def close(self) -> None:
        pass


class PythonStepper(Stepper):
    """The per-step loop in Python: the zero-order hold, one torque per step."""

    hold = False

    def steps(self, m, k0: int, k1: int) -> int:
        read_outputs, write_inputs, do_step = m.plant.step_calls()
        names = m.plant.fmi_names  # the C functions, for failure reasons
        y, u, dt, warning = m.plant.outputs, m.plant.inputs, m.dt, int(FmiStatus.WARNING)
        out_log, tau_log, isfinite = m._out, m._tau, math.isfinite
        torque, derivative = m.controller.torque, m.controller.state_derivative
        rows, xc, bound2 = m._rows, m._xc, m.divergence_bound ** 2
        two_states, ix, iy = len(xc) == 2, _X, _Y
        hold, held = self.hold, m._held
        k = k0
        try:
            for k in range(k0, k1):
                t = k * dt
                if read_outputs() > warning:
                    m._fail_at(k, f"{names['get']} failed", k, fmu=True)
                    return k
                out_log[k] = y
                r = rows[k]
                ex, ey = r[XD] - y[ix], r[YD] - y[iy]
                if not ex * ex + ey * ey <= bound2:  # also catches NaN outputs
                    m._fail_at(k, m._output_problem(), k)
                    return k
                tau1, tau2 = torque(t, xc, y, r)
                if not (isfinite(tau1) and isfinite(tau2)):
                    m._fail_at(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); "
                               "not sent to the FMU", k)
                    return k
                if hold:  # the torque of the step before acts now
                    tau1, tau2, held[0], held[1] = held[0], held[1], tau1, tau2
                u[0] = tau1
                u[1] = tau2
                tau_log[k] = u
                if write_inputs() > warning:
                    m._fail_at(k, f"{names['set']} of the torques failed", k, fmu=True)
                    return k
                if two_states:
                    d0, d1 = derivative(t, xc, y, r)
                    xc[0] += dt * d0
                    xc[1] += dt * d1
                elif xc:
                    for i, d in enumerate(derivative(t, xc, y, r)):
                        xc[i] += dt * d
                if do_step(t, dt) > warning:
                    m._fail_at(k, f"{names['step']} failed", k + 1, fmu=True)
                    return k + 1
        except Exception as exc:  # the controller's code: the FMI calls return a status
            return m._controller_raised(k, exc)
        return k1


class HeldStepper(PythonStepper):
    """The Python loop with the master's one-step delay: the torque computed at t_k acts
    from t_k+1 (0 on the first step)."""

    hold = True
    coupling = Coupling.DELAYED

    def final_torque(self, m, n: int, y: list[float], r: list[float]):
        if super().final_torque(m, n, y, r) is None:
            return None
        return tuple(m._held)


class CompiledStepper(Stepper):
    """A controller's compiled law in numba's loop (:mod:`.compiled`): the same numbers as
    :class:`PythonStepper`."""

    name = "compiled"

    def __init__(self, loop) -> None:
        self.loop = loop

    def steps(self, m, k0: int, k1: int) -> int:
        try:
            k, code = self.loop.run(k0, k1, m._xc, m.divergence_bound)
        except Exception as exc:  # a law's IndexError from numba's bound check
            return m._controller_raised(int(self.loop.fail[2]), exc)
        if code:
            compiled_failure(m, k, code, self.loop)
        return k


class FmuStepper(Stepper):
    """A controller FMU beside the plant (:class:`~.fmu_loop.ControllerFmuLoop`), its steps
    in Python or compiled."""

    def __init__(self, fmu_loop, coupling: Coupling | str) -> None:
        self.fmu_loop, self.coupling = fmu_loop, coupling
        self.name = "compiled" if fmu_loop.compiled else "python"

    @property
    def can_snapshot(self) -> bool:
        return self.fmu_loop.controller.description.can_snapshot

    def steps(self, m, k0: int, k1: int) -> int:
        fmu_loop = self.fmu_loop
        if not fmu_loop.compiled:
            def failed(k, reason, n_logged, fmu=False, status="diverged"):
                # no reason: the outputs are off the bound
                m._fail_at(k, m._output_problem() if reason is None else reason, n_logged,
                           fmu=fmu, status=status)
            return fmu_loop.steps(k0, k1, m._rows, m._out, m._tau,
                                  m.divergence_bound ** 2, failed)
        k, code = fmu_loop.compiled_steps(k0, k1, m._table, m._out, m._tau,
                                          m.divergence_bound)
        if code:
            compiled_failure(m, k, code, fmu_loop.compiled_loop, fmu_loop)
        return k

    def final_torque(self, m, n: int, y: list[float], r: list[float]):
        return self.fmu_loop.final_torque(n, y, r) or m._tau[n - 1]

    def logged(self, n: int) -> tuple[tuple[str, ...], object]:
        return self.fmu_loop.logged_names, self.fmu_loop.logged[:n].copy()

    def start(self) -> str:
        return self.fmu_loop.start()

    def snapshot(self) -> object:
        return self.fmu_loop.snapshot()

    def restore(self, state) -> None:
        self.fmu_loop.restore(state)

    def free_state(self, state) -> None:
        self.fmu_loop.free_state(state)

    def close(self) -> None:
        self.fmu_loop.close()


def compiled_failure(m, k: int, code: int, loop, fmu_loop=None) -> None:
    """The same failure as the Python loops report for a compiled loop's ``code`` (its
    ``y`` the last outputs read, its ``fail`` a non-finite torque pair)."""
    from . import compiled as c

    names = m.plant.fmi_names
    if code == c.GET_FAILED:
        m._fail_at(k, f"{names['get']} failed", k, fmu=True)
    elif code == c.OFF_BOUND:
        # the message names the outputs the plant's buffer holds in the Python loop
        m.plant.outputs[:] = loop.y.tolist()
        m._fail_at(k, m._output_problem(), k)
    elif code == c.NON_FINITE_TORQUE:
        tau1, tau2 = (float(v) for v in loop.fail[:2])
        m._fail_at(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); "
                   "not sent to the FMU", k)
    elif code == c.SET_FAILED:
        m._fail_at(k, f"{names['set']} of the torques failed", k, fmu=True)
    elif code == c.STEP_FAILED:
        m._fail_at(k - 1, f"{names['step']} failed", k, fmu=True)
    else:  # a call of the controller FMU's own
        k_fail, reason = fmu_loop.call_failure(k, code)
        m._fail_at(k_fail, reason, k, status="error")


def choose_stepper(m, stepper: str, coupling: Coupling | None) -> Stepper:
    """The stepper of master ``m``'s run, chosen once when it is set up.

    Raises
    ------
    ValueError
        "compiled" for a Python controller without a compiled law or with a delayed
        coupling; "direct" for a controller FMU without feedthrough.
    """
    law = m.controller.fmu_law()
    if law is not None:
        return _fmu_stepper(m, law, stepper, coupling)
    if coupling is Coupling.DELAYED:
        if stepper == "compiled":
            raise ValueError(f"stepper='compiled': controller {m.controller.name!r} with a "
                             "delayed coupling runs in the Python loop")
        return HeldStepper()
    return _compiled_or_python(m, stepper)


def _compiles(m, stepper: str) -> bool:
    """Whether ``stepper`` makes this run's steps compiled, for a controller that can be."""
    return stepper == "compiled" or (stepper == "auto" and (
        m.n >= AUTO_COMPILED_STEPS or "numba" in sys.modules))


def _fmu_stepper(m, law, stepper: str, coupling: Coupling | None) -> FmuStepper:
    """A controller FMU's loop; the master holds its torques a step when asked to delay a
    controller FMU with direct feedthrough."""
    from .fmu_loop import ControllerFmuLoop

    own = law.adapter.coupling
    if coupling is Coupling.DIRECT and own is not Coupling.DIRECT:
        raise ValueError(f"coupling='direct': controller FMU {m.controller.name!r} has "
                         f"no direct feedthrough ({own}); its torques lag a step")
    hold = coupling is Coupling.DELAYED and own is Coupling.DIRECT
    fmu_loop = ControllerFmuLoop(law, m.plant, m.dt, m._held, hold=hold,
                                 compiled=_compiles(m, stepper), rows=m.n + 1)
    return FmuStepper(fmu_loop, Coupling.DELAYED if hold else own)


def _compiled_or_python(m, stepper: str) -> Stepper:
    """The compiled loop of a Python controller's compiled law, or the Python one."""
    law = m.controller.compiled_law()
    if stepper == "python" or (law is None and stepper == "auto"):
        return PythonStepper()
    if law is None:
        raise ValueError(f"stepper='compiled': controller {m.controller.name!r} "
                         f"({type(m.controller).__name__}) has no compiled law "
                         "(docs/api.md, 'Your own controller, compiled')")
    if not _compiles(m, stepper):
        return PythonStepper()
    from . import compiled  # numba loads only for runs that use it

    try:
        return CompiledStepper(compiled.CompiledLoop(m.plant.compiled_binding(), law, m.dt,
                                                     m._table, m._out, m._tau))
    except compiled.LawCompileError as exc:
        if stepper == "compiled":
            raise
        warnings.warn(f"{exc}; controller {m.controller.name!r} runs in the Python "
                      "loop", RuntimeWarning, stacklevel=5)
        return PythonStepper()
