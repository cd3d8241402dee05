"""Landing zones that follow the cloud: highest-density regions with a distribution-free
tolerance statement (issue 21).

What a zone is
--------------
The zone at level p is the region where a kernel estimate of the landing density is at least a
threshold, the threshold chosen so that, with confidence gamma (0.95), the zone holds at least
the fraction p of *future* landings of the same configuration. It follows the cloud: a run over
weather members gives one island per cluster, a wind that turns with height a bent zone.

How it is built (split conformal / tolerance region)
----------------------------------------------------
1. The landings are split in two halves by a hash of ``sample_id`` (:func:`build_half`): the
   split does not follow the order of a Latin-hypercube or Sobol' design.
2. *Build half*: a Gaussian kernel density estimate f on a grid, in coordinates whitened by the
   cloud's sample covariance (u = Lambda^-1/2 V^T (x - mean)), with one bandwidth h in those
   coordinates, i.e. the kernel covariance h^2 S ("sphering", Wand & Jones, *JASA* 88 (1993)
   520). The estimate is binned (linear binning) and convolved by FFT (Wand, *J. Comput. Graph.
   Stat.* 3 (1994) 433). h minimises the least-squares cross-validation score (Rudemo, *Scand. J.
   Stat.* 9 (1982) 65; Bowman, *Biometrika* 71 (1984) 353), computed on the same bins, over
   [one grid cell, twice the normal-reference n^(-1/6)]: cross-validation follows the clusters
   of a clustered cloud where the normal-reference (Scott) rule, made for one Gaussian,
   over-smooths them. That estimate is then the pilot of an adaptive one (Abramson's
   square-root law, :meth:`DensityGrid.fit`): narrower kernels in the clusters, wider in the
   sparse fringe, where one bandwidth sized for the clusters leaves an island round every
   outlying landing.
3. *Calibration half* (m landings): each landing's score is f at its point (bilinear on the
   grid; 0 beyond it). With the scores sorted, s_(1) <= ... <= s_(m), the region
   {f >= s_(k)} holds a future landing with probability C = 1 - G(s_(k)), G the distribution of
   the score of a future landing; G(s_(k)) is the k-th order statistic of m uniforms, so
   C ~ Beta(m - k + 1, k) whatever the landing distribution and the estimate (Wilks, *Ann. Math.
   Stat.* 12 (1941) 91; the split construction of Lei, Robins & Wasserman, *JASA* 108 (2013)
   278). P(C >= p) = P(Binomial(m, 1 - p) >= k); the zone takes the largest k for which this is
   at least gamma (:func:`wilks_rank`). No k exists when p^m > 1 - gamma (m < 299 at p = 0.99,
   gamma = 0.95): then there is no zone, and the block says why.
4. The outline is the level line f = s_(k) traced on the grid (marching squares, contourpy),
   one or more polygons with holes (shapely), mapped back to metres east / north of the pad and
   to WGS84.

The statement holds for independent rockets (the ``random`` sampler) of the configuration
flown, as the Monte Carlo draws them; with ``lhs`` or ``sobol`` it is approximate. The
outline is the grid's: it differs from the exact level set by less than a grid cell
(``zones_method.cell_m``).
"""

import math

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from dispersion import boundary as range_boundary
from dispersion import geo, rundir
from dispersion.flight import SCENARIOS
from dispersion.stats.clouds import ok_points, pad_origin, principal_axes
from dispersion.stats.moments import Moments

__all__ = ["ZONE_P", "ZONE_CONFIDENCE", "GRID_CELLS", "build_half", "wilks_rank",
           "min_calibration", "Whitening", "DensityGrid", "zone_list", "zone_geometry",
           "CloudZones", "zones_from_points",
           "landing_zones"]


