"""Bad input to both FMUs: the right status, one clear log line naming the value, no crash."""

import ctypes
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime

from support import fmu_util

ERROR, DISCARD = 3, 2


@pytest.fixture
def recorded(any_fmu_files):
    """A co-simulation instance, initialised at q = (0.3, -0.5), with a message recorder."""
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", {"q1": 0.3, "q2": -0.5}, recorder=rec)
    yield fmu, rec
    fmu.freeInstance()


def _status_of(call):
    with pytest.raises(FMICallException) as err:
        call()
    return err.value.status


def _assert_one_line(rec, *fragments):
    errors = [m for m in rec.messages if m[0] >= DISCARD]
    assert len(errors) == 1, rec.messages
    for fragment in fragments:
        assert fragment in errors[0][2], errors[0][2]


@pytest.mark.parametrize("name,value,fragment", [
    ("tau1", math.nan, "tau1 = nan is not finite"),
    ("tau2", math.inf, "tau2 = inf is not finite"),
    ("FP", 0.0, "FP = 0 is out of range: it must be > 0"),
    ("FP", -3.0, "FP = -3 is out of range: it must be > 0"),
    ("FP", math.nan, "FP = nan is not finite"),
])
def test_bad_values_are_rejected_and_change_nothing(recorded, any_fmu_files, name, value, fragment):
    """A rejected value is fmi2Discard (FMI 2.0 allows it for fmi2SetReal): the call did
    nothing and the instance goes on; fmi2Error would end the instance (docs/fmu.md)."""
    fmu, rec = recorded
    vr = any_fmu_files.vr[name]
    before = fmu.getReal([vr])
    assert _status_of(lambda: fmu.setReal([vr], [value])) == DISCARD
    _assert_one_line(rec, fragment)
    assert fmu.getReal([vr]) == before
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)  # still usable


@pytest.mark.parametrize("name,value,fragment", [
    ("l1", 0.0, "l1 = 0 is out of range"),
    ("h_internal", -1e-4, "h_internal = -0.0001 is out of range"),
    ("fc1", -1.0, "fc1 = -1 is out of range: it must be >= 0"),
])
def test_bad_parameters_before_initialisation(any_fmu_files, name, value, fragment):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", recorder=rec, initialize=False)
    assert _status_of(lambda: fmu.setReal([any_fmu_files.vr[name]], [value])) == DISCARD
    _assert_one_line(rec, fragment)
    fmu.freeInstance()


