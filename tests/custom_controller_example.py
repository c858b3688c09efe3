"""Controllers of a user's own, imported by path (custom_controller_example:JointPD) in tests."""

from scara_cosim.control.base import Controller, diagonal_gain
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT

__all__ = ["JointPD", "Unlabelled", "NeedsGain", "Incomplete", "NotAController",
           "BrokenConstructor", "not_a_class"]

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
