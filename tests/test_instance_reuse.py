"""The linear analysis borrows model-exchange instances (reset and re-initialised) instead of opening one per point."""

import dataclasses
import math
import threading

import numpy as np
import pytest

from scara_cosim.analysis.linear.closed_loop import check_plant_jacobian
from scara_cosim.analysis.linear.linearisation import closed_loop_matrix, controller_poles, linearisation_points
from scara_cosim.control.registry import make_controller
from scara_cosim.fmi import instance, plant_pool
from scara_cosim.fmi.model_exchange import ModelExchangePlant, PlantEvaluationError
from scara_cosim.model.parameters import nominal_parameters

CONTROLLERS = ("pd", "id", "smcd", "smcd-task")


@pytest.fixture
def instances(monkeypatch):
    """Counts the FMU instances made from now on; starts with no idle instance."""
    plant_pool.close_idle_plants()
    made = []
    init = instance.FmuInstance.__init__

    def counted(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(instance.FmuInstance, "__init__", counted)
    yield made
    plant_pool.close_idle_plants()


@pytest.fixture(scope="module")
def points():
    return linearisation_points(4)


def _poles_of_several_loops(points, fmu):
    perturbed = dataclasses.replace(nominal_parameters(), FP=2.5)
    return [controller_poles(name, points, params, fmu=fmu)
            for name in CONTROLLERS for params in (None, perturbed)]


def test_linearising_several_loops_opens_one_model_exchange_instance(instances, points,
                                                                     fmu_path):
    _poles_of_several_loops(points, str(fmu_path))
    assert len(instances) == 1


def test_a_reused_instance_gives_the_jacobians_of_fresh_ones(instances, points, fmu_path,
                                                             monkeypatch):
    reused = _poles_of_several_loops(points, str(fmu_path))
    plant_pool.close_idle_plants()
    monkeypatch.setattr(plant_pool, "IDLE_PER_FMU", 0)  # every loan a new instance
    fresh = _poles_of_several_loops(points, str(fmu_path))
    assert len(instances) == 1 + len(CONTROLLERS) * 2 * len(points)
    for r, f in zip(reused, fresh):
        for pr, pf in zip(r.points, f.points):
            assert np.array_equal(pr.a_matrix, pf.a_matrix)
            assert np.array_equal(pr.poles, pf.poles)


def test_a_restarted_instance_evaluates_as_a_new_one(any_fmu_path):
    x_a, x_b = (0.3, 1.1, 0.05, -0.04), (-0.2, 0.7, -0.03, 0.06)
    params = dataclasses.replace(nominal_parameters(), FP=1.7)
    tau = (2.0, -1.0)
    with ModelExchangePlant(x_b, params, any_fmu_path) as new:
        want = (new.derivatives(0.0, x_b, tau), *new.directional_jacobian(0.0, x_b, tau))
    with ModelExchangePlant(x_a, fmu=any_fmu_path) as plant:
        plant.derivatives(0.0, x_a, tau)
        plant.restart(x_b, params)
        got = (plant.derivatives(0.0, x_b, tau), *plant.directional_jacobian(0.0, x_b, tau))
        assert plant.params is params
    for g, w in zip(got, want):
        assert np.array_equal(g, w)


def test_a_refused_start_discards_the_borrowed_instance(instances, fmu_path):
    x = (0.3, 1.1, 0.05, -0.04)
    with plant_pool.model_exchange_plant(x, fmu=fmu_path) as first:
        want = first.derivatives(0.0, x, (1.0, 1.0))
    with pytest.raises(PlantEvaluationError):
        with plant_pool.model_exchange_plant((math.nan, 0.0, 0.1, 0.1), fmu=fmu_path):
            pass
    assert first._fmu is None  # closed, not put back in whatever state the FMU left it
    with plant_pool.model_exchange_plant(x, fmu=fmu_path) as again:
        assert again is not first
        assert np.array_equal(again.derivatives(0.0, x, (1.0, 1.0)), want)
    assert len(instances) == 2


def test_an_instance_whose_block_failed_is_not_lent_again(instances, fmu_path):
    x = (0.3, 1.1, 0.05, -0.04)
    with pytest.raises(PlantEvaluationError):
        with plant_pool.model_exchange_plant(x, fmu=fmu_path) as plant:
            plant.derivatives(0.0, (0.3, 1.1, math.inf, 0.0), (0.0, 0.0))
    assert plant._fmu is None
    with plant_pool.model_exchange_plant(x, fmu=fmu_path) as other:
        assert other is not plant


def test_threads_linearising_at_once_hold_their_own_instances(instances, points, fmu_path):
    fmu = str(fmu_path)
    ctrl = make_controller("smcd")
    serial = [closed_loop_matrix(ctrl, p, fmu=fmu) for p in points]
    both_inside = threading.Barrier(2, timeout=30)
    held, results = [], [None, None]

    def work(i):
        x = points[0].plant_state()
        with plant_pool.model_exchange_plant(x, fmu=fmu) as plant:
            held.append(plant)
            both_inside.wait()
        results[i] = [closed_loop_matrix(ctrl, p, fmu=fmu) for p in points]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert held[0] is not held[1]
    assert len(instances) == 2
    for res in results:
        assert all(np.array_equal(a, b) for a, b in zip(res, serial))


def test_the_plant_jacobian_check_reuses_the_instance_too(instances, fmu_path):
    first = check_plant_jacobian((0.3, 1.1, 0.05, -0.04), (1.0, 0.5), fmu=fmu_path)
    again = check_plant_jacobian((0.3, 1.1, 0.05, -0.04), (1.0, 0.5), fmu=fmu_path)
    assert len(instances) == 1
    assert np.array_equal(first.a_linearize, again.a_linearize)
    assert np.array_equal(first.b_fmu, again.b_fmu)
