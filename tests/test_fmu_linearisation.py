"""Controller FMUs linearised from the outside: the tests' C PD, the exported PD and the C PI-D against the laws they equal, directional derivatives against differences, the realisation against a known system, and `analyse` on Dask."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.analysis.linear.fmu_law import FmuLawProbe, realise
from scara_cosim.analysis.linear.linearisation import controller_poles, linearisation_points
from scara_cosim.analysis.sampled.discrete import zoh
from scara_cosim.analysis.sampled.loops import analyse_sampled, loop_systems, loops_at
from scara_cosim.control import make_controller
from scara_cosim.sim import FmuController, simulate

from support import controller_fmus as cf
from support.pid_twin import PidTwin

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3
#: Sampled poles (|z| about 1) agree to this, absolutely; the dt limits to DT_RTOL relative.
Z_TOL, DT_RTOL = 1e-9, 1e-6
#: The continuous poles: the FMU's loop is A + B K of its parts, the law's the difference
#: of the whole loop, so they differ by the differences' error (1.5e-7 measured on |s| ~ 10).
S_RTOL = 1e-6


@pytest.fixture(scope="module")
def points():
    return linearisation_points(4)


@pytest.fixture(scope="module")
def pid_fmu(tmp_path_factory):
    if cf.c_compiler() is None:
        pytest.skip("no C compiler (cc or gcc) on PATH")
    return cf.build_pid_controller_fmu(tmp_path_factory.mktemp("pid"))


def _agree(law, fmu_controller, points, fmu_path):
    """The FMU's sampled poles and dt limit against the law's, and its continuous poles."""
    ours = analyse_sampled(law, points, [DT], nominal=True, margins=False, fmu=fmu_path)
    theirs = analyse_sampled(fmu_controller, points, [DT], nominal=True, margins=False,
                             fmu=fmu_path)
    for z_law, z_fmu in zip(ours.at[0].poles, theirs.at[0].poles):
        assert z_law.shape == z_fmu.shape
        assert np.max(np.abs(z_law - z_fmu)) <= Z_TOL
    limit, found = ours.dt_limit.limit, theirs.dt_limit.limit
    assert abs(found - limit) <= DT_RTOL * limit
    s_law = controller_poles(law, points, fmu=fmu_path)
    s_fmu = controller_poles(fmu_controller, points, fmu=fmu_path)
    for a, b in zip(s_law.points, s_fmu.points):
        assert np.max(np.abs(a.poles - b.poles) / np.abs(a.poles)) <= S_RTOL
    return theirs


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_c_pd_fmu_has_the_pd_s_sampled_poles_and_dt_limit(controller_fmus, points,
                                                             fmu_path, fmi_version):
    fmu = FmuController(controller_fmus("feedthrough", fmi_version))
    found = _agree(make_controller("pd"), fmu, points, fmu_path)
    assert all(s.stepped(DT)[0].shape == (0, 0) for s in found.systems)  # no state found


def test_the_exported_pd_has_the_pd_s_sampled_poles_and_dt_limit(tmp_path, points, fmu_path):
    fmu = FmuController(cf.exported_controller_fmu(tmp_path, "pd"))
    _agree(make_controller("pd"), fmu, points, fmu_path)


def test_the_pid_fmu_equals_its_twin_in_runs_and_in_the_analysis(pid_fmu, points, fmu_path):
    fmu, twin = FmuController(pid_fmu), PidTwin()
    a, b = simulate(fmu, 1.0, DT), simulate(twin, 1.0, DT)
    assert a.status == b.status == "ok"
    assert np.array_equal(a.log.outputs, b.log.outputs)  # the same law, bit for bit
    found = _agree(twin, fmu, points, fmu_path)
    # two integrals realised: z_{k+1} = z_k + dt e_k is F = I in any basis
    f = found.systems[0].stepped(DT)[0]
    assert f.shape == (2, 2) and np.allclose(f, np.eye(2), rtol=0, atol=1e-9)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_directional_derivatives_give_the_differences_torque_jacobian(controller_fmus, points,
                                                                       fmi_version):
    fmu = FmuController(controller_fmus("directional", fmi_version))
    with FmuLawProbe(fmu) as through, FmuLawProbe(fmu, directional=False) as differenced:
        assert through.directional and not differenced.directional
        for p in points:
            d_dd = through.at(p.t, p.plant_state(), p.reference).d
            d_fd = differenced.at(p.t, p.plant_state(), p.reference).d
            # both see the same inputs, so they agree to rounding (1.8e-15 measured) ...
            assert np.max(np.abs(d_dd - d_fd)) <= 1e-12 * 40.0
            # ... and give the PD's gains up to the rounding of x0 + h - x0, the step's
            # (|x0| eps_mach / h, about 4e-9 relative)
            gains = np.array([[-40.0, 0.0, -10.0, 0.0], [0.0, -40.0, 0.0, -10.0]])
            assert np.max(np.abs(d_dd - gains)) <= 1e-8 * 40.0


def test_the_delayed_pd_fmu_is_the_pd_one_step_later(controller_fmus, points, fmu_path):
    """No feedthrough: tau_k = K x_{k-1}, so the sampled loop is [[Phi, Gamma], [K, 0]]."""
    pd = make_controller("pd")
    with loops_at(FmuController(controller_fmus("delayed")), points, fmu=fmu_path) as found:
        for p, s in zip(points, found):
            law = loop_systems(pd, p, fmu=fmu_path)
            phi, gamma = zoh(law.a, law.b, DT)
            expected = np.block([[phi, gamma], [law.kx, np.zeros((2, 2))]])
            z_fmu = np.sort_complex(np.linalg.eigvals(s.sampled(DT)))
            z_exp = np.sort_complex(np.linalg.eigvals(expected))
            assert np.max(np.abs(z_fmu - z_exp)) <= Z_TOL


def test_the_realisation_has_a_known_system_s_poles():
    rng = np.random.default_rng(7)
    f = np.diag([0.9, -0.5, 0.3])
    g, h = rng.normal(size=(3, 4)), rng.normal(size=(2, 3))
    markov = [h @ np.linalg.matrix_power(f, k) @ g for k in range(8)]
    f_r, g_r, h_r = realise(markov, 1.0)
    assert f_r.shape == (3, 3)
    assert np.allclose(np.sort(np.linalg.eigvals(f_r).real), [-0.5, 0.3, 0.9], atol=1e-12)
    assert np.allclose(h_r @ f_r @ g_r, markov[1], atol=1e-12)
    assert realise([np.zeros((2, 4))] * 8, 1.0)[0].shape == (0, 0)


def test_without_fmu_states_it_says_what_it_lacks(controller_fmus):
    with pytest.raises(ValueError, match="no directional derivatives and no canGetAndSetFMUstate"):
        FmuLawProbe(FmuController(controller_fmus("nostate")))


def test_analyse_on_dask_takes_the_fmus_like_laws(controller_fmus, pid_fmu, tmp_path):
    """Two workers: the FMUs' bytes travel as the runs' do; the PD FMU's numbers are the PD's."""
    pd_fmu, out = str(controller_fmus("feedthrough")), tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "scara_cosim.app.cli", "analyse", "--quick", "--workers", "2",
         "--controllers", f"pd,{pd_fmu},{pid_fmu}", "--out", str(out)],
        capture_output=True, text=True, timeout=900, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    poles = json.loads((out / "poles.json").read_text())
    assert poles["not_analysed"] == {} and poles["failed"] == {}
    assert set(poles["nominal"]) == {"pd", pd_fmu, str(pid_fmu)}
    sampled = json.loads((out / "sampled.json").read_text())
    assert sampled["failed"] == {}
    assert sampled["nominal"][pd_fmu]["dt_limit"] == sampled["nominal"]["pd"]["dt_limit"]
    rows = {r["controller"]: r for r in sampled["limit_table"]}
    assert set(rows) == {"pd", pd_fmu, str(pid_fmu)}
    # the margins and the predicted limits checked by runs, for the FMUs as for the law
    ours, theirs = (sampled["nominal"][k]["at"][0]["margins"] for k in ("pd", pd_fmu))
    for name in ("gain", "phase"):
        assert np.allclose(theirs[name], ours[name], rtol=1e-6, atol=0)
    assert theirs["disk"] == pytest.approx(ours["disk"], rel=1e-6)
    for key in (pd_fmu, str(pid_fmu)):
        checks = sampled["checks"][key]
        assert checks["dt"]["runs"] and checks["fp"]["runs"]
        # each FMU's predicted limits checked by runs (the PI-D's FP checks fail from 39:
        # a result, not an error)
        assert rows[key]["dt_tolerated"] is not None and rows[key]["fp_failed"] is not None
    assert (rows[pd_fmu]["dt_tolerated"], rows[pd_fmu]["fp_tolerated"]) == (
        rows["pd"]["dt_tolerated"], rows["pd"]["fp_tolerated"])
