"""Streaming moments and one-dimensional statistics of a run's outputs.

A run larger than memory is summarised part by part: :class:`Moments` accumulates the count,
mean and co-moment matrix of d-dimensional points by the pairwise update of Chan, Golub &
LeVeque (1979), with full float64 accuracy for any number of blocks.
"""

import math

import numpy as np

__all__ = ["Moments", "quantiles", "moment_stats", "spearman", "rankdata"]


class Moments:
    """Running count, mean and co-moment matrix of d-dimensional points (Chan et al. 1979).

    ``add`` takes a block of shape (k, d); the pairwise update keeps full float64 accuracy for any
    number of blocks (no sum-of-squares cancellation).
    """

    def __init__(self, d):
        self.n = 0
        self.mean = np.zeros(d)
        self.m2 = np.zeros((d, d))
        self.min = np.full(d, np.inf)
        self.max = np.full(d, -np.inf)

    def add(self, x):
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        nb = x.shape[0]
        if nb == 0:
            return
        mb = x.mean(axis=0)
        dev = x - mb
        m2b = dev.T @ dev
        na = self.n
        n = na + nb
        delta = mb - self.mean
        self.mean = self.mean + delta * (nb / n)
        self.m2 = self.m2 + m2b + np.outer(delta, delta) * (na * nb / n)
        self.n = n
        self.min = np.minimum(self.min, x.min(axis=0))
        self.max = np.maximum(self.max, x.max(axis=0))
        # A coordinate that never varied has its value as mean exactly (a block mean of equal
        # values can round an ulp off it, and the deviations then are not exactly zero).
        constant = self.min == self.max
        self.mean = np.where(constant, self.min, self.mean)

    def cov(self):
        """Sample covariance (ddof = 1); zeros for fewer than two points, and exact zeros for
        a coordinate that never varied (degenerate clouds are normal input, SPEC 3.4)."""
        if self.n < 2:
            return np.zeros_like(self.m2)
        c = self.m2 / (self.n - 1)
        constant = self.min == self.max
        c[constant, :] = 0.0
        c[:, constant] = 0.0
        return c


def quantiles(values):
    """mean, std (ddof 1), min, p01 ... p99, max of a 1-D array; all None when empty."""
    keys = ("mean", "std", "min", "p01", "p05", "p50", "p95", "p99", "max")
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {k: None for k in keys}
    q = np.percentile(v, [1, 5, 50, 95, 99])
    constant = v.min() == v.max()  # numpy's mean of equal values can be an ulp off them
    return {
        "mean": float(v[0] if constant else v.mean()),
        "std": (0.0 if constant else float(v.std(ddof=1))) if v.size > 1 else None,
        "min": float(v.min()),
        "p01": float(q[0]),
        "p05": float(q[1]),
        "p50": float(q[2]),
        "p95": float(q[3]),
        "p99": float(q[4]),
        "max": float(v.max()),
    }


def moment_stats(mo):
    if mo.n == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    return {
        "n": int(mo.n),
        "mean": float(mo.mean[0]),
        "std": float(math.sqrt(max(mo.cov()[0, 0], 0.0))) if mo.n > 1 else None,
        "min": float(mo.min[0]),
        "max": float(mo.max[0]),
    }


def rankdata(x):
    """Ranks 1 .. n of the values of x, ties given the mean of their ranks (as
    scipy.stats.rankdata's "average", without importing scipy.stats)."""
    x = np.asarray(x)
    n = x.size
    order = np.argsort(x, kind="mergesort")
    xs = x[order]
    new = np.r_[True, xs[1:] != xs[:-1]]
    del xs
    ranks = np.empty(n)
    if new.all():  # no ties: the sorted position (the common case, without the groups)
        ranks[order] = np.arange(1, n + 1)
        return ranks
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], n]  # each group of equal values: sorted positions start .. end-1
    ranks[order] = np.repeat((starts + ends + 1) / 2.0, ends - starts)
    return ranks


def spearman(x, y_rank):
    """Spearman rho of x against pre-ranked y (same length); None when undefined (constant)."""
    if x.size < 3:
        return None
    xr = rankdata(x)
    y_rank = np.asarray(y_rank, dtype=float)  # may be held as float32 (exact ranks)
    sx = xr.std()
    sy = y_rank.std()
    if sx == 0 or sy == 0:
        return None
    rho = float(np.mean((xr - xr.mean()) * (y_rank - y_rank.mean())) / (sx * sy))
    return max(-1.0, min(1.0, rho))