ZONE_P = (0.50, 0.90, 0.95, 0.99)
ZONE_CONFIDENCE = 0.95
#: Cells per side of the whitened grid (padded to twice that for the FFT), and fewer for a
#: cloud of fewer than :data:`FINE_GRID_FROM` build landings, whose bandwidth is wider (the
#: FFTs then cost a quarter)
GRID_CELLS = 512
COARSE_GRID_CELLS = 256
FINE_GRID_FROM = 5000
SMALL_GRID_CELLS = 128  # under SMALL_GRID_UNDER build landings
SMALL_GRID_UNDER = 800
#: Half-width of the grid in whitened units at most: landings farther than this many standard
#: deviations of the cloud from its mean score 0 and lie outside every zone
MAX_RADIUS = 12.0
#: Bandwidths tried by cross-validation (geometric grid)
N_BANDWIDTHS = 28


def build_half(sample_id):
    """True for the rockets whose landings build the density, False for those that calibrate
    it: one bit of a 64-bit mix of ``sample_id`` (splitmix64's finaliser, Steele, Lea & Flood,
    OOPSLA 2014), so the halves are a fair coin per rocket whatever the design's order."""
    z = np.asarray(sample_id).astype(np.uint64)
    with np.errstate(over="ignore"):
        z = (z + np.uint64(0x9E3779B97F4A7C15))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(63)) == 0


def wilks_rank(m, p, confidence=ZONE_CONFIDENCE):
    """Largest rank k (1-based) such that the region above the k-th smallest of m calibration
    scores holds at least p of future landings with the given confidence, and that confidence.

    P(coverage >= p) = P(Binomial(m, 1 - p) >= k) = I_{1-p}(k, m - k + 1) (regularised
    incomplete beta), decreasing in k. Returns (0, None) when even k = 1 falls short.
    """
    if m < 1:
        return 0, None
    from scipy import special  # delayed: as scipy.fft (:func:`_fft`), for a summary only

    k = np.arange(1, m + 1)
    conf = special.betainc(k, m - k + 1, 1.0 - p)
    good = np.flatnonzero(conf >= confidence)
    if good.size == 0:
        return 0, None
    i = int(good[-1])
    return i + 1, float(conf[i])


def min_calibration(p, confidence=ZONE_CONFIDENCE):
    """Fewest calibration landings for which a zone at p exists: p^m <= 1 - confidence."""
    return math.ceil(math.log(1.0 - confidence) / math.log(p) - 1e-12)


class Whitening:
    """The affine map from metres east / north to the cloud's whitened coordinates and back.

    ``ok`` is False for a degenerate cloud (fewer than 3 points or a zero principal axis: every
    landing on a line or at one point), which has no zones.
    """

    def __init__(self, mean, lam, vec, n):
        self.mean = np.asarray(mean, float)
        self.lam = np.asarray(lam, float)
        self.vec = np.asarray(vec, float)
        self.ok = bool(n >= 3 and self.lam[1] > 0.0)
        if self.ok:
            self.to_enu = self.vec * np.sqrt(self.lam)  # x - mean = to_enu @ u
            self.to_u = np.linalg.inv(self.to_enu)

    def u(self, east, north):
        """Whitened coordinates, shape (k, 2)."""
        d = np.column_stack([np.asarray(east, float) - self.mean[0],
                             np.asarray(north, float) - self.mean[1]])
        return d @ self.to_u.T

    def affine(self):
        """Shapely's affine parameters [a, b, d, e, xoff, yoff] for u -> (east, north)."""
        a = self.to_enu
        return [a[0, 0], a[0, 1], a[1, 0], a[1, 1], self.mean[0], self.mean[1]]


