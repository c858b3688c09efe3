"""The pythonfmu slave of an exported controller FMU: one study controller, built from the FMU's JSON resource.

pythonfmu packs this file into every exported controller FMU (``resources/``) and its
C library imports it as a top-level module in the host's Python, so one fixed module
serves every key: the controller (key, law, gains) is read from
``resources/controller.json`` (:data:`CONFIG_FILE`) and built with
:class:`scara_cosim.study.ControllerSpec`.

Timing, as a Python controller under the project's zero-order hold: the torques are
computed when read, ``controller.torque(t, xc, y, r)`` of the current inputs and state
(direct feedthrough); ``doStep(t, h)`` integrates the state by forward Euler with the
inputs set before it, ``xc += h * state_derivative(t, xc, y, r)``, and sets the time to
``t + h``.

The law's gains are tunable parameters after the inputs and outputs (``kp1``, ``kp2``
for a gain per joint, one for a scalar gain: :mod:`gain_parameters`, listed in the JSON
resource's ``"parameters"``). Setting one rebuilds the law from the spec with the
changed gains, before initialisation or between steps; the state ``xc`` is kept (every
law here is a function of the state and its gains), and a value the law refuses fails
that set with the law's message.
"""

from __future__ import annotations

import json
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from scara_cosim.model.controller_interface import (CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES,
                                                    REFERENCE_NAMES)
from scara_cosim.study import ControllerSpec

from scara_cosim.app.export.gain_parameters import GainParameter, gain_changes

__all__ = ["CONFIG_FILE", "ScaraController", "spec_from_config"]

#: The controller's description inside the FMU's resources folder.
CONFIG_FILE = "controller.json"


def spec_from_config(config: dict) -> ControllerSpec:
    """The study spec a controller FMU's JSON resource describes (gain pairs as tuples)."""
    gains = tuple((str(name), tuple(value) if isinstance(value, list) else value)
                  for name, value in config["gains"])
    return ControllerSpec(key=config["key"], controller=config["controller"], gains=gains,
                          label=config.get("label", ""))


class ScaraController(Fmi2Slave):
    """A study controller as an FMI 2.0 co-simulation slave (inputs y and r, outputs tau)."""

    author = "scara-cosim"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        config = json.loads((Path(self.resources) / CONFIG_FILE).read_text(encoding="utf-8"))
        spec = spec_from_config(config)
        self._spec = spec
        self.controller = spec.build()
        self.description = (f"scara-cosim controller {spec.key!r} ({spec.label}): "
                            f"{self.controller!r}")
        self.time = 0.0
        self.xc = [float(v) for v in self.controller.initial_state()]
        # the controller sees y and r as plain lists of floats, as in the project's loop
        self.y = [0.0] * len(MEASURED_NAMES)
        self.r = [0.0] * len(REFERENCE_NAMES)
        self._tau = None  # the torques of the current inputs and state, once computed
        for values, names in ((self.y, MEASURED_NAMES), (self.r, REFERENCE_NAMES)):
            for i, name in enumerate(names):
                self.register_variable(Real(
                    name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                    start=0.0, getter=lambda v=values, i=i: v[i],
                    setter=lambda value, v=values, i=i: self._set_input(v, i, value)))
        for i, name in enumerate(CONTROLLER_OUTPUT_NAMES):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                getter=lambda i=i: self._torque()[i]))
        # an FMU exported before its gains were parameters has no "parameters"
        self._parameters = tuple(GainParameter(**p) for p in config.get("parameters", ()))
        self._values = {p.name: p.start for p in self._parameters}
        for p in self._parameters:
            self.register_variable(Real(
                p.name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                start=p.start, getter=lambda n=p.name: self._values[n],
                setter=lambda value, n=p.name: self._set_gain(n, value)))

    def _set_gain(self, name: str, value: float) -> None:
        values = {**self._values, name: float(value)}
        changes = gain_changes(self._parameters, values)
        try:
            spec = self._spec.with_gains(**changes) if changes else self._spec
            controller = spec.build()
        except ValueError as exc:  # the law refuses it: SetReal fails with its message
            self.log(f"{name}={value!r}: {exc}", Fmi2Status.error)
            raise
        self.controller = controller
        self._values = values
        self._tau = None

    def _set_input(self, values: list, i: int, value: float) -> None:
        values[i] = float(value)
        self._tau = None

    def _torque(self) -> tuple[float, float]:
        if self._tau is None:
            self._tau = tuple(self.controller.torque(self.time, self.xc, self.y, self.r))
        return self._tau

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        # pythonfmu 0.7 passes the stop time and tolerance too; 0.6 only the start
        self.time = float(start_time)
        self._tau = None

    # fmi2GetFMUstate and fmi2SetFMUstate (canGetAndSetFMUstate): pythonfmu's own state
    # holds the variables' values only; a step also reads the time, the law's states and
    # the law its tunable gains built (an FMU state holds the parameters' values too).
    # The lists are changed in place, as the variables' getters and setters hold them.
    def _get_fmu_state(self) -> dict:
        return {"time": self.time, "xc": list(self.xc), "y": list(self.y), "r": list(self.r),
                "gains": dict(self._values), "controller": self.controller}

    def _set_fmu_state(self, state: dict) -> None:
        self.time = float(state["time"])
        self.xc[:], self.y[:], self.r[:] = state["xc"], state["y"], state["r"]
        self._values, self.controller = dict(state["gains"]), state["controller"]
        self._tau = None

    def do_step(self, current_time: float, step_size: float) -> bool:
        t, xc = float(current_time), self.xc
        if xc:
            for i, d in enumerate(self.controller.state_derivative(t, xc, self.y, self.r)):
                xc[i] += step_size * d
        self.time = t + step_size
        self._tau = None
        return True
