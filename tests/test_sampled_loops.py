"""The sampled loops of the real plant and laws (scara_cosim.analysis.sampled.loops) against the co-simulation FMU's own step, the continuous loop and dt -> 0."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from scara_cosim.analysis.linear.linearisation import closed_loop_matrix, linearisation_points
from scara_cosim.analysis.sampled.loops import analyse_sampled, loop_systems
from scara_cosim.fmi import Plant
from scara_cosim.model.trajectory import Q1D_DOT, Q2D_DOT
from scara_cosim.study import study_specs

# Stated tolerances: matrices relative to max(1, the row's largest entry).
SYSTEMS_TOL = 1e-6     # the systems' continuous loop against the interconnected loop's A
KEYS = ("pd", "pdg", "id", "smcd", "smcd-task", "smcd-designed")


@pytest.fixture(scope="module")
def fmu(fmu_path):
    return str(fmu_path)


@pytest.fixture(scope="module")
def points():
    found = linearisation_points(12)
    # the two points where the slower joint moves fastest: no velocity reaches 0 in a step
    speed = [min(abs(p.reference[Q1D_DOT]), abs(p.reference[Q2D_DOT])) for p in found]
    return tuple(found[i] for i in np.argsort(speed)[-2:])


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.maximum(1.0, np.abs(b).max(axis=1, keepdims=True))
    return float((np.abs(a - b) / scale).max())


@pytest.mark.parametrize("key", KEYS)
def test_the_systems_give_back_the_continuous_loop(key, points, fmu):
    controller = study_specs([key])[0].build()
    for point in points:
        systems = loop_systems(controller, point, fmu=fmu)
        assert _relative(systems.continuous(), closed_loop_matrix(controller, point, fmu=fmu)) \
            < SYSTEMS_TOL


def _one_step(plant: Plant, controller, point, state: np.ndarray, dt: float) -> np.ndarray:
    """The master's step from ``state`` = [q, qd, z] at the point's time: the law's torque
    held over dt by the co-simulation FMU, the law's states by forward Euler."""
    x, z = state[:4], state[4:]
    r = point.reference
    plant.initialize(q0=x[:2], qd0=x[2:], start_time=point.t)
    read, write, step = plant.step_calls()
    read()
    y = list(plant.outputs)
    tau = controller.torque(point.t, z, y, r)
    plant.inputs[0], plant.inputs[1] = tau
    write()
    assert step(point.t, dt) == 0
    read()
    dz = np.asarray(controller.state_derivative(point.t, z, y, r), dtype=float)
    return np.concatenate((np.array(plant.outputs[:4]), z + dt * dz))


def _step_jacobian(controller, point, dt: float, fmu: str) -> np.ndarray:
    """Central differences of the master's step at the point's reference state. The step
    is small (h = 1e-8, rounding about 1e-8 of an entry) because the reaching law's
    curvature jumps at s = 0: a central difference is off by about |s(h)| / beta there."""
    state = np.concatenate((point.plant_state(), controller.initial_state()))
    h = 1e-8
    with Plant(fmu) as plant:
        columns = []
        for i in range(state.size):
            e = np.zeros(state.size)
            e[i] = h
            columns.append((_one_step(plant, controller, point, state + e, dt)
                            - _one_step(plant, controller, point, state - e, dt)) / (2 * h))
    return np.column_stack(columns)


@pytest.mark.parametrize("key", ("pd", "id", "smcd", "smcd-task"))
def test_the_sampled_matrix_is_the_masters_step_to_second_order_in_dt(key, points, fmu):
    """The FMU's own step (its RK4 integration, torque held) against the ZOH of the frozen
    linearisation: the two differ only by the state's motion within the step, which moves
    the plant's Jacobian, so by O(dt^2): below 3 dt^2 (relative; at 1 ms the entries of
    Phi - I are about 1e-3, so 3e-6 is a few thousandths of the step's dynamics)."""
    controller = study_specs([key])[0].build()
    point = points[-1]
    systems = loop_systems(controller, point, fmu=fmu)
    errors = {dt: _relative(systems.sampled(dt), _step_jacobian(controller, point, dt, fmu))
              for dt in (1e-2, 1e-3)}
    assert all(error < 3.0 * dt ** 2 for dt, error in errors.items()), errors


def _matched_distance(a: np.ndarray, b: np.ndarray) -> float:
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


@pytest.mark.parametrize("key", ("pd", "smcd", "smcd-designed"))
def test_the_discrete_poles_tend_to_the_continuous_ones_as_dt_goes_to_0(key, points, fmu):
    """ln(z)/dt of the full loop against the interconnected loop's frozen-time poles: the
    hold and the Euler step shift each pole by O(dt) (the hold acts as half a step of
    delay), so the distance falls tenfold with each tenfold smaller dt, to 2e-4 rad/s at
    dt = 1e-6 s."""
    controller = study_specs([key])[0].build()
    point = points[0]
    continuous = np.linalg.eigvals(closed_loop_matrix(controller, point, fmu=fmu))
    dts = (1e-3, 1e-4, 1e-5, 1e-6)
    result = analyse_sampled(controller, (point,), dts, margins=False, nominal=True, fmu=fmu)
    distances = [_matched_distance(np.log(at.poles[0].astype(complex)) / at.dt, continuous)
                 for at in result.at]
    ratios = [a / b for a, b in zip(distances, distances[1:])]
    assert all(9.5 < r < 10.5 for r in ratios), distances
    assert distances[-1] < 2e-4, distances
