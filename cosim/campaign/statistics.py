"""Statistics of a campaign: proportions with their Wilson intervals, Sobol indices."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wilson", "sobol_from_design"]


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Return the Wilson score interval of a proportion k/n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


def sobol_from_design(
    f_a: np.ndarray, f_b: np.ndarray, f_ab: np.ndarray, *, bootstrap: int = 0
) -> tuple[np.ndarray, ...]:
    """First-order and total Sobol indices from Saltelli's design (scipy.stats.sobol_indices).

    ``f_a`` and ``f_b`` are the outputs at the N points of A and B, ``f_ab`` the (d, N)
    outputs at AB_i. With ``bootstrap`` resamples, also their 95 % bootstrap intervals:
    ``(s1, st, s1_low, s1_high, st_low, st_high)`` (seeded: the same numbers every time).
    """
    from scipy.stats import sobol_indices

    n = len(f_a)
    func = {"f_A": np.asarray(f_a, float)[None, :], "f_B": np.asarray(f_b, float)[None, :],
            "f_AB": np.asarray(f_ab, float)[:, None, :]}  # fmt: skip
    res = sobol_indices(func=func, n=n, rng=np.random.default_rng(0))
    s1, st = np.asarray(res.first_order).ravel(), np.asarray(res.total_order).ravel()
    if not bootstrap:
        return s1, st
    b = res.bootstrap(confidence_level=0.95, n_resamples=bootstrap)
    ci1, cit = b.first_order.confidence_interval, b.total_order.confidence_interval
    return s1, st, *(np.asarray(x).ravel() for x in (ci1.low, ci1.high, cit.low, cit.high))
