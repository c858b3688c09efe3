"""Nominal rigid-body model of the SR-800 (docs/model.md) in numpy, plus a scalar fast path.

The vectorised functions take joint arrays with a last axis of length 2 and broadcast
over leading axes. :class:`NominalModel` evaluates the same formulas on plain floats for
controllers that run once per communication step. Both describe the *sliding* model
``M qdd = tau - C qd - f`` with ``sign(0) = 0``; resolving stiction (a joint stuck at zero
velocity) is the FMU's job and is deliberately not attempted here.

FP scales M12, M21 and M22 only (paper eq. 22). These functions apply ``params.FP`` (or an
explicit ``fp``) for all time; switching at ``t_perturb`` belongs to the plant, not to a
model of it.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import PlantParameters, nominal_parameters

__all__ = [
    "inertia_matrix",
    "inertia_determinant",
    "fp_ceiling_at",
    "fp_ceiling",
    "coriolis_matrix",
    "coriolis_times_qd",
    "friction",
    "forward_dynamics",
    "inverse_dynamics",
    "MODEL_COEFFICIENTS",
    "N_MODEL_COEFFICIENTS",
    "SCALAR_FUNCTIONS",
    "model_coefficients",
    "model_friction",
    "model_inertia",
    "model_bias",
    "model_inverse_dynamics",
    "model_forward_dynamics",
    "NominalModel",
]


def _pair(a: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-1:] != (2,):
        raise ValueError(f"{name} must have a last axis of length 2, got shape {a.shape}")
    return a


def inertia_matrix(q2: np.ndarray, params: PlantParameters, fp: float | None = None) -> np.ndarray:
    """Inertia matrix M(q2) with the perturbation factor on M12, M21, M22 (eq. 22).

    Parameters
    ----------
    q2 : array_like
        Elbow angle(s) in rad; M does not depend on q1.
    params : PlantParameters
        Model coefficients.
    fp : float, optional
        Perturbation factor; ``params.FP`` when omitted.

    Returns
    -------
    ndarray, shape q2.shape + (2, 2)
        Symmetric inertia matrix in kg.m2.
    """
    fp = params.FP if fp is None else float(fp)
    c2 = np.cos(np.asarray(q2, dtype=float))
    m11 = params.M11_0 + params.M11_c2 * c2
    m12 = params.M12_0 * fp + params.M12_c2 * c2
    m22 = np.full_like(c2, params.M22_0 * fp)
    return np.stack((np.stack((m11, m12), axis=-1), np.stack((m12, m22), axis=-1)), axis=-2)


def inertia_determinant(q2: np.ndarray, params: PlantParameters,
                        fp: float | None = None) -> np.ndarray:
    """det M(q2) with the perturbation factor; M is positive definite exactly where it is > 0.

    ``M22 = FP M22_0 > 0`` for every FP > 0, so the determinant decides.

    Parameters
    ----------
    q2 : array_like
        Elbow angle(s) in rad.
    params : PlantParameters
        Model coefficients.
    fp : float, optional
        Perturbation factor; ``params.FP`` when omitted.

    Returns
    -------
    ndarray, shape of q2
        ``M11 M22 - M12^2`` in kg^2.m^4.
    """
    fp = params.FP if fp is None else float(fp)
    c2 = np.cos(np.asarray(q2, dtype=float))
    m12 = params.M12_0 * fp + params.M12_c2 * c2
    return (params.M11_0 + params.M11_c2 * c2) * params.M22_0 * fp - m12 * m12


def fp_ceiling_at(cos_q2: np.ndarray, params: PlantParameters | None = None) -> np.ndarray:
    """Largest FP at which M is still positive definite, per cos q2, in closed form.

    With ``a = (M11_0 + M11_c2 c) M22_0``, ``b = M12_0`` and ``d = M12_c2 c``,
    ``det M = a FP - (b FP + d)^2``: positive strictly between the roots of
    ``b^2 FP^2 - (a - 2 b d) FP + d^2 = 0``, and this is the larger root. NaN where the
    discriminant is negative (no FP makes M positive definite at that pose).

    Parameters
    ----------
    cos_q2 : array_like
        cos q2, in [-1, 1].
    params : PlantParameters, optional
        Model coefficients; the nominal ones when omitted (their FP is not used).

    Returns
    -------
    ndarray, shape of cos_q2
    """
    p = nominal_parameters() if params is None else params
    c = np.asarray(cos_q2, dtype=float)
    a = (p.M11_0 + p.M11_c2 * c) * p.M22_0
    b, d = p.M12_0, p.M12_c2 * c
    lin = a - 2.0 * b * d
    with np.errstate(invalid="ignore"):
        disc = np.sqrt(lin * lin - 4.0 * b * b * d * d)
    return (lin + disc) / (2.0 * b * b)


def fp_ceiling(params: PlantParameters | None = None) -> float:
    """Largest FP at which M stays positive definite for every q2 (docs/model.md).

    det M is concave in c = cos q2 (its c^2 coefficient is ``-M12_c2^2``), so at any FP
    its minimum over c in [-1, 1] lies at an end: M is positive definite for every q2
    exactly when it is at c = -1 and c = +1, and the ceiling is the smaller of
    :func:`fp_ceiling_at` at the two ends. Exact, no sampling of q2.

    See Also
    --------
    fp_ceiling_at : the bound at given values of cos q2.
    nominal_parameters : the parameters it defaults to.

    Examples
    --------
    >>> from scara_cosim.model import fp_ceiling
    >>> round(fp_ceiling(), 2)
    169.56
    """
    return float(np.min(fp_ceiling_at(np.array([-1.0, 1.0]), params)))


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Matrix C(q, qd) exactly as printed (eq. 8), including the doubtful C21 coefficient.

    Parameters
    ----------
    q, qd : array_like, shape (..., 2)
        Joint angles (rad) and velocities (rad/s).
    params : PlantParameters
        Model coefficients.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        C with ``C11 = C11_0 - C11_s2 s2 qd2``, ``C12 = -C12_s2 s2 (qd1 + qd2)``,
        ``C21 = C21_s2 s2 qd1``, ``C22 = C22_0``.
    """
    q, qd = _pair(q, "q"), _pair(qd, "qd")
    q, qd = np.broadcast_arrays(q, qd)
    s2 = np.sin(q[..., 1])
    w1, w2 = qd[..., 0], qd[..., 1]
    c11 = params.C11_0 - params.C11_s2 * s2 * w2
    c12 = -params.C12_s2 * s2 * (w1 + w2)
    c21 = params.C21_s2 * s2 * w1
    c22 = np.full_like(s2, params.C22_0)
    return np.stack((np.stack((c11, c12), axis=-1), np.stack((c21, c22), axis=-1)), axis=-2)


