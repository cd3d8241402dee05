"""Landing zones (dispersion.stats.zones) against known truth (issue 21, item 5).

Three known densities in metres: one Gaussian (anisotropic, rotated), a mixture of two
well-separated Gaussians of unequal weights, and a banana (a Gaussian bent along a circular
arc: theta ~ N(0, 0.5 rad), r ~ N(R, sigma_r), point (r sin theta, r cos theta)).

True coverage of a zone, the known density's mass over the zone's published polygons
(``polygons_enu_m``), is integrated by Green's theorem, exactly up to a one-dimensional
quadrature: the mass of a region is the line integral of F dy round its boundary with
dF/dx = f. For a Gaussian, in its whitened coordinates (a linear map takes the polygon's
straight edges to straight edges), F = Phi(x) phi(y); for the banana, in the (theta, r) plane,
where its density is a product of two normals (the 1/r Jacobian of the density in metres
cancels the r of dA = r dr dtheta), G = Phi(theta / s_theta) phi_r(r) and the mass is the
integral of G dr along the image of each edge. Each edge gets 8 Gauss-Legendre nodes; the
error is below 1e-9 (16 nodes agree), and :func:`test_mass_quadrature_matches_monte_carlo`
checks it against 10^6 fresh draws and shapely.contains_xy (agreement within 4 binomial sigma,
about 2e-3 at p = 0.5). The true highest-density region's area is pi chi2_2(p) sqrt(det Sigma)
for the Gaussian and, for the mixture and the banana, from the density on a 1500 x 1500 grid
(sorted, the level holding mass p, the cells above it: within 2e-5 of the closed form on the
Gaussian, and of a 1200-cell grid on the others).
"""

import functools
import math

import numpy as np
import pytest
import shapely
from scipy import fft as sp_fft
from scipy import special
from scipy import stats as sps

from dispersion import boundary as range_boundary
from dispersion import rundir
from dispersion.stats import clouds, summary, zones

from conftest_post import make_run

P = zones.ZONE_P
N = 2000  # landings per repetition: ~1000 calibrate, rank k = 5 at p = 0.99
REPS = 12  # seeded repetitions per density (0.7-1.1 s each here: the cross-validated, adaptive fit)
# Failures (true coverage < p) allowed. With the method's confidence >= 0.95 a repetition fails
# with probability <= 0.05, independently (fresh seeds). Per (density, p), 12 repetitions:
# P(more than 4 fail) <= 1.8e-4, <= 0.22 % over the 12 cells (union bound). Pooled over the three
# densities, 36 per p: P(more than 7 fail) <= 3.3e-4, <= 0.13 % over the four levels; the median
# rank (confidence 0.5, the deliberately wrong method) fails each with probability 1/2 and passes
# the pooled count with probability 1.6e-4 per level. Over 40 repetitions (2026-12-20) the
# method failed 4, 4, 0, 1 (gaussian, p = 0.5 .. 0.99), 1, 4, 0, 1 (mixture), 3, 4, 5, 4
# (banana): 31 of 480, 6.5 % (the levels of one repetition are not independent); the median
# rank 18-24 of each 40.
MAX_FAILURES_CELL = 4
MAX_FAILURES_POOLED = 7
_GL_T, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_T, _GL_W = 0.5 * (_GL_T + 1.0), 0.5 * _GL_W  # on [0, 1]


def _rings(geom):
    """Rings of a (Multi)Polygon as closed (k, 2) arrays, oriented for Green's theorem: outer
    rings anticlockwise, holes clockwise."""
    out = []
    for poly in shapely.get_parts(shapely.orient_polygons(geom)):
        out.append(np.asarray(poly.exterior.coords))
        out.extend(np.asarray(r.coords) for r in poly.interiors)
    return out


def _edge_nodes(ring):
    """Gauss-Legendre nodes on each edge of a closed ring: points (e, 8, 2), d/dt (e, 1, 2)."""
    a, b = ring[:-1, None, :], ring[1:, None, :]
    return a + _GL_T[None, :, None] * (b - a), b - a


