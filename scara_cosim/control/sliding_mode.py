"""The sliding-mode laws with the dynamic model (SMCD, paper eq. 10-16), in joint and task space."""

from __future__ import annotations

import math
from types import MappingProxyType

from scara_cosim.model import PlantParameters, nominal_parameters
from scara_cosim.model.dynamics import model_coefficients
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT, XD, XD_DOT, YD, YD_DOT

from .base import Controller, diagonal_gain
from .laws import smcd_law, smcd_task_law

__all__ = ["PAPER_SMCD_GAINS", "SlidingModeDynamic", "TaskSpaceSlidingMode"]

#: The paper's SMCD values (eq. 10-16): the defaults of both sliding-mode laws.
PAPER_SMCD_GAINS = MappingProxyType({"lp": 0.1, "li": 70.0, "ld": 0.5, "beta": 0.6,
                                     "delta": 1.2})
_PAPER = PAPER_SMCD_GAINS


class _SlidingModeGains:
    """Validated surface gains shared by the joint- and task-space sliding-mode laws."""

    def __init__(self, lp, li, ld, beta, delta) -> None:
        self._lp = diagonal_gain("lp", lp, positive=False)
        self._li = diagonal_gain("li", li, positive=False)
        self._ld = diagonal_gain("ld", ld)
        self._beta = diagonal_gain("beta", beta)
        self._delta = diagonal_gain("delta", delta)
        # The law divides by ld three times; fold it into the other gains once.
        self._lp_ld = tuple(p / d for p, d in zip(self._lp, self._ld))
        self._li_ld = tuple(i / d for i, d in zip(self._li, self._ld))
        self._delta_ld = tuple(k / d for k, d in zip(self._delta, self._ld))

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"lp": self._lp, "li": self._li, "ld": self._ld,
                "beta": self._beta, "delta": self._delta}

    def _surface_parameters(self) -> tuple[float, ...]:
        """The laws' first 14 parameters (laws.SMCD_MODEL): the gains, pairwise."""
        return (*self._lp, *self._li, *self._ld, *self._lp_ld, *self._li_ld,
                *self._delta_ld, *self._beta)



class SlidingModeDynamic(_SlidingModeGains, Controller):
    """Sliding-mode control with the dynamic model (SMCD), joint space, paper eq. 10-16.

    ``s = lp e + li z + ld ed`` with ``z = integral of e`` from 0 (the controller state),
    ``tau = M(q) [(lp ed + li e)/ld + qdd_d + (delta/ld) s/(|s| + beta)] + C qd + f``
    element-wise. With an exact model ``s' = -delta s / (|s| + beta)``, and on s = 0 the
    error obeys ``ld e'' + lp e' + li e = 0`` (eq. 18, which asks for distinct real roots,
    ``lp^2 > 4 ld li``; :func:`scara_cosim.analysis.linear.surface.analyse_surface` computes its roots and
    what the paper's gains imply).

    Parameters
    ----------
    lp, li : float or sequence of 2 floats
        Proportional and integral surface gains (>= 0).
    ld, beta, delta : float or sequence of 2 floats
        Derivative surface gain, boundary-layer width and switching gain (> 0).
        All five default to the paper's values, :data:`PAPER_SMCD_GAINS`.
    params : PlantParameters, optional
        The controller's model; :func:`nominal_parameters` when omitted.
    """

    name = "smcd"
    n_states = 2
    law = staticmethod(smcd_law)

    def __init__(self, lp=_PAPER["lp"], li=_PAPER["li"], ld=_PAPER["ld"], beta=_PAPER["beta"],
                 delta=_PAPER["delta"], params: PlantParameters | None = None) -> None:
        _SlidingModeGains.__init__(self, lp, li, ld, beta, delta)
        self.params = nominal_parameters() if params is None else params

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._surface_parameters(), *model_coefficients(self.params))

    def sliding_surface(self, xc, y, r) -> tuple[float, float]:
        """Surface value s = (s1, s2) for controller state xc and outputs y."""
        (lp1, lp2), (li1, li2), (ld1, ld2) = self._lp, self._li, self._ld
        return (lp1 * (r[Q1D] - y[0]) + li1 * xc[0] + ld1 * (r[Q1D_DOT] - y[2]),
                lp2 * (r[Q2D] - y[1]) + li2 * xc[1] + ld2 * (r[Q2D_DOT] - y[3]))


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
    defaults it ran experiment 1 (though with large, lightly damped errors: the paper's
    surface has complex roots, see :func:`scara_cosim.analysis.linear.surface.analyse_surface`).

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
    label = "SMCD, task space"
    n_states = 2
    law = staticmethod(smcd_task_law)

    def __init__(self, lp=_PAPER["lp"], li=_PAPER["li"], ld=_PAPER["ld"], beta=_PAPER["beta"],
                 delta=_PAPER["delta"], params: PlantParameters | None = None,
                 singular_det: float = 5e-2, damping: float = 1e-1) -> None:
        _SlidingModeGains.__init__(self, lp, li, ld, beta, delta)
        self._det_min = diagonal_gain("singular_det", singular_det)[0]
        self._damping = diagonal_gain("damping", damping)[0]
        self.params = nominal_parameters() if params is None else params

    def gains(self) -> dict[str, tuple[float, float]]:
        out = super().gains()
        out["singular_det"] = (self._det_min,) * 2
        out["damping"] = (self._damping,) * 2
        return out

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._surface_parameters(), self._det_min, self._damping ** 2,
                *model_coefficients(self.params))

    def sliding_surface(self, xc, y, r) -> tuple[float, float]:
        """Cartesian surface value s = (sx, sy)."""
        l1, l2 = float(self.params.l1), float(self.params.l2)
        q12 = y[0] + y[1]
        c12, s12 = math.cos(q12), math.sin(q12)
        x = l1 * math.cos(y[0]) + l2 * c12
        yy = l1 * math.sin(y[0]) + l2 * s12
        vx = -yy * y[2] - l2 * s12 * y[3]
        vy = x * y[2] + l2 * c12 * y[3]
        (lpx, lpy), (lix, liy), (ldx, ldy) = self._lp, self._li, self._ld
        return (lpx * (r[XD] - x) + lix * xc[0] + ldx * (r[XD_DOT] - vx),
                lpy * (r[YD] - yy) + liy * xc[1] + ldy * (r[YD_DOT] - vy))
