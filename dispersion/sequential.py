"""Anytime-valid bounds on P(outside): a Monte Carlo that may stop once go / no-go is settled.

A Clopper-Pearson interval recomputed after every chunk is not a 95 % interval any more once
the run stops the first time it looks decided: looking again and again, a run whose true
probability sits at the threshold crosses it by chance far more often than 5 % of the time
(the tests show it). A *confidence sequence* is a sequence of intervals that holds at every
sample size at once, with probability at least 1 - alpha, so it stays valid under any stopping
rule, this one included.

The one used here is Robbins' beta-binomial mixture (Robbins 1970, "Statistical methods
related to the law of the iterated logarithm", Ann. Math. Statist. 41; Howard, Ramdas,
McAuliffe & Sekhon 2021, "Time-uniform, nonparametric, nonasymptotic confidence sequences",
Ann. Statist. 49, section 3): for k outside-range landings among n rockets and a Beta(a, b)
mixing density, the mixture likelihood ratio

    M_n(p) = B(a + k, b + n - k) / B(a, b) / (p^k (1 - p)^(n - k))

is a nonnegative martingale with mean 1 under the true p, so by Ville's inequality
P(sup_n M_n(p) >= 1/alpha) <= alpha, and {p : M_n(p) < 1/alpha} is a (1 - alpha) confidence
sequence. -log M_n is convex in p with its minimum at k/n, where M_n <= 1, so each set is an
interval [lower, upper] found by bisection on either side of k/n.

The mixing density is a tuning choice that changes the width, never the validity. Beta(1, b)
with mean p0 = 1 / (1 + b), the go / no-go threshold, puts its weight where the decision is
hard: with no landing outside, GO at p0 = 1e-3 comes at 4,800 rockets for one scenario and
6,100 for three (a fixed-N
Clopper-Pearson bound needs 2,995, but is valid only if N was fixed in advance).

The verdict over several scenarios splits alpha between them (Bonferroni): GO needs every
scenario's upper bound under p0, NO-GO any scenario's lower bound over it, each at alpha / m.
"""

from __future__ import annotations

import numpy as np

#: Error probability of a decision (95 % confidence). [-]
ALPHA = 0.05
#: How the bound is made, for the manifest and the report.
METHOD = ("confidence sequence: Robbins' beta-binomial mixture, Beta(1, (1 - p0) / p0), alpha "
          "split over the scenarios (Bonferroni); valid under optional stopping")

#: Bisection steps: the bracket [1e-300, k/n] shrinks to 2^-80 of itself, below 1e-20 relative
#: to any probability that matters here.
_STEPS = 80


def prior_for(threshold: float) -> tuple[float, float]:
    """Beta(a, b) mixing parameters with mean ``threshold``: (1, (1 - p0) / p0)."""
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold must be in (0, 1), got {threshold!r}")
    return 1.0, (1.0 - threshold) / threshold


def log_mixture_ratio(k, n, p, a, b):
    """log M_n(p) of the module docstring, elementwise over arrays k, n, p. [-]"""
    k, n, p = (np.asarray(x, dtype=float) for x in (k, n, p))
    with np.errstate(divide="ignore", invalid="ignore"):
        logl = np.where(k > 0, k * np.log(p), 0.0) + np.where(n - k > 0, (n - k) * np.log1p(-p),
                                                              0.0)
    from scipy.special import betaln  # delayed: scipy.special's import is a third of a second
    return betaln(a + k, b + n - k) - betaln(a, b) - logl


def confidence_sequence(k, n, alpha=0.05, threshold=1e-3):
    """The (1 - alpha) confidence sequence's interval after k of n landed outside.

    Parameters
    ----------
    k, n : int or array_like
        Landings outside the range and rockets counted so far (0 <= k <= n).
    alpha : float
        Error probability over the whole sequence (all n at once). [-]
    threshold : float
        The go / no-go threshold p0; sets the mixing density (:func:`prior_for`). [-]

    Returns
    -------
    (lower, upper) : float or ndarray
        Bounds on P(outside): the true probability lies in [lower, upper] at every n of the
        sequence with probability at least 1 - alpha.
    """
    a, b = prior_for(threshold)
    k, n = np.broadcast_arrays(np.asarray(k, dtype=float), np.asarray(n, dtype=float))
    if np.any((k < 0) | (k > n)):
        raise ValueError("need 0 <= k <= n")
    level = np.log(1.0 / alpha)
    phat = np.where(n > 0, k / np.maximum(n, 1.0), 0.5)

    def outside(p):  # True where p is outside the confidence set
        return log_mixture_ratio(k, n, p, a, b) >= level

    # lower bound: bisection on [tiny, phat] (0 when k = 0: M_n(p) < 1/alpha near 0)
    lo, hi = np.full(k.shape, 1e-300), phat.copy()
    for _ in range(_STEPS):
        mid = 0.5 * (lo + hi)
        out = outside(mid)
        lo, hi = np.where(out, mid, lo), np.where(out, hi, mid)
    lower = np.where((k == 0) | (n == 0), 0.0, hi)
    # upper bound: bisection on [phat, 1 - tiny]
    lo, hi = phat.copy(), np.full(k.shape, 1.0 - 1e-16)
    for _ in range(_STEPS):
        mid = 0.5 * (lo + hi)
        out = outside(mid)
        lo, hi = np.where(out, lo, mid), np.where(out, mid, hi)
    upper = np.where((k == n) | (n == 0), 1.0, lo)
    if lower.ndim == 0:
        return float(lower), float(upper)
    return lower, upper


def decide(k, n, threshold, alpha=0.05):
    """"go", "no-go" or None (not settled) for counts of one scenario or of several.

    ``k`` and ``n`` may be sequences, one entry per scenario: GO needs every scenario's upper
    bound below the threshold, NO-GO any scenario's lower bound above it, each scenario's
    sequence at alpha / m (Bonferroni), so the verdict is wrong with probability at most alpha.
    """
    k, n = np.atleast_1d(np.asarray(k, dtype=float)), np.atleast_1d(np.asarray(n, dtype=float))
    lower, upper = confidence_sequence(k, n, alpha / k.size, threshold)
    lower, upper = np.atleast_1d(lower), np.atleast_1d(upper)
    if np.any(lower > threshold):
        return "no-go"
    if np.all(upper < threshold):
        return "go"
    return None