def coriolis_times_qd(q: np.ndarray, qd: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Product C(q, qd) qd, shape (..., 2), in N.m."""
    qd = _pair(qd, "qd")
    return np.einsum("...ij,...j->...i", coriolis_matrix(q, qd, params), qd)


def friction(qd: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Friction torque f(qd) of eq. 9 for a sliding joint.

    Parameters
    ----------
    qd : array_like, shape (..., 2)
        Joint velocities in rad/s.
    params : PlantParameters
        ``fc1``, ``fc2`` and ``friction_eps``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``fc_i sign(qd_i)`` (0 at qd_i = 0) when ``friction_eps == 0``, otherwise the
        smooth ``fc_i tanh(qd_i / friction_eps)``.
    """
    qd = _pair(qd, "qd")
    fc = np.array((params.fc1, params.fc2))
    if params.friction_eps > 0.0:
        return fc * np.tanh(qd / params.friction_eps)
    return fc * np.sign(qd)


def _solve2(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Explicit 2x2 solve: vectorises over any leading shape and avoids LAPACK overhead
    # for the many tiny systems of a trajectory.
    m11, m12 = m[..., 0, 0], m[..., 0, 1]
    m21, m22 = m[..., 1, 0], m[..., 1, 1]
    det = m11 * m22 - m12 * m21
    x1 = (m22 * b[..., 0] - m12 * b[..., 1]) / det
    x2 = (m11 * b[..., 1] - m21 * b[..., 0]) / det
    return np.stack((x1, x2), axis=-1)


def forward_dynamics(
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    params: PlantParameters,
    fp: float | None = None,
) -> np.ndarray:
    """Joint acceleration ``M^-1 (tau - C qd - f)`` of the sliding model (eq. 6).

    Exact wherever every joint velocity is nonzero; at a zero velocity it uses
    ``sign(0) = 0`` and therefore ignores stiction.

    Parameters
    ----------
    q, qd, tau : array_like, shape (..., 2)
        Joint angles (rad), velocities (rad/s) and torques (N.m); broadcast together.
    params : PlantParameters
        Model coefficients.
    fp : float, optional
        Perturbation factor; ``params.FP`` when omitted.

    Returns
    -------
    ndarray, shape (..., 2)
        Joint accelerations in rad/s2.
    """
    q, qd, tau = _pair(q, "q"), _pair(qd, "qd"), _pair(tau, "tau")
    rhs = tau - coriolis_times_qd(q, qd, params) - friction(qd, params)
    return _solve2(inertia_matrix(q[..., 1], params, fp), rhs)


def inverse_dynamics(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    params: PlantParameters,
    fp: float | None = None,
) -> np.ndarray:
    """Torque ``M qdd + C qd + f`` that produces acceleration qdd while sliding.

    Parameters
    ----------
    q, qd, qdd : array_like, shape (..., 2)
        Joint angles, velocities and accelerations.
    params : PlantParameters
        Model coefficients.
    fp : float, optional
        Perturbation factor; ``params.FP`` when omitted.

    Returns
    -------
    ndarray, shape (..., 2)
        Joint torques in N.m.
    """
    q, qd, qdd = _pair(q, "q"), _pair(qd, "qd"), _pair(qdd, "qdd")
    m = inertia_matrix(q[..., 1], params, fp)
    return (
        np.einsum("...ij,...j->...i", m, qdd)
        + coriolis_times_qd(q, qd, params)
        + friction(qd, params)
    )


#: The nominal model's coefficients in the order of :func:`model_coefficients` (FP applied
#: to M12_0 and M22): the layout the per-step functions below read from offset ``o``.
MODEL_COEFFICIENTS = ("l1", "l2", "m11_0", "m11_c2", "m12_0", "m12_c2", "m22", "c11_0",
                      "c11_s2", "c12_s2", "c21_s2", "c22_0", "fc1", "fc2", "eps")
N_MODEL_COEFFICIENTS = len(MODEL_COEFFICIENTS)


def model_coefficients(params: PlantParameters) -> tuple[float, ...]:
    """The coefficients of ``params`` as :data:`MODEL_COEFFICIENTS` (plain floats)."""
    fp = float(params.FP)
    return (float(params.l1), float(params.l2), float(params.M11_0), float(params.M11_c2),
            float(params.M12_0) * fp, float(params.M12_c2), float(params.M22_0) * fp,
            float(params.C11_0), float(params.C11_s2), float(params.C12_s2),
            float(params.C21_s2), float(params.C22_0), float(params.fc1), float(params.fc2),
            float(params.friction_eps))


# The per-step model on a flat coefficient vector c (a tuple in Python, a float64 array in
# the compiled loop) from offset o: one source for both, so it uses only what numba's
# nopython mode compiles to the same IEEE operations (no ** on floats: CPython's pow and
# numba's x*x differ in the last bit).

def model_friction(c, o, qd1, qd2):
    """Friction torques (f1, f2) at velocities (qd1, qd2), as :func:`friction`."""
    eps, fc1, fc2 = c[o + 14], c[o + 12], c[o + 13]
    if eps > 0.0:
        return fc1 * math.tanh(qd1 / eps), fc2 * math.tanh(qd2 / eps)
    f1 = fc1 if qd1 > 0.0 else (-fc1 if qd1 < 0.0 else 0.0)
    f2 = fc2 if qd2 > 0.0 else (-fc2 if qd2 < 0.0 else 0.0)
    return f1, f2


def model_inertia(c, o, q2):
    """Entries (M11, M12, M22) of the symmetric inertia matrix at elbow angle q2."""
    c2 = math.cos(q2)
    return c[o + 2] + c[o + 3] * c2, c[o + 4] + c[o + 5] * c2, c[o + 6]


def model_bias(c, o, q2, qd1, qd2):
    """Velocity-dependent torques ``C(q, qd) qd + f(qd)``."""
    s2 = math.sin(q2)
    f1, f2 = model_friction(c, o, qd1, qd2)
    h1 = (c[o + 7] - c[o + 8] * s2 * qd2) * qd1 - c[o + 9] * s2 * (qd1 + qd2) * qd2
    h2 = c[o + 10] * s2 * qd1 * qd1 + c[o + 11] * qd2
    return h1 + f1, h2 + f2


def model_inverse_dynamics(c, o, q2, qd1, qd2, a1, a2):
    """Torques ``M(q) a + C(q, qd) qd + f(qd)`` for a joint acceleration a = (a1, a2)."""
    m11, m12, m22 = model_inertia(c, o, q2)
    h1, h2 = model_bias(c, o, q2, qd1, qd2)
    return m11 * a1 + m12 * a2 + h1, m12 * a1 + m22 * a2 + h2


def model_forward_dynamics(c, o, q2, qd1, qd2, tau1, tau2):
    """Joint accelerations ``M^-1 (tau - C qd - f)`` of the sliding model."""
    m11, m12, m22 = model_inertia(c, o, q2)
    h1, h2 = model_bias(c, o, q2, qd1, qd2)
    b1, b2 = tau1 - h1, tau2 - h2
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


#: The per-step functions, which the compiled loop registers with numba.
SCALAR_FUNCTIONS = (model_friction, model_inertia, model_bias, model_inverse_dynamics,
                    model_forward_dynamics)


class NominalModel:
    """The same model on plain Python floats, for per-step controller evaluation.

    Every method takes and returns floats (tuples of two for vectors) and allocates no
    numpy arrays; each is the per-step function of the same name on
    :attr:`coefficients`.

    Parameters
    ----------
    params : PlantParameters
        Model coefficients; ``params.FP`` is applied to M12, M21, M22 for all time.
    """

    __slots__ = ("coefficients", "l1", "l2")

    def __init__(self, params: PlantParameters) -> None:
        self.coefficients = model_coefficients(params)
        self.l1, self.l2 = self.coefficients[0], self.coefficients[1]

    def friction(self, qd1: float, qd2: float) -> tuple[float, float]:
        """Friction torques (f1, f2) at velocities (qd1, qd2), as :func:`friction`."""
        return model_friction(self.coefficients, 0, qd1, qd2)

    def inertia(self, q2: float) -> tuple[float, float, float]:
        """Entries (M11, M12, M22) of the symmetric inertia matrix at elbow angle q2."""
        return model_inertia(self.coefficients, 0, q2)

    def bias(self, q2: float, qd1: float, qd2: float) -> tuple[float, float]:
        """Velocity-dependent torques ``C(q, qd) qd + f(qd)``."""
        return model_bias(self.coefficients, 0, q2, qd1, qd2)

    def inverse_dynamics(
        self, q2: float, qd1: float, qd2: float, a1: float, a2: float
    ) -> tuple[float, float]:
        """Torques ``M(q) a + C(q, qd) qd + f(qd)`` for a joint acceleration a = (a1, a2)."""
        return model_inverse_dynamics(self.coefficients, 0, q2, qd1, qd2, a1, a2)

    def forward_dynamics(
        self, q2: float, qd1: float, qd2: float, tau1: float, tau2: float
    ) -> tuple[float, float]:
        """Joint accelerations ``M^-1 (tau - C qd - f)`` of the sliding model."""
        return model_forward_dynamics(self.coefficients, 0, q2, qd1, qd2, tau1, tau2)
