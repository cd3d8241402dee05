"""Uncertainty specs -> per-rocket parameter arrays, seeded (SPEC 3.2, 3.3; STYLE 7).

Every sampler first draws points u in the unit hypercube, one coordinate per perturbed
parameter, then maps each coordinate through its distribution's inverse CDF:

- ``random``: independent uniform u from the generator (plain Monte Carlo);
- ``lhs``: a Latin hypercube (McKay, Beckman & Conover 1979): each parameter's range is cut into
  N equally likely strata and every stratum holds exactly one rocket;
- ``sobol``: a scrambled Sobol' sequence (Owen scrambling), a low-discrepancy design.

The inverse-CDF map honours truncation exactly: a truncated normal is sampled as
``mean + std * Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))`` (:func:`truncated_normal_ppf`), so no draw can
leave [low, high] and no rejection loop is needed. Randomness comes only from the generator
passed in; a run gives chunk k the generator of the k-th child of its root SeedSequence, so its
content depends on the seed, sampler and chunk size, never on the number of workers.
"""

from __future__ import annotations

import warnings

import numpy as np

from dispersion.config import Distribution, physical_bounds

SAMPLERS = ("random", "lhs", "sobol")



def _qmc():
    """scipy.stats.qmc, imported when a design needs it: scipy.stats takes about a second to
    import, and a plain Monte Carlo run (and ``fly``, ``check``) never uses it."""
    from scipy.stats import qmc  # delayed: scipy.stats costs a second of start-up

    return qmc


def _special():
    """scipy.special, imported on the first draw: importing it (scipy's array-API layer, which
    loads numpy.testing and numpy.f2py) costs a third of a second of start-up that ``fly``,
    ``check`` and ``--version`` never use."""
    from scipy import special  # delayed: a third of a second of start-up, for the draws only

    return special


def unit_design(sampler: str, n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """Points in the open unit hypercube, shape (n, d), from one of :data:`SAMPLERS`."""
    if d == 0:
        return np.empty((n, 0))
    if sampler == "random":
        u = rng.random((n, d))
    elif sampler == "lhs":
        u = _qmc().LatinHypercube(d, rng=rng).random(n)
    elif sampler == "sobol":
        qmc = _qmc()
        with warnings.catch_warnings():
            # balance properties want n a power of two; any n is still a valid design
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d, scramble=True, rng=rng).random(n)
    else:
        raise ValueError(f"unknown sampler {sampler!r}; expected one of {', '.join(SAMPLERS)}")
    # u = 0 exactly (probability 2^-53 per draw) would map to -inf for a normal
    tiny = np.finfo(float).eps
    return np.clip(u, tiny, 1.0 - tiny)


def triangular_ppf(u, c):
    """Inverse CDF of the triangular distribution on [0, 1] with its mode at c in [0, 1]:
    the CDF is x^2 / c left of the mode and 1 - (1 - x)^2 / (1 - c) right of it."""
    u = np.asarray(u, dtype=float)
    return np.where(u < c, np.sqrt(c * u), 1.0 - np.sqrt((1.0 - c) * (1.0 - u)))


