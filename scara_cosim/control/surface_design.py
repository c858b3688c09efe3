"""Surface gains of the SMCD (ld e'' + lp e' + li e = 0) for a chosen damping and frequency."""

from __future__ import annotations

import math

__all__ = ["design_surface"]


def design_surface(ld: float, zeta: float, omega_n: float) -> tuple[float, float]:
    """Surface gains (lp, li) giving damping ratio ``zeta`` and natural frequency ``omega_n``.

    ``lp = 2 zeta omega_n ld`` and ``li = omega_n^2 ld``, so that
    ``lp^2 - 4 ld li = 4 ld^2 omega_n^2 (zeta^2 - 1)``: the paper's condition
    ``lp^2 > 4 ld li`` (distinct real roots) holds exactly when ``zeta > 1``.

    Parameters
    ----------
    ld : float
        Derivative gain (> 0), kept as chosen.
    zeta : float
        Damping ratio; must be > 1 so the condition holds.
    omega_n : float
        Natural frequency in rad/s (> 0).

    Returns
    -------
    lp, li : float

    Raises
    ------
    ValueError
        If ``zeta <= 1`` (repeated or complex roots, the condition fails), or ``ld`` or
        ``omega_n`` is not a positive finite number.
    """
    ld, zeta, omega_n = float(ld), float(zeta), float(omega_n)
    if not (math.isfinite(ld) and ld > 0.0):
        raise ValueError(f"ld={ld!r} must be finite and > 0")
    if not (math.isfinite(omega_n) and omega_n > 0.0):
        raise ValueError(f"omega_n={omega_n!r} must be finite and > 0")
    if not (math.isfinite(zeta) and zeta > 1.0):
        raise ValueError(
            f"zeta={zeta!r}: lp^2 > 4 ld li (distinct real roots) needs zeta > 1; "
            "zeta = 1 gives a double root and zeta < 1 complex roots")
    return 2.0 * zeta * omega_n * ld, omega_n * omega_n * ld
