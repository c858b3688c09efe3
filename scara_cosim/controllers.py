"""The paper's controllers (docs/model.md) behind one interface, and a registry by name.

Every controller is a pure function of ``(t, xc, y, r)``: ``xc`` is its internal state
(owned and integrated by the caller), ``y = [q1, q2, qd1, qd2]`` the plant outputs and
``r`` one row of :class:`~scara_cosim.trajectory.ReferenceTable`. The co-simulation master
integrates :meth:`Controller.state_derivative` by forward Euler; python-control wraps the
same objects as ``nlsys`` blocks. Neither method mutates the controller.

Errors are ``e = q_d - q`` and ``ed = qd_d - qd``. Gains are diagonal and given as a
scalar (both axes) or a length-2 sequence. Model-based controllers take a
:class:`PlantParameters` (default :func:`nominal_parameters`, FP = 1) and apply its FP for
all time.

``torque`` runs once per 1 ms step over 260 s runs, so it uses float arithmetic on locals
only; pass rows from :meth:`ReferenceTable.rows_as_lists` for the fastest path.
"""

from __future__ import annotations

import abc
import inspect
import math
from collections.abc import Sequence
from types import MappingProxyType

import numpy as np

from .parameters import PlantParameters, nominal_parameters
from .plant_model import NominalModel
from .trajectory import (
    Q1D, Q1D_DDOT, Q1D_DOT, Q2D, Q2D_DDOT, Q2D_DOT,
    XD, XD_DDOT, XD_DOT, YD, YD_DDOT, YD_DOT,
)

__all__ = [
    "Controller",
    "PD",
    "PDFrictionCompensation",
    "InverseDynamics",
    "SlidingModeDynamic",
    "TaskSpaceSlidingMode",
    "CONTROLLERS",
    "make_controller",
]


def _gain(name: str, value: float | Sequence[float], *,
          positive: bool = True) -> tuple[float, float]:
    """Validate a diagonal gain; return it as two floats.

    Raises ``ValueError`` naming the gain and the offending value.
    """
    if np.ndim(value) == 0:
        values = (value, value)
    else:
        values = tuple(value)
        if len(values) != 2:
            raise ValueError(f"gain {name}={value!r} must be a scalar or have 2 entries")
    out = []
    for i, v in enumerate(values):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"gain {name}[{i}]={v!r} is not a number") from None
        if not math.isfinite(f) or (f <= 0.0 if positive else f < 0.0):
            bound = "> 0" if positive else ">= 0"
            raise ValueError(f"gain {name}[{i}]={v!r} must be finite and {bound}")
        out.append(f)
    return out[0], out[1]


class Controller(abc.ABC):
    """Common interface of all controllers.

    Attributes
    ----------
    name : str
        Registry key (``"pd"``, ``"pdg"``, ...).
    n_states : int
        Number of internal continuous states.
    """

    name: str = ""
    n_states: int = 0

    def initial_state(self) -> np.ndarray:
        """Internal state at t = 0, shape (n_states,); zeros for every controller here."""
        return np.zeros(self.n_states)

    @abc.abstractmethod
    def torque(self, t: float, xc: Sequence[float], y: Sequence[float],
               r: Sequence[float]) -> tuple[float, float]:
        """Joint torques (tau1, tau2) in N.m.

        Parameters
        ----------
        t : float
            Time in s (unused by the laws here, kept for the common signature).
        xc : array_like, shape (n_states,)
            Controller state.
        y : array_like, shape (4,)
            Plant outputs [q1, q2, qd1, qd2].
        r : array_like, shape (12,)
            One reference row, columns as :data:`scara_cosim.trajectory.COLUMNS`.
        """

    def state_derivative(self, t: float, xc: Sequence[float], y: Sequence[float],
                         r: Sequence[float]) -> tuple[float, ...]:
        """Time derivative of the internal state, a tuple of length n_states."""
        return ()

    def gains(self) -> dict[str, tuple[float, float]]:
        """The gains, by constructor argument name, for logs and reports (none by default)."""
        return {}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v}" for k, v in self.gains().items())
        return f"{type(self).__name__}({args})"


