"""The co-simulation adapter binds its step calls itself, so the master does not depend on fmpy's internals."""

import sys

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from scara_cosim.control.joint_space import PD
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.fmi.instance import FmiStatus, FmuInstance, PlantError
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.sim.master import simulate

DT = 1e-3
T_PERTURB = 0.5  # FP = 300 from here: M(q) is indefinite, the FMU discards the step


class FMU2SlaveWithoutFunctions(FMU2Slave):
    """fmpy's FMU2Slave as before 0.3.26: no ``_functions`` table of its ctypes functions.

    fmpy itself still needs the table, so it is handed back only inside fmpy's own calls.
    (fmpy picks the FMI version of its functions by the class name, hence the name.)
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._table = self.__dict__.pop("_functions")

    def _call(self, fname, *args):
        self._functions = self._table
        try:
            return super()._call(fname, *args)
        finally:
            del self._functions


def _diverging_run(plant=None):
    return simulate(PD(), 1.5, DT, fp=300.0, t_perturb=T_PERTURB, plant=plant)


def test_failed_step_is_logged_at_its_step_without_fmpys_private_functions(monkeypatch):
    """The log holds every sample up to the failed doStep, whatever fmpy keeps privately.

    The run fails within the master's first chunk of 4096 steps; an adapter that fell back
    to fmpy's raising methods lost every sample of the chunk before the failure.
    """
    if not hasattr(FMU2Slave, "_call"):
        pytest.skip("this fmpy has no FMU2Slave._call to simulate an older fmpy with")
    normal = _diverging_run()
    # the adapter picks fmpy's class by FMI version and interface from this table
    monkeypatch.setitem(sys.modules[FmuInstance.__module__]._CLASSES, (2, "cs"),
                        FMU2SlaveWithoutFunctions)
    plant = Plant()
    try:
        assert not hasattr(plant._fmu, "_functions")
        old = _diverging_run(plant)
    finally:
        plant.close()
    assert normal.status == old.status == "diverged"
    assert "fmi2DoStep failed" in normal.reason
    # The last sample is the one read just before the failed step, at the perturbation.
    last = normal.log.t[-1]
    assert T_PERTURB - 2 * DT < last <= normal.t_fail <= last + DT
    assert len(normal.log) == round(last / DT) + 1
    assert old.t_fail == normal.t_fail
    np.testing.assert_array_equal(old.log.t, normal.log.t)
    np.testing.assert_array_equal(old.log.outputs, normal.log.outputs)
    np.testing.assert_array_equal(old.log.torque, normal.log.torque)


def test_step_calls_move_values_and_return_the_fmi_status():
    p = nominal_parameters()
    with Plant() as plant:
        plant.initialize()
        read_outputs, write_inputs, do_step = plant.step_calls()
        assert read_outputs() == FmiStatus.OK
        assert list(plant.outputs) == [0.0, 0.0, 0.0, 0.0, p.l1 + p.l2, 0.0]
        plant.inputs[0], plant.inputs[1] = 1.0, -1.0
        assert write_inputs() == FmiStatus.OK
        assert plant.get_values(["tau1", "tau2"]) == [1.0, -1.0]
        assert do_step(0.0, DT) == FmiStatus.OK
        assert plant.last_successful_time() == DT
        assert read_outputs() == FmiStatus.OK
        assert list(plant.outputs) == plant.get_values(["q1", "q2", "qd1", "qd2", "x", "y"])


def test_a_closed_plant_refuses_step_calls():
    plant = Plant()
    plant.close()
    with pytest.raises(PlantError, match="closed"):
        plant.step_calls()


def test_plants_opened_from_many_threads_leave_the_working_directory_alone(monkeypatch):
    # fmpy changes the working directory while it loads a library and restores what it
    # saw; unguarded, concurrent loads leave the process in an FMU's temporary folder.
    # A slower library load (10 ms, the GIL released) makes the overlap certain.
    import os
    import threading
    import time

    import fmpy.fmi1

    real_load = fmpy.fmi1.cdll.LoadLibrary

    def slow_load(path):
        time.sleep(0.01)
        return real_load(path)

    monkeypatch.setattr(fmpy.fmi1.cdll, "LoadLibrary", slow_load)
    before = os.getcwd()
    errors = []

    def open_and_close():
        try:
            for _ in range(5):
                Plant().close()
        except Exception as exc:  # reported below, a thread cannot fail the test itself
            errors.append(exc)

    threads = [threading.Thread(target=open_and_close) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    try:
        assert errors == [] and os.getcwd() == before
    finally:
        os.chdir(before)
