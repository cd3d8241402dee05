"""Run statistics: apogee distribution, containment ellipses, range-boundary probability.

`summarize(run_dir)` reads the run's Parquet dataset (``samples/part-*.parquet``) file by file and
batch by batch, reading only the columns it needs, so a run larger than memory works: means and
covariances are accumulated by the pairwise update of Chan, Golub & LeVeque (1979), then a second
pass computes each rocket's Mahalanobis distance. What is held in memory is at most a few floats per
rocket (apogee altitude, distance from the pad, Mahalanobis distance per cloud; for the rank
correlations one input column at a time).

All numbers are over rockets whose ``status`` is ``ok`` and whose point in the cloud is finite (a
scenario that does not exist, e.g. ``drogue`` for a one-parachute rocket, has NaN columns and so
no point).

Definitions (also stated in the report)
---------------------------------------
containment ellipse (p = 0.50, 0.90, 0.95, 0.99)
    The sample covariance ellipse around the sample mean, scaled by the p-quantile of the
    Mahalanobis distance of the points, so that the fraction p of the points lies inside
    (exactly ``ceil(p N)`` points when no two distances tie; ``containment`` is the measured
    fraction, which is p up to 1/N). It holds its fraction whatever the cloud's shape; for a
    Gaussian cloud it tends to the chi-square (2 dof) ellipse.
three-sigma ellipse
    Semi-axes 3 sqrt(eigenvalue) of the sample covariance, the convention of FAA 14 CFR 101.29
    ("within three standard deviations of the mean impact point"). In two dimensions it holds
    1 - exp(-9/2) = 98.9 % of a Gaussian cloud, not 99.7 %; ``containment`` is measured.
orientation
    Azimuth of the major axis, degrees clockwise from true north, in [0, 180).
outside_range
    Landings outside the site's boundary polygon. The polygon's vertices (lat/lon) are converted to
    the pad's ENU tangent plane with :mod:`dispersion.geo` and the test is shapely's (GEOS)
    point-in-polygon on (east, north), the frame the landings are computed in, with the polygon
    closed: a landing exactly on the boundary line is inside (:func:`dispersion.boundary.contains`).
    Edges are straight in that plane (close to geodesics near the pad: a 20 km edge differs from a
    straight line in lat/lon by a few metres). ``upper_95`` is the one-sided 95 % Clopper-Pearson
    upper bound on the probability (Clopper & Pearson, Biometrika 26, 1934):
    ``beta.ppf(0.95, k + 1, n - k)``, 1.0 when k = n; about 3 / n when k = 0.
boundary_margin_m
    Per scenario, the signed distance from the 99 % containment ellipse (``ellipse_99``) and from
    the three-sigma ellipse (``three_sigma``) to the boundary, in metres: positive = the ellipse
    lies wholly inside the range and this is its smallest distance to the boundary line; negative
    = it crosses the boundary and this is minus the largest distance by which it reaches outside
    (:func:`dispersion.boundary.ellipse_margin_m`, which states its accuracy).
weather members (``wind_members``; runs that fly ``--wind-members``)
    Every rocket flies one of M wind/air profiles (its label in the Parquet column
    ``wind_member``). The spread of an output splits exactly into the part between the members
    (the spread of the per-member means) and the part within them (the other uncertainties at
    one member's weather), by the law of total variance with population (ddof 0) moments:
    total = within + between (:func:`member_decomposition`). For a landing cloud the variances
    are the traces of the 2-D covariances, so the rms values are radial; ``between_fraction``
    is the share of the variance the members explain.
"""

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from scipy import stats as _sps

from dispersion import boundary as range_boundary
from dispersion import geo, windinfo
from dispersion.errors import ConfigError as _ConfigError
from dispersion.flight import SCENARIOS
CONTAINMENT_P = (0.50, 0.90, 0.95, 0.99)
MEMBER_COLUMN = "wind_member"  # the weather member's label of each rocket (member runs only)
SUMMARY_VERSION = 1
_BATCH_ROWS = 65_536

# Streamed (mean/std/min/max) outputs reported besides apogee; percentiles would need them in memory.
_EXTRA_OUTPUTS = (
    "rail_exit_speed_mps",
    "rail_exit_time_s",
    "burnout_time_s",
    "burnout_altitude_m",
    "max_speed_mps",
    "max_mach",
    "max_accel_mps2",
    "max_q_pa",
    "apogee_time_s",
) + tuple(f"landing_{s}_{q}" for s in SCENARIOS for q in ("time_s", "speed_mps"))

__all__ = [
    "summarize",
    "write_summary",
    "check",
    "format_summary",
    "clopper_pearson_upper",
    "points_in_polygon",
    "boundary_enu",
    "ellipse_outline",
    "ellipse_block",
    "sample_points",
    "load_manifest",
    "sample_files",
    "member_decomposition",
    "cloud_ellipses",
    "member_kind_words",
]


# --------------------------------------------------------------------------------------------
# Reading the run


def load_manifest(run_dir):
    """The run's ``manifest.json`` as a dict ({} when absent)."""
    path = Path(run_dir) / "manifest.json"
    if not path.exists():
        return {}
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def sample_files(run_dir):
    """Complete chunk files of the run, sorted by name (temporary ``.``/``_`` files skipped)."""
    samples = Path(run_dir) / "samples"
    if not samples.is_dir():
        return []
    return sorted(
        p
        for p in samples.iterdir()
        if p.suffix == ".parquet" and p.is_file() and not p.name.startswith((".", "_"))
    )


def _iter_batches(run_dir, columns):
    """Yield dicts of numpy arrays (one per requested column) batch by batch over the dataset.

    A column missing from a file comes back as NaN (float) or "" (``status`` and the other text
    columns). The status columns and ``wind_member`` are object arrays of str; every other column
    float64 (``sample_id`` int64). A file pyarrow cannot read raises DamagedRun naming it (one
    line, no pyarrow traceback).
    """
    for path in sample_files(run_dir):
        try:
            yield from _file_batches(path, columns)
        except (pa.ArrowException, OSError) as exc:
            reason = " ".join(str(exc).split())[:200]
            raise DamagedRun(damage_advice(run_dir, [(path, f"unreadable Parquet "
                                                            f"({type(exc).__name__}: {reason})")])
                             ) from None


def _parts_have(run_dir, column):
    """Whether any part file of the run has the column (read from the Parquet footers only)."""
    for path in sample_files(run_dir):
        try:
            if column in pq.read_schema(path).names:
                return True
        except (pa.ArrowException, OSError):
            continue  # unreadable: _iter_batches names it
    return False


def _file_batches(path, columns):
    """:func:`_iter_batches` for one part file."""
    pf = pq.ParquetFile(path)
    names = set(pf.schema_arrow.names)
    present = [c for c in columns if c in names]
    if not present:
        # still need the row count for NaN-filled columns
        n = pf.metadata.num_rows
        if n:
            yield {c: _missing(c, n) for c in columns}
        return
    for batch in pf.iter_batches(batch_size=_BATCH_ROWS, columns=present):
        n = batch.num_rows
        out = {}
        for c in columns:
            if c not in names:
                out[c] = _missing(c, n)
                continue
            col = batch.column(batch.schema.get_field_index(c))
            if _is_text(c):
                if pa.types.is_dictionary(col.type):
                    col = col.dictionary_decode()
                out[c] = np.asarray(col.fill_null("").to_numpy(zero_copy_only=False), dtype=object)
            elif c == "sample_id":
                out[c] = col.to_numpy(zero_copy_only=False)
            else:
                out[c] = np.asarray(
                    pc.cast(col, pa.float64()).fill_null(np.nan).to_numpy(zero_copy_only=False),
                    dtype=float,
                )
        yield out