class Gaussian:
    """N(mean, Sigma) with axes sd_major, sd_minor, the major at azimuth_deg (cw from north)."""

    def __init__(self, mean, sd_major, sd_minor, azimuth_deg):
        th = math.radians(azimuth_deg)
        axes = np.array([[math.sin(th), math.cos(th)], [math.cos(th), -math.sin(th)]]).T
        self.mean = np.asarray(mean, float)
        self.sd = (sd_major, sd_minor)
        self.cov = axes @ np.diag([sd_major**2, sd_minor**2]) @ axes.T
        self.chol = np.linalg.cholesky(self.cov)
        self.inv_chol = np.linalg.inv(self.chol)  # positive determinant: keeps orientation

    def sample(self, rng, n):
        x = self.mean + rng.standard_normal((n, 2)) @ self.chol.T
        return x[:, 0], x[:, 1]

    def density(self, e, n):
        z = np.stack([e - self.mean[0], n - self.mean[1]], -1) @ self.inv_chol.T
        return np.exp(-0.5 * np.sum(z * z, -1)) / (2 * math.pi * np.prod(self.sd))

    def mass(self, geom):
        total = 0.0
        for ring in _rings(geom):
            z = (ring - self.mean) @ self.inv_chol.T
            pts, d = _edge_nodes(z)
            f = special.ndtr(pts[..., 0]) * np.exp(-0.5 * pts[..., 1] ** 2) / math.sqrt(2 * math.pi)
            total += float(np.sum(d[:, 0, 1] * (f @ _GL_W)))
        return total

    def hdr_area(self, p):
        return math.pi * -2.0 * math.log1p(-p) * self.sd[0] * self.sd[1]


class Mixture:
    """Weighted Gaussians."""

    def __init__(self, weights, parts):
        self.w = np.asarray(weights, float) / np.sum(weights)
        self.parts = parts

    def sample(self, rng, n):
        which = rng.choice(len(self.parts), size=n, p=self.w)
        e, nn = np.empty(n), np.empty(n)
        for j, g in enumerate(self.parts):
            m = which == j
            e[m], nn[m] = g.sample(rng, int(m.sum()))
        return e, nn

    def density(self, e, n):
        return sum(w * g.density(e, n) for w, g in zip(self.w, self.parts))

    def mass(self, geom):
        return sum(w * g.mass(geom) for w, g in zip(self.w, self.parts))

    def hdr_area(self, p):
        return _grid_hdr_area(self, p)


class Banana:
    """theta ~ N(0, sd_theta), r ~ N(radius, sd_r); the point (r sin theta, r cos theta)."""

    def __init__(self, radius, sd_r, sd_theta):
        self.radius, self.sd_r, self.sd_theta = radius, sd_r, sd_theta

    def sample(self, rng, n):
        th = self.sd_theta * rng.standard_normal(n)
        r = self.radius + self.sd_r * rng.standard_normal(n)
        return r * np.sin(th), r * np.cos(th)

    def density(self, e, n):
        r = np.hypot(e, n)
        return (sps.norm.pdf(np.arctan2(e, n), 0.0, self.sd_theta)
                * sps.norm.pdf(r, self.radius, self.sd_r) / r)

    def mass(self, geom):
        total = 0.0
        for ring in _rings(geom):
            # the (theta, r) map is smooth on the zone: away from the pad and the cut at
            # theta = +-pi (the negative north axis)
            assert np.min(np.hypot(ring[:, 0], ring[:, 1])) > 0.5 * self.radius
            assert not np.any((ring[:, 1] < 0) & (np.abs(ring[:, 0]) < 0.5 * self.radius))
            pts, d = _edge_nodes(ring)
            x, y = pts[..., 0], pts[..., 1]
            r = np.hypot(x, y)
            dr = (x * d[..., 0] + y * d[..., 1]) / r
            g = (special.ndtr(np.arctan2(x, y) / self.sd_theta)
                 * sps.norm.pdf(r, self.radius, self.sd_r))
            total += float(np.sum((g * dr) @ _GL_W))
        return total

    def hdr_area(self, p):
        return _grid_hdr_area(self, p)