class PD(Controller):
    """PD control, paper eq. 21: ``tau = Kv ed + Kp e``.

    Parameters
    ----------
    kp, kv : float or sequence of 2 floats
        Diagonal position and velocity gains (> 0); paper values by default.
    """

    name = "pd"

    def __init__(self, kp: float | Sequence[float] = (40.0, 40.0),
                 kv: float | Sequence[float] = (10.0, 10.0)) -> None:
        self._kp = _gain("kp", kp)
        self._kv = _gain("kv", kv)

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"kp": self._kp, "kv": self._kv}

    def torque(self, t, xc, y, r):
        kp1, kp2 = self._kp
        kv1, kv2 = self._kv
        return (kv1 * (r[Q1D_DOT] - y[2]) + kp1 * (r[Q1D] - y[0]),
                kv2 * (r[Q2D_DOT] - y[3]) + kp2 * (r[Q2D] - y[1]))


class PDFrictionCompensation(PD):
    """PD with friction compensation ("PD+G"), paper eq. 20: ``tau = Kv ed + Kp e + f(qd)``.

    Parameters
    ----------
    kp, kv : float or sequence of 2 floats
        Diagonal gains (> 0); paper values by default.
    params : PlantParameters, optional
        Friction model; :func:`nominal_parameters` when omitted.
    """

    name = "pdg"

    def __init__(self, kp: float | Sequence[float] = (40.0, 20.0),
                 kv: float | Sequence[float] = (20.0, 14.0),
                 params: PlantParameters | None = None) -> None:
        super().__init__(kp, kv)
        self.params = nominal_parameters() if params is None else params
        self._model = NominalModel(self.params)

    def torque(self, t, xc, y, r):
        kp1, kp2 = self._kp
        kv1, kv2 = self._kv
        f1, f2 = self._model.friction(y[2], y[3])
        return (kv1 * (r[Q1D_DOT] - y[2]) + kp1 * (r[Q1D] - y[0]) + f1,
                kv2 * (r[Q2D_DOT] - y[3]) + kp2 * (r[Q2D] - y[1]) + f2)


class InverseDynamics(Controller):
    """Computed-torque control, paper eq. 19.

    ``tau = M(q) (qdd_d + Kv ed + Kp e) + C(q, qd) qd + f(qd)``; with an exact model the
    error obeys ``e'' + Kv e' + Kp e = 0`` per joint. The paper gives no gains for this
    controller: the defaults are the PD gains (Kp = 40, Kv = 10), our choice (docs/model.md).

    Parameters
    ----------
    kp, kv : float or sequence of 2 floats
        Diagonal gains (> 0).
    params : PlantParameters, optional
        The controller's model; :func:`nominal_parameters` when omitted.
    """

    name = "id"

    def __init__(self, kp: float | Sequence[float] = (40.0, 40.0),
                 kv: float | Sequence[float] = (10.0, 10.0),
                 params: PlantParameters | None = None) -> None:
        self._kp = _gain("kp", kp)
        self._kv = _gain("kv", kv)
        self.params = nominal_parameters() if params is None else params
        self._model = NominalModel(self.params)

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"kp": self._kp, "kv": self._kv}

    def torque(self, t, xc, y, r):
        kp1, kp2 = self._kp
        kv1, kv2 = self._kv
        q2, qd1, qd2 = y[1], y[2], y[3]
        a1 = r[Q1D_DDOT] + kv1 * (r[Q1D_DOT] - qd1) + kp1 * (r[Q1D] - y[0])
        a2 = r[Q2D_DDOT] + kv2 * (r[Q2D_DOT] - qd2) + kp2 * (r[Q2D] - q2)
        return self._model.inverse_dynamics(q2, qd1, qd2, a1, a2)