def _is_text(column):
    return column in ("status", MEMBER_COLUMN) or column.endswith("_status")


def _missing(column, n):
    if _is_text(column):
        return np.full(n, "", dtype=object)
    return np.full(n, np.nan)


def _landing_status_column(east_col):
    """The status column of the scenario a cloud's east column belongs to (None if none)."""
    for s in SCENARIOS:
        if east_col == f"landing_{s}_east_m":
            return f"landing_{s}_status"
    return None


def _ok_points(b, east_col, north_col):
    """Rows of a batch that count in a cloud: an ok ascent, for a landing an ok descent in
    that scenario (SPEC 3.4; runs written before per-scenario status have the ascent's alone),
    and a finite point."""
    ok = b["status"] == "ok"
    sc = _landing_status_column(east_col)
    if sc is not None:
        ok &= (b[sc] == "ok") | (b[sc] == "")
    return ok & np.isfinite(b[east_col]) & np.isfinite(b[north_col])


# --------------------------------------------------------------------------------------------
# Streaming moments


class _Moments:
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


class _MemberMoments:
    """Count, mean and co-moment matrix of d-dimensional points per weather member.

    ``labels`` (M,) in order of appearance, ``n`` (M,), ``mean`` (M, d), ``m2`` (M, d, d); a batch
    is added in a few vectorised passes (per-member sums by ``np.bincount``, then the pairwise
    update of Chan et al. 1979 for all members at once, as :class:`_Moments` does for one), so
    memory is O(M) whatever the number of rows. Rows with the empty label (a part without the
    ``wind_member`` column) are left out.
    """

    def __init__(self, d):
        self.d = d
        self.labels = []
        self._row = {}
        self.n = np.zeros(0)
        self.mean = np.zeros((0, d))
        self.m2 = np.zeros((0, d, d))

    def _rows(self, names):
        """Rows of the labels ``names``, new members appended with zero moments."""
        new = [x for x in names if x not in self._row]
        for x in new:
            self._row[x] = len(self.labels)
            self.labels.append(x)
        if new:
            k = len(new)
            self.n = np.concatenate([self.n, np.zeros(k)])
            self.mean = np.concatenate([self.mean, np.zeros((k, self.d))])
            self.m2 = np.concatenate([self.m2, np.zeros((k, self.d, self.d))])
        return np.array([self._row[x] for x in names], dtype=np.intp)

    def add(self, names, codes, x):
        """Add points x, shape (k, d) (or (k,) when d = 1), of the members ``names[codes]``.

        ``names`` : list of distinct str; ``codes`` : int array (k,) into it (:func:`_member_codes`).
        """
        codes = np.asarray(codes, dtype=np.intp)
        if codes.size == 0:
            return
        x = np.asarray(x, dtype=float).reshape(codes.size, self.d)
        k = len(names)
        nb = np.bincount(codes, minlength=k).astype(float)
        keep = (nb > 0) & np.array([bool(name) for name in names])
        if not keep.any():
            return

        def per_member_sum(values):
            return np.bincount(codes, weights=values, minlength=k)

        mb = np.column_stack([per_member_sum(x[:, j]) for j in range(self.d)])
        mb /= np.where(nb > 0, nb, 1.0)[:, None]
        dev = x - mb[codes]
        m2b = np.empty((k, self.d, self.d))
        for i in range(self.d):
            for j in range(i, self.d):
                m2b[:, i, j] = m2b[:, j, i] = per_member_sum(dev[:, i] * dev[:, j])
        rows = self._rows([name for name, kept in zip(names, keep) if kept])
        na, nb, mb, m2b = self.n[rows], nb[keep], mb[keep], m2b[keep]
        n = na + nb
        delta = mb - self.mean[rows]
        self.mean[rows] = self.mean[rows] + delta * (nb / n)[:, None]
        self.m2[rows] = (self.m2[rows] + m2b
                         + delta[:, :, None] * delta[:, None, :] * (na * nb / n)[:, None, None])
        self.n[rows] = n

    def member_mean(self, label):
        """(count, mean (d,)) of one member, (0, None) when it has no point."""
        row = self._row.get(label)
        return (0, None) if row is None else (int(self.n[row]), self.mean[row])


def _member_codes(labels):
    """(names, codes) of a batch's member labels, ``names[codes] == labels``: pandas' hashing
    factorisation, several times faster than sorting the strings."""
    import pandas as pd

    codes, names = pd.factorize(np.asarray(labels, dtype=object))
    return [str(x) for x in names], codes


def _tally(counter, values):
    """Add the occurrences of each value (as str) of an array to the dict ``counter``."""
    names, counts = np.unique(np.asarray(values).astype(str), return_counts=True)
    for name, k in zip(names.tolist(), counts.tolist()):
        counter[name] = counter.get(name, 0) + k


# --------------------------------------------------------------------------------------------
# Geometry


def _principal_axes(cov):
    """Eigen-decomposition of a 2x2 covariance, major axis first.

    Returns ``lam`` (2,) variances along the axes [m^2] and ``vec`` (2, 2) unit axes as columns
    in (east, north). An eigenvalue below 1e-12 of the largest (or below 1e-12 m^2) is set to
    exactly 0: a collinear or single-point cloud has a zero axis, and its Mahalanobis distance is
    then taken in the remaining axes only (pseudo-inverse), never divided by rounding noise.
    """
    w, v = np.linalg.eigh(np.asarray(cov, dtype=float))
    lam = np.clip(w[::-1], 0.0, None)
    vec = v[:, ::-1]
    tol = max(1e-12 * lam[0], 1e-12)
    lam = np.where(lam <= tol, 0.0, lam)
    return lam, vec


def _azimuth_deg(vec):
    """Azimuth of the axis (east, north), clockwise from north, folded into [0, 180)."""
    az = math.degrees(math.atan2(vec[0], vec[1])) % 180.0
    return 0.0 if az >= 180.0 else az


def _mahalanobis2(east, north, mean, lam, vec):
    """Squared Mahalanobis distance of points (shape (k,)) with a pseudo-inverse covariance."""
    de = east - mean[0]
    dn = north - mean[1]
    d2 = np.zeros_like(de)
    for i in range(2):
        if lam[i] > 0:
            t = de * vec[0, i] + dn * vec[1, i]
            d2 += t * t / lam[i]
    return d2


def ellipse_outline(center_east_m, center_north_m, semi_major_m, semi_minor_m, orientation_deg, n=72):
    """Vertices of an ellipse, counterclockwise seen from above, closed (first == last).

    Parameters
    ----------
    center_east_m, center_north_m : float
        Centre, metres east and north of the pad. [m]
    semi_major_m, semi_minor_m : float
        Semi-axes. [m]
    orientation_deg : float
        Azimuth of the major axis, clockwise from north. [deg]
    n : int
        Number of distinct vertices.

    Returns
    -------
    east, north : ndarray, shape (n + 1,)
    """
    th = math.radians(orientation_deg)
    u = np.array([math.sin(th), math.cos(th)])  # major axis (east, north)
    w = np.array([-math.cos(th), math.sin(th)])  # minor axis, u x w = +1 -> counterclockwise
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)
    t[-1] = 0.0  # close exactly
    east = center_east_m + semi_major_m * np.cos(t) * u[0] + semi_minor_m * np.sin(t) * w[0]
    north = center_north_m + semi_major_m * np.cos(t) * u[1] + semi_minor_m * np.sin(t) * w[1]
    return east, north