def _grid_hdr_area(truth, p):
    return _grid_hdr_areas(truth)[p]


@functools.lru_cache(maxsize=None)
def _grid_hdr_areas(truth, cells=1500):
    """{p: area of {f >= level} holding mass p}, from f on a grid over the range of 4e5 draws
    widened by 30 % on each side (the mass outside < 1e-3)."""
    e, n = truth.sample(np.random.default_rng(0), 400_000)
    pad = 0.3 * max(np.ptp(e), np.ptp(n))
    ge = np.linspace(e.min() - pad, e.max() + pad, cells)
    gn = np.linspace(n.min() - pad, n.max() + pad, cells)
    da = (ge[1] - ge[0]) * (gn[1] - gn[0])
    f = np.sort(truth.density(*np.meshgrid(ge, gn)).ravel())[::-1]
    mass = np.cumsum(f) * da
    assert abs(mass[-1] - 1.0) < 1e-3, mass[-1]
    return {p: float(np.searchsorted(mass, p * mass[-1]) + 1) * da for p in P}


TRUTHS = {
    "gaussian": Gaussian((800.0, -400.0), 300.0, 80.0, 30.0),
    "mixture": Mixture((0.65, 0.35), (Gaussian((-1500.0, 0.0), 250.0, 120.0, 60.0),
                                      Gaussian((1500.0, 600.0), 150.0, 100.0, 0.0))),
    "banana": Banana(2000.0, 80.0, 0.5),
}
SEEDS = {"gaussian": 1000, "mixture": 2000, "banana": 3000}


@functools.lru_cache(maxsize=None)
def _reps(name):
    """REPS seeded clouds of N points of one density, each with its zones {p: zone} and the
    same zones at the median rank ("wrong"): zone_list run again with confidence 0.5 on the same
    density grid and calibration half, the deliberately wrong method."""
    truth = TRUTHS[name]
    out = []
    real = zones.zone_list
    for i in range(REPS):
        e, n = truth.sample(np.random.default_rng(SEEDS[name] + i), N)
        wrong = []

        def spy(grid, w, calib, scores, *rest, _wrong=wrong):
            _wrong.append(real(grid, w, calib, scores, *rest[:3], 0.5)[0])
            return real(grid, w, calib, scores, *rest)

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(zones, "zone_list", spy)
            zl, unavailable, method = zones.zones_from_points(e, n)
        assert not unavailable and len(wrong) == 1
        out.append({"east": e, "north": n, "method": method,
                    "zones": {z["p"]: z for z in zl}, "wrong": {z["p"]: z for z in wrong[0]}})
    return out


def _coverage(truth, zone):
    """The true density's mass over the zone (Green's theorem, module docstring)."""
    return truth.mass(zones.zone_geometry(zone))


def _failures(name, key):
    """{p: repetitions whose zone (``key`` "zones" or "wrong") holds less than p}."""
    truth = TRUTHS[name]
    return {p: sum(_coverage(truth, r[key][p]) < p for r in _reps(name)) for p in P}


# ---------------------------------------------------------------------------------------------
# the truth itself


def test_gaussian_mass_of_its_own_ellipse_is_p():
    g = TRUTHS["gaussian"]
    t = np.linspace(0.0, 2.0 * math.pi, 4001)
    for p in P:
        k = math.sqrt(-2.0 * math.log1p(-p))
        ring = g.mean + np.column_stack([k * np.cos(t), k * np.sin(t)]) @ g.chol.T
        assert g.mass(shapely.Polygon(ring)) == pytest.approx(p, abs=1e-6)  # 4000-gon: 2e-7
        # a hole: the ring minus a smaller copy of itself
        inner = g.mean + 0.5 * (ring - g.mean)
        holed = shapely.Polygon(ring, [inner[::-1]])
        assert g.mass(holed) == pytest.approx(p - (1 - math.exp(-k * k / 8)), abs=1e-6)


