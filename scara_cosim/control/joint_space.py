"""The paper's joint-space laws, eq. 19-21: PD, PD+G (friction compensation), inverse dynamics."""

from __future__ import annotations

from collections.abc import Sequence
from types import MappingProxyType

from scara_cosim.model import PlantParameters, nominal_parameters
from scara_cosim.model.dynamics import model_coefficients

from .base import Controller, diagonal_gain
from .laws import id_law, pd_law, pdg_law

__all__ = ["PAPER_PD_GAINS", "PAPER_PDG_GAINS", "PD", "PDFrictionCompensation",
           "InverseDynamics"]

#: The paper's PD gains (eq. 21); also the inverse-dynamics defaults, as the paper gives
#: none for that law (our choice, docs/model.md).
PAPER_PD_GAINS = MappingProxyType({"kp": (40.0, 40.0), "kv": (10.0, 10.0)})
#: The paper's PD+G gains (eq. 20).
PAPER_PDG_GAINS = MappingProxyType({"kp": (40.0, 20.0), "kv": (20.0, 14.0)})


class PD(Controller):
    """PD control, paper eq. 21: ``tau = Kv ed + Kp e``.

    Parameters
    ----------
    kp, kv : float or sequence of 2 floats
        Diagonal position and velocity gains (> 0); paper values by default.
    """

    name = "pd"
    law = staticmethod(pd_law)

    def __init__(self, kp: float | Sequence[float] = PAPER_PD_GAINS["kp"],
                 kv: float | Sequence[float] = PAPER_PD_GAINS["kv"]) -> None:
        self._kp = diagonal_gain("kp", kp)
        self._kv = diagonal_gain("kv", kv)

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"kp": self._kp, "kv": self._kv}

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._kp, *self._kv)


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
    law = staticmethod(pdg_law)

    def __init__(self, kp: float | Sequence[float] = PAPER_PDG_GAINS["kp"],
                 kv: float | Sequence[float] = PAPER_PDG_GAINS["kv"],
                 params: PlantParameters | None = None) -> None:
        super().__init__(kp, kv)
        self.params = nominal_parameters() if params is None else params

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._kp, *self._kv, *model_coefficients(self.params))


class InverseDynamics(Controller):
    """Computed-torque control, paper eq. 19.

    ``tau = M(q) (qdd_d + Kv ed + Kp e) + C(q, qd) qd + f(qd)``; with an exact model the
    error obeys ``e'' + Kv e' + Kp e = 0`` per joint. The paper gives no gains for this
    controller: the defaults are the PD gains, :data:`PAPER_PD_GAINS`, our choice
    (docs/model.md).

    Parameters
    ----------
    kp, kv : float or sequence of 2 floats
        Diagonal gains (> 0).
    params : PlantParameters, optional
        The controller's model; :func:`nominal_parameters` when omitted.
    """

    name = "id"
    law = staticmethod(id_law)

    def __init__(self, kp: float | Sequence[float] = PAPER_PD_GAINS["kp"],
                 kv: float | Sequence[float] = PAPER_PD_GAINS["kv"],
                 params: PlantParameters | None = None) -> None:
        self._kp = diagonal_gain("kp", kp)
        self._kv = diagonal_gain("kv", kv)
        self.params = nominal_parameters() if params is None else params

    def gains(self) -> dict[str, tuple[float, float]]:
        return {"kp": self._kp, "kv": self._kv}

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._kp, *self._kv, *model_coefficients(self.params))
