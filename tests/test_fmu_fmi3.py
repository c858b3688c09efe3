"""The FMI 3.0 FMU against the FMI 2.0 one (fmpy's FMI 3 API), and what only FMI 3.0 has."""

import ctypes

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from support import fmu_util
from references import reference_plant as rp

OK, DISCARD, ERROR = 0, 2, 3
# Both FMUs run the same C model and instance layer: equal within 1e-15 (measured: 0).
VERSION_TOL = 1e-15
CASE = rp.ACCURACY_CASE
T = np.arange(round(CASE["t_end"] / CASE["dt"]) + 1) * CASE["dt"]
START = {"q1": CASE["q0"][0], "q2": CASE["q0"][1]}
FP_SWITCH = {"FP": 2.0, "t_perturb": 0.7}


def _run(files, start, tunables_at=None):
    """The accuracy case in co-simulation; ``tunables_at = (k, values)`` sets tunable
    parameters between steps k - 1 and k, after initialisation."""
    if tunables_at is None:
        return fmu_util.run_cosim(files, rp.accuracy_case_torque, T, start)
    k, values = tunables_at
    fmu = fmu_util.instantiate(files, "cs", start)
    head = fmu_util.run_cosim(files, rp.accuracy_case_torque, T[:k + 1], fmu=fmu)
    fmu.setReal([files.vr[n] for n in values], list(values.values()))
    tail = fmu_util.run_cosim(files, rp.accuracy_case_torque, T[k:], fmu=fmu)
    fmu.terminate()
    fmu.freeInstance()
    return np.vstack([head, tail[1:]])


@pytest.mark.parametrize("start,tunables_at", [
    (START, None),
    ({**START, **FP_SWITCH}, None),
    (START, (300, FP_SWITCH)),
], ids=["accuracy case", "FP switch", "FP switch set at 0.3 s"])
def test_cosimulation_equals_fmi2(fmu_files, fmi3_files, start, tunables_at):
    fmi2 = _run(fmu_files, start, tunables_at)
    fmi3 = _run(fmi3_files, start, tunables_at)
    np.testing.assert_allclose(fmi3, fmi2, rtol=0, atol=VERSION_TOL)
    if tunables_at is not None or "FP" in start:
        # the switch acts: the run leaves the unperturbed one after 0.7 s
        plain = _run(fmu_files, START)
        after = T > 0.75
        assert np.abs(fmi2[after, :2] - plain[after, :2]).max() > 1e-6
        np.testing.assert_array_equal(fmi2[T < 0.7], plain[T < 0.7])


def _zoh_input(t):
    tau = np.array([rp.accuracy_case_torque(tk) for tk in t])
    sig = np.zeros(2 * len(t) - 1, dtype=[("time", float), ("tau1", float), ("tau2", float)])
    sig["time"] = np.repeat(t, 2)[1:]
    sig["tau1"] = np.repeat(tau[:, 0], 2)[:-1]
    sig["tau2"] = np.repeat(tau[:, 1], 2)[:-1]
    return sig


def test_model_exchange_under_cvode_equals_fmi2(fmu_path, fmi3_files):
    """fmpy's CVode drives both FMUs' model exchange through the same calls: same numbers."""
    t = T[T <= 3.0]
    runs = [simulate_fmu(path, fmi_type="ModelExchange", start_values={**START, **FP_SWITCH},
                         input=_zoh_input(t), stop_time=t[-1], output_interval=CASE["dt"],
                         relative_tolerance=1e-10, output=list(fmu_util.STATE_NAMES))
            for path in (str(fmu_path), fmi3_files.path)]
    assert len(runs[0]) == len(runs[1]) > len(t) - 1
    for name in fmu_util.STATE_NAMES:
        np.testing.assert_allclose(runs[1][name], runs[0][name], rtol=0, atol=VERSION_TOL)


def _raw(fmu, name, *argtypes):
    """fmpy binds only the functions of the interface; any other, straight from the library."""
    function = getattr(fmu.dll, name)
    function.argtypes = [ctypes.c_void_p, *argtypes]
    function.restype = ctypes.c_int
    return lambda *args: function(fmu.component, *args)


def test_time_and_event_indicators_are_variables(fmi3_files):
    vr = fmi3_files.vr
    me = fmu_util.instantiate(fmi3_files, "me", {"q2": 0.4, "tau1": 3.0, "tau2": 0.5})
    me.newDiscreteStates()
    me.enterContinuousTimeMode()
    me.setTime(0.25)
    z = (ctypes.c_double * 2)()
    me.getEventIndicators(z, 2)
    assert me.getReal([vr["z1"], vr["z2"], vr["time"]]) == [z[0], z[1], 0.25]
    # joint 1 is pushed past its stiction limit, joint 2 held: fc2 - |holding torque| > 0
    assert z[0] > 0 and z[1] > 0
    me.terminate()
    me.freeInstance()
    cs = fmu_util.instantiate(fmi3_files, "cs", START)
    for k in range(3):
        cs.doStep(currentCommunicationPoint=T[k], communicationStepSize=CASE["dt"])
    assert cs.getReal([vr["time"], vr["q1"]]) == [T[2] + CASE["dt"], START["q1"]]
    cs.terminate()
    cs.freeInstance()