class _SlidingModeGains:
    """Validated surface gains shared by the joint- and task-space sliding-mode laws."""

    def __init__(self, lp, li, ld, beta, delta) -> None:
        self._lp = _gain("lp", lp, positive=False)
        self._li = _gain("li", li, positive=False)
        self._ld = _gain("ld", ld)
        self._beta = _gain("beta", beta)
        self._delta = _gain("delta", delta)
        # The law divides by ld three times; fold it into the other gains once.
        self._lp_ld = tuple(p / d for p, d in zip(self._lp, self._ld))
        self._li_ld = tuple(i / d for i, d in zip(self._li, self._ld))
        self._delta_ld = tuple(k / d for k, d in zip(self._delta, self._ld))

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"lp": self._lp, "li": self._li, "ld": self._ld,
                "beta": self._beta, "delta": self._delta}

    def error_dynamics_roots(self) -> tuple[tuple[complex, complex], ...]:
        """Roots of ``ld r^2 + lp r + li`` per axis: the error's modes on the surface s = 0.

        Eq. 18 wants distinct real roots, ``lp^2 > 4 ld li``. The paper's values
        (0.1, 70, 0.5) give ``0.01 < 140``: a damping ratio of 0.0085, so the error rings
        at about 11.8 rad/s and decays with a time constant ``2 ld / lp = 10 s``.
        """
        out = []
        for lp, li, ld in zip(self._lp, self._li, self._ld):
            disc = complex(lp * lp - 4.0 * ld * li) ** 0.5
            out.append(((-lp - disc) / (2.0 * ld), (-lp + disc) / (2.0 * ld)))
        return tuple(out)


class SlidingModeDynamic(_SlidingModeGains, Controller):
    """Sliding-mode control with the dynamic model (SMCD), joint space, paper eq. 10-16.

    ``s = lp e + li z + ld ed`` with ``z = integral of e`` from 0 (the controller state),
    ``tau = M(q) [(lp ed + li e)/ld + qdd_d + (delta/ld) s/(|s| + beta)] + C qd + f``
    element-wise. With an exact model ``s' = -delta s / (|s| + beta)``, and on s = 0 the
    error obeys ``ld e'' + lp e' + li e = 0`` (see :meth:`error_dynamics_roots` for what
    the paper's gains imply).

    Parameters
    ----------
    lp, li : float or sequence of 2 floats
        Proportional and integral surface gains (>= 0).
    ld, beta, delta : float or sequence of 2 floats
        Derivative surface gain, boundary-layer width and switching gain (> 0).
    params : PlantParameters, optional
        The controller's model; :func:`nominal_parameters` when omitted.
    """

    name = "smcd"
    n_states = 2

    def __init__(self, lp=0.1, li=70.0, ld=0.5, beta=0.6, delta=1.2,
                 params: PlantParameters | None = None) -> None:
        _SlidingModeGains.__init__(self, lp, li, ld, beta, delta)
        self.params = nominal_parameters() if params is None else params
        self._model = NominalModel(self.params)

    def sliding_surface(self, xc, y, r) -> tuple[float, float]:
        """Surface value s = (s1, s2) for controller state xc and outputs y."""
        (lp1, lp2), (li1, li2), (ld1, ld2) = self._lp, self._li, self._ld
        return (lp1 * (r[Q1D] - y[0]) + li1 * xc[0] + ld1 * (r[Q1D_DOT] - y[2]),
                lp2 * (r[Q2D] - y[1]) + li2 * xc[1] + ld2 * (r[Q2D_DOT] - y[3]))

    def torque(self, t, xc, y, r):
        (lp1, lp2), (li1, li2), (ld1, ld2) = self._lp, self._li, self._ld
        (pd1, pd2), (id1, id2), (kd1, kd2) = self._lp_ld, self._li_ld, self._delta_ld
        b1, b2 = self._beta
        q2, qd1, qd2 = y[1], y[2], y[3]
        e1, e2 = r[Q1D] - y[0], r[Q2D] - q2
        ed1, ed2 = r[Q1D_DOT] - qd1, r[Q2D_DOT] - qd2
        s1 = lp1 * e1 + li1 * xc[0] + ld1 * ed1
        s2 = lp2 * e2 + li2 * xc[1] + ld2 * ed2
        a1 = pd1 * ed1 + id1 * e1 + r[Q1D_DDOT] + kd1 * s1 / (abs(s1) + b1)
        a2 = pd2 * ed2 + id2 * e2 + r[Q2D_DDOT] + kd2 * s2 / (abs(s2) + b2)
        return self._model.inverse_dynamics(q2, qd1, qd2, a1, a2)

    def state_derivative(self, t, xc, y, r):
        return r[Q1D] - y[0], r[Q2D] - y[1]


