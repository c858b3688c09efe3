"""The Python twin of the tests' PI-D controller FMU (controller_fmu/pid_fmi2.c): the same law as a Controller."""

from __future__ import annotations

from scara_cosim.control import Controller
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT

__all__ = ["PidTwin"]


class PidTwin(Controller):
    """``tau = kv ed + kp e + ki z`` with ``z' = e`` per joint, the FMU's start gains by
    default; the master steps z by forward Euler, as the FMU's doStep does."""

    name = "pid-twin"
    label = "PI-D (the test FMU's twin)"
    n_states = 2

    def __init__(self, kp=(40.0, 40.0), kv=(10.0, 10.0), ki=(20.0, 20.0)) -> None:
        self.kp, self.kv, self.ki = tuple(kp), tuple(kv), tuple(ki)

    def torque(self, t, xc, y, r):
        (kp1, kp2), (kv1, kv2), (ki1, ki2) = self.kp, self.kv, self.ki
        return (kv1 * (r[Q1D_DOT] - y[2]) + kp1 * (r[Q1D] - y[0]) + ki1 * xc[0],
                kv2 * (r[Q2D_DOT] - y[3]) + kp2 * (r[Q2D] - y[1]) + ki2 * xc[1])

    def state_derivative(self, t, xc, y, r):
        return (r[Q1D] - y[0], r[Q2D] - y[1])

    def gains(self) -> dict:
        return {"kp": self.kp, "kv": self.kv, "ki": self.ki}
