"""The continuous-time closed loop on the model-exchange FMU: the limit of the sampled loop as dt goes to 0."""

import numpy as np
import pytest

from scara_cosim.sim.continuous import scalar_reference, simulate_continuous
from scara_cosim.control.registry import make_controller
from scara_cosim.sim.master import simulate
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.trajectory import FlowerTrajectory

HORIZON = 1.0  # s: the start transient from q = (0, 0), where the indexes come from


def _indexes_cs(name: str, dt: float) -> np.ndarray:
    m = simulate(make_controller(name), HORIZON, dt).metrics
    return np.array([m.ise_x, m.ise_y, m.itse_x, m.itse_y])


def test_scalar_reference_equals_the_vectorised_one():
    params = nominal_parameters()
    t = np.linspace(0.0, 130.0, 2001)
    table = FlowerTrajectory().joint_references(t, params).rows
    ref = scalar_reference(FlowerTrajectory(), params)
    np.testing.assert_allclose(np.array([ref(v) for v in t]), table, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["pd", "pdg", "id", "smcd"])
def test_sampled_loop_converges_to_the_continuous_one_at_first_order(name):
    cont = simulate_continuous(make_controller(name), HORIZON)
    assert cont.ok, cont.reason
    exact = np.array(cont.ise + cont.itse)
    err3 = np.abs(_indexes_cs(name, 1e-3) / exact - 1.0)
    err4 = np.abs(_indexes_cs(name, 1e-4) / exact - 1.0)
    # Zero-order hold is a first-order method: ten times smaller dt, ten times smaller
    # error on every index (the trapezoid sums add only O(dt^2)).
    np.testing.assert_allclose(err3 / err4, 10.0, rtol=0.2)
    assert err4.max() < 5e-3


def test_error_bound_ends_the_run_as_diverged():
    # The arm starts 0.447 m from the flower: a 0.3 m bound is crossed at once.
    res = simulate_continuous(make_controller("pd"), 1.0, error_bound=0.3)
    assert res.status == "diverged" and "bound" in res.reason
    assert res.t_fail == 0.0


def test_continuous_loop_keeps_requested_samples():
    grid = np.linspace(0.0, 0.2, 21)
    res = simulate_continuous(make_controller("pd"), 0.2, t_eval=grid)
    plain = simulate_continuous(make_controller("pd"), 0.2)
    np.testing.assert_array_equal(res.t, grid)
    # Samples that stop short of the end do not change the indexes either.
    short = simulate_continuous(make_controller("pd"), 0.2, t_eval=grid[:5])
    np.testing.assert_array_equal(short.t, grid[:5])
    assert short.ise == plain.ise
    # Sampling reads the dense output: it does not change the solution.
    assert res.ise == plain.ise and res.itse == plain.itse
    np.testing.assert_array_equal(res.states[0], [0.0, 0.0, 0.0, 0.0])
    # Against the sampled loop at 0.1 ms, first order apart (velocities near 1 rad/s).
    cs = simulate(make_controller("pd"), 0.2, 1e-4).log.outputs[::100, :4]
    np.testing.assert_allclose(res.states, cs, rtol=0, atol=1e-3)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_bad_length_is_refused(bad):
    with pytest.raises(ValueError, match="t_end"):
        simulate_continuous(make_controller("pd"), bad)