def test_banana_mass_of_a_polar_box():
    b = TRUTHS["banana"]
    th = np.linspace(-0.3, 0.7, 2001)
    r1, r2 = 1950.0, 2100.0
    ring = np.vstack([np.column_stack([r2 * np.sin(th), r2 * np.cos(th)]),
                      np.column_stack([r1 * np.sin(th[::-1]), r1 * np.cos(th[::-1])])])
    exact = ((special.ndtr(0.7 / 0.5) - special.ndtr(-0.3 / 0.5))
             * (special.ndtr((r2 - 2000.0) / 80.0) - special.ndtr((r1 - 2000.0) / 80.0)))
    assert b.mass(shapely.Polygon(ring)) == pytest.approx(exact, abs=1e-6)


@pytest.mark.parametrize("name", sorted(TRUTHS))
def test_mass_quadrature_matches_monte_carlo(name):
    # 10^6 fresh draws and shapely.contains_xy on the first repetition's zones: binomial sigma
    # sqrt(c (1 - c) / 1e6) <= 5e-4; 4.5 sigma over the 12 comparisons (false alarm 8e-5).
    truth = TRUTHS[name]
    e, n = truth.sample(np.random.default_rng(77), 1_000_000)
    for p, zone in _reps(name)[0]["zones"].items():
        geom = zones.zone_geometry(zone)
        c = truth.mass(geom)
        mc = float(np.mean(shapely.contains_xy(geom, e, n)))
        assert abs(mc - c) < 4.5 * math.sqrt(c * (1 - c) / e.size), (p, mc, c)


def test_hdr_area_of_the_grid_matches_the_gaussian_closed_form():
    g = TRUTHS["gaussian"]
    for p in P:
        assert _grid_hdr_area(g, p) == pytest.approx(g.hdr_area(p), rel=1e-3)


# ---------------------------------------------------------------------------------------------
# coverage


@pytest.mark.parametrize("name", sorted(TRUTHS))
def test_true_coverage_at_least_p_per_density(name):
    fails = _failures(name, "zones")
    assert all(f <= MAX_FAILURES_CELL for f in fails.values()), fails


def test_true_coverage_at_least_p_pooled_and_the_wrong_method_fails():
    for key, ok in (("zones", True), ("wrong", False)):
        pooled = {p: 0 for p in P}
        for name in TRUTHS:
            for p, f in _failures(name, key).items():
                pooled[p] += f
        passed = {p: f <= MAX_FAILURES_POOLED for p, f in pooled.items()}
        if ok:
            assert all(passed.values()), pooled
        else:  # the median rank holds p only about half the time: the test catches it
            assert not any(passed.values()), pooled


def test_wrong_method_really_is_the_median_rank():
    for r in _reps("gaussian")[:3]:
        for p in P:
            z, w = r["zones"][p], r["wrong"][p]
            m = z["n_calibrate"]
            assert w["rank"] == zones.wilks_rank(m, p, 0.5)[0] > z["rank"]
            assert w["area_m2"] < z["area_m2"]


# ---------------------------------------------------------------------------------------------
# area

# The zone's area over the true highest-density region's, measured over 40 repetitions
# (2026-12-20; the test's 12 are the first of them), min / median / max:
#            p = 0.50            0.90                0.95                0.99
# gaussian   0.98 / 1.09 / 1.17  0.98 / 1.08 / 1.21  1.03 / 1.08 / 1.24  0.99 / 1.15 / 1.45
# mixture    1.04 / 1.16 / 1.25  1.03 / 1.15 / 1.28  1.07 / 1.19 / 1.42  1.15 / 1.43 / 2.00
# banana     0.99 / 1.11 / 1.19  1.03 / 1.14 / 1.26  1.04 / 1.24 / 1.49  1.32 / 1.94 / 3.50
# The bounds below are those with a margin. The banana's 99 % zone is the method's weak spot:
# one whitening for the whole arc and kernels round in it blur the thin arc's tails (and leave
# an island or two at its tips), where the true region is a narrow band.
AREA_MAX = {
    "gaussian": {0.5: 1.35, 0.9: 1.35, 0.95: 1.4, 0.99: 1.7},
    "mixture": {0.5: 1.4, 0.9: 1.45, 0.95: 1.6, 0.99: 2.3},
    "banana": {0.5: 1.35, 0.9: 1.45, 0.95: 1.7, 0.99: 4.0},
}
AREA_MIN = 0.9  # a zone much smaller than the true region cannot hold p


