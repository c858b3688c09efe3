"""How the analysis writes numbers in its JSON and tables: complex as [re, im], infinite as null, poles as text."""

from __future__ import annotations

import math

__all__ = ["as_pair", "finite_or_none", "format_pole", "format_roots"]


def as_pair(z: complex) -> list[float]:
    """A complex number as JSON's [re, im]."""
    return [float(z.real), float(z.imag)]


def finite_or_none(value):
    """A value, or each of a sequence, with a float that is not finite (inf, NaN) as None
    (JSON's null); anything else as it is."""
    if isinstance(value, (tuple, list)):
        return [finite_or_none(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value


def format_pole(p) -> str:
    """A pole given as [re, im], conjugate pairs written once as a ± bj."""
    re_, im = p
    return f"{re_:.4g}" if abs(im) < 1e-9 else f"{re_:.4g} ± {abs(im):.4g}j"


def format_roots(roots) -> str:
    """Roots as [re, im] pairs, each complex-conjugate pair written once."""
    return ", ".join(format_pole(r) for r in roots if r[1] >= -1e-9)
