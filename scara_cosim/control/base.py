"""The controller interface every control law implements, and the check of its diagonal gains.

Every controller is a pure function of ``(t, xc, y, r)``: ``xc`` is its internal state
(owned and integrated by the caller), ``y = [q1, q2, qd1, qd2]`` the plant outputs and
``r`` one row of :class:`~scara_cosim.model.trajectory.ReferenceTable`. The co-simulation master
integrates :meth:`Controller.state_derivative` by forward Euler; python-control wraps the
same objects as ``nlsys`` blocks. Neither method mutates the controller.

Errors are ``e = q_d - q`` and ``ed = qd_d - qd``. Gains are diagonal and given as a
scalar (both axes) or a length-2 sequence. Model-based controllers take a
:class:`PlantParameters` (default :func:`nominal_parameters`, FP = 1) and apply its FP for
all time.

``torque`` runs once per 1 ms step over 260 s runs, so it uses float arithmetic on locals
only; pass rows from :meth:`ReferenceTable.rows_as_lists` for the fastest path.

A controller may instead give its law as a pure function (:attr:`Controller.law`, with
its parameter vector from :meth:`Controller.law_parameters`): then ``torque`` and
``state_derivative`` evaluate that function, and the compiled loop
(:mod:`scara_cosim.sim.compiled`) runs the same function compiled with numba
(docs/api.md, "Your own controller, compiled").
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["Controller", "CompiledLaw", "FmuLaw", "defines_law", "diagonal_gain"]


def diagonal_gain(name: str, value: float | Sequence[float], *,
                  positive: bool = True) -> tuple[float, float]:
    """Validate a diagonal gain given as a scalar (both axes) or a pair; return two floats.

    Parameters
    ----------
    name : str
        The gain's argument name, for the error message.
    value : float or sequence of 2 floats
        The gain.
    positive : bool
        Require > 0 (True) or only >= 0 (False).

    Raises
    ------
    ValueError
        Naming the gain and the offending value.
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


@dataclasses.dataclass(frozen=True)
class CompiledLaw:
    """What the compiled loop runs for one controller.

    Attributes
    ----------
    law : callable
        ``law(t, xc, y, r, p, dxc) -> (tau1, tau2)`` (:attr:`Controller.law`).
    parameters : tuple of float
        Its ``p``.
    noise : array of shape (n, 4) or None
        Offsets added to (q1, q2, qd1, qd2) before the law sees them; row
        ``int(t * noise_rate + 0.5)`` at time t.
    noise_rate : float
        1 / dt of the noise rows.
    limits : (float, float) or None
        Torque saturation in N.m.
    """

    law: Callable
    parameters: tuple[float, ...]
    noise: object = None
    noise_rate: float = 0.0
    limits: tuple[float, float] | None = None


@dataclasses.dataclass(frozen=True)
class FmuLaw:
    """What the master runs for a controller FMU: the FMU, and the measurement around it.

    Attributes
    ----------
    adapter : object
        The controller FMU (:class:`scara_cosim.sim.FmuController`); this layer does not
        know FMI, the master does.
    noise, noise_rate, limits
        As :class:`CompiledLaw`: offsets of (q1, q2, qd1, qd2) the FMU's inputs get, and
        the saturation of its torques.
    """

    adapter: object
    noise: object = None
    noise_rate: float = 0.0
    limits: tuple[float, float] | None = None


class Controller(abc.ABC):
    """Common interface of all controllers.

    A law is given either by overriding :meth:`torque` (and :meth:`state_derivative`
    when it has a state), or as a pure function in :attr:`law` with its parameters from
    :meth:`law_parameters`; only the second runs in the compiled loop.

    Attributes
    ----------
    name : str
        Registry key (``"pd"``, ``"pdg"``, ...). A law of your own sets its own (a
        subclass inherits its parent's): :func:`~scara_cosim.sim.master.simulate` records
        it as the result's ``controller``.
    label : str
        How tables and figures name the law; the class name when empty. The study names
        the paper's four laws as the paper does and marks every other one "(not the
        paper's)".
    n_states : int
        Number of internal continuous states.
    law : callable or None
        ``law(t, xc, y, r, p, dxc) -> (tau1, tau2)``, a pure function in numba's nopython
        subset (set it with ``staticmethod``): it returns the torques and writes the state
        derivative into ``dxc``. None for a law given by :meth:`torque`.
    """

    name: str = ""
    label: str = ""
    n_states: int = 0
    law: Callable | None = None

    def initial_state(self) -> np.ndarray:
        """Internal state at t = 0, shape (n_states,); zeros for every controller here."""
        return np.zeros(self.n_states)

    def law_parameters(self) -> tuple[float, ...]:
        """The parameter vector ``p`` of :attr:`law` (gains, model coefficients)."""
        return ()

    def compiled_law(self) -> CompiledLaw | None:
        """The law the compiled loop runs for this controller, or None when it has none."""
        if self.law is None:
            return None
        return CompiledLaw(self.law, self._parameters()[0])

    def fmu_law(self) -> FmuLaw | None:
        """The controller FMU the master runs in this controller's place, or None (a law
        in Python)."""
        return None

    def _parameters(self) -> tuple[tuple[float, ...], list[float]]:
        # built on first use and kept: a controller does not change after construction.
        # The scratch list takes the derivative torque() does not need; sharing it between
        # threads is harmless, as nothing reads it.
        found = self.__dict__.get("_law_p")
        if found is None:
            found = self.__dict__["_law_p"] = (
                tuple(float(v) for v in self.law_parameters()), [0.0] * self.n_states)
        return found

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
            One reference row, columns as :data:`scara_cosim.model.trajectory.COLUMNS`.
        """
        if self.law is None:
            raise NotImplementedError(f"{type(self).__name__} defines neither torque() nor a law")
        p, scratch = self._parameters()
        return self.law(t, xc, y, r, p, scratch)

    def state_derivative(self, t: float, xc: Sequence[float], y: Sequence[float],
                         r: Sequence[float]) -> tuple[float, ...]:
        """Time derivative of the internal state, a tuple of length n_states."""
        if self.law is None or not self.n_states:
            return ()
        dxc = [0.0] * self.n_states
        self.law(t, xc, y, r, self._parameters()[0], dxc)
        return tuple(dxc)

    def gains(self) -> dict[str, tuple[float, float]]:
        """The gains, by constructor argument name, for logs and reports (none by default)."""
        return {}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v}" for k, v in self.gains().items())
        return f"{type(self).__name__}({args})"


def defines_law(cls: type) -> bool:
    """Whether a Controller subclass gives a law: :attr:`Controller.law` or its own torque()."""
    return cls.law is not None or cls.torque is not Controller.torque