@pytest.mark.parametrize("name", sorted(TRUTHS))
def test_area_against_the_true_highest_density_region(name):
    truth = TRUTHS[name]
    for p in P:
        ratio = np.array([r["zones"][p]["area_m2"] for r in _reps(name)]) / truth.hdr_area(p)
        assert ratio.min() >= AREA_MIN and ratio.max() <= AREA_MAX[name][p], (p, ratio)


def _ellipse_area(east, north, p):
    (el,) = [x for x in clouds.cloud_ellipses(east, north, {})["ellipses"] if x["p"] == p]
    return math.pi * el["semi_major_m"] * el["semi_minor_m"]


def test_gaussian_zone_is_one_polygon_close_to_the_ellipse():
    # 99 % zone over the same points' 99 % ellipse, 40 repetitions: 1.06 / 1.20 / 1.37
    # (min / median / max): the tolerance premium of k = 5 of ~1000 calibration landings (the
    # ellipse holds exactly 99 % of its own points) and the kernel's blur.
    ratios = []
    for r in _reps("gaussian"):
        assert all(z["polygon_count"] == 1 for z in r["zones"].values())
        assert all(not any(h) for h in (z["holes_enu_m"] for z in r["zones"].values()))
        ratios.append(r["zones"][0.99]["area_m2"] / _ellipse_area(r["east"], r["north"], 0.99))
    assert 1.0 <= min(ratios) and max(ratios) <= 1.5, ratios
    assert 1.1 <= np.median(ratios) <= 1.3, ratios


def test_mixture_zone_has_one_island_per_cluster_and_beats_the_ellipse():
    # The 90 % zone over the 90 % ellipse, 40 repetitions: 0.26 / 0.29 / 0.32. Its two largest
    # polygons hold one cluster each; in 20 of 40 repetitions it is exactly two polygons, the
    # others add one small island (at most 2.4 % of the area, 0.5 % of the mass).
    truth = TRUTHS["mixture"]
    exactly_two = 0
    for r in _reps("mixture"):
        zone = r["zones"][0.9]
        parts = sorted(shapely.get_parts(zones.zone_geometry(zone)), key=lambda g: -g.area)
        for g in truth.parts:
            assert sum(q.contains(shapely.Point(*g.mean)) for q in parts[:2]) == 1
        assert sum(q.area for q in parts[2:]) <= 0.05 * zone["area_m2"]
        exactly_two += zone["polygon_count"] == 2
        assert zone["area_m2"] <= 0.4 * _ellipse_area(r["east"], r["north"], 0.9)
    assert exactly_two >= REPS // 4  # 20 of 40 measured


# ---------------------------------------------------------------------------------------------
# out of sample


@pytest.mark.parametrize("name", sorted(TRUTHS))
def test_out_of_sample_containment(name):
    # The second repetition's N points in the first one's zones. Given the zone's coverage C the
    # count is Binomial(N, C), and C ~ Beta(m - k + 1, k) (the module's statement), so the count
    # is beta-binomial: below its 1e-3 quantile with probability 1e-3 (4 levels x 3 densities:
    # false alarm <= 1.2 %).
    first, second = _reps(name)[:2]
    for p, zone in first["zones"].items():
        inside = int(np.sum(shapely.contains_xy(zones.zone_geometry(zone), second["east"],
                                                second["north"])))
        m, k = zone["n_calibrate"], zone["rank"]
        assert inside >= sps.betabinom.ppf(1e-3, N, m - k + 1, k), (p, inside / N)


# ---------------------------------------------------------------------------------------------
# edge cases