def points_in_polygon(x, y, poly_x, poly_y):
    """Which points lie in the polygon: :func:`dispersion.boundary.contains` (kept for callers).

    Parameters
    ----------
    x, y : ndarray, shape (N,)
        Points (e.g. east, north). [m]
    poly_x, poly_y : array_like, shape (V,)
        Polygon vertices in order, closed implicitly (a repeated first vertex is harmless).

    Returns
    -------
    inside : ndarray of bool, shape (N,)
        Closed polygon: points on an edge are inside; NaN points are outside.
    """
    return range_boundary.contains((poly_x, poly_y), x, y)


def boundary_enu(site_config):
    """The site's range boundary in the pad's ENU plane, or None when the site has none.

    Parameters
    ----------
    site_config : dict
        ``manifest["site"]["config"]``: latitude_deg, longitude_deg, elevation_m, boundary_deg
        ([[lat, lon], ...], closed implicitly).

    Returns
    -------
    (east, north) : tuple of ndarray, shape (V,), or None
        Vertices projected on the tangent plane at the pad. [m]
    """
    boundary = (site_config or {}).get("boundary_deg")
    if not boundary:
        return None
    return range_boundary.enu_vertices(boundary, *_pad(site_config))


def _pad(site_config):
    return (
        float(site_config.get("latitude_deg", 0.0)),
        float(site_config.get("longitude_deg", 0.0)),
        float(site_config.get("elevation_m", 0.0)),
    )


def clopper_pearson_upper(k, n, confidence=0.95):
    """One-sided Clopper-Pearson upper confidence bound on a binomial probability.

    Parameters
    ----------
    k : int
        Number of hits (e.g. landings outside the range).
    n : int
        Number of trials.
    confidence : float
        One-sided confidence level.

    Returns
    -------
    float
        ``beta.ppf(confidence, k + 1, n - k)``; 1.0 when k >= n (and when n = 0: no information).
        For k = 0 this is 1 - (1 - confidence)^(1/n), about 3/n at 95 % (the "rule of three").

    Notes
    -----
    Clopper, C. J. & Pearson, E. S. (1934), "The use of confidence or fiducial limits illustrated
    in the case of the binomial", Biometrika 26(4), 404-413.
    """
    k = int(k)
    n = int(n)
    if n <= 0 or k >= n:
        return 1.0
    return float(_sps.beta.ppf(confidence, k + 1, n - k))


# --------------------------------------------------------------------------------------------
# Statistics


def _quantiles(values):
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


def cloud_ellipses(east_m, north_m, site_config):
    """:func:`ellipse_block` of a cloud held in memory: east and north [m], shape (n,) each.

    The same moments, principal axes and Mahalanobis distances :func:`summarize` streams over a
    run's parts, for a caller that has the points at hand (``dispersion limits``' cells).
    """
    xy = np.column_stack([np.asarray(east_m, float), np.asarray(north_m, float)])
    mo = _Moments(2)
    if xy.shape[0]:
        mo.add(xy)
        lam, vec = _principal_axes(mo.cov())
        d2 = _mahalanobis2(xy[:, 0], xy[:, 1], mo.mean, lam, vec)
    else:
        d2 = np.zeros(0)
    return ellipse_block(mo, d2, site_config)


def ellipse_block(moments, d2, site_config):
    """Containment and three-sigma ellipses of one 2-D cloud.

    Parameters
    ----------
    moments : _Moments
        Streamed count, mean and co-moments of the cloud (east, north). [m]
    d2 : ndarray, shape (n,)
        Squared Mahalanobis distance of every point (from :func:`_mahalanobis2`).
    site_config : dict
        For the centre's latitude and longitude.

    Returns
    -------
    dict
        n, centre (ENU and lat/lon), std, covariance, ``ellipses`` (p = 0.50 ... 0.99) and
        ``three_sigma``; with n = 0, only n and empty ellipses.
    """
    n = int(moments.n)
    if n == 0:
        return {"n": 0, "ellipses": [], "three_sigma": None}
    cov = moments.cov()
    lam, vec = _principal_axes(cov)
    mean = moments.mean
    lat0, lon0, h0 = _pad(site_config)
    clat, clon, _ = geo.enu_to_geodetic(mean[0], mean[1], 0.0, lat0, lon0, h0)
    orient = _azimuth_deg(vec[:, 0]) if lam[0] > 0 else 0.0
    centre = {
        "center_east_m": float(mean[0]),
        "center_north_m": float(mean[1]),
        "center_lat_deg": float(clat),
        "center_lon_deg": float(clon),
    }
    d2s = np.sort(np.asarray(d2, dtype=float))
    ellipses = []
    for p in CONTAINMENT_P:
        m = max(1, math.ceil(p * n - 1e-9))  # smallest count with count / n >= p
        k2 = d2s[m - 1]
        inside = int(np.searchsorted(d2s, k2, side="right"))
        k = math.sqrt(k2)
        ellipses.append(
            {
                "p": p,
                **centre,
                "semi_major_m": float(k * math.sqrt(lam[0])),
                "semi_minor_m": float(k * math.sqrt(lam[1])),
                "orientation_deg": orient,
                "containment": inside / n,
                "mahalanobis_radius": k,
            }
        )
    inside3 = int(np.searchsorted(d2s, 9.0, side="right"))
    three = {
        **centre,
        "semi_major_m": float(3.0 * math.sqrt(lam[0])),
        "semi_minor_m": float(3.0 * math.sqrt(lam[1])),
        "orientation_deg": orient,
        "containment": inside3 / n,
    }
    return {
        "n": n,
        **centre,
        "std_east_m": float(math.sqrt(max(cov[0, 0], 0.0))),
        "std_north_m": float(math.sqrt(max(cov[1, 1], 0.0))),
        "covariance_m2": [[float(cov[0, 0]), float(cov[0, 1])], [float(cov[1, 0]), float(cov[1, 1])]],
        "ellipses": ellipses,
        "three_sigma": three,
    }


def _clouds():
    """Name -> (east column, north column) of every 2-D cloud summarised."""
    c = {f"landing_{s}": (f"landing_{s}_east_m", f"landing_{s}_north_m") for s in SCENARIOS}
    c["apogee"] = ("apogee_east_m", "apogee_north_m")
    c["main_deploy"] = ("main_deploy_east_m", "main_deploy_north_m")
    return c


def _spearman(x, y_rank):
    """Spearman rho of x against pre-ranked y (same length); None when undefined (constant)."""
    if x.size < 3:
        return None
    xr = _sps.rankdata(x)
    sx = xr.std()
    sy = y_rank.std()
    if sx == 0 or sy == 0:
        return None
    rho = float(np.mean((xr - xr.mean()) * (y_rank - y_rank.mean())) / (sx * sy))
    return max(-1.0, min(1.0, rho))


# --------------------------------------------------------------------------------------------
# Weather members: how much of the spread the weather explains


_MEMBER_KINDS = {"time": ("time step", "time steps"),
                 "number": ("ensemble member", "ensemble members"),
                 "time_number": ("time step of one ensemble member",
                                 "time steps x ensemble members"),
                 "file": ("wind file", "wind files")}


