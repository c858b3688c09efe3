"""The forensics build the flower reference of a run once per process per grid, and share it read only."""

import numpy as np
import pytest

from scara_cosim.analysis.forensics import reference as forensic_reference
from scara_cosim.analysis.forensics.runs import ForensicRun, run_indexes
from scara_cosim.analysis.forensics.thresholds import FpScan, scan_fp
from scara_cosim.model import trajectory
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.sim.master import simulate


@pytest.fixture
def reference_builds(monkeypatch):
    """Counts the flower tables built from now on, with the forensics' cache empty."""
    forensic_reference.clear_references()
    grids = []
    build = trajectory.FlowerTrajectory.joint_references

    def counted(self, t_grid, params):
        grids.append(len(t_grid))
        return build(self, t_grid, params)

    monkeypatch.setattr(trajectory.FlowerTrajectory, "joint_references", counted)
    yield grids
    forensic_reference.clear_references()


def test_forensic_runs_build_each_reference_once(reference_builds, fmu_path):
    fmu = str(fmu_path)
    configs = [ForensicRun("pd", t_end=0.5, fmu=fmu), ForensicRun("smcd", t_end=0.5, fmu=fmu),
               ForensicRun("pd", t_end=0.5, dt=2e-3, fmu=fmu),
               ForensicRun("pdg", t_end=0.5, fmu=fmu)]
    for cfg in configs:
        assert run_indexes(cfg).ok
    scan_fp(FpScan("t", configs[0], (1.0, 2.0), t_perturb=0.25, t_end=0.5))
    assert sorted(reference_builds) == [251, 501]


def test_a_shared_reference_gives_the_masters_own_results(fmu_path):
    cfg = ForensicRun("smcd", t_end=0.5, fmu=str(fmu_path))
    got = run_indexes(cfg)
    own = simulate(cfg.build_controller(), cfg.t_end, cfg.dt).metrics
    assert got.values == (own.ise_x, own.ise_y, own.itse_x, own.itse_y)


def test_the_shared_reference_is_read_only():
    ref = forensic_reference.run_reference(0.5, 1e-3)
    assert forensic_reference.run_reference(0.5, 1e-3) is ref
    assert ref.rows.shape == (501, 12)
    for array in (ref.t, ref.rows, ref.column("xd")):
        with pytest.raises(ValueError):
            array[0] = 1.0
    fresh = trajectory.FlowerTrajectory().joint_references(np.arange(501) * 1e-3,
                                                           nominal_parameters())
    assert np.array_equal(ref.rows, fresh.rows)
    assert ref.rows_as_lists() == fresh.rows.tolist()
