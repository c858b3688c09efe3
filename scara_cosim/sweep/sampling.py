"""Seeded draws of the sweep: factor distributions and measurement noise, keyed by run coordinates."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["DISTRIBUTIONS", "generator", "name_key", "draw_factor", "noise_table",
           "factor_bounds", "NOISE_STREAM"]

#: Accepted distributions: name to (required keys, optional keys with defaults). Values
#: drawn are factors of the parameter's nominal value.
DISTRIBUTIONS: Mapping[str, tuple[tuple[str, ...], Mapping[str, float]]] = {
    "uniform": (("low", "high"), {}),      # factor ~ U(low, high)
    "normal": (("mean", "std"), {}),       # factor ~ N(mean, std^2)
    "lognormal": (("sigma",), {"mu": 0.0}),  # factor = exp(mu + sigma z), z ~ N(0, 1)
    "choice": (("values",), {}),           # one of the listed factors, equally likely
}

#: Stream key of the measurement noise; parameter streams use :func:`name_key`, which is
#: below 2**32 like this one but never equal to it by construction (it skips this value).
NOISE_STREAM = 0xFFFFFFFF


def name_key(name: str) -> int:
    """A stable 32-bit key for a parameter's random stream (not Python's salted ``hash``)."""
    key = int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "big")
    return key if key != NOISE_STREAM else key - 1


def generator(seed: int, sample: int, stream: int) -> np.random.Generator:
    """The random generator of one (sample, stream) of a sweep.

    It depends only on the spec's seed, the sample index and the stream (a parameter or
    the noise), never on the order runs are executed in or on the worker that runs them,
    so every run is reproducible on its own. The same sample gets the same plant and the
    same noise for every controller and grid point (common random numbers), which makes
    the comparison between controllers sharper.
    """
    return np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(int(seed), spawn_key=(int(sample), int(stream)))))


def draw_factor(distribution: str, params: Mapping[str, object], seed: int, sample: int,
                name: str) -> float:
    """The factor of parameter ``name`` in sample ``sample``.

    Parameters
    ----------
    distribution : str
        A key of :data:`DISTRIBUTIONS`.
    params : mapping
        Its parameters, validated by the spec.
    seed, sample : int
        Spec seed and sample index.
    name : str
        FMU parameter name (selects the stream).
    """
    rng = generator(seed, sample, name_key(name))
    if distribution == "uniform":
        low, high = float(params["low"]), float(params["high"])
        return low + (high - low) * float(rng.random())
    if distribution == "normal":
        return float(params["mean"]) + float(params["std"]) * float(rng.standard_normal())
    if distribution == "lognormal":
        mu = float(params.get("mu", 0.0))
        return math.exp(mu + float(params["sigma"]) * float(rng.standard_normal()))
    if distribution == "choice":
        values = params["values"]
        return float(values[int(rng.integers(len(values)))])
    raise ValueError(f"unknown distribution {distribution!r}; accepted: {sorted(DISTRIBUTIONS)}")


def factor_bounds(distribution: str, params: Mapping[str, object]) -> tuple[float, float]:
    """Smallest and largest factor the distribution can draw (infinite when unbounded)."""
    if distribution == "uniform":
        return float(params["low"]), float(params["high"])
    if distribution == "choice":
        values = [float(v) for v in params["values"]]
        return min(values), max(values)
    if distribution == "lognormal":
        return 0.0, math.inf
    return -math.inf, math.inf


def noise_table(seed: int, sample: int, n_rows: int, std_q: float,
                std_qd: float) -> np.ndarray:
    """Measurement noise of one run: ``n_rows`` rows of (q1, q2, qd1, qd2) offsets.

    White Gaussian noise, independent per step and per signal, with standard deviations
    ``std_q`` (rad) and ``std_qd`` (rad/s). Row k is the noise at t = k dt. The draws come
    from the sample's noise stream, so a run on a finer dt grid sees the same first rows.
    """
    z = generator(seed, sample, NOISE_STREAM).standard_normal((n_rows, 4))
    z *= np.array([std_q, std_q, std_qd, std_qd])
    return z