def member_kind_words(kind, count=2):
    """What a run's weather members are, in words (``"time steps"``, ``"ensemble member"``, ...);
    ``kind`` as in ``manifest["wind"]["members"]["kind"]``, singular when count is 1."""
    one, many = _MEMBER_KINDS.get(kind, ("weather member", "weather members"))
    return one if count == 1 else many


def member_decomposition(counts, means, comoments):
    """Between- and within-member covariance of grouped points: the law of total variance.

    Parameters
    ----------
    counts : array_like, shape (M,)
        Number of points n_g of each member (members with none are ignored).
    means : array_like, shape (M, d)
        Each member's mean mu_g.
    comoments : array_like, shape (M, d, d)
        Each member's co-moment matrix M_g = sum over its points of (x - mu_g)(x - mu_g)^T.

    Returns
    -------
    dict or None
        None without points. Else ``n`` = sum n_g; ``mean`` (d,), the grand mean mu;
        ``within`` (d, d) = sum M_g / n, the pooled within-member covariance; ``between`` (d, d)
        = sum n_g (mu_g - mu)(mu_g - mu)^T / n, the covariance of the member means, each weighted
        by its count; ``total`` = within + between, the population covariance of all the points.
        [unit of the points, squared]

    Notes
    -----
    The law of total variance, Var X = E[Var(X | G)] + Var(E[X | G]), G the member (e.g. Weiss,
    *A Course in Probability*, Addison-Wesley, 2006), applied to the sample's own distribution:
    with population (ddof 0) moments it holds exactly for the sample (the one-way analysis of
    variance's split of the total sum of squares into within- and between-group sums), up to
    rounding however the points were batched.
    """
    counts = np.asarray(counts, dtype=float)
    has = counts > 0
    if not has.any():
        return None
    counts = counts[has]
    means = np.asarray(means, dtype=float)[has]
    n = counts.sum()
    mean = counts @ means / n
    dev = means - mean
    within = np.asarray(comoments, dtype=float)[has].sum(axis=0) / n
    between = (dev * counts[:, None]).T @ dev / n
    return {"n": int(n), "mean": mean, "within": within, "between": between,
            "total": within + between}


def _split(between, within, what):
    """Standard deviations (``what`` = "std") or rms radii ("rms") from the between- and
    within-member variances [m^2], and the share of the variance between the members."""
    total = between + within
    return {f"between_{what}_m": math.sqrt(max(between, 0.0)),
            f"within_{what}_m": math.sqrt(max(within, 0.0)),
            f"total_{what}_m": math.sqrt(max(total, 0.0)),
            "between_fraction": between / total if total > 0 else None}


def _member_apogee(moments):
    """``wind_members.apogee_altitude_m``: the split of the apogee altitude's variance."""
    dec = member_decomposition(moments.n, moments.mean, moments.m2)
    if dec is None:
        return {"n": 0, **dict.fromkeys(_split(0.0, 0.0, "std"))}
    return {"n": dec["n"], **_split(float(dec["between"][0, 0]), float(dec["within"][0, 0]), "std")}


def _max_separation(points):
    """Largest distance between two of the points, shape (k, 2) [m]; 0 for fewer than two.
    Over the convex hull's vertices when there are many (the pairs grow as k^2)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    if len(p) > 200:
        from scipy.spatial import ConvexHull, QhullError

        try:
            p = p[ConvexHull(p).vertices]
        except QhullError:  # collinear points: their extent along the line
            t = p @ _principal_axes(np.cov(p.T))[1][:, 0]
            return float(t.max() - t.min())
    d = p[:, None, :] - p[None, :, :]
    return float(np.sqrt((d ** 2).sum(axis=-1)).max())


def _member_landing(moments, order):
    """``wind_members.landing[s]``: the split of one landing cloud's spread, the member means
    (in ``order``) and their 1-sigma ellipse (the principal axes of the between covariance)."""
    dec = member_decomposition(moments.n, moments.mean, moments.m2)
    keys = ("between_semi_major_m", "between_semi_minor_m", "between_orientation_deg",
            "member_separation_m")
    if dec is None:
        return {"n": 0, **dict.fromkeys(_split(0.0, 0.0, "rms")), **dict.fromkeys(keys),
                "members": []}
    lam, vec = _principal_axes(dec["between"])
    members = [(label, *moments.member_mean(label)) for label in order]
    members = [m for m in members if m[1]]
    means = np.array([mean for _, _, mean in members])
    return {
        "n": dec["n"],
        **_split(float(np.trace(dec["between"])), float(np.trace(dec["within"])), "rms"),
        "between_semi_major_m": math.sqrt(lam[0]),
        "between_semi_minor_m": math.sqrt(lam[1]),
        "between_orientation_deg": _azimuth_deg(vec[:, 0]) if lam[0] > 0 else 0.0,
        "member_separation_m": _max_separation(means),
        "members": [{"label": label, "n": n, "mean_east_m": float(mean[0]),
                     "mean_north_m": float(mean[1])} for label, n, mean in members],
    }


def _with_outside(blk, outside):
    """A scenario's member block with each member's ok landings outside the range
    (``outside_count``, ``outside_upper_95``: Clopper-Pearson over its ok landings) and the
    ``worst_member``: the one whose upper bound is highest (None without a boundary)."""
    if outside is None:
        blk["worst_member"] = None
        return blk
    for m in blk["members"]:
        k = int(outside.get(m["label"], 0))
        m["outside_count"] = k
        m["outside_upper_95"] = clopper_pearson_upper(k, m["n"]) if m["n"] else None
    ranked = [m for m in blk["members"] if m.get("outside_upper_95") is not None]
    worst = max(ranked, key=lambda m: (m["outside_upper_95"], m["outside_count"]), default=None)
    blk["worst_member"] = (None if worst is None else
                           {"label": worst["label"], "n": worst["n"],
                            "outside_count": worst["outside_count"],
                            "probability": worst["outside_count"] / worst["n"],
                            "upper_95": worst["outside_upper_95"]})
    return blk


def _members_summary(block, rows, apogee, landings, scenarios, outside=None):
    """``summary["wind_members"]`` (keys in :func:`summarize`) from the manifest's
    ``wind.members`` record (may be missing: then the labels are those of the samples), the rows
    per label, the per-member moments of the apogee and of each flown scenario's landings, and
    (with a range boundary) each scenario's ok landings outside it per member."""
    block = block if isinstance(block, dict) else {}
    recorded = [str(x) for x in block.get("labels") or []]
    seen = sorted(x for x in rows if x)
    extra = [x for x in seen if x not in recorded]
    order = recorded + extra
    notes = []
    if not block:
        notes.append("the manifest records no wind.members block: the members are the labels "
                     "found in the samples' wind_member column")
    elif extra:
        notes.append(f"{len(extra)} member labels of the samples are not in the manifest's: "
                     + ", ".join(extra[:5]) + (" ..." if len(extra) > 5 else ""))
    if rows.get(""):
        notes.append(f"{rows['']} rockets have no wind_member label (a part without the column): "
                     "left out of the member statistics")
    return {
        "count": block.get("count", len(order)),
        "kind": block.get("kind"),
        "labels": recorded or order,
        "nominal": block.get("nominal"),
        "window": block.get("window"),
        "envelope": block.get("envelope"),
        "rockets_per_member": {label: rows.get(label, 0) for label in order},
        "apogee_altitude_m": _member_apogee(apogee),
        "landing": {s: _with_outside(_member_landing(landings[s], order),
                                     None if outside is None else outside[s])
                    for s in scenarios},
        "method": "law of total variance with population (ddof 0) moments: total = within + "
                  "between; landing spreads are covariance traces (rms radii)",
        "notes": notes,
    }


