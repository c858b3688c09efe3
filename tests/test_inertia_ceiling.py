"""det M and the FP ceiling (scara_cosim.model.dynamics) against eigenvalues of M on a dense q2 grid."""

import dataclasses

import numpy as np
import pytest

from scara_cosim.model.dynamics import (fp_ceiling, fp_ceiling_at, inertia_determinant,
                                        inertia_matrix)
from scara_cosim.model.parameters import nominal_parameters

P = nominal_parameters()
Q2 = np.linspace(-np.pi, np.pi, 20001)  # includes q2 = 0 and q2 = +-pi, the ends of cos q2
#: A plant whose M11 shrinks as cos q2 grows: its ceiling is at cos q2 = +1, not -1.
FLIPPED = dataclasses.replace(P, M11_c2=-P.M11_c2, M12_c2=-P.M12_c2)


def _positive_definite_everywhere(params, fp: float) -> bool:
    """Independent truth: the smallest eigenvalue of M over the whole q2 grid is > 0."""
    return bool(np.linalg.eigvalsh(inertia_matrix(Q2, params, fp=fp)).min() > 0.0)


@pytest.mark.parametrize("fp", [1.0, 37.5, 169.0, 250.0])
def test_determinant_is_that_of_the_inertia_matrix(fp):
    np.testing.assert_allclose(inertia_determinant(Q2, P, fp),
                               np.linalg.det(inertia_matrix(Q2, P, fp=fp)), rtol=1e-12, atol=1e-12)


def test_ceiling_at_a_pose_is_a_root_of_the_determinant():
    cos_q2 = np.linspace(-1.0, 1.0, 41)
    top = fp_ceiling_at(cos_q2, P)
    q2 = np.arccos(cos_q2)
    assert np.all(inertia_determinant(q2, P, 1.0) > 0.0)
    for scale, sign in ((1.0 - 1e-9, 1.0), (1.0 + 1e-9, -1.0)):
        dets = np.array([inertia_determinant(q, P, f) for q, f in zip(q2, top * scale)])
        assert np.all(sign * dets > 0.0), (scale, dets)


@pytest.mark.parametrize("params, end", [(P, -1.0), (FLIPPED, 1.0)], ids=["printed", "flipped"])
def test_ceiling_for_every_q2_against_eigenvalues(params, end):
    ceiling = fp_ceiling(params)
    assert ceiling == float(fp_ceiling_at(end, params))  # the binding end of cos q2
    assert ceiling < float(fp_ceiling_at(-end, params))
    assert _positive_definite_everywhere(params, ceiling * (1.0 - 1e-9))
    assert not _positive_definite_everywhere(params, ceiling * (1.0 + 1e-9))


def test_printed_coefficients_give_the_documented_ceilings():
    # docs/model.md: 169.56 at cos q2 = -1, 206.99 at cos q2 = +1
    assert fp_ceiling(P) == pytest.approx(169.56, abs=0.005)
    assert float(fp_ceiling_at(1.0, P)) == pytest.approx(206.99, abs=0.005)


def test_no_ceiling_where_no_fp_makes_m_positive_definite():
    weak = dataclasses.replace(P, M12_c2=5.0)  # |M12| outgrows M11 M22 at cos q2 = +1
    assert np.isnan(fp_ceiling_at(1.0, weak))
    fps = np.linspace(0.01, 500.0, 5001)
    assert max(float(inertia_determinant(0.0, weak, f)) for f in fps) <= 0.0
