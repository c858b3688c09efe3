"""FMU state snapshots of both FMUs: get/set and serialize/deserialize continue bit-identically."""

import concurrent.futures

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from support import fmu_util
from references import reference_plant as rp

START = {"q1": 0.3, "q2": -0.5}
DT = 1e-3
T = np.arange(2001) * DT  # 2 s: both joints stick and slip on the way
SPLIT = 700


def _continue(files, fmu, k0):
    """Run from communication point k0 to the end on an already positioned instance."""
    tau_vr = [files.vr["tau1"], files.vr["tau2"]]
    state_vr = [files.vr[n] for n in fmu_util.STATE_NAMES]
    out = []
    for k in range(k0, len(T) - 1):
        fmu.setReal(tau_vr, list(rp.accuracy_case_torque(T[k])))
        fmu.doStep(currentCommunicationPoint=T[k], communicationStepSize=T[k + 1] - T[k])
        out.append(fmu.getReal(state_vr))
    return np.array(out)


@pytest.fixture(scope="module")
def uninterrupted(any_fmu_files):
    return fmu_util.run_cosim(any_fmu_files, rp.accuracy_case_torque, T, START)


def _positioned(files):
    fmu = fmu_util.instantiate(files, "cs", START)
    fmu_util.run_cosim(files, rp.accuracy_case_torque, T[:SPLIT + 1], fmu=fmu)
    return fmu


def test_get_set_state_same_instance_is_bit_identical(any_fmu_files, uninterrupted):
    fmu = _positioned(any_fmu_files)
    state = fmu.getFMUstate()
    first = _continue(any_fmu_files, fmu, SPLIT)
    fmu.setFMUstate(state)
    again = _continue(any_fmu_files, fmu, SPLIT)
    fmu.freeFMUstate(state)
    assert np.array_equal(first, uninterrupted[SPLIT + 1:])
    assert np.array_equal(again, uninterrupted[SPLIT + 1:])


def test_serialized_state_restores_in_a_fresh_instance(any_fmu_files, uninterrupted):
    fmu = _positioned(any_fmu_files)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()
    fresh = fmu_util.instantiate(any_fmu_files, "cs", initialize=False, name="fresh")
    restored = fresh.deSerializeFMUstate(blob)
    fresh.setFMUstate(restored)
    fresh.freeFMUstate(restored)
    rest = _continue(any_fmu_files, fresh, SPLIT)
    assert np.array_equal(rest, uninterrupted[SPLIT + 1:])


@pytest.mark.parametrize("damage", ["truncated", "bad_magic", "bad_version", "bad_state"])
def test_damaged_serialized_state_is_refused(any_fmu_files, damage):
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(any_fmu_files, "cs", START, recorder=rec)
    state = fmu.getFMUstate()
    blob = bytearray(fmu.serializeFMUstate(state))
    if damage == "truncated":
        blob = blob[:-8]
    elif damage == "bad_magic":
        blob[0] ^= 0xFF
    elif damage == "bad_version":
        blob[4] = 99
    else:
        # the machine state follows magic, version, size and the variable count; 3 is
        # two states at once, which no instance can be in
        blob[20:24] = (3).to_bytes(4, "little")
    with pytest.raises(FMICallException) as err:
        fmu.deSerializeFMUstate(bytes(blob))
    assert err.value.status == 3
    text = rec.text()
    assert "state" in text and any(w in text for w in ("bytes", "not a state", "damaged"))
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def _independent_run(args):
    files, start, scale = args
    return fmu_util.run_cosim(files, lambda t: tuple(scale * v for v in rp.accuracy_case_torque(t)),
                              T[:1001], start)


def test_four_instances_in_threads_equal_serial_runs(any_fmu_files):
    jobs = [(any_fmu_files, {"q1": 0.1 * i, "q2": -0.5 + 0.2 * i}, 1.0 + 0.5 * i) for i in range(4)]
    serial = [_independent_run(j) for j in jobs]
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(_independent_run, jobs))
    for s, t in zip(serial, threaded):
        assert np.array_equal(s, t)
    assert not np.array_equal(serial[0], serial[1])