def summarize(run_dir):
    """Statistics of a run, in the ``summary.json`` shape of SPEC 3.4 (plus additions).

    Parameters
    ----------
    run_dir : path-like
        Run directory with ``manifest.json`` and ``samples/part-*.parquet``.

    Returns
    -------
    dict
        JSON-ready (no NaN: undefined values are None). Keys: run_id, samples, rows, status_counts,
        apogee_altitude_m, landing {main, drogue, ballistic}, apogee_position, main_deploy,
        outputs (streamed mean/std/min/max of other outputs), sensitivity (Spearman rho of each
        perturbed input against apogee altitude and each scenario's landing distance from the pad),
        range (boundary in use), scenarios, rocket/site names, nominal, notes; and, only when
        the parts have a ``wind_member`` column (a run flying weather members), wind_members:

        - ``count``, ``kind`` ("time", "number" or "file"), ``labels``, ``nominal``, ``window``,
          ``envelope``: copied from ``manifest["wind"]["members"]`` (None where it lacks them);
        - ``rockets_per_member``: {label: rows of any status};
        - ``apogee_altitude_m``: over the ok apogees, ``n``, ``between_std_m`` (std of the
          per-member means, each weighted by its count), ``within_std_m`` (pooled std within
          the members), ``total_std_m`` and ``between_fraction`` (between / total variance);
        - ``landing`` {flown scenario: ...}: over the landings the scenario's ellipses use, the
          same split of the 2-D spread by covariance traces, ``between_rms_m``,
          ``within_rms_m``, ``total_rms_m`` (rms radii [m]) and ``between_fraction``; the 1-sigma
          ellipse of the member means, ``between_semi_major_m``, ``between_semi_minor_m``,
          ``between_orientation_deg`` (principal axes of the between covariance);
          ``member_separation_m`` (largest distance between two member means); ``members``, a
          list of {label, n, mean_east_m, mean_north_m} in the order of ``labels``, with a range
          boundary also ``outside_count`` and ``outside_upper_95`` (that member's ok landings
          outside, Clopper-Pearson 95 % upper bound); ``worst_member`` {label, n,
          outside_count, probability, upper_95}, the member of the highest bound (None without
          a boundary). Each bound holds for its member alone: the largest of M bounds is not
          a 95 % bound on the worst member (no correction for choosing it), so it is a guide to
          the hours or members to avoid, not a verdict;
        - ``method``, ``notes``.

        All moments are population (ddof 0) ones, so that total = within + between exactly
        (:func:`member_decomposition`); ``total_std_m`` is therefore sqrt((n - 1) / n) times
        ``apogee_altitude_m.std``. Memory is O(members), the moments streamed per member.
    """
    run_dir = Path(run_dir)
    manifest = load_manifest(run_dir)
    site_cfg = (manifest.get("site") or {}).get("config") or {}
    rocket_cfg = (manifest.get("rocket") or {}).get("config") or {}
    clouds = _clouds()
    bnd = boundary_enu(site_cfg)
    bpoly = range_boundary.polygon(bnd) if bnd is not None else None

    # ---- pass 1: counts, moments, apogee and distance values, outside counts ---------------
    cols = (["status", "apogee_altitude_m"] + [f"landing_{s}_status" for s in SCENARIOS]
            + [c for pair in clouds.values() for c in pair])
    cols += [c for c in _EXTRA_OUTPUTS if c not in cols]
    with_members = _parts_have(run_dir, MEMBER_COLUMN)
    if with_members:
        cols.append(MEMBER_COLUMN)
    member_rows = {}
    member_apogee = _MemberMoments(1)
    member_landing = {s: _MemberMoments(2) for s in SCENARIOS}
    member_outside = {s: {} for s in SCENARIOS}  # ok landings outside the range, per member
    status_counts = {}
    scenario_status = {s: {} for s in SCENARIOS}
    rows = 0
    ok_masks = []
    apogee_vals, apogee_mask = [], []
    moments = {name: _Moments(2) for name in clouds}
    extra = {c: _Moments(1) for c in _EXTRA_OUTPUTS}
    dist_vals = {s: [] for s in SCENARIOS}
    dist_mask = {s: [] for s in SCENARIOS}
    outside = {s: 0 for s in SCENARIOS}
    for b in _iter_batches(run_dir, cols):
        st = b["status"]
        rows += st.size
        _tally(status_counts, st)
        for s in SCENARIOS:
            _tally(scenario_status[s], b[f"landing_{s}_status"])
        member = b.get(MEMBER_COLUMN)
        if member is not None:
            names, codes = _member_codes(member)
            for name, k in zip(names, np.bincount(codes, minlength=len(names)).tolist()):
                member_rows[name] = member_rows.get(name, 0) + k
        ok = st == "ok"
        ok_masks.append(ok)
        a = b["apogee_altitude_m"]
        m = ok & np.isfinite(a)
        apogee_vals.append(a[m])
        apogee_mask.append(m)
        if member is not None:
            member_apogee.add(names, codes[m], a[m])
        for name, (ce, cn) in clouds.items():
            e, n = b[ce], b[cn]
            m = _ok_points(b, ce, cn)
            points = np.column_stack([e[m], n[m]])
            moments[name].add(points)
            if name.startswith("landing_"):
                s = name[len("landing_"):]
                dist_vals[s].append(np.hypot(e[m], n[m]))
                dist_mask[s].append(m)
                if member is not None:
                    member_landing[s].add(names, codes[m], points)
                if bnd is not None:
                    out = ~range_boundary.contains(bpoly, e[m], n[m])
                    outside[s] += int(np.count_nonzero(out))
                    if member is not None:
                        per = np.bincount(codes[m], weights=out, minlength=len(names))
                        for name, k in zip(names, per.tolist()):
                            member_outside[s][name] = member_outside[s].get(name, 0) + int(k)
        for c in _EXTRA_OUTPUTS:
            v = b[c]
            extra[c].add(v[ok & np.isfinite(v)])

    def cat(parts, dtype=float):
        return np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)

    for counts in scenario_status.values():
        counts.pop("", None)  # runs written before per-scenario status
    ok_all = cat(ok_masks, bool)
    apogee = cat(apogee_vals)
    apogee_m = cat(apogee_mask, bool)
    dists = {s: cat(dist_vals[s]) for s in SCENARIOS}
    dmask = {s: cat(dist_mask[s], bool) for s in SCENARIOS}
    del ok_masks, apogee_vals, dist_vals

    # ---- pass 2: Mahalanobis distances against the final means and covariances --------------
    axes = {}
    for name, mo in moments.items():
        if mo.n:
            lam, vec = _principal_axes(mo.cov())
            axes[name] = (mo.mean.copy(), lam, vec)
    d2 = {name: [] for name in axes}
    if axes:
        cols2 = (["status"] + [f"landing_{s}_status" for s in SCENARIOS]
                 + [c for name in axes for c in clouds[name]])
        for b in _iter_batches(run_dir, cols2):
            for name, (mean, lam, vec) in axes.items():
                ce, cn = clouds[name]
                e, n = b[ce], b[cn]
                m = _ok_points(b, ce, cn)
                d2[name].append(_mahalanobis2(e[m], n[m], mean, lam, vec))

    blocks = {
        name: ellipse_block(moments[name], cat(d2.get(name, [])), site_cfg) for name in clouds
    }

    manifest_scen = manifest.get("scenarios")
    scenarios = list(manifest_scen) if manifest_scen else [s for s in SCENARIOS if moments[f"landing_{s}"].n]

    landing = {}
    for s in SCENARIOS:
        blk = dict(blocks[f"landing_{s}"])
        blk["available"] = s in scenarios
        if scenario_status[s]:
            blk["status_counts"] = dict(sorted(scenario_status[s].items(),
                                               key=lambda kv: (kv[0] != "ok", kv[0])))
        n = blk["n"]
        d = dists[s]
        if n:
            q = np.percentile(d, [50, 95, 99])
            blk["distance_from_pad_m"] = {
                "p50": float(q[0]),
                "p95": float(q[1]),
                "p99": float(q[2]),
                "max": float(d.max()),
                "mean": float(d.mean()),
            }
        else:
            blk["distance_from_pad_m"] = None
            blk["note"] = (
                "no ok rocket has a landing in this scenario"
                if s in scenarios
                else "scenario not flown by this rocket"
            )
        blk["boundary_margin_m"] = _boundary_margins(bpoly, blk) if bpoly is not None else None
        if bnd is None or n == 0:
            blk["outside_range"] = None
        else:
            k = outside[s]
            blk["outside_range"] = {
                "count": k,
                "n": n,
                "probability": k / n,
                "upper_95": clopper_pearson_upper(k, n),
            }
        for q_name in ("time_s", "speed_mps"):
            blk[f"landing_{q_name}"] = _moment_stats(extra[f"landing_{s}_{q_name}"])
        landing[s] = blk

    # ---- sensitivity: one input column in memory at a time ----------------------------------
    inputs = [str(u) for u in (manifest.get("uncertainty") or [])]
    targets = {"apogee_altitude_m": (apogee_m, apogee)}
    for s in SCENARIOS:
        if landing[s]["n"]:
            targets[f"landing_{s}_distance_m"] = (dmask[s], dists[s])
    target_ranks = {t: _sps.rankdata(v) if v.size else v for t, (m, v) in targets.items()}
    rho = {t: {} for t in targets}
    for inp in inputs:
        x_all = cat([b[inp] for b in _iter_batches(run_dir, [inp])])
        if x_all.size != ok_all.size:  # dataset changed under us, or the column is missing
            x_all = np.full(ok_all.size, np.nan)
        for t, (m, v) in targets.items():
            x = x_all[m]
            fin = np.isfinite(x)
            if fin.all():
                rho[t][inp] = _spearman(x, target_ranks[t])
            else:
                rho[t][inp] = _spearman(x[fin], _sps.rankdata(v[fin]))
        del x_all

    notes = []
    n_samples = manifest.get("samples")
    if n_samples is not None and rows != n_samples:
        notes.append(f"incomplete run: {rows} of {n_samples} rockets found in samples/")
    not_ok = {k: v for k, v in status_counts.items() if k != "ok"}
    if not_ok:
        notes.append(
            "rockets without status ok are left out of the statistics and counted as landing "
            "outside in the go / no-go verdict: "
            + ", ".join(f"{k} {v}" for k, v in sorted(not_ok.items()))
        )
    if bnd is None:
        notes.append("site has no range boundary (boundary_deg): outside_range not computed")
    warnings = _run_warnings(manifest, apogee)
    rule = manifest.get("until_decided")
    if rule:  # the bound the verdict uses after optional stopping (sequential.py)
        from dispersion import sequential

        for s in scenarios:
            o = landing[s].get("outside_range")
            if o:
                unknown = max(0, rows - o["n"])
                o["upper_anytime"] = sequential.confidence_sequence(
                    o["count"] + unknown, o["n"] + unknown, rule["alpha"] / len(scenarios),
                    rule["max_outside"])[1]

    summary = {
        "summary_version": SUMMARY_VERSION,
        "run_id": manifest.get("run_id"),
        "samples": n_samples if n_samples is not None else rows,
        "rows": rows,
        "status_counts": dict(sorted(status_counts.items(), key=lambda kv: (kv[0] != "ok", kv[0]))),
        "apogee_altitude_m": _quantiles(apogee),
        "landing": landing,
        "apogee_position": blocks["apogee"],
        "main_deploy": blocks["main_deploy"],
        "outputs": {c: _moment_stats(extra[c]) for c in _EXTRA_OUTPUTS if not c.startswith("landing_")},
        "sensitivity": {"method": "spearman", "inputs": inputs, "rho": rho},
        "range": {
            "boundary": bnd is not None,
            "boundary_deg": site_cfg.get("boundary_deg") if bnd is not None else None,
            "method": "point in closed polygon (shapely/GEOS) on the pad's ENU tangent plane",
        },
        "scenarios": scenarios,
        "rocket": {"name": rocket_cfg.get("name"),
                   "path": (manifest.get("rocket") or {}).get("path"),
                   "default": (manifest.get("rocket") or {}).get("default")},
        "site": {
            **{k: site_cfg.get(k) for k in ("name", "latitude_deg", "longitude_deg",
                                            "elevation_m", "wind")},
            "path": (manifest.get("site") or {}).get("path"),
            "default": (manifest.get("site") or {}).get("default")},
        "nominal": manifest.get("nominal"),
        "notes": notes,
        "warnings": warnings,
        "until_decided": manifest.get("until_decided"),
    }
    if with_members:
        wind_block = manifest.get("wind") if isinstance(manifest.get("wind"), dict) else {}
        summary["wind_members"] = _members_summary(
            wind_block.get("members"), member_rows, member_apogee, member_landing, scenarios,
            member_outside if bnd is not None else None)
    return _json_clean(summary)