def _log1mexp(d):
    """log(1 - exp(d)) for d <= 0, accurate at both ends (Maechler 2012, "Accurately computing
    log(1 - exp(-|a|))", CRAN Rmpfr vignette: expm1 above -ln 2, log1p below)."""
    d = np.asarray(d, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(d > -np.log(2.0), np.log(-np.expm1(d)), np.log1p(-np.exp(d)))


def _log_normal_mass(a, b):
    """log(Phi(b) - Phi(a)) for a < b, in the tail where it is accurate: from log Phi on the
    left of 0, by symmetry on the right, and 1 - Phi(a) - Phi(-b) across it."""
    special = _special()
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    out = np.empty(a.shape)
    left, right = b <= 0, a > 0
    mid = ~(left | right)
    lb, la = special.log_ndtr(b[left]), special.log_ndtr(a[left])
    out[left] = lb + _log1mexp(la - lb)
    ua, ub = special.log_ndtr(-a[right]), special.log_ndtr(-b[right])
    out[right] = ua + _log1mexp(ub - ua)
    out[mid] = np.log1p(-special.ndtr(a[mid]) - special.ndtr(-b[mid]))
    return out


def truncated_normal_ppf(u, a, b):
    """Inverse CDF of the standard normal truncated to [a, b] (either may be infinite).

    Phi(x) = Phi(a) + u (Phi(b) - Phi(a)), solved in log space in the tail where it is
    accurate: on the left (a < 0) log Phi(x) = logaddexp(log Phi(a), log u + log Z) and
    x = Phi^-1 of it (scipy.special.ndtri_exp); otherwise the mirror image, -x for the window
    [-b, -a] at 1 - u. Z = Phi(b) - Phi(a) (:func:`_log_normal_mass`). The same formulation as
    scipy.stats.truncnorm (its ppf agrees to a few ulps, ``tests/test_sampling.py``), without
    importing scipy.stats.
    """
    special = _special()
    u, a, b = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(a, dtype=float),
                                  np.asarray(b, dtype=float))
    out = np.empty(u.shape)
    left = a < 0
    right = ~left
    if left.any():
        ul, al, bl = u[left], a[left], b[left]
        log_phi = np.logaddexp(special.log_ndtr(al), np.log(ul) + _log_normal_mass(al, bl))
        out[left] = special.ndtri_exp(log_phi)
    if right.any():
        ur, ar, br = u[right], a[right], b[right]
        log_phi = np.logaddexp(special.log_ndtr(-br), np.log1p(-ur) + _log_normal_mass(ar, br))
        out[right] = -special.ndtri_exp(log_phi)
    return out


def inverse_cdf(dist: Distribution, nominal: float, u: np.ndarray) -> np.ndarray:
    """Map uniform u in (0, 1) through the inverse CDF of one distribution. Shape of u."""
    if dist.dist == "uniform":
        return dist.low + u * (dist.high - dist.low)
    if dist.dist == "rayleigh":  # inverse of 1 - exp(-x^2 / (2 std^2))
        return dist.std * np.sqrt(-2.0 * np.log1p(-u))
    if dist.dist == "triangular":
        width = dist.high - dist.low
        return dist.low + width * triangular_ppf(u, (dist.mode - dist.low) / width)
    mean = nominal if dist.mean is None else dist.mean
    a = -np.inf if dist.low is None else (dist.low - mean) / dist.std
    b = np.inf if dist.high is None else (dist.high - mean) / dist.std
    if np.isinf(a) and np.isinf(b):
        return mean + dist.std * _special().ndtri(u)
    x = mean + dist.std * truncated_normal_ppf(u, a, b)
    # ppf rounding can land an ulp outside the window; the bounds are a promise
    return np.clip(x, -np.inf if dist.low is None else dist.low,
                   np.inf if dist.high is None else dist.high)


def draw(distributions, nominal: dict[str, float], n: int, rng: np.random.Generator,
         sampler: str = "random") -> dict[str, np.ndarray]:
    """Draw every perturbed parameter for n rockets.

    Parameters
    ----------
    distributions : sequence of Distribution
        The rocket's and the site's ``[uncertainty]`` entries, in file order (the order fixes
        which coordinate of the design each parameter takes).
    nominal : dict
        Nominal value of each parameter (the mean of a normal without ``mean``).
    n : int
        Number of rockets.
    rng : numpy.random.Generator
    sampler : {"random", "lhs", "sobol"}

    Returns
    -------
    dict of name -> ndarray, shape (n,)
        Values in the unit of each name.
    """
    u = unit_design(sampler, n, len(distributions), rng)
    return {d.name: inverse_cdf(d, nominal[d.name], u[:, j])
            for j, d in enumerate(distributions)}


def physically_valid(params: dict[str, np.ndarray], n: int) -> np.ndarray:
    """True for rockets whose every drawn value lies within its physical bounds
    (:func:`~dispersion.config.physical_bounds`)."""
    ok = np.ones(n, bool)
    for name, values in params.items():
        low, high, closed = physical_bounds(name)
        values = np.asarray(values)
        above = values >= low if closed else values > low
        ok &= np.isfinite(values) & above & (values <= high)
    return ok
