"""The error state of both FMUs: after an error only debugging gets, state restore, reset, free.

Restored FMU states are validated like set values: every parameter against its bounds,
the states, and the interface (model exchange or co-simulation) they were taken from.
"""

import ctypes
import math
import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime

from support import fmu_util

OK, DISCARD, ERROR = 0, 2, 3
IN_ERROR_STATE = "is in the error state"


def _status_of(call):
    try:
        call()
    except FMICallException as err:
        return err.status
    return OK


def _assert_refused_in_error_state(rec, call):
    rec.messages.clear()
    assert _status_of(call) == ERROR
    assert len(rec.messages) == 1 and IN_ERROR_STATE in rec.messages[0][2], rec.messages


def test_failed_exit_initialisation_enters_the_error_state(any_fmu_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", {"q2": 3.1, "FP": 300.0}, recorder=rec,
                               initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert _status_of(fmu.exitInitializationMode) == ERROR
    vr_q2 = any_fmu_files.vr["q2"]
    _assert_refused_in_error_state(rec, lambda: fmu.setReal([vr_q2], [0.0]))
    _assert_refused_in_error_state(rec, fmu.exitInitializationMode)
    _assert_refused_in_error_state(rec, fmu.terminate)
    assert fmu.getReal([vr_q2]) == [3.1]  # gets stay allowed, for debugging
    fmu.reset()  # and reset brings the instance back
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    fmu.freeInstance()


def test_failed_new_discrete_states_enters_the_error_state(any_fmu_files):
    """FP = 200 keeps M(q) positive definite at q2 = 0 but not at q2 = 3.1."""
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "me", {"FP": 200.0}, recorder=rec)
    x = (ctypes.c_double * 4)(0.0, 3.1, 0.0, 0.0)
    fmu.setContinuousStates(x, 4)
    assert _status_of(fmu.newDiscreteStates) == ERROR
    assert "M(q) is not positive definite" in rec.text()
    _assert_refused_in_error_state(rec, fmu.enterContinuousTimeMode)
    _assert_refused_in_error_state(rec, fmu.newDiscreteStates)
    _assert_refused_in_error_state(rec, lambda: fmu.setTime(0.1))
    fmu.getContinuousStates(x, 4)  # allowed in the error state
    assert list(x) == [0.0, 3.1, 0.0, 0.0]
    fmu.freeInstance()


def test_after_an_error_a_saved_state_or_reset_recovers(any_fmu_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", {"q1": 0.3, "q2": -0.5}, recorder=rec)
    saved = fmu.getFMUstate()
    # a communication point that is not the FMU's time is an error
    assert _status_of(lambda: fmu.doStep(currentCommunicationPoint=5.0,
                                         communicationStepSize=1e-3)) == ERROR
    step = (lambda: fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3))
    _assert_refused_in_error_state(rec, step)
    _assert_refused_in_error_state(rec, lambda: fmu.setReal([any_fmu_files.vr["tau1"]], [1.0]))
    if any_fmu_files.version == 2:  # FMI 3.0 has no status query
        _assert_refused_in_error_state(rec, lambda: fmu.getRealStatus(fmi2LastSuccessfulTime))
    assert fmu.getReal([any_fmu_files.vr["q1"]]) == [0.3]
    fmu.setFMUstate(saved)  # the standard's way back
    step()
    fmu.freeFMUstate(saved)
    assert _status_of(lambda: fmu.setReal([12345], [0.0])) == ERROR  # unknown reference
    _assert_refused_in_error_state(rec, step)
    fmu.reset()  # back to Instantiated, with the start values
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert fmu.getReal([any_fmu_files.vr["q1"]]) == [0.0]
    fmu.freeInstance()


# Distinct start values, so each one's bytes can be found in a serialised state.
MARKED = {"h_internal": 1.2345e-4, "FP": 1.23456, "l1": 0.4451234, "fc1": 1.0251234,
          "q1": 0.3123456, "qd2": 0.0123456}


@pytest.mark.parametrize("name,bad,fragment", [
    ("h_internal", 0.0, "h_internal = 0 is out of range: it must be >= 1e-08"),
    ("h_internal", 1e-12, "h_internal = 1e-12 is out of range"),
    ("FP", 0.0, "FP = 0 is out of range: it must be > 0"),
    ("FP", -2.0, "FP = -2 is out of range"),
    ("FP", math.nan, "FP = nan is not finite"),
    ("l1", 0.0, "l1 = 0 is out of range"),
    ("fc1", -1.0, "fc1 = -1 is out of range: it must be >= 0"),
    ("q1", math.nan, "q1 = nan is not finite"),
    ("qd2", math.inf, "qd2 = inf is not finite"),
])
@pytest.mark.parametrize("route", ["deserialize", "set_state"])
def test_restored_state_is_validated_like_set_values(any_fmu_files, name, bad, fragment, route):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", MARKED, recorder=rec)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    mark = struct.pack("<d", MARKED[name])
    assert mark in blob
    damaged = blob.replace(mark, struct.pack("<d", bad))
    rec.messages.clear()
    if route == "deserialize":
        status = _status_of(lambda: fmu.deSerializeFMUstate(damaged))
    else:
        ctypes.memmove(state, damaged, len(damaged))  # the snapshot the FMU handed out
        status = _status_of(lambda: fmu.setFMUstate(state))
    assert status == ERROR
    assert len(rec.messages) == 1 and fragment in rec.messages[0][2], rec.messages
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def test_model_exchange_state_is_refused_by_a_cosimulation_instance(any_fmu_files):
    me = fmu_util.instantiate(any_fmu_files, "me", {"q1": 0.3}, name="me")
    state = me.getFMUstate()
    blob = me.serializeFMUstate(state)
    me.freeFMUstate(state)
    me.freeInstance()
    rec = fmu_util.Recorder()
    cs = fmu_util.instantiate(any_fmu_files, "cs", recorder=rec, name="cs")
    assert _status_of(lambda: cs.deSerializeFMUstate(blob)) == ERROR
    assert "model-exchange state" in rec.text() and "co-simulation instance" in rec.text()
    cs.freeInstance()


def test_a_valid_snapshot_still_round_trips(any_fmu_files):
    fmu = fmu_util.instantiate(any_fmu_files, "cs", MARKED)
    state = fmu.getFMUstate()
    restored = fmu.deSerializeFMUstate(fmu.serializeFMUstate(state))
    fmu.setFMUstate(restored)
    values = fmu.getReal([any_fmu_files.vr[n] for n in MARKED])
    np.testing.assert_array_equal(values, list(MARKED.values()))
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    fmu.freeInstance()