def test_too_few_landings_for_the_99_percent_zone():
    e, n = TRUTHS["gaussian"].sample(np.random.default_rng(5), 400)
    zl, unavailable, method = zones.zones_from_points(e, n)
    assert method["n_calibrate"] < zones.min_calibration(0.99) == 299
    assert [z["p"] for z in zl] == [0.5, 0.9, 0.95]
    (u,) = unavailable
    assert u["p"] == 0.99 and "too few landings" in u["note"] and "299" in u["note"]


def test_degenerate_cloud_has_no_zones():
    t = np.linspace(0.0, 1.0, 500)
    for e, n in ((100.0 + 300.0 * t, -50.0 + 120.0 * t), (np.full(500, 7.0), np.full(500, 3.0))):
        zl, unavailable, method = zones.zones_from_points(e, n)
        assert zl == [] and method is None
        assert [u["p"] for u in unavailable] == list(P)
        assert all("line or at one point" in u["note"] for u in unavailable)
    zl, unavailable, method = zones.zones_from_points([1.0, 2.0], [3.0, 5.0])
    assert zl == [] and method is None and len(unavailable) == len(P)


@pytest.mark.parametrize("m, p", [(5, 0.5), (40, 0.9), (299, 0.99), (1000, 0.95),
                                  (1000, 0.99), (2500, 0.99), (13, 0.5)])
def test_wilks_rank_against_brute_force_binomial(m, p):
    # P(coverage >= p) for rank k is P(Binomial(m, 1 - p) >= k): the largest k where that is
    # >= 0.95, found by walking k up
    conf = sps.binom.sf(np.arange(m), m, 1 - p)  # conf[k - 1]: rank k
    best = max((k for k in range(1, m + 1) if conf[k - 1] >= 0.95), default=0)
    k, achieved = zones.wilks_rank(m, p)
    assert k == best and k > 0
    assert achieved == pytest.approx(conf[k - 1], rel=1e-9)
    if k < m:
        assert conf[k] < 0.95


def test_min_calibration():
    assert zones.min_calibration(0.99) == 299
    assert zones.min_calibration(0.5) == 5
    for p in P:
        m = zones.min_calibration(p)
        assert zones.wilks_rank(m, p)[0] == 1 and zones.wilks_rank(m - 1, p) == (0, None)


def test_build_half_is_half_and_deterministic():
    sid = np.arange(200_000)
    half = zones.build_half(sid)
    assert abs(half.mean() - 0.5) < 4 * 0.5 / math.sqrt(sid.size)
    assert np.array_equal(half, zones.build_half(sid.copy()))
    perm = np.random.default_rng(1).permutation(sid.size)
    assert np.array_equal(zones.build_half(sid[perm]), half[perm])  # per rocket, not per order
    for stride in (2, 8, 1024):  # a design's structured ids are split evenly too
        sub = zones.build_half(sid[::stride])
        assert abs(sub.mean() - 0.5) < 4 * 0.5 / math.sqrt(sub.size)
    # no run of the design's order in one half: neighbours agree half the time
    assert abs(np.mean(half[1:] == half[:-1]) - 0.5) < 4 * 0.5 / math.sqrt(sid.size)


# ---------------------------------------------------------------------------------------------
# the density grid's arithmetic, made cheaper without changing its numbers (issue 22, item 3)


def _binned_grid(cells=32, n=400, seed=5):
    u = np.random.default_rng(seed).normal(size=(n, 2))
    grid = zones.DensityGrid(float(np.max(np.hypot(u[:, 0], u[:, 1]))), n, cells)
    grid.add(u)
    return grid


