"""The analysis's loops as tasks: on a real Dask cluster, in place, and one loop at a time, the same poles and limits bit for bit."""

import numpy as np
import pytest

from scara_cosim.analysis.linear.fp_stability import linear_stability_limit, sweep_fp
from scara_cosim.analysis.linear.linearisation import controller_poles, linearisation_points
from scara_cosim.analysis.poles.tasks import analyse_loops, engine_task_mapper, in_place
from scara_cosim.engine.cluster import Engine
from scara_cosim.study.specs import study_specs

FPS = (1.0, 40.0, 120.0)
TOL = 10.0


@pytest.fixture(scope="module")
def setting(fmu_path):
    return study_specs(["pd", "smcd-designed"]), linearisation_points(3), str(fmu_path)


def _a_matrices(poles):
    return [p.a_matrix for p in poles.points]


def _assert_same(left, right):
    assert left.nominal.keys() == right.nominal.keys()
    for key in left.nominal:
        for a, b in zip(_a_matrices(left.nominal[key]), _a_matrices(right.nominal[key])):
            assert np.array_equal(a, b)
        assert left.sweeps[key].fps == right.sweeps[key].fps
        assert np.array_equal(left.sweeps[key].max_real, right.sweeps[key].max_real)
        assert left.limits[key] == right.limits[key]


def test_tasks_in_place_equal_each_loop_computed_alone(setting):
    specs, points, fmu = setting
    loops = analyse_loops(specs, points, FPS, TOL, in_place(fmu))
    for spec in specs:
        ctrl = spec.build()
        alone = sweep_fp(ctrl, FPS, points, fmu=fmu, key=spec.key)
        assert np.array_equal(loops.sweeps[spec.key].max_real, alone.max_real)
        nominal = controller_poles(ctrl, points, fmu=fmu)
        for a, b in zip(_a_matrices(loops.nominal[spec.key]), _a_matrices(nominal)):
            assert np.array_equal(a, b)
        assert loops.limits[spec.key] == linear_stability_limit(
            ctrl, points, tol=TOL, sweep=alone, fmu=fmu, key=spec.key)


def test_tasks_on_a_local_dask_cluster_equal_them_in_place(setting):
    specs, points, fmu = setting
    here = analyse_loops(specs, points, FPS, TOL, in_place(fmu))
    with Engine(2) as engine:
        spread = analyse_loops(specs, points, FPS, TOL, engine_task_mapper(engine, fmu))
    _assert_same(spread, here)