def _run_warnings(manifest, apogee):
    """The run's input warnings (the manifest's, from the start of the run), and one more when
    the highest apogee flown rises above the wind data although the nominal apogee did not."""
    warnings = list(manifest.get("warnings") or [])
    wind_block = manifest.get("wind")
    if wind_block and apogee.size and np.isfinite(apogee).any():
        nominal = (manifest.get("nominal") or {}).get("apogee_altitude_m")
        highest = float(np.nanmax(apogee))
        if nominal is None or windinfo.coverage_warning(wind_block, nominal) is None:
            late = windinfo.coverage_warning(wind_block, highest)
            if late is not None:
                warnings.append(late.replace("the apogee of", "the highest apogee flown,", 1))
    return warnings


def _boundary_margins(bpoly, blk):
    """``boundary_margin_m`` of one scenario block: signed distance [m] of its 99 % containment
    ellipse and of its three-sigma ellipse to the boundary (None for an ellipse that does not
    exist); see :func:`dispersion.boundary.ellipse_margin_m`."""
    def margin(ell):
        if not ell or ell.get("semi_major_m") is None:
            return None
        return range_boundary.ellipse_margin_m(
            bpoly, ell["center_east_m"], ell["center_north_m"], ell["semi_major_m"],
            ell["semi_minor_m"], ell["orientation_deg"])

    e99 = next((e for e in blk.get("ellipses") or [] if e.get("p") == 0.99), None)
    return {"ellipse_99": margin(e99), "three_sigma": margin(blk.get("three_sigma"))}


