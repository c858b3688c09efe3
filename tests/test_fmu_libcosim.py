"""A second, independent importer: DNV's libcosim (libcosimpy, over the FMI Library) runs the CS FMU as fmpy does.

libcosim keeps time in integer nanoseconds and calls ``fmi2DoStep(t_k, h)`` with
t_k = k * step / 1e9 s. fmpy is driven through the same communication points, with the
accuracy case's torques held per step (set before each step through libcosim's override
manipulator), so both importers must give the same numbers.
"""

import platform

import numpy as np
import pytest

from support import fmu_util
from references import reference_plant as rp

# libcosimpy ships wheels for these platforms only (see the test extra in pyproject.toml)
_WHEELS = {("Linux", "x86_64"), ("Windows", "AMD64")}
if (platform.system(), platform.machine()) not in _WHEELS:
    pytest.skip("libcosimpy has no wheel for this platform", allow_module_level=True)

from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

STEP_NS = 1_000_000       # 1 ms, the accuracy case's communication step
TOL = 1e-15               # rad, rad/s; measured 0 (bit-identical) on this machine


def _run_libcosim(fmu_path, n_steps, q0):
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=STEP_NS)
    slave = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu_path),
                                                                  instance_name="sr800"))
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(slave)}
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    assert execution.real_initial_value(slave, vr["q1"], q0[0])
    assert execution.real_initial_value(slave, vr["q2"], q0[1])
    states = [vr[n] for n in fmu_util.STATE_NAMES]
    out = np.empty((n_steps + 1, 4))
    out[0] = (q0[0], q0[1], 0.0, 0.0)
    for k in range(n_steps):
        tau = rp.accuracy_case_torque(k * STEP_NS / 1e9)
        assert override.slave_real_values(slave, [vr["tau1"], vr["tau2"]], list(tau))
        assert execution.step(), f"libcosim step {k} failed"
        out[k + 1] = observer.last_real_values(slave, states)
    assert execution.status().current_time == n_steps * STEP_NS
    return out


def test_libcosim_equals_fmpy_on_the_accuracy_case(fmu_path, fmu_files):
    case = rp.ACCURACY_CASE
    n = round(case["t_end"] / case["dt"])
    assert STEP_NS / 1e9 == case["dt"]
    by_libcosim = _run_libcosim(fmu_path, n, case["q0"])
    times = np.array([k * STEP_NS / 1e9 for k in range(n + 1)])
    by_fmpy = fmu_util.run_cosim(fmu_files, rp.accuracy_case_torque, times,
                                 {"q1": case["q0"][0], "q2": case["q0"][1]})
    print(f"libcosim vs fmpy: max |difference| = {np.abs(by_libcosim - by_fmpy).max():.3g}")
    np.testing.assert_allclose(by_libcosim, by_fmpy, rtol=0, atol=TOL)
    # both joints really slide in this case, so equal numbers are not equal constants
    assert (np.abs(by_fmpy[:, 2:]).max(axis=0) > 1e-4).all()
