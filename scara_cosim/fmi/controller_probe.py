"""A controller FMU evaluated from fixed points for its linearisation: FMU states, directional derivatives, step responses."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException


from .controller_fmu import ControllerDescription, ControllerFmuFailure, ControllerInstance
from .instance import FmiStatus

__all__ = ["ProbeCapabilities", "probe_capabilities", "ControllerProbe"]


@dataclasses.dataclass(frozen=True)
class ProbeCapabilities:
    """What a controller FMU offers for its linearisation from the outside.

    Attributes
    ----------
    directional : bool
        ``providesDirectionalDerivative`` (FMI 2.0) or ``providesDirectionalDerivatives``
        (FMI 3.0) of its CoSimulation element: its torques' derivatives in its inputs.
    snapshot : bool
        ``canGetAndSetFMUstate``: every evaluation can start from one saved state, which
        the step responses (its states over a step) need.
    """

    directional: bool
    snapshot: bool

    @property
    def missing(self) -> str:
        """Why its states over a step cannot be probed ("" when they can): the
        capabilities it lacks, as the report names them."""
        if self.snapshot:
            return ""
        if self.directional:
            return ("no canGetAndSetFMUstate: its directional derivatives give the torques' "
                    "derivatives in its inputs, but without restoring a saved state its "
                    "states over a step cannot be probed")
        return "no directional derivatives and no canGetAndSetFMUstate"


def probe_capabilities(description: ControllerDescription) -> ProbeCapabilities:
    """A controller FMU's :class:`ProbeCapabilities`, read from its model description.

    The CoSimulation element's attribute is read as written: FMI 3.0 spells it
    ``providesDirectionalDerivatives``, which fmpy's reader (0.3) does not copy into the
    FMI 2.0 name it keeps.
    """
    from .controller_fmu import _root

    name = ("providesDirectionalDerivative" if description.fmi_version == 2
            else "providesDirectionalDerivatives")
    cosim = _root(description.path).find("CoSimulation")
    flag = "" if cosim is None else cosim.get(name, "")
    return ProbeCapabilities(directional=flag.strip() in ("true", "1"),
                             snapshot=bool(description.can_snapshot))


class ControllerProbe:
    """One instance of a controller FMU, initialised at points and saved there, that
    gives its torques and its step responses from each saved point.

    Parameters
    ----------
    description : ControllerDescription
    gains : mapping
        Its parameter values (set before each initialisation).
    shown_as : str, optional
        How messages name the FMU.

    Raises
    ------
    ControllerFmuFailure
        If the instance cannot be made.
    """

    def __init__(self, description: ControllerDescription, gains: Mapping[str, float],
                 shown_as: str | None = None) -> None:
        self.description = description
        self.capabilities = probe_capabilities(description)
        self._gains = dict(gains)
        self._instance = ControllerInstance(description, "linearisation", shown_as)
        self._calls = self._instance.step_calls()
        self._points: list[tuple[object, float]] = []
        # tau1, tau2 are the FMU's outputs the map names, converted as the loops convert them
        self._torque_map = description.wiring.torques
        self._tau_vr = [self._instance.value_reference(n)
                        for n in description.wiring.output_names]
        self._in_vr = [self._instance.value_reference(n) for n in description.inputs]

    def save_point(self, t: float) -> int:
        """Initialise the instance at time ``t`` and save its state there; the point's
        index for the other methods. Without ``canGetAndSetFMUstate`` only one point is
        kept (the last initialised) and nothing is stepped."""
        self._instance.initialize(self._gains, start_time=float(t))
        state = self._instance.get_state() if self.capabilities.snapshot else None
        self._points.append((state, float(t)))
        return len(self._points) - 1

    def _restore(self, point: int) -> float:
        state, t = self._points[point]
        if state is not None:
            self._instance.set_state(state)
        elif point != len(self._points) - 1:
            raise ControllerFmuFailure(f"{self.description.path}: only the last point is kept "
                                       "without canGetAndSetFMUstate")
        return t

    def _check(self, status: int, what: str) -> None:
        if status > FmiStatus.WARNING:
            raise ControllerFmuFailure(self._instance._failure(
                f"the controller FMU's {self._instance.fmi_names[what]} failed while it was "
                "linearised"))

    def _torques(self, values: Sequence[float]) -> np.ndarray:
        buf = self._instance.inputs
        for i, v in enumerate(values):
            buf[i] = v
        self._check(self._calls.write_inputs(), "set")
        self._check(self._calls.read_outputs(), "get")
        out = self._instance.outputs
        return np.array([c.apply(out[i]) for i, c in enumerate(self._torque_map)], dtype=float)

    def torques(self, point: int, inputs: Sequence[float]) -> np.ndarray:
        """tau1, tau2 from the saved point with ``inputs`` (the values of
        ``description.inputs``) set."""
        self._restore(point)
        return self._torques(inputs)

    def responses(self, point: int, first: Sequence[float], later: Sequence[float],
                  dt: float, steps: int) -> np.ndarray:
        """The torques of ``steps + 1`` communication points from the saved point, shape
        ``(steps + 1, 2)``: ``first`` set at the point, ``later`` at every later one, a
        doStep of ``dt`` between them, as the master steps it.

        Raises
        ------
        ControllerFmuFailure
            Without ``canGetAndSetFMUstate`` (no start to come back to), or on a failed call.
        """
        if not self.capabilities.snapshot:
            raise ControllerFmuFailure(f"{self.description.path}: {self.capabilities.missing}")
        t = self._restore(point)
        out = np.empty((steps + 1, 2))
        for k in range(steps + 1):
            out[k] = self._torques(first if k == 0 else later)
            if k < steps:
                self._check(self._calls.do_step(t + k * dt, dt), "step")
        return out

    def output_jacobian(self, point: int, inputs: Sequence[float]) -> np.ndarray:
        """d(tau1, tau2)/d(inputs) from the FMU's directional derivatives at the saved
        point with ``inputs`` set, shape ``(2, n_inputs)``: one call per input, seeded 1.

        Raises
        ------
        ControllerFmuFailure
            If the FMU does not provide them, or the call fails.
        """
        if not self.capabilities.directional:
            raise ControllerFmuFailure(f"{self.description.path}: it provides no directional "
                                       "derivatives")
        self._restore(point)
        self._torques(inputs)
        columns = []
        for vr in self._in_vr:
            try:
                found = self._instance._fmu.getDirectionalDerivative(self._tau_vr, [vr], [1.0])
            except FMICallException:
                raise ControllerFmuFailure(self._instance._failure(
                    "the controller FMU's directional derivatives failed")) from None
            columns.append(np.asarray(found, dtype=float))
        if not columns:
            return np.zeros((2, 0))
        # d tau / d out is each torque's map factor (its offset does not move)
        factors = np.array([[c.factor] for c in self._torque_map])
        return factors * np.column_stack(columns)

    def close(self) -> None:
        """Free the saved states and the instance; safe to call twice."""
        if self._instance is None:
            return
        for state, _ in self._points:
            if state is not None:
                try:
                    self._instance.free_state(state)
                except ControllerFmuFailure:
                    pass  # the instance is freed next anyway
        self._points.clear()
        self._instance.close()
        self._instance = None

    def __enter__(self) -> ControllerProbe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
