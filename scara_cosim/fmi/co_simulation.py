"""Co-simulation adapter: the SR-800 FMU as the plant of a fixed-step master, without fmpy in sight.

The master sees a small interface: :attr:`Plant.outputs` and :attr:`Plant.inputs` as
float sequences, the three calls of :meth:`Plant.step_calls` that return a status, and
methods that raise :class:`PlantError` for everything else. The FMU may be of FMI 2.0 or
3.0; the interface is the same.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Callable, Mapping, MutableSequence, Sequence
from pathlib import Path
from typing import NamedTuple

from fmpy.fmi1 import FMICallException

from scara_cosim.model import INPUT_NAMES, OUTPUT_NAMES

from .instance import FmiStatus, FmuInstance, PlantError
from .library import LAST_SUCCESSFUL_TIME, RawStepFunctions, raw_step_functions, step_library

__all__ = [
    "StepCalls",
    "CompiledBinding",
    "Plant",
]



class StepCalls(NamedTuple):
    """The three FMI calls of one communication step, bound to one plant instance.

    Each returns the status as an int (see :class:`FmiStatus`) and never raises.

    Attributes
    ----------
    read_outputs : callable ``() -> int``
        ``fmi2GetReal`` (``fmi3GetFloat64``) of :data:`OUTPUT_NAMES` into :attr:`Plant.outputs`.
    write_inputs : callable ``() -> int``
        ``fmi2SetReal`` (``fmi3SetFloat64``) of :data:`INPUT_NAMES` from :attr:`Plant.inputs`.
    do_step : callable ``(t, dt) -> int``
        ``fmi2DoStep`` (``fmi3DoStep``) from t over dt.
    """

    read_outputs: Callable[[], int]
    write_inputs: Callable[[], int]
    do_step: Callable[[float, float], int]


class CompiledBinding(NamedTuple):
    """One plant instance as a compiled loop calls it: C functions and raw addresses.

    Attributes
    ----------
    functions : RawStepFunctions
    component : int
        The fmi2Component / fmi3Instance.
    vr_in, vr_out : tuple of int
        Value references of :data:`INPUT_NAMES` and :data:`OUTPUT_NAMES`.
    step_outputs : tuple of 4 int
        FMI 3.0 only (zeros for 2.0): where ``fmi3DoStep`` writes eventHandlingNeeded,
        terminateSimulation, earlyReturn and lastSuccessfulTime, the plant's own buffers,
        so that :meth:`Plant.last_successful_time` reads what the compiled loop's step left.
    """

    functions: RawStepFunctions
    component: int
    vr_in: tuple[int, ...]
    vr_out: tuple[int, ...]
    step_outputs: tuple[int, int, int, int]


class Plant(FmuInstance):
    """One instance of the SR-800 co-simulation FMU, FMI 2.0 or 3.0.

    Value references are looked up by name in the model description.

    Parameters
    ----------
    path : str or Path, optional
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` when omitted.
    instance_name : str
        FMI instance name (appears in the FMU's log lines).

    Attributes
    ----------
    outputs : sequence of 6 floats
        :data:`OUTPUT_NAMES` as of the last ``read_outputs``; ``outputs[0:4]`` is
        ``[q1, q2, qd1, qd2]``. The same object for the life of the instance, so a loop
        can keep it (it is a C buffer: indexing it gives floats).
    inputs : mutable sequence of 2 floats
        The torques :data:`INPUT_NAMES` the next ``write_inputs`` sends.
    messages : list of str
        Log lines the FMU sent, as ``"[STATUS] category: message"``.
    fmi_names : dict
        The C functions of the step calls (``"get"``, ``"set"``, ``"step"``), for messages.

    See Also
    --------
    resolve_fmu : which FMU ``path=None`` opens.
    scara_cosim.sim.Master : steps a controller against a plant.

    Examples
    --------
    >>> from scara_cosim.fmi import Plant
    >>> plant = Plant()
    >>> plant.close()
    """

    def __init__(self, path: str | Path | None = None, instance_name: str = "scara") -> None:
        super().__init__(path, instance_name, "cs")
        self._lib = step_library(self.library_path, self.fmi_version)
        self._component = ctypes.c_void_p(self._fmu.component)
        self.fmi_names = {what: self.c_name(what) for what in ("get", "set", "step")}
        if self.fmi_version == 3:
            # FMI 3.0's doStep reports the last successful time itself (no status query)
            self._do_step, self._last_time = self._lib.step_function(self._component)
        else:
            self._do_step = functools.partial(self._lib.do_step, self._component)
        self._vr_in = self._vr_array(INPUT_NAMES)
        self._vr_out = self._vr_array(OUTPUT_NAMES)
        self.inputs: MutableSequence[float] = (ctypes.c_double * len(INPUT_NAMES))()
        self.outputs: Sequence[float] = (ctypes.c_double * len(OUTPUT_NAMES))()

    def _vr_array(self, names: Sequence[str]):
        return (ctypes.c_uint * len(names))(*(self.value_reference(n) for n in names))

    def _check_open(self) -> None:
        if self._fmu is None:
            raise PlantError("the plant instance is closed")

    def step_calls(self) -> StepCalls:
        """The step loop's three FMI calls, with every argument but the time bound.

        Raises PlantError if the instance is closed.
        """
        self._check_open()
        lib, comp = self._lib, self._component
        return StepCalls(
            read_outputs=functools.partial(lib.get_real, comp, self._vr_out,
                                           len(OUTPUT_NAMES), self.outputs),
            write_inputs=functools.partial(lib.set_real, comp, self._vr_in,
                                           len(INPUT_NAMES), self.inputs),
            do_step=self._do_step)

    def compiled_binding(self) -> CompiledBinding:
        """The step loop's C functions and addresses, for the compiled loop.

        Raises PlantError if the instance is closed.
        """
        self._check_open()
        outputs = (0, 0, 0, 0)
        if self.fmi_version == 3:
            flags, last = self._do_step.outputs
            outputs = (*(ctypes.addressof(f) for f in flags), ctypes.addressof(last))
        return CompiledBinding(raw_step_functions(self.library_path, self.fmi_version),
                               int(self._component.value), tuple(self._vr_in),
                               tuple(self._vr_out), outputs)

    # -- life cycle ---------------------------------------------------------------------

    def initialize(self, q0: Sequence[float] = (0.0, 0.0), qd0: Sequence[float] = (0.0, 0.0),
                   fp: float = 1.0, t_perturb: float = 0.0, start_time: float = 0.0,
                   overrides: Mapping[str, float] | None = None) -> None:
        """Set start values and run setup / enter / exit initialisation.

        Parameters
        ----------
        q0, qd0 : sequence of 2 floats
            Initial joint angles (rad) and velocities (rad/s); the experiments start at rest at 0.
        fp, t_perturb : float
            Inertia factor and the time from which it acts.
        start_time : float
            Start of the experiment in s.
        overrides : mapping, optional
            Further parameter start values by name (e.g. ``{"fc1": 0.0}``).

        Raises
        ------
        PlantError
            If the FMU rejects a value (the message carries its log lines).
        """
        if self._initialized:
            self.reset()
        values = {"q1": q0[0], "q2": q0[1], "qd1": qd0[0], "qd2": qd0[1],
                  "FP": fp, "t_perturb": t_perturb}
        values.update(overrides or {})
        self.set_values(values)
        try:
            self._initialise(start_time)
        except FMICallException as exc:
            raise PlantError(self._failure(f"initialisation failed: {exc}")) from None
        self._initialized = True

    def reset(self) -> None:
        """Return the instance to the state just after instantiation (fmi2Reset, fmi3Reset)."""
        self._call(self.c_name("reset"), self._fmu.reset)
        self._initialized = False

    # -- values -----------------------------------------------------------------------

    def set_values(self, values: Mapping[str, float]) -> None:
        """Set real variables by name.

        Raises
        ------
        PlantError
            On a non-finite value or one the FMU rejects, naming the variable.
        """
        for name, value in values.items():
            value = float(value)
            if not math.isfinite(value):
                raise PlantError(f"{name}={value!r} is not finite")
            try:
                self._fmi("set", [self.value_reference(name)], [value])
            except FMICallException:
                raise PlantError(self._failure(f"the FMU rejected {name}={value!r}")) from None

    def get_values(self, names: Sequence[str]) -> list[float]:
        """Current values of the real variables ``names``."""
        vrs = [self.value_reference(n) for n in names]
        return self._call(f"{self.c_name('get')} of {list(names)}", self._fmi, "get", vrs)

    def last_successful_time(self) -> float:
        """How far a failed step got: ``fmi2GetRealStatus(fmi2LastSuccessfulTime)``, or the
        time the latest ``fmi3DoStep`` reported (FMI 3.0 leaves a discarded step at its start).

        Raises
        ------
        PlantError
            If the FMU does not answer.
        """
        if self.fmi_version == 3:
            return self._last_time.value
        value = ctypes.c_double()
        status = self._lib.get_real_status(self._component, LAST_SUCCESSFUL_TIME,
                                           ctypes.byref(value))
        if status > FmiStatus.WARNING:
            raise PlantError(self._failure("fmi2GetRealStatus(fmi2LastSuccessfulTime) failed"))
        return value.value

    # -- FMU state ----------------------------------------------------------------------

    def serialize(self, state) -> bytes:
        """Serialise a snapshot to bytes (e.g. to send it to another process)."""
        return self._state_call("serialize", state)

    def deserialize(self, data: bytes):
        """Turn bytes from :meth:`serialize` back into a snapshot of this FMU."""
        return self._state_call("deserialize", data)
