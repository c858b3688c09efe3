"""The FMU under a second importer (tests/support/fmi_harness.c, dlopen) gives what fmpy gives."""

import numpy as np

from support import fmi_harness
from support import fmu_util
from references import reference_plant as rp


def test_c_harness_equals_fmpy_on_the_accuracy_case(fmu_path, fmu_files):
    case = rp.ACCURACY_CASE
    harness = fmi_harness.run_harness(fmu_path, case["t_end"], case["dt"], case["q0"])
    t = harness[:, 0]
    fmpy_states = fmu_util.run_cosim(fmu_files, rp.accuracy_case_torque, t,
                                     {"q1": case["q0"][0], "q2": case["q0"][1]})
    np.testing.assert_allclose(harness[:, 1:], fmpy_states, rtol=0, atol=1e-12)
    assert np.abs(harness[:, 1:] - fmpy_states).max() <= 1e-12
