"""The paper's largest tolerated FP per controller, from scara_cosim.paper (the one place it is kept)."""

from __future__ import annotations

__all__ = ["paper_fp_tolerated"]


def paper_fp_tolerated() -> dict[str, float]:
    """Paper section 4.2: PD 110, PD+G 90, ID 82, SMCD 163, read from :mod:`scara_cosim.paper`.

    A copy is returned so callers may not change the shared read-only mapping.
    """
    from scara_cosim.paper import PAPER_FP_TOLERATED

    return dict(PAPER_FP_TOLERATED)