class TaskSpaceSlidingMode(_SlidingModeGains, Controller):
    """SMCD on the end-effector error ("smcd-task"), the paper's stated intent.

    With ``ex = p_d - FK(q)``, ``evx = pd_dot - J qd`` and ``z = integral of ex`` (the
    state), ``s = lp ex + li z + ld evx`` and the Cartesian acceleration command is
    ``a_x = pd_ddot + (lp evx + li ex)/ld + (delta/ld) s/(|s| + beta)``. It is mapped to
    joints by ``qdd_c = J^-1 (a_x - Jdot qd)`` and ``tau = M qdd_c + C qd + f``, so with an
    exact model the Cartesian error has the joint-space law's error dynamics.

    J is singular at q2 = 0 or pi, and the runs start the arm at q = (0, 0). Where
    ``|det J| < singular_det`` the inverse becomes the damped least-squares
    ``J^T (J J^T + lam^2 I)^-1`` with ``lam^2 = damping^2 (1 - (det J / singular_det)^2)``,
    which is continuous and equals J^-1 at the threshold. Away from singularities (the
    whole flower, where |det J| >= 0.10 m^2) the law is exact. The defaults come from a
    quick check from q = (0, 0) with the paper's gains: with ``singular_det = damping =
    1e-2`` the arm whipped back through q2 = 0 and diverged within 0.2 s; with the
    defaults it ran the 130 s (though with large, lightly damped errors, see
    :meth:`error_dynamics_roots`).

    Parameters
    ----------
    lp, li, ld, beta, delta : float or sequence of 2 floats
        As :class:`SlidingModeDynamic`, per Cartesian axis (x, y); units now in m.
    params : PlantParameters, optional
        The controller's model; :func:`nominal_parameters` when omitted.
    singular_det : float
        Threshold on ``|det J| = l1 l2 |sin q2|`` in m^2 below which damping starts.
    damping : float
        Damping ``lam`` at the singularity itself, in m.
    """

    name = "smcd-task"
    n_states = 2

    def __init__(self, lp=0.1, li=70.0, ld=0.5, beta=0.6, delta=1.2,
                 params: PlantParameters | None = None,
                 singular_det: float = 5e-2, damping: float = 1e-1) -> None:
        _SlidingModeGains.__init__(self, lp, li, ld, beta, delta)
        self._det_min = _gain("singular_det", singular_det)[0]
        self._damping = _gain("damping", damping)[0]
        self.params = nominal_parameters() if params is None else params
        self._model = NominalModel(self.params)

    def gains(self) -> dict[str, tuple[float, float]]:
        out = super().gains()
        out["singular_det"] = (self._det_min,) * 2
        out["damping"] = (self._damping,) * 2
        return out

    def _cartesian(self, y) -> tuple[float, ...]:
        l1, l2 = self._model.l1, self._model.l2
        q1, q12 = y[0], y[0] + y[1]
        c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q12), math.sin(q12)
        return c1, s1, c12, s12, l1 * c1 + l2 * c12, l1 * s1 + l2 * s12

    def sliding_surface(self, xc, y, r) -> tuple[float, float]:
        """Cartesian surface value s = (sx, sy)."""
        c1, s1, c12, s12, x, yy = self._cartesian(y)
        l2 = self._model.l2
        vx = -yy * y[2] - l2 * s12 * y[3]
        vy = x * y[2] + l2 * c12 * y[3]
        (lpx, lpy), (lix, liy), (ldx, ldy) = self._lp, self._li, self._ld
        return (lpx * (r[XD] - x) + lix * xc[0] + ldx * (r[XD_DOT] - vx),
                lpy * (r[YD] - yy) + liy * xc[1] + ldy * (r[YD_DOT] - vy))

    def torque(self, t, xc, y, r):
        l1, l2 = self._model.l1, self._model.l2
        c1, s1, c12, s12, x, yy = self._cartesian(y)
        q2, w1, w2 = y[1], y[2], y[3]
        w12 = w1 + w2
        # J = [[j11, j12], [j21, j22]]; its first column is (-y, x) of the FK.
        j11, j12, j21, j22 = -yy, -l2 * s12, x, l2 * c12
        ex, ey = r[XD] - x, r[YD] - yy
        evx = r[XD_DOT] - (j11 * w1 + j12 * w2)
        evy = r[YD_DOT] - (j21 * w1 + j22 * w2)
        (lpx, lpy), (lix, liy), (ldx, ldy) = self._lp, self._li, self._ld
        sx = lpx * ex + lix * xc[0] + ldx * evx
        sy = lpy * ey + liy * xc[1] + ldy * evy
        (px, py), (ix, iy), (kx, ky) = self._lp_ld, self._li_ld, self._delta_ld
        bx, by = self._beta
        ax = r[XD_DDOT] + px * evx + ix * ex + kx * sx / (abs(sx) + bx)
        ay = r[YD_DDOT] + py * evy + iy * ey + ky * sy / (abs(sy) + by)
        # Subtract Jdot qd so that J qdd_c + Jdot qd = a_x.
        hx = ax + l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12
        hy = ay + l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12
        det = j11 * j22 - j12 * j21
        if abs(det) >= self._det_min:
            a1 = (j22 * hx - j12 * hy) / det
            a2 = (j11 * hy - j21 * hx) / det
        else:
            lam2 = self._damping ** 2 * (1.0 - (det / self._det_min) ** 2)
            g11 = j11 * j11 + j12 * j12 + lam2
            g12 = j11 * j21 + j12 * j22
            g22 = j21 * j21 + j22 * j22 + lam2
            gdet = g11 * g22 - g12 * g12
            u1 = (g22 * hx - g12 * hy) / gdet
            u2 = (g11 * hy - g12 * hx) / gdet
            a1 = j11 * u1 + j21 * u2
            a2 = j12 * u1 + j22 * u2
        return self._model.inverse_dynamics(q2, w1, w2, a1, a2)

    def state_derivative(self, t, xc, y, r):
        _, _, _, _, x, yy = self._cartesian(y)
        return r[XD] - x, r[YD] - yy


#: Controller classes by registry name (read-only).
CONTROLLERS = MappingProxyType({
    cls.name: cls
    for cls in (PD, PDFrictionCompensation, InverseDynamics, SlidingModeDynamic,
                TaskSpaceSlidingMode)
})


def make_controller(name: str, **gains) -> Controller:
    """Build the controller registered as ``name`` with the given keyword gains.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.
    **gains
        Constructor arguments (gains, ``params`` for model-based controllers); omitted
        ones keep the paper's defaults.

    Raises
    ------
    ValueError
        For an unknown name, an argument the controller does not take, or a bad gain;
        the message names it.
    """
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}"
        ) from None
    accepted = set(inspect.signature(cls).parameters)
    unknown = sorted(set(gains) - accepted)
    if unknown:
        raise ValueError(
            f"controller {name!r} takes no argument {unknown[0]!r}; it takes {sorted(accepted)}"
        )
    return cls(**gains)
