"""Controllers of a user's own, imported by path (support.custom_controller_example:JointPD) in tests."""

import decimal
import math
import os

from scara_cosim.control.base import Controller, diagonal_gain
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT

__all__ = ["JointPD", "DiesInAWorker", "ends_a_worker_on_zero", "Unlabelled", "NeedsGain", "Incomplete", "NotAController",
           "BrokenConstructor", "not_a_class", "CompiledPID", "NaNAfterAQuarter",
           "pid_law", "nan_after_a_quarter_law", "NotCompilable", "ReadsPastItsParameters",
           "RaisesAtHalfASecond"]

_POSITION = (Q1D, Q2D)
_VELOCITY = (Q1D_DOT, Q2D_DOT)


class JointPD(Controller):
    """PD written per joint over index tables instead of the registry's unrolled form.

    Its law is the registry's ``pd``, ``tau_i = Kv_i ed_i + Kp_i e_i``, with the same
    products and sum in the same order, so every run, search and linearisation of it
    must equal PD's with the same gains bit for bit.
    """

    name = "joint-pd"
    label = "Joint PD (test module)"

    def __init__(self, kp=(40.0, 40.0), kv=(10.0, 10.0)):
        self._kp = diagonal_gain("kp", kp)
        self._kv = diagonal_gain("kv", kv)

    def gains(self):
        return {"kp": self._kp, "kv": self._kv}

    def torque(self, t, xc, y, r):
        return tuple(self._kv[i] * (r[_VELOCITY[i]] - y[2 + i])
                     + self._kp[i] * (r[_POSITION[i]] - y[i]) for i in (0, 1))


class Unlabelled(JointPD):
    """JointPD without a label of its own: tables fall back to the class name."""

    label = ""


class NeedsGain(JointPD):
    """A law whose constructor requires a gain."""

    def __init__(self, kp, kv=10.0):
        super().__init__(kp, kv)


class Incomplete(Controller):
    """Forgets to implement ``torque``: abstract, cannot run."""


class NotAController:
    """Has a torque method but is no Controller subclass."""

    def torque(self, t, xc, y, r):
        return 0.0, 0.0


class BrokenConstructor(JointPD):
    """A constructor that fails with something other than a ValueError."""

    def __init__(self, kp=40.0):
        raise RuntimeError(f"cannot use kp={kp}")


def not_a_class():
    """A function where a class is expected."""


def pid_law(t, xc, y, r, p, dxc):
    """PID per joint, p = (kp1, kp2, kv1, kv2, ki1, ki2); its state is the integral of e."""
    e1, e2 = r[Q1D] - y[0], r[Q2D] - y[1]
    dxc[0] = e1
    dxc[1] = e2
    return (p[2] * (r[Q1D_DOT] - y[2]) + p[0] * e1 + p[4] * xc[0],
            p[3] * (r[Q2D_DOT] - y[3]) + p[1] * e2 + p[5] * xc[1])


class CompiledPID(Controller):
    """A user's law with a state, given as a pure function: it runs in the compiled loop."""

    name = "compiled-pid"
    n_states = 2
    law = staticmethod(pid_law)

    def __init__(self, kp=(40.0, 40.0), kv=(10.0, 10.0), ki=(5.0, 5.0)):
        self._gains = {"kp": diagonal_gain("kp", kp), "kv": diagonal_gain("kv", kv),
                       "ki": diagonal_gain("ki", ki)}

    def gains(self):
        return dict(self._gains)

    def law_parameters(self):
        return (*self._gains["kp"], *self._gains["kv"], *self._gains["ki"])


def nan_after_a_quarter_law(t, xc, y, r, p, dxc):
    """A P law on joint 1 whose torque turns NaN after 0.25 s."""
    if t > 0.25:
        return math.nan, 0.0
    return p[0] * (r[Q1D] - y[0]), 0.0


class NaNAfterAQuarter(Controller):
    """A compiled law that fails: the run must stop at its first non-finite torque."""

    name = "nan-after-a-quarter"
    law = staticmethod(nan_after_a_quarter_law)

    def law_parameters(self):
        return (40.0,)


def _uses_decimal(t, xc, y, r, p, dxc):
    return float(decimal.Decimal(p[0])), 0.0  # plain Python: numba cannot type it


class NotCompilable(Controller):
    """Offers a law numba cannot compile: auto runs it in Python, compiled refuses it."""

    name = "not-compilable"
    law = staticmethod(_uses_decimal)

    def law_parameters(self):
        return (1.0,)


def _reads_past_p(t, xc, y, r, p, dxc):
    return p[3], 0.0


class ReadsPastItsParameters(Controller):
    """Its law indexes p beyond its end: an IndexError, in either loop."""

    name = "reads-past-p"
    law = staticmethod(_reads_past_p)

    def law_parameters(self):
        return (1.0,)


class RaisesAtHalfASecond(JointPD):
    """JointPD whose torque raises from t = 0.5 s on: a bug in a user's controller."""

    name = "raises-at-half-a-second"

    def torque(self, t, xc, y, r):
        if t >= 0.5:
            log = os.environ.get("RAISES_LOG")  # where a test counts the raises
            if log:
                with open(log, "a", encoding="utf-8") as f:
                    f.write(f"{t}\n")
            raise ZeroDivisionError("gain schedule divided by zero\nsecond line never shown")
        return super().torque(t, xc, y, r)


class DiesInAWorker(JointPD):
    """JointPD that ends the process it runs in when that is a worker: a crash in native code."""

    name = "dies-in-a-worker"

    def torque(self, t, xc, y, r):
        import multiprocessing

        if multiprocessing.parent_process() is not None:  # never the test's own process
            os._exit(3)
        return super().torque(t, xc, y, r)


def ends_a_worker_on_zero(chunk: tuple) -> int:
    """An engine task that ends the worker process it runs in when given 0, else 10 x."""
    import multiprocessing

    if chunk[0] == 0 and multiprocessing.parent_process() is not None:
        os._exit(3)
    return 10 * chunk[0]