class DensityGrid:
    """A binned Gaussian kernel estimate on a square grid of whitened coordinates.

    Parameters
    ----------
    radius : float
        The grid spans [-R, R]^2 with R = radius + a margin of 3 largest bandwidths (radius
        clipped at :data:`MAX_RADIUS`). [whitened units]
    n_expected : int
        Points expected in the build half, for the bandwidth range.
    cells : int
        Cells per side.
    """

    def __init__(self, radius, n_expected, cells=GRID_CELLS):
        self.h_ref = max(n_expected, 2) ** (-1.0 / 6.0)  # normal reference, 2-D sphered
        self.h_max = 2.0 * self.h_ref
        r = min(float(radius), MAX_RADIUS) + 3.0 * self.h_max
        self.cells = int(cells)
        self.lo = -r
        self.d = 2.0 * r / (self.cells - 1)  # grid nodes at lo + i d, i = 0 .. cells - 1
        self.counts = np.zeros((self.cells, self.cells))  # [iy, ix], linear binning
        self.n = 0
        self.self_terms = np.zeros(3)  # sums of corner-weight products at 0, d, d sqrt 2
        self.h = None
        self.f = None
        self.adaptive = None

    def _cell(self, u):
        """Lower-left node index (ix, iy) and fractions (fx, fy); ``inside`` marks the points
        within the grid."""
        gx = (u[:, 0] - self.lo) / self.d
        gy = (u[:, 1] - self.lo) / self.d
        inside = (gx >= 0) & (gy >= 0) & (gx < self.cells - 1) & (gy < self.cells - 1)
        gx, gy = gx[inside], gy[inside]
        ix, iy = np.floor(gx).astype(np.intp), np.floor(gy).astype(np.intp)
        return inside, ix, iy, gx - ix, gy - iy

    def add(self, u):
        """Bin build-half points (k, 2) (linear binning; points beyond the grid are counted in
        n and carry no weight on it)."""
        self.n += u.shape[0]
        inside, ix, iy, fx, fy = self._cell(u)
        w = ((1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy)
        flat = self.counts.reshape(-1)
        c = self.cells
        for (dx, dy), wk in zip(((0, 0), (1, 0), (0, 1), (1, 1)), w):
            flat += np.bincount((iy + dy) * c + ix + dx, weights=wk, minlength=c * c)
        w00, w10, w01, w11 = w
        self.self_terms += (
            float(np.sum(w00**2 + w10**2 + w01**2 + w11**2)),
            float(2.0 * np.sum(w00 * w10 + w01 * w11 + w00 * w01 + w10 * w11)),
            float(2.0 * np.sum(w00 * w11 + w10 * w01)),
        )

    def _spectrum(self):
        m = 2 * self.cells
        spec = _rfft2_padded(self.counts, m)
        fy = np.fft.fftfreq(m, self.d)[:, None]
        fx = np.fft.rfftfreq(m, self.d)[None, :]
        return spec, fx * fx + fy * fy

    def _transfer(self, f2, h):
        """The Gaussian kernel's discrete transfer function (per unit area of a cell), on the
        (m, m // 2 + 1) spectrum's grid of squared frequencies ``f2``: computed on the rows of
        f_y >= 0 and the Nyquist row, and mirrored (f_y and -f_y are exact negatives)."""
        m = f2.shape[0]
        half = m // 2 + 1
        t = np.empty_like(f2)
        t[:half] = np.exp(-2.0 * math.pi**2 * h * h * f2[:half]) / (self.d * self.d)
        t[half:] = t[1:m - half + 1][::-1]
        return t

    def lscv(self, h_values, spec=None):
        """Least-squares cross-validation score of each bandwidth (binned, Parseval).

        LSCV(h) = int f^2 - 2/n sum_i f_-i(X_i) = S(h sqrt 2)/n^2 - 2 (S(h) - D(h))/(n (n-1)),
        S(h) = sum_ij K_h(X_i - X_j) on the bins, D(h) the binned self-pairs i = j. S(h) is the
        power spectrum P of the counts weighted by the kernel's transfer function, which is
        separable, exp(-2 pi^2 h^2 (f_x^2 + f_y^2)) = g_h(f_x) g_h(f_y): S(h) = g_h(f_y)^T P
        g_h(f_x), every bandwidth (and its sqrt 2 multiple) in one matrix product. The scores
        only choose the bandwidth (their rounding, ~1e-15 of them, is far below the gaps
        between the bandwidths tried).
        """
        if spec is None:
            spec = self._spectrum()
        c_hat, _ = spec
        m = 2 * self.cells
        power = c_hat.real**2 + c_hat.imag**2
        power[:, 1:-1] *= 2.0  # the rfft's half spectrum stands for both halves
        h = np.asarray(h_values, dtype=float)
        both = np.concatenate([h, math.sqrt(2.0) * h])[:, None]
        a = -2.0 * math.pi**2 * both * both
        gx = np.exp(a * np.fft.rfftfreq(m, self.d) ** 2)  # (2k, m // 2 + 1)
        gy = np.exp(a * np.fft.fftfreq(m, self.d) ** 2)  # (2k, m)
        s = np.einsum("ky,ky->k", gy, gx @ power.T) / (self.d * self.d * m * m)
        s1, s2 = s[:h.size], s[h.size:]
        n = max(self.n, 2)
        k = np.exp(-np.array([0.0, self.d**2, 2.0 * self.d**2])[None, :] / (2 * h[:, None]**2)) / (
            2 * math.pi * h[:, None]**2)
        diag = k @ self.self_terms
        return s2 / n**2 - 2.0 * (s1 - diag) / (n * (n - 1))

    def fit(self, h=None, adaptive=True):
        """Choose the bandwidth (cross-validation unless ``h`` is given) and smooth.

        With ``adaptive`` (the default) the fixed-bandwidth estimate is the pilot of Abramson's
        square-root law (*Ann. Stat.* 10 (1982) 1217; Silverman, *Density Estimation*, 1986,
        5.3): each point's bandwidth is h (f_pilot(X_i) / g)^(-1/2), g the geometric mean of
        the pilot over the points, so the kernels narrow in the dense clusters and widen in
        the sparse fringe, where one fixed h sized for the clusters leaves a spray of islands
        around single landings. On the grid the local factor is taken at each node, rounded
        to steps of a factor 1.4 (one FFT per step) and kept within [one cell, an eighth of
        the padded grid] (no wrap-around).
        """
        spec = self._spectrum()
        if h is None:
            hs = np.geomspace(self.d, self.h_max, N_BANDWIDTHS)
            score = self.lscv(hs, spec)
            h = float(hs[int(np.argmin(score))])
        self.h = float(h)
        c_hat, f2 = spec
        m = 2 * self.cells
        norm = max(self.n, 1) * self.d**2
        f = self._smooth(c_hat * self._transfer(f2, self.h))
        self.adaptive = None
        if adaptive:
            weights = self.counts[self.counts > 0]
            pilot = f[self.counts > 0] / norm
            if weights.size and np.all(pilot > 0):
                g = math.exp(float(weights @ np.log(pilot)) / float(weights.sum()))
                h_node = self.h * np.sqrt(g / np.maximum(f / norm, 1e-300))
                h_node = np.clip(h_node, self.d, m * self.d / 16.0)
                step = math.log(1.4)
                cls = np.rint(np.log(h_node / self.h) / step).astype(int)
                total = np.zeros_like(c_hat)
                used = np.unique(cls[self.counts > 0])
                for c in used:
                    part = np.where((cls == c) & (self.counts > 0), self.counts, 0.0)
                    hc = float(np.clip(self.h * math.exp(c * step), self.d, m * self.d / 16.0))
                    total += _rfft2_padded(part, m) * self._transfer(f2, hc)
                f = self._smooth(total)
                self.adaptive = {"rule": "Abramson square-root law, pilot the fixed-h estimate",
                                 "classes": int(used.size),
                                 "factor_min": float(math.exp(used.min() * step)),
                                 "factor_max": float(math.exp(used.max() * step))}
        self.f = np.clip(f / norm, 0.0, None)  # FFT rounding below zero far from the points
        return self

    def _smooth(self, product):
        """Counts per node smoothed: the inverse FFT of spectrum x transfer, cropped."""
        m = 2 * self.cells
        return _irfft2_cropped(product * self.d**2, m, self.cells)

    def score(self, u):
        """The density (per whitened unit area) at points (k, 2): bilinear; 0 beyond the grid."""
        out = np.zeros(u.shape[0])
        inside, ix, iy, fx, fy = self._cell(u)
        f = self.f
        out[inside] = ((1 - fx) * (1 - fy) * f[iy, ix] + fx * (1 - fy) * f[iy, ix + 1]
                       + (1 - fx) * fy * f[iy + 1, ix] + fx * fy * f[iy + 1, ix + 1])
        return out

    def region(self, level):
        """The region {f >= level} as a shapely (Multi)Polygon in whitened coordinates."""
        import contourpy  # delayed: the outlines alone use it (a summary, not `fly` or `check`)

        axis = self.lo + self.d * np.arange(self.cells)
        gen = contourpy.contour_generator(axis, axis, self.f, name="serial",
                                          fill_type=contourpy.FillType.OuterOffset)
        points, offsets = gen.filled(level, np.inf)
        polys = []
        for pts, offs in zip(points, offsets):
            rings = [pts[offs[i]:offs[i + 1]] for i in range(len(offs) - 1)]
            polys.append(shapely.Polygon(rings[0], rings[1:]))
        geom = shapely.MultiPolygon(polys) if polys else shapely.MultiPolygon()
        geom = shapely.make_valid(geom)
        # Fewer vertices, never less ground: Douglas-Peucker within a tenth of a cell cuts
        # inside convex bends, so the result is grown back by that much (arcs of 16 segments
        # per turn, inscribed, so grown by 1 / cos(pi/16) to cover them)
        tol = 0.1 * self.d
        geom = geom.simplify(tol, preserve_topology=True)
        return geom.buffer(tol / math.cos(math.pi / 16), quad_segs=4)


def _fft():
    """scipy.fft, imported by the first density fit: importing scipy.fft or scipy.special
    (scipy's array-API layer, which loads numpy.testing and numpy.f2py) costs a third of a
    second of start-up that ``fly``, ``check`` and ``--version`` never use."""
    from scipy import fft  # delayed: a third of a second of start-up, for a summary only

    return fft


def _rfft2_padded(a, m):
    """``scipy.fft.rfft2(a, s=(m, m))`` pass by pass, as scipy makes it (the rows' real
    transforms, then the columns'), with the rows' pass only over the band of rows of ``a``
    that are not all zero: the same numbers, in a third to a quarter of the time here (the
    zero padding and the empty rows of a sparse grid are most of the rows)."""
    fft = _fft()
    rows = np.flatnonzero(np.any(a != 0.0, axis=1))
    out = np.zeros((m, m // 2 + 1), dtype=complex)
    if rows.size:
        r0, r1 = int(rows[0]), int(rows[-1]) + 1
        out[r0:r1] = fft.rfft(a[r0:r1], n=m, axis=1)
    return fft.fft(out, axis=0, overwrite_x=True)


def _irfft2_cropped(spec, m, cells):
    """``scipy.fft.irfft2(spec, s=(m, m))[:cells, :cells]`` pass by pass, as scipy makes it
    (the columns' complex transforms, then the rows' real ones), with the rows' pass only over
    the ``cells`` rows kept, unscaled, and then the one factor 1 / m^2 scipy applies: the same
    numbers in about a third of the time here."""
    fft = _fft()
    cols = fft.ifft(spec, axis=0, norm="forward")[:cells]
    return fft.irfft(cols, n=m, axis=1, norm="forward")[:, :cells] * (1.0 / (m * m))


def _polygons(geom):
    """A (Multi)Polygon as a list of polygons, each a list of rings (outer first, then holes),
    each ring an (k, 2) array of [x, y] (closed: first == last), outer rings counterclockwise
    and holes clockwise in (x, y) = (east, north)."""
    parts = [orient(g, 1.0) for g in shapely.get_parts(geom)
             if isinstance(g, shapely.Polygon) and not g.is_empty]
    return [[np.asarray(p.exterior.coords)] + [np.asarray(r.coords) for r in p.interiors]
            for p in parts]


def zone_list(grid, whitening, calib_scores, all_scores, site_origin, bpoly=None,
              levels=ZONE_P, confidence=ZONE_CONFIDENCE, decimals=1):
    """``landing.S.zones`` and ``landing.S.zones_unavailable``.

    Parameters
    ----------
    grid : DensityGrid
        Fitted on the build half.
    whitening : Whitening
    calib_scores : ndarray, shape (m,)
        The calibration half's scores.
    all_scores : ndarray, shape (n,)
        Every landing's score (both halves), for the in-sample containment.
    site_origin : (lat0, lon0, h0)
        The pad, for the WGS84 outlines.
    bpoly : shapely.Polygon, optional
        The range boundary in the pad's plane, for ``boundary_margin_m``.

    Returns
    -------
    zones : list of dict
        One per level that has a zone (SPEC 3.4): p, confidence, area_m2 [m^2],
        containment_in_sample, calibration_containment, confidence_achieved, rank,
        n_calibrate, level_per_m2, polygon_count, boundary_margin_m [m],
        ``polygons_enu_m`` (each polygon's outer ring, a closed list of [east, north] [m]),
        ``holes_enu_m`` (per polygon, its holes' rings, usually none), ``polygons_deg`` and
        ``holes_deg`` (the same as [latitude, longitude] [deg], as the site's boundary_deg).
    unavailable : list of dict
        p, confidence and ``note`` (why not) for each level without a zone.
    """
    calib = np.sort(np.asarray(calib_scores))
    all_sorted = np.sort(np.asarray(all_scores))
    m = calib.size
    jac = math.sqrt(whitening.lam[0] * whitening.lam[1])  # m^2 per whitened unit area
    lat0, lon0, h0 = site_origin

    def deg(ring):
        la, lo, _ = geo.enu_to_geodetic(ring[:, 0], ring[:, 1], 0.0, lat0, lon0, h0)
        return np.column_stack([la, lo]).round(7).tolist()

    zones, unavailable = [], []
    for p in levels:
        k, achieved = wilks_rank(m, p, confidence)
        level = float(calib[k - 1]) if k else 0.0
        if k == 0:
            need = min_calibration(p, confidence)
            note = (f"too few landings for a zone holding {p:.0%} of future landings with "
                    f"{confidence:.0%} confidence: {m} calibrate it, at least {need} needed "
                    f"(about {2 * need} rockets)")
        elif not level > 0.0:
            note = ("the landings beyond the density grid (more than "
                    f"{MAX_RADIUS:.0f} standard deviations from the mean) are too many for a "
                    f"zone at {p:.0%}")
        else:
            note = None
        if note is not None:
            unavailable.append({"p": p, "confidence": confidence, "note": note})
            continue
        geom = shapely.affinity.affine_transform(grid.region(level), whitening.affine())
        polys = _polygons(geom)
        inside = all_sorted.size - int(np.searchsorted(all_sorted, level, side="left"))
        zones.append({
            "p": p,
            "confidence": confidence,
            "area_m2": float(geom.area),
            "containment_in_sample": inside / max(all_sorted.size, 1),
            "calibration_containment": (m - k + 1) / m,
            "confidence_achieved": achieved,
            "rank": k,
            "n_calibrate": int(m),
            "level_per_m2": level / jac,
            "polygon_count": len(polys),
            "boundary_margin_m": (range_boundary.shape_margin_m(bpoly, geom)
                                  if bpoly is not None else None),
            "polygons_enu_m": [rings[0].round(decimals).tolist() for rings in polys],
            "holes_enu_m": [[r.round(decimals).tolist() for r in rings[1:]] for rings in polys],
            "polygons_deg": [deg(rings[0]) for rings in polys],
            "holes_deg": [[deg(r) for r in rings[1:]] for rings in polys],
        })
    return zones, unavailable


def zone_geometry(zone, key="enu_m"):
    """A zone's polygons (``polygons_<key>`` with ``holes_<key>``) as a shapely MultiPolygon."""
    holes = zone.get(f"holes_{key}") or [[] for _ in zone[f"polygons_{key}"]]
    return shapely.MultiPolygon([shapely.Polygon(outer, h)
                                 for outer, h in zip(zone[f"polygons_{key}"], holes)])


def _method(grid, whitening, n_build, n_calibrate):
    """``landing.S.zones_method``: how the zones were made, with the bandwidth in metres."""
    sd = np.sqrt(whitening.lam)
    return {
        "density": "Gaussian kernel, covariance h^2 S (S the cloud's sample covariance), binned "
                   "on a grid and convolved by FFT",
        "bandwidth_rule": "least-squares cross-validation on the build half",
        "bandwidth_h": grid.h,
        "bandwidth_major_m": grid.h * float(sd[0]),
        "bandwidth_minor_m": grid.h * float(sd[1]),
        "bandwidth_normal_reference_h": grid.h_ref,
        "bandwidth_at_grid_limit": bool(grid.h <= grid.d * (1 + 1e-9)),
        "adaptive": grid.adaptive,
        "grid_cells": grid.cells,
        "cell_m": [grid.d * float(sd[0]), grid.d * float(sd[1])],
        "n_build": int(n_build),
        "n_calibrate": int(n_calibrate),
        "split": "by a hash of sample_id (splitmix64), half builds the density, half sets the "
                 "threshold",
        "tolerance": "Wilks: the zone holds at least p of future landings with the stated "
                     "confidence (independent rockets of this configuration)",
    }


def _no_zones(reason, levels=ZONE_P, confidence=ZONE_CONFIDENCE):
    """(zones, unavailable) of a cloud without any zone."""
    return [], [{"p": p, "confidence": confidence, "note": reason} for p in levels]


class CloudZones:
    """One cloud's zones, built in the passes of :data:`PASSES` over its landings, every pass
    seeing every ok landing with its ``sample_id`` (in memory at once, or part by part):

    1. ``moments``: the build half's mean and covariance (the whitening);
    2. ``radius``: the build half's largest whitened distance (the grid's extent);
    3. ``bin``: the build half binned, then the density fitted;
    4. ``score``: every landing's density (the calibration half's ranks; the in-sample share).

    Nothing but the build half shapes the density, so a calibration landing and a future one
    are alike to it: the exchangeability Wilks' statement rests on.
    """

    PASSES = ("moments", "radius", "bin", "score")

    def __init__(self, cells=None, h=None):
        self.cells, self.h = cells, h
        self.mo = Moments(2)
        self.n_all = 0
        self.r2 = 0.0
        self.w = self.grid = None
        self.calib, self.scores = [], []
        self.reason = None

    def feed(self, step, east, north, sample_id):
        """One block of landings (east, north [m], their sample ids) in pass ``step``."""
        if self.reason is not None:
            return
        half = build_half(sample_id)
        if step == "moments":
            self.n_all += east.size
            self.mo.add(np.column_stack([east[half], north[half]]))
            return
        u = self.w.u(east, north)
        if step == "radius":
            if half.any():
                self.r2 = max(self.r2, float(np.max(np.sum(u[half] ** 2, axis=1))))
        elif step == "bin":
            self.grid.add(u[half])
        else:
            # float32: 4 bytes a landing (a monotone rounding keeps the ranks Wilks needs;
            # the level line moves by 6e-8 of the density, inside the outline's margin)
            sc = self.grid.score(u).astype(np.float32)
            self.calib.append(sc[~half])
            self.scores.append(sc)

    def end(self, step):
        """Close pass ``step``: set up what the next one needs."""
        if self.reason is not None:
            return
        if step == "moments":
            if self.n_all < 3 or self.mo.n < 3:
                self.reason = "fewer than 3 landings"
                return
            lam, vec = principal_axes(self.mo.cov())
            self.w = Whitening(self.mo.mean, lam, vec, self.mo.n)
            if not self.w.ok:
                self.reason = "the landings lie on a line or at one point"
        elif step == "radius":
            cells = self.cells or (GRID_CELLS if self.mo.n >= FINE_GRID_FROM
                                   else COARSE_GRID_CELLS if self.mo.n >= SMALL_GRID_UNDER
                                   else SMALL_GRID_CELLS)
            self.grid = DensityGrid(math.sqrt(self.r2), self.mo.n, cells)
        elif step == "bin":
            self.grid.fit(self.h)

    def result(self, site_origin, bpoly=None, levels=ZONE_P, confidence=ZONE_CONFIDENCE):
        """(zones, unavailable, method) as :func:`zone_list` (method None without zones)."""
        if self.n_all == 0:
            return [], [], None
        if self.reason is not None:
            return (*_no_zones(self.reason, levels, confidence), None)
        calib, scores = np.concatenate(self.calib), np.concatenate(self.scores)
        self.calib, self.scores = [], []
        zones, unavailable = zone_list(self.grid, self.w, calib, scores, site_origin, bpoly,
                                       levels, confidence)
        return zones, unavailable, _method(self.grid, self.w, self.grid.n, calib.size)


def zones_from_points(east, north, site_config=None, sample_id=None, bpoly=None,
                      levels=ZONE_P, confidence=ZONE_CONFIDENCE, cells=None, h=None):
    """The zones of a cloud held in memory (tests, small callers): :class:`CloudZones` fed
    the whole cloud at once; returns (zones, unavailable, method) as :func:`zone_list`
    (method None without zones).

    ``sample_id`` defaults to 0 .. n-1 (the split's hash); ``h`` fixes the bandwidth in
    whitened units instead of cross-validating it.
    """
    east = np.asarray(east, float)
    north = np.asarray(north, float)
    sid = np.arange(east.size) if sample_id is None else np.asarray(sample_id)
    cloud = CloudZones(cells, h)
    for step in CloudZones.PASSES:
        cloud.feed(step, east, north, sid)
        cloud.end(step)
    if cloud.n_all == 0:
        return (*_no_zones("no landings", levels, confidence), None)
    return cloud.result(pad_origin(site_config or {}), bpoly, levels, confidence)


def landing_zones(run_dir, site_config, bpoly=None, scenarios=SCENARIOS):
    """The zones of every landing scenario of a run, streamed over its parts
    (:class:`CloudZones`: four passes), holding a score per landing, never the landings.

    Returns
    -------
    dict
        {scenario: {"zones": [...], "zones_unavailable": [...], "zones_method": {...} or
        None}} (empty lists for a scenario without an ok landing).
    """
    clouds = {s: CloudZones() for s in scenarios}
    cols = (["status", "sample_id"] + [f"landing_{s}_status" for s in scenarios]
            + [f"landing_{s}_{q}_m" for s in scenarios for q in ("east", "north")])
    for step in CloudZones.PASSES:
        live = {s: c for s, c in clouds.items() if c.reason is None}
        if not live:
            break
        row = 0
        for b in rundir.iter_batches(run_dir, cols):
            sid = b["sample_id"]
            if not np.issubdtype(np.asarray(sid).dtype, np.integer):
                sid = np.arange(row, row + sid.size)  # a run written without sample_id
            row += sid.size
            for s, cloud in live.items():
                ce, cn = f"landing_{s}_east_m", f"landing_{s}_north_m"
                m = ok_points(b, ce, cn)
                cloud.feed(step, b[ce][m], b[cn][m], sid[m])
        for cloud in live.values():
            cloud.end(step)
    origin = pad_origin(site_config)
    out = {}
    for s, cloud in clouds.items():
        zones, unavailable, method = cloud.result(origin, bpoly)
        out[s] = {"zones": zones, "zones_unavailable": unavailable, "zones_method": method}
    return out