@pytest.mark.parametrize("name,fragment", [
    ("time", "time (value reference 30) is the independent variable and cannot be set"),
    ("z1", "z1 (value reference 31) cannot be set: it is calculated"),
])
def test_fmi3_only_variables_cannot_be_set(fmi3_files, name, fragment):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(fmi3_files, "cs", recorder=rec, initialize=False)
    with pytest.raises(FMICallException) as err:
        fmu.setReal([fmi3_files.vr[name]], [1.0])
    assert err.value.status == ERROR
    assert [m[2] for m in rec.messages] == [f"fmi3SetFloat64: {fragment}"]
    fmu.freeInstance()


def test_value_count_must_match_the_references(fmi3_files):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(fmi3_files, "cs", START, recorder=rec)
    vr = (ctypes.c_uint32 * 2)(fmi3_files.vr["q1"], fmi3_files.vr["q2"])
    values = (ctypes.c_double * 3)()
    get = _raw(fmu, "fmi3GetFloat64", ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
               ctypes.c_size_t)
    assert get(vr, 2, values, 3) == ERROR
    assert rec.messages[-1][2] == ("fmi3GetFloat64: nValues = 3 but 2 value references "
                                   "(every variable is a scalar)")
    fmu.freeInstance()


LACKING = [  # function, its argument types after the instance, arguments, why not
    ("fmi3GetAdjointDerivative", [ctypes.c_void_p, ctypes.c_size_t] * 4, [None, 0] * 4,
     "providesAdjointDerivatives is false"),
    ("fmi3EnterConfigurationMode", [], [], "the FMU has no structural parameters"),
    ("fmi3EnterStepMode", [], [], "hasEventMode is false"),
    ("fmi3EvaluateDiscreteStates", [], [], "the FMU has no clocks"),
    ("fmi3GetIntervalDecimal", [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                                ctypes.c_void_p], [None, 0, None, None], "no clocks"),
    ("fmi3GetNumberOfVariableDependencies", [ctypes.c_uint32, ctypes.c_void_p], [2, None],
     "providesPerElementDependencies is false"),
    ("fmi3ActivateModelPartition", [ctypes.c_uint32, ctypes.c_double], [0, 0.0],
     "no scheduled execution"),
]


@pytest.mark.parametrize("function,argtypes,args,why", LACKING, ids=[c[0] for c in LACKING])
def test_features_the_fmu_lacks_are_refused_clearly(fmi3_files, function, argtypes, args, why):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(fmi3_files, "cs", START, recorder=rec)
    assert _raw(fmu, function, *argtypes)(*args) == ERROR
    assert len(rec.messages) == 1, rec.messages
    assert rec.messages[0][2].startswith(f"{function}: not supported: "), rec.messages
    assert why in rec.messages[0][2], rec.messages
    fmu.freeInstance()


def test_counts_of_states_and_event_indicators(fmi3_files):
    fmu = fmu_util.instantiate(fmi3_files, "me", START)
    for function, expected in (("fmi3GetNumberOfContinuousStates", 4),
                               ("fmi3GetNumberOfEventIndicators", 2)):
        n = ctypes.c_size_t(99)
        assert _raw(fmu, function, ctypes.POINTER(ctypes.c_size_t))(ctypes.byref(n)) == OK
        assert n.value == expected
    assert fmi3_files.md.numberOfContinuousStates == 4
    assert fmi3_files.md.numberOfEventIndicators == 2
    fmu.freeInstance()


@pytest.mark.parametrize("keyword,fragment", [
    ({"eventModeUsed": True}, "eventModeUsed is true, but the FMU has no event mode"),
    ({"requiredIntermediateVariables": [2]},
     "1 intermediate variables requested, but the FMU provides no intermediate update"),
], ids=["event mode", "intermediate update"])
def test_cosimulation_options_the_fmu_lacks_refuse_instantiation(fmi3_files, keyword, fragment):
    rec = fmu_util.Recorder()
    fmu = FMU3Slave(guid=fmi3_files.md.guid, unzipDirectory=fmi3_files.unzipdir,
                    modelIdentifier="ScaraSR800", instanceName="x")
    fmu_util.expect_no_instance(lambda: fmu.instantiate(logMessage=rec.log_message, **keyword))
    fmu.freeLibrary()
    assert len(rec.messages) == 1 and fragment in rec.messages[0][2], rec.messages


def test_a_discarded_step_can_be_retried_at_once(fmi3_files):
    """After fmi3Discard the instance is as before the call (FMI 3.0), so the importer may
    go on with a shorter step; FMI 2.0 would be in StepFailed and refuse it."""
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(fmi3_files, "cs", START, recorder=rec)
    with pytest.raises(FMICallException) as err:
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e5)
    assert err.value.status == DISCARD
    assert fmu.getRealStatus(2) == 0.0
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert fmu.getRealStatus(2) == 1e-3
    fmu.terminate()
    fmu.freeInstance()