def test_wrong_call_order(any_fmu_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", recorder=rec, initialize=False)
    status = _status_of(lambda: fmu.doStep(currentCommunicationPoint=0.0,
                                           communicationStepSize=1e-3))
    assert status == ERROR
    _assert_one_line(rec, f"{any_fmu_files.fn('fmi2DoStep')} must not be called in state "
                          "Instantiated")
    fmu.freeInstance()


def test_fixed_parameter_cannot_change_after_initialisation(recorded, any_fmu_files):
    fmu, rec = recorded
    assert _status_of(lambda: fmu.setReal([any_fmu_files.vr["l1"]], [0.5])) == ERROR
    _assert_one_line(rec, "l1 (value reference", "cannot be set in state StepComplete")


def test_model_exchange_call_on_cosimulation_instance(recorded, any_fmu_files):
    fmu, rec = recorded
    name = any_fmu_files.fn("fmi2SetTime")
    set_time = getattr(fmu.dll, name)  # fmpy binds only the co-simulation functions here
    set_time.argtypes = [ctypes.c_void_p, ctypes.c_double]
    set_time.restype = ctypes.c_int
    assert set_time(fmu.component, 1.0) == ERROR
    _assert_one_line(rec, f"{name} is a model-exchange function")


def test_null_arguments(recorded, any_fmu_files):
    fmu, rec = recorded
    fn = any_fmu_files.fn
    assert _status_of(lambda: fmu.fmi2SetReal(fmu.component, None, 2, None)) == ERROR
    _assert_one_line(rec, f"{fn('fmi2SetReal')}: argument vr is NULL (n = 2)")
    rec.messages.clear()
    vr = (ctypes.c_uint * 1)(2)
    assert _status_of(lambda: fmu.fmi2GetReal(fmu.component, vr, 1, None)) == ERROR
    _assert_one_line(rec, f"{fn('fmi2GetReal')}: argument value is NULL (n = 1)")


@pytest.mark.parametrize("call,function,fragment", [
    (lambda fmu: fmu.getReal([999]), "fmi2GetReal", "unknown value reference 999"),
    (lambda fmu: fmu.setReal([12345], [1.0]), "fmi2SetReal", "unknown value reference 12345"),
], ids=["get", "set"])
def test_unknown_value_reference(recorded, any_fmu_files, call, function, fragment):
    # each on a fresh instance: after an fmi2Error the instance is in the error state
    fmu, rec = recorded
    assert _status_of(lambda: call(fmu)) == ERROR
    _assert_one_line(rec, f"{any_fmu_files.fn(function)}: {fragment}")


def test_wrong_guid_is_refused(any_fmu_files):
    """Another GUID (FMI 3.0: instantiation token) gives no instance, and the FMU says why in
    one line naming both."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    rec = fmu_util.Recorder()
    fmu = (FMU2Slave if any_fmu_files.version == 2 else FMU3Slave)(
        guid="{not-this-fmu}", unzipDirectory=any_fmu_files.unzipdir,
        modelIdentifier="ScaraSR800", instanceName="x")
    if any_fmu_files.version == 2:
        fmu_util.expect_no_instance(lambda: fmu.instantiate(callbacks=rec.callbacks))
    else:
        fmu_util.expect_no_instance(lambda: fmu.instantiate(logMessage=rec.log_message))
    fmu.freeLibrary()
    _assert_one_line(rec, "'{not-this-fmu}' does not match this FMU's "
                     f"'{any_fmu_files.md.guid}'")


def test_inertia_not_positive_definite_discards_at_the_switch(any_fmu_files):
    """FP = 300 from t = 10.5 ms at q2 = 2 rad makes det M < 0: Discard exactly there.

    FMI 2.0 keeps the state of the last good time, inside the step; after an FMI 3.0
    fmi3Discard the instance is as it was before the call (docs/fmu.md)."""
    rec = fmu_util.Recorder()
    start = {"q1": 0.0, "q2": 2.0, "FP": 300.0, "t_perturb": 0.0105}
    fmu = fmu_util.instantiate(any_fmu_files, "cs", start, recorder=rec)
    vr_q = [any_fmu_files.vr[n] for n in fmu_util.STATE_NAMES]
    status = None
    for k in range(20):
        before = fmu.getReal(vr_q)
        try:
            fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        except FMICallException as err:
            status = err.status
            break
    assert status == DISCARD and k == 10
    _assert_one_line(rec, "M(q) is not positive definite at t = 0.0105", "q2 = 2",
                     "FP in force = 300")
    q = fmu.getReal(vr_q)
    if any_fmu_files.version == 2:
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.0105
        assert np.all(np.isfinite(q))  # the state of the last good time is readable
    else:
        # from fmi3DoStep: where the previous step ended, as the FMU added it up
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == (k - 1) * 1e-3 + 1e-3
        assert q == before
    assert _status_of(lambda: fmu.doStep(currentCommunicationPoint=0.011,
                                         communicationStepSize=1e-3)) == ERROR
    fmu.freeInstance()


def test_non_finite_state_discards(any_fmu_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", recorder=rec)
    fmu.setReal([any_fmu_files.vr["tau1"], any_fmu_files.vr["tau2"]], [1e308, -1e308])  # finite
    assert _status_of(lambda: fmu.doStep(currentCommunicationPoint=0.0,
                                         communicationStepSize=1e-3)) == DISCARD
    _assert_one_line(rec, "the state became non-finite after t = 0")
    last = fmu.getRealStatus(fmi2LastSuccessfulTime)
    assert 0.0 <= last < 1e-3
    fmu.freeInstance()


def test_start_pose_outside_positive_definite_region_fails_initialisation(any_fmu_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", {"q2": 3.1, "FP": 300.0}, recorder=rec,
                               initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert _status_of(fmu.exitInitializationMode) == ERROR
    _assert_one_line(rec, f"{any_fmu_files.fn('fmi2ExitInitializationMode')}: "
                          "M(q) is not positive definite")
    fmu.freeInstance()


def test_logging_needs_no_proxy_and_survives_dead_loggers(fmu_path, tmp_path):
    """Regression: messages reach a plain ctypes logger as finished text, and an FMU that
    logs through fmpy's default callbacks after our own loggers are gone does not crash."""
    script = tmp_path / "log_check.py"
    script.write_text(f"""
import gc, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from support import fmu_util
from fmpy.fmi2 import FMU2Slave
files = fmu_util.open_fmu({str(fmu_path)!r})
rec = fmu_util.Recorder()
fmu = fmu_util.instantiate(files, "cs", recorder=rec)
try:
    fmu.setReal([files.vr["FP"]], [-2.0])
except Exception:
    pass
assert rec.messages[-1][2] == "fmi2SetReal: FP = -2 is out of range: it must be > 0; rejected"
fmu.freeInstance()
del fmu, rec
gc.collect()
other = FMU2Slave(guid="{{wrong}}", unzipDirectory=files.unzipdir, modelIdentifier="ScaraSR800",
                  instanceName="x")
try:
    other.instantiate()
except Exception:
    print("refused cleanly")
""")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "refused cleanly" in proc.stdout