def test_lscv_is_the_sum_over_every_pair_of_bins():
    """S(h) of the cross-validation score, summed pair by pair of bins in space: the Gaussian of
    variance h^2 between their nodes, weighted by both counts (the padded grid is twice the
    data's, so no pair wraps round; the sampled kernel's aliasing, exp(-pi^2 h^2 / (2 d^2)) of
    the spectrum at its highest frequency, is below e^-44 at h >= 3 cells)."""
    grid = _binned_grid()
    iy, ix = np.nonzero(grid.counts)
    w = grid.counts[iy, ix]
    r2 = ((ix[:, None] - ix[None, :]) ** 2 + (iy[:, None] - iy[None, :]) ** 2) * grid.d**2

    def s(h):
        return float(w @ (np.exp(-r2 / (2 * h * h)) / (2 * math.pi * h * h)) @ w)

    n = grid.n
    hs = np.array([3.0, 4.0, 6.0]) * grid.d
    self_pairs = [grid.self_terms @ (np.exp(-np.array([0.0, 1.0, 2.0]) * grid.d**2 / (2 * h * h))
                                     / (2 * math.pi * h * h)) for h in hs]
    want = [s(math.sqrt(2.0) * h) / n**2 - 2.0 * (s(h) - d) / (n * (n - 1))
            for h, d in zip(hs, self_pairs)]
    assert grid.lscv(hs) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("cells", [32, 37])
def test_the_grids_transforms_are_scipys_bit_for_bit(cells):
    """The forward transform skips the rows that are all zero and the inverse the rows it
    crops, yet both give scipy.fft.rfft2's and irfft2's numbers exactly (a power of two or
    not), and the transfer function mirrored over -f_y is the one computed everywhere."""
    rng = np.random.default_rng(3)
    a = np.zeros((cells, cells))
    a[5:19, 2:30] = rng.random((14, 28)) * (rng.random((14, 28)) < 0.4)
    m = 2 * cells
    spec = zones._rfft2_padded(a, m)
    assert np.array_equal(spec, sp_fft.rfft2(a, s=(m, m)))
    assert np.array_equal(zones._rfft2_padded(np.zeros_like(a), m), np.zeros_like(spec))
    product = spec * rng.random(spec.shape)
    assert np.array_equal(zones._irfft2_cropped(product, m, cells),
                          sp_fft.irfft2(product, s=(m, m))[:cells, :cells])
    grid = _binned_grid(cells)
    _, f2 = grid._spectrum()
    h = 2.5 * grid.d
    assert np.array_equal(grid._transfer(f2, h),
                          np.exp(-2.0 * math.pi**2 * h * h * f2) / (grid.d * grid.d))


# ---------------------------------------------------------------------------------------------
# streamed over a run's parts against in memory


def _streamed_and_in_memory(tmp_path, n):
    e, nn = TRUTHS["mixture"].sample(np.random.default_rng(11), n)
    run = make_run(tmp_path, n=n, scenarios=("main",), landings={"main": (e, nn)},
                   chunk_size=700)
    site = rundir.load_manifest(run)["site"]["config"]
    bpoly = range_boundary.polygon(clouds.boundary_enu(site))
    streamed = summary.summarize(run)["landing"]["main"]
    memory, unavailable, method = zones.zones_from_points(e, nn, site, np.arange(n), bpoly)
    return streamed, memory, unavailable, method


def _assert_same_zones(streamed, memory, unavailable, method):
    assert [z["p"] for z in streamed["zones"]] == [z["p"] for z in memory]
    assert streamed["zones_unavailable"] == unavailable
    for a, b in zip(streamed["zones"], memory):
        assert a["area_m2"] == pytest.approx(b["area_m2"], rel=1e-6)
        assert a["boundary_margin_m"] == pytest.approx(b["boundary_margin_m"], rel=1e-6)
        for key in ("rank", "n_calibrate", "polygon_count", "containment_in_sample"):
            assert a[key] == b[key], key
    assert streamed["zones_method"]["bandwidth_h"] == pytest.approx(method["bandwidth_h"],
                                                                    rel=1e-9)


def test_streamed_zones_equal_in_memory(tmp_path):
    """Both paths are CloudZones fed the same landings (whole, or part by part), whatever the
    split's sizes: 3000 rockets put 1512 in the build half, 3570 exactly half."""
    assert int(zones.build_half(np.arange(3000)).sum()) == 1512
    for n in (3000, 3570):
        _assert_same_zones(*_streamed_and_in_memory(tmp_path / str(n), n))
