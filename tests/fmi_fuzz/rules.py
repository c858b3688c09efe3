"""FMI 2.0 call-sequence rules the fuzzer holds the FMU to: which call is allowed in which state.

The tables follow the state machines of the FMI 2.0 standard (co-simulation section 4.2.4,
model exchange section 3.2.3). ``REQUIRED`` lists the states in which a call must be
accepted (given valid arguments); ``TOLERATED`` lists states in which the standard is
silent or an FMU may reasonably differ (the fuzzer then only checks that the call returns
a status and does not crash). In every other state the call must be refused with
fmi2Error and must change nothing.

After any fmi2Error the instance is in the standard's Error state ("the simulation
cannot be continued with this FMU instance"), where only the calls listed there are
allowed: reading values (for debugging), the FMU-state functions, fmi2SetDebugLogging,
fmi2Reset and fmi2FreeInstance; fmi2SetFMUstate with a state stored before the error,
or fmi2Reset, leaves it. A value the FMU refuses in fmi2SetReal or
fmi2SetContinuousStates may instead be discarded (fmi2Discard, which FMI 2.0 allows
there): the call then sets nothing and the instance goes on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["INST", "INIT", "SC", "SF", "EV", "CT", "TERM", "ERR", "STATES", "RUNNING",
           "REQUIRED", "TOLERATED", "ME_ONLY", "CS_ONLY", "allowed", "settable_in",
           "value_problem"]

INST, INIT, SC, SF, EV, CT, TERM, ERR = "Instantiated", "InitializationMode", \
    "StepComplete", "StepFailed", "EventMode", "ContinuousTimeMode", "Terminated", "Error"
STATES = (INST, INIT, SC, SF, EV, CT, TERM, ERR)
RUNNING = frozenset({SC, SF, EV, CT})
_ALL = frozenset(STATES)
_VALUES = frozenset({INIT, SC, SF, EV, CT, TERM})      # where values can be read
_SNAPSHOT = frozenset({INST, INIT, SC, SF, EV, CT, TERM})

REQUIRED: Mapping[str, frozenset] = {
    "fmi2SetDebugLogging": _ALL,
    "fmi2SetupExperiment": frozenset({INST}),
    "fmi2EnterInitializationMode": frozenset({INST}),
    "fmi2ExitInitializationMode": frozenset({INIT}),
    "fmi2Terminate": RUNNING,
    "fmi2Reset": _ALL,
    "fmi2GetReal": _VALUES,
    "fmi2SetReal": frozenset({INST, INIT, SC, EV, CT}),  # narrowed per variable below
    "fmi2GetFMUstate": _SNAPSHOT,
    # restart from a formerly stored state is the standard's way out of Error
    "fmi2SetFMUstate": _SNAPSHOT | {ERR},
    "fmi2FreeFMUstate": _ALL,
    "fmi2SerializedFMUstateSize": _SNAPSHOT,
    "fmi2SerializeFMUstate": _SNAPSHOT,
    "fmi2DeSerializeFMUstate": _SNAPSHOT,
    "fmi2GetDirectionalDerivative": _VALUES,
    # co-simulation
    "fmi2DoStep": frozenset({SC}),
    "fmi2GetStatus": frozenset({SC, SF, TERM}),
    "fmi2GetRealStatus": frozenset({SC, SF, TERM}),
    "fmi2GetBooleanStatus": frozenset({SC, SF, TERM}),
    "fmi2GetStringStatus": frozenset({SC, SF, TERM}),
    # model exchange
    "fmi2EnterEventMode": frozenset({EV, CT}),
    "fmi2NewDiscreteStates": frozenset({EV}),
    "fmi2EnterContinuousTimeMode": frozenset({EV}),
    "fmi2CompletedIntegratorStep": frozenset({CT}),
    "fmi2SetTime": frozenset({EV, CT}),
    "fmi2SetContinuousStates": frozenset({CT}),
    "fmi2GetDerivatives": frozenset({EV, CT, TERM}),
    "fmi2GetEventIndicators": frozenset({EV, CT, TERM}),
    "fmi2GetContinuousStates": frozenset({EV, CT, TERM}),
    "fmi2GetNominalsOfContinuousStates": frozenset({EV, CT, TERM}),
}

TOLERATED: Mapping[str, frozenset] = {
    "fmi2GetReal": frozenset({ERR}),
    "fmi2GetFMUstate": frozenset({ERR}),
    "fmi2SerializedFMUstateSize": frozenset({ERR}),
    "fmi2SerializeFMUstate": frozenset({ERR}),
    "fmi2DeSerializeFMUstate": frozenset({ERR}),
    "fmi2GetDirectionalDerivative": frozenset({ERR}),
    "fmi2SetContinuousStates": frozenset({EV}),
    "fmi2GetDerivatives": frozenset({INIT, ERR}),
    "fmi2GetEventIndicators": frozenset({INIT, ERR}),
    "fmi2GetContinuousStates": frozenset({INIT, ERR}),
    "fmi2GetNominalsOfContinuousStates": frozenset({INST, INIT, ERR}),
}

ME_ONLY = frozenset({"fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                     "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
                     "fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2GetContinuousStates",
                     "fmi2GetNominalsOfContinuousStates"})
CS_ONLY = frozenset({"fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus",
                     "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
                     "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"})


def allowed(function: str, kind: str, state: str) -> str:
    """Return ``"required"``, ``"tolerated"`` or ``"refused"`` for ``function`` in ``state``.

    Parameters
    ----------
    function : str
        FMI 2.0 function name.
    kind : {"cs", "me"}
        Interface the instance was created for; the other interface's functions are refused.
    state : str
        One of :data:`STATES`.
    """
    if (kind == "cs" and function in ME_ONLY) or (kind == "me" and function in CS_ONLY):
        return "refused"
    if state in REQUIRED.get(function, ()):
        return "required"
    if state in TOLERATED.get(function, ()):
        return "tolerated"
    return "refused"


def settable_in(variable, state: str) -> bool:
    """May ``variable`` (a :class:`scara_cosim.model.parameters.Variable`) be set in ``state``?

    FMI 2.0: inputs before initialisation ends and whenever the inputs can change
    (between steps, in event and continuous-time mode); tunable parameters before
    initialisation ends, between steps and in event mode; fixed parameters and the start
    values of states only before initialisation ends; calculated variables never.
    """
    before_run = state in (INST, INIT)
    if variable.causality == "input":
        return before_run or state in (SC, EV, CT)
    if variable.causality == "parameter":
        if variable.variability == "tunable":
            return before_run or state in (SC, EV)
        return before_run
    if variable.state:
        return before_run
    return False


def value_problem(variable, value: float) -> str | None:
    """Why ``value`` is not a valid value of ``variable`` (bounds of plant_variables.toml)."""
    if not math.isfinite(value):
        return "not finite"
    low, low_x = getattr(variable, "min", None), getattr(variable, "min_exclusive", None)
    high, high_x = getattr(variable, "max", None), getattr(variable, "max_exclusive", None)
    if (low is not None and not value >= low) or (low_x is not None and not value > low_x):
        return "below its minimum"
    if (high is not None and not value <= high) or (high_x is not None and not value < high_x):
        return "above its maximum"
    return None