def _moment_stats(mo):
    if mo.n == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    return {
        "n": int(mo.n),
        "mean": float(mo.mean[0]),
        "std": float(math.sqrt(max(mo.cov()[0, 0], 0.0))) if mo.n > 1 else None,
        "min": float(mo.min[0]),
        "max": float(mo.max[0]),
    }


def _json_clean(obj):
    """Recursively turn numpy scalars into Python ones and NaN/inf into None."""
    if isinstance(obj, dict):
        return {str(k): _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_json_clean(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def atomic_write_bytes(path, data):
    """Write bytes to path via a temporary file in the same directory and os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; outputs are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path, text):
    """UTF-8 text counterpart of :func:`atomic_write_bytes` (newlines written as is)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_summary(run_dir):
    """Compute the summary and write ``RUN_DIR/summary.json`` atomically; return the dict."""
    summary = summarize(run_dir)
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    atomic_write_text(Path(run_dir) / "summary.json", text)
    return summary


def read_summary(run_dir):
    """``summary.json`` if present, else a fresh :func:`summarize`."""
    path = Path(run_dir) / "summary.json"
    if path.exists():
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    return summarize(run_dir)


# --------------------------------------------------------------------------------------------
# Go / no-go and text


def verdict(summary, max_outside=1e-3):
    """Go / no-go against the range boundary.

    Returns
    -------
    (code, lines) : (int, list of str)
        0 go (every flown scenario's ``upper_95`` <= max_outside), 3 no-go (one line per failing
        scenario; a flown scenario with no ok landing fails: nothing is known about it), 2 when the
        site has no boundary.

    Notes
    -----
    The verdict is conservative about what the run does not know: an incomplete run (fewer rows
    than the manifest's N) is no-go, and a rocket with no landing in a scenario (any status but
    ``ok``) counts as landing outside in that scenario's bound. ``summary.json`` itself keeps
    the SPEC's statistics over ok rockets.
    """
    if not (summary.get("range") or {}).get("boundary"):
        return 2, ["no range boundary given (site boundary_deg): cannot check go / no-go"]
    failing, passing = [], []
    expected, rows = summary.get("samples"), summary.get("rows")
    if expected is not None and rows is not None and rows < expected:
        failing.append(f"NO-GO run incomplete: {rows} of {expected} rockets flown; finish it "
                       f"with `dispersion run --resume --run-id {summary.get('run_id')}`")
    for s in summary.get("scenarios") or []:
        blk = (summary.get("landing") or {}).get(s) or {}
        out = blk.get("outside_range")
        if not blk.get("n") or out is None:
            failing.append(f"NO-GO {s}: no ok landing in this scenario, nothing to assess")
            continue
        unknown = max(0, (rows if rows is not None else out["n"]) - out["n"])
        rule = summary.get("until_decided")
        if rule:  # a run that may have stopped once decided: the anytime-valid bound
            upper = out["upper_anytime"]  # summarize's, the rockets without a landing counted
            kind = "anytime-valid"
        else:
            upper = (out["upper_95"] if unknown == 0
                     else clopper_pearson_upper(out["count"] + unknown, out["n"] + unknown))
            kind = "95 %"
        line = (
            f"{s}: {out['count']} of {out['n']} landings outside the range "
            f"(p = {out['probability']:.2e}, {kind} upper bound {upper:.2e}"
            + (f", counting the {unknown} rockets without a landing as outside" if unknown
               else "")
        )
        if upper > max_outside:
            hint = ""
            if out["count"] + unknown == 0 and 0 < max_outside < 1 and not rule:
                # smallest N whose zero-hit bound 1 - 0.05^(1/N) is <= max_outside
                need = math.ceil(math.log(0.05) / math.log1p(-max_outside))
                hint = f"; too few rockets to show it: zero outside needs N >= {need}"
            failing.append(f"NO-GO {line} > {max_outside:.2e}){hint}")
        else:
            passing.append(f"go {line} <= {max_outside:.2e})")
    if not failing and not passing:
        return 3, ["NO-GO: no scenario to assess"]
    if failing:
        return 3, failing
    return 0, [f"GO: every scenario within P(outside) upper bound {max_outside:.2e}"] + passing


def check(run_dir, max_outside=1e-3):
    """``dispersion check``: 0 go, 3 no-go, 2 no boundary; returns (exit_code, lines).

    Verifies first that the part files on disk match the manifest (:func:`verify_parts`: each
    part present, with its recorded hash and row count, and no part unknown to it): on a
    mismatch the run is no-go, one line per damaged part and the command that repairs it, since
    ``summary.json`` may describe rockets no longer on disk. Then reads ``summary.json`` if
    present, else summarises the run.
    """
    problems = verify_parts(run_dir)
    if problems:
        lines = [f"NO-GO the samples do not match the manifest: {path}: {problem}"
                 for path, problem in problems]
        return 3, lines + [f"summary.json was not used; {damage_remedy(run_dir, problems)}"]
    summary = read_summary(run_dir)
    code, lines = verdict(summary, max_outside)
    lines = list(lines)
    for note in summary.get("notes") or []:
        if note.startswith(("incomplete", "rockets without")):
            lines.append(f"warning: {note}")
    return code, lines


def _f(x, fmt="{:.0f}", none="n/a"):
    return none if x is None else fmt.format(x)


def format_summary(summary):
    """Short human-readable text of a summary (``dispersion stats RUN_DIR``)."""
    out = []
    counts = ", ".join(f"{k} {v}" for k, v in (summary.get("status_counts") or {}).items())
    out.append(f"run {summary.get('run_id')}: N = {summary.get('samples')} ({counts or 'no rows'})")
    for what in ("rocket", "site"):
        info = summary.get(what) or {}
        if info.get("path"):
            default = " (built-in default)" if info.get("default") else ""
            out.append(f"{what}: {info.get('name')}, {info.get('path')}{default}")
    ap = summary.get("apogee_altitude_m") or {}
    out.append(
        f"apogee AGL: mean {_f(ap.get('mean'))} m, std {_f(ap.get('std'), '{:.1f}')} m, "
        f"p01 {_f(ap.get('p01'))} m, p99 {_f(ap.get('p99'))} m"
    )
    flown = summary.get("scenarios") or SCENARIOS
    out.append("ellipses: semi-axes (half-widths) in metres, major axis azimuth from north")
    for s in SCENARIOS:
        blk = (summary.get("landing") or {}).get(s) or {}
        if s not in flown:
            continue
        if not blk.get("n"):
            out.append(f"{s:9s}: no landings ({blk.get('note', 'n/a')})")
            continue
        e95 = next((e for e in blk["ellipses"] if abs(e["p"] - 0.95) < 1e-9), None)
        t3 = blk["three_sigma"]
        d = blk["distance_from_pad_m"]
        line = (
            f"{s:9s}: n {blk['n']}, p95 ellipse {e95['semi_major_m']:.0f} x {e95['semi_minor_m']:.0f} m"
            f" @ {e95['orientation_deg']:.0f} deg, 3-sigma {t3['semi_major_m']:.0f} x "
            f"{t3['semi_minor_m']:.0f} m ({100 * t3['containment']:.1f} % inside), "
            f"distance p99 {d['p99']:.0f} m"
        )
        o = blk.get("outside_range")
        if o:
            line += f", outside {o['count']} (p {o['probability']:.2e}, 95 % upper {o['upper_95']:.2e}"
            if o.get("upper_anytime") is not None:
                line += f", anytime-valid upper {o['upper_anytime']:.2e}"
            line += ")"
        out.append(line)
    if summary.get("wind_members"):
        out.extend(_member_lines(summary["wind_members"]))
    rule = summary.get("until_decided")
    if rule:
        out.append(f"until decided: {rule.get('stopped') or 'not finished'}")
    for note in summary.get("notes") or []:
        out.append(f"note: {note}")
    for warning in summary.get("warnings") or []:
        out.append(f"warning: {warning}")
    return "\n".join(out)


def _pct(fraction):
    return "n/a" if fraction is None else f"{100 * fraction:.0f} %"


def _member_lines(wm):
    """Two lines of :func:`format_summary` for a run flying weather members."""
    count = wm.get("count") or 0
    per = list((wm.get("rockets_per_member") or {}).values())
    window = wm.get("window")
    labels = wm.get("labels") or []
    if not window and wm.get("kind") == "time" and labels:
        window = (labels[0], labels[-1])  # the file's steps, all flown
    first = (f"wind members: {count} {member_kind_words(wm.get('kind'), count)}"
             + (f" ({window[0]} to {window[1]})" if window else "")
             + ("" if not per else f", {min(per)} rockets each" if min(per) == max(per)
                else f", {min(per)} to {max(per)} rockets each"))
    ap = wm.get("apogee_altitude_m") or {}
    if ap.get("n"):
        first += (f"; members explain {_pct(ap['between_fraction'])} of the apogee variance "
                  f"(between {ap['between_std_m']:.0f} m, within {ap['within_std_m']:.0f} m std)")
    parts = []
    for s, blk in (wm.get("landing") or {}).items():
        if blk.get("n"):
            parts.append(f"{s} {_pct(blk['between_fraction'])} (between {blk['between_rms_m']:.0f} m"
                         f" rms, within {blk['within_rms_m']:.0f} m rms)")
    lines = [first]
    if parts:
        lines.append("  share of the landing spread (variance) the members explain: "
                     + "; ".join(parts))
    return lines + [f"  note: {note}" for note in wm.get("notes") or []]


def sample_points(run_dir, east_col, north_col, max_points, n_valid=None):
    """A deterministic thinned set of ok, finite points of one cloud, for plotting.

    Parameters
    ----------
    run_dir : path-like
    east_col, north_col : str
        Columns, e.g. ``landing_main_east_m``, ``landing_main_north_m``.
    max_points : int
        At most this many points are returned (every k-th point in dataset order).
    n_valid : int, optional
        Number of valid points if known (e.g. the summary's ``n``); counted otherwise.

    Returns
    -------
    east, north : ndarray, shape (<= max_points,) [m]
    """
    cols = ["status", east_col, north_col]
    status_col = _landing_status_column(east_col)
    if status_col is not None:
        cols.append(status_col)
    if n_valid is None:
        n_valid = 0
        for b in _iter_batches(run_dir, cols):
            n_valid += int(np.count_nonzero(_ok_points(b, east_col, north_col)))
    if n_valid == 0 or max_points <= 0:
        return np.zeros(0), np.zeros(0)
    stride = max(1, math.ceil(n_valid / max_points))
    es, ns = [], []
    seen = 0
    for b in _iter_batches(run_dir, cols):
        m = _ok_points(b, east_col, north_col)
        e, n = b[east_col][m], b[north_col][m]
        idx = np.arange(seen, seen + e.size)
        pick = idx % stride == 0
        es.append(e[pick])
        ns.append(n[pick])
        seen += e.size
    east, north = np.concatenate(es), np.concatenate(ns)
    return east[:max_points], north[:max_points]


# --------------------------------------------------------------------------------------------
# Do the parts on disk match the manifest? (`stats`, `report`, `check`; issue 9, item 6)


class DamagedRun(_ConfigError):
    """A run whose part files do not match its manifest: exit 2 in ``stats`` and ``report``."""


_HASH_BLOCK = 1 << 20  # bytes per read while hashing a part


def file_sha256(path):
    """SHA-256 (hex) of a file, read in 1 MiB blocks."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_HASH_BLOCK), b""):
            h.update(block)
    return h.hexdigest()


def part_problem(path, rows, sha256=None):
    """Why a part file does not match its manifest entry, as a few words; None when it does.

    With ``sha256`` (recorded when the part was written) the file's bytes must hash to it; then,
    or without one (runs written before hashes were recorded), its Parquet footer must read and
    give ``rows`` rows.
    """
    path = Path(path)
    if not path.is_file():
        return "missing"
    if sha256 is not None:
        digest = file_sha256(path)
        if digest != sha256:
            return (f"its bytes changed since it was written (SHA-256 {digest[:12]}..., "
                    f"the manifest has {sha256[:12]}...)")
    try:
        n = pq.ParquetFile(path).metadata.num_rows
    except Exception as exc:  # noqa: BLE001 - whatever pyarrow raises, the file is unreadable
        return f"unreadable Parquet ({type(exc).__name__})"
    if rows is not None and n != rows:
        return f"{n} rows, the manifest has {rows}"
    return None


def verify_parts(run_dir):
    """The run's part files against its manifest: a list of (path, problem), empty when all match.

    Checked: every chunk the manifest has done is on disk; every part on disk (done or not, as a
    killed run may leave one unrecorded) has the manifest's hash and row count; no part on disk is
    unknown to the manifest. A manifest without chunks (not written by ``dispersion run``) has
    nothing to check against.
    """
    run_dir = Path(run_dir)
    chunks = load_manifest(run_dir).get("chunks")
    if not chunks:
        return []
    samples = run_dir / "samples"
    problems, known = [], set()
    for c in chunks:
        path = samples / Path(c["file"]).name
        known.add(path.name)
        if not path.is_file():
            if c.get("status") == "done":
                problems.append((path, f"missing (chunk {c['index']} of {c.get('rows')} rockets "
                                       f"is done in the manifest)"))
            continue
        problem = part_problem(path, c.get("rows"), c.get("sha256"))
        if problem is not None:
            problems.append((path, problem))
    for path in sample_files(run_dir):
        if path.name not in known:
            problems.append((path, "not a part of this run (no chunk of the manifest)"))
    return problems


def resume_command(run_dir):
    """The command that finishes or repairs a run: ``dispersion run --resume ...``."""
    run_dir = Path(run_dir)
    return f"dispersion run --resume --run-id {run_dir.name} --out {run_dir.parent}"


def damage_remedy(run_dir, problems):
    """What repairs a damaged run: resume flies missing or changed parts again; a stray part
    must be moved away by hand."""
    todo = []
    if any(not p.startswith("not a part") for _, p in problems):
        todo.append(f"`{resume_command(run_dir)}` flies the missing or changed parts again")
    if any(p.startswith("not a part") for _, p in problems):
        todo.append(f"move the stray part out of {Path(run_dir) / 'samples'}")
    return " and ".join(todo)


def damage_advice(run_dir, problems):
    """One line for a damaged run: the first problem, how many more, and what to do."""
    path, problem = problems[0]
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    return f"{path}: {problem}{more}; {damage_remedy(run_dir, problems)}"


def require_intact(run_dir):
    """Raise DamagedRun (one line naming the file and the remedy) unless the parts match."""
    problems = verify_parts(run_dir)
    if problems:
        raise DamagedRun(damage_advice(run_dir, problems))
