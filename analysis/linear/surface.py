"""Error dynamics on the SMCD sliding surface ld e'' + lp e' + li e = 0 (paper eq. 18) and its design."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

__all__ = ["SurfaceAnalysis", "analyse_surface", "surface_gains"]


def surface_gains(controller, joint: int = 0) -> dict[str, float]:
    """``{"lp", "li", "ld"}`` of one joint of an SMCD controller object (its ``gains()``).

    The analysis reads the gains from the very controller it analyses, so the paper's
    values live only in the controller's defaults.
    """
    g = controller.gains()
    return {name: float(g[name][joint]) for name in ("lp", "li", "ld")}


@dataclasses.dataclass(frozen=True)
class SurfaceAnalysis:
    """What the surface gains imply for the error once s = 0.

    Attributes
    ----------
    lp, li, ld : float
        Surface gains.
    roots : tuple of complex
        Roots of ``ld r^2 + lp r + li`` (poles of ``1 / (ld s^2 + lp s + li)``), sorted
        by real part then imaginary part.
    zeta : float
        Damping ratio of the second-order polynomial, ``lp / (2 sqrt(ld li))``; above 1
        for distinct real roots (which then have no single damping ratio of their own).
    omega_n : float
        Natural frequency ``sqrt(li / ld)`` in rad/s.
    pole_damping, pole_wn : tuple of float
        Per-root damping ratio and magnitude as returned by ``control.damp`` (a real
        root has damping 1).
    condition_met : bool
        Whether the paper's condition for distinct real roots, ``lp^2 > 4 ld li``, holds.
    discriminant : float
        ``lp^2 - 4 ld li``.
    decay_time_constant : float
        ``1 / min|Re r|`` in s: how slowly the slowest error mode dies out.
    """

    lp: float
    li: float
    ld: float
    roots: tuple[complex, ...]
    zeta: float
    omega_n: float
    pole_damping: tuple[float, ...]
    pole_wn: tuple[float, ...]
    condition_met: bool
    discriminant: float
    decay_time_constant: float

    def summary(self) -> str:
        """One plain sentence on what the gains give."""
        verdict = "MEETS" if self.condition_met else "FAILS"
        roots = ", ".join(_fmt_complex(r) for r in self.roots)
        return (
            f"lp={self.lp:g}, li={self.li:g}, ld={self.ld:g}: lp^2 = {self.lp ** 2:.4g} "
            f"{'>' if self.condition_met else '<='} 4 ld li = {4 * self.ld * self.li:.4g}, "
            f"so the surface {verdict} the condition for distinct real roots; "
            f"roots {roots}, zeta = {self.zeta:.4g}, omega_n = {self.omega_n:.4g} rad/s, "
            f"slowest decay time constant {self.decay_time_constant:.4g} s."
        )

    def to_dict(self) -> dict:
        """JSON-ready form (complex roots as [re, im])."""
        out = dataclasses.asdict(self)
        out["roots"] = [[r.real, r.imag] for r in self.roots]
        out["pole_damping"] = list(self.pole_damping)
        out["pole_wn"] = list(self.pole_wn)
        return out


def _fmt_complex(z: complex) -> str:
    if abs(z.imag) < 1e-12:
        return f"{z.real:.4g}"
    return f"{z.real:.4g}{z.imag:+.4g}j"


def _check_gains(lp: float, li: float, ld: float) -> tuple[float, float, float]:
    lp, li, ld = float(lp), float(li), float(ld)
    for name, v in (("lp", lp), ("li", li), ("ld", ld)):
        if not math.isfinite(v):
            raise ValueError(f"surface gain {name}={v!r} is not finite")
    if ld <= 0.0:
        raise ValueError(f"surface gain ld={ld!r} must be > 0 (it divides the control law)")
    if lp < 0.0 or li < 0.0:
        raise ValueError(f"surface gains lp={lp!r}, li={li!r} must be >= 0")
    return lp, li, ld


def analyse_surface(lp: float, li: float, ld: float) -> SurfaceAnalysis:
    """Roots, damping and the eq.-18 condition of the surface polynomial ``ld s^2 + lp s + li``.

    Parameters
    ----------
    lp, li, ld : float
        Proportional, integral and derivative surface gains (``ld > 0``, the others >= 0).

    Returns
    -------
    SurfaceAnalysis

    Raises
    ------
    ValueError
        For a non-finite or out-of-range gain, naming it.

    See Also
    --------
    surface_gains : the gains of a controller's sliding surface.
    scara_cosim.control.design_surface : gains that meet the condition.

    Examples
    --------
    >>> from scara_cosim.analysis import analyse_surface
    >>> surface = analyse_surface(60.0, 100.0, 10.0)
    >>> round(surface.zeta, 4), round(surface.omega_n, 4), surface.condition_met
    (0.9487, 3.1623, False)
    """
    lp, li, ld = _check_gains(lp, li, ld)
    # The roots of the polynomial are the poles of its reciprocal.
    sys = control.tf([1.0], [ld, lp, li])
    wn, damping, poles = control.damp(sys, doprint=False)
    order = np.lexsort((np.imag(poles), np.real(poles)))
    roots = tuple(complex(p) for p in np.asarray(poles)[order])
    disc = lp * lp - 4.0 * ld * li
    slowest = min(abs(r.real) for r in roots) if roots else math.inf
    return SurfaceAnalysis(
        lp=lp, li=li, ld=ld,
        roots=roots,
        zeta=lp / (2.0 * math.sqrt(ld * li)) if li > 0.0 else math.inf,
        omega_n=math.sqrt(li / ld),
        pole_damping=tuple(float(d) for d in np.asarray(damping)[order]),
        pole_wn=tuple(float(w) for w in np.asarray(wn)[order]),
        condition_met=disc > 0.0,
        discriminant=disc,
        decay_time_constant=1.0 / slowest if slowest > 0.0 else math.inf,
    )
