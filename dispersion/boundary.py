"""The range boundary: checked at load, landings tested against it, ellipse margins measured.

A site's ``[range] boundary_deg`` is a list of ``[latitude_deg, longitude_deg]`` vertices, closed
implicitly (a repeated closing vertex is harmless), in either order (clockwise or
counter-clockwise). Everything here works in the pad's local East-North-Up tangent plane
(:func:`dispersion.geo.geodetic_to_enu`), the frame the landings are computed in, so that
distances are metres. Edges are straight in that plane (close to geodesics near the pad: a
20 km edge differs from a straight line in latitude/longitude by a few metres).

Geometry is done by shapely 2 (GEOS): validity of the polygon (OGC simple-feature rules, as
explained by ``shapely.validation.explain_validity``), vectorised point-in-polygon
(``shapely.intersects_xy``) and distances (``shapely.distance``).

Definitions
-----------
inside
    A point is inside the range when it lies in the *closed* polygon: a landing exactly on the
    boundary line counts as inside (it has not left the range; with float64 landings this is a
    set of measure zero anyway). NaN points are outside.
margin of an ellipse (:func:`ellipse_margin_m`)
    The signed distance from the filled ellipse E to the boundary. When E lies wholly inside the
    closed polygon P, the smallest distance from E to the boundary line (>= 0; 0 = touching).
    Otherwise minus the largest distance by which E reaches outside P, i.e.
    ``-max over x in E of dist(x, P)`` (the directed Hausdorff distance from E to P; <= 0).
    The margin never increases when the ellipse grows: of two nested ellipses, the larger has
    the smaller (or equal) margin.
"""

import math
import re

import numpy as np
import shapely
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from dispersion import geo
from dispersion.errors import ConfigError

__all__ = ["validate", "enu_vertices", "polygon", "contains", "ellipse_margin_m",
           "shape_margin_m"]

KEY = "[range] `boundary_deg`"
MIN_WIDTH_M = 0.1  # mean width (2 area / perimeter of the hull) below which points are "on a line"
#: Vertices further from the pad than this are refused [km]. The boundary is drawn on the pad's
#: tangent plane, where a point at surface distance s from the pad sits at R sin(s / R), short by
#: s^3 / (6 R^2): 33 m at 200 km, 4 km at 1,000 km (R = 6,371 km), by then no range's boundary
#: but a typo (a dropped minus sign, a longitude in the latitude's place).
MAX_VERTEX_DISTANCE_KM = 1000.0
OUTLINE_SPACING_M = 0.5  # target distance between ellipse outline samples
OUTLINE_MIN, OUTLINE_MAX = 64, 1 << 16  # bounds on the number of outline samples
_QUAD_SEGS = 64  # buffer arcs: 4 * 64 segments per full circle


# --------------------------------------------------------------------------------------------
# geometry in the pad's plane


def enu_vertices(points_deg, pad_lat_deg, pad_lon_deg, pad_elevation_m):
    """Boundary vertices projected on the pad's tangent plane.

    Parameters
    ----------
    points_deg : array_like, shape (V, 2)
        ``[latitude_deg, longitude_deg]`` pairs. [deg]
    pad_lat_deg, pad_lon_deg : float
        The pad. [deg]
    pad_elevation_m : float
        The pad's height; the vertices are taken at the same height. [m]

    Returns
    -------
    east, north : ndarray, shape (V,)
        [m]
    """
    pts = np.asarray(points_deg, dtype=float).reshape(-1, 2)
    east, north, _ = geo.geodetic_to_enu(pts[:, 0], pts[:, 1], pad_elevation_m, pad_lat_deg,
                                         pad_lon_deg, pad_elevation_m)
    return np.asarray(east, dtype=float), np.asarray(north, dtype=float)


def polygon(boundary):
    """The boundary as a prepared shapely Polygon, exterior ring counter-clockwise.

    Parameters
    ----------
    boundary : (east, north) tuple of array_like, shape (V,), or shapely.Polygon
        Vertices on the pad's tangent plane, closed implicitly [m] (what
        :func:`dispersion.stats.boundary_enu` returns); a Polygon is returned as it is.
    """
    if isinstance(boundary, shapely.Polygon):
        return boundary
    east, north = (np.asarray(c, dtype=float).ravel() for c in boundary)
    poly = orient(shapely.Polygon(np.column_stack([east, north])), sign=1.0)
    shapely.prepare(poly)
    return poly


def contains(boundary, east_m, north_m):
    """Which points lie inside the range (closed polygon: on the boundary line counts as inside).

    Parameters
    ----------
    boundary : (east, north) tuple or shapely.Polygon
        See :func:`polygon`. [m]
    east_m, north_m : array_like, broadcastable, e.g. shape (N,)
        Points on the pad's tangent plane. [m]

    Returns
    -------
    ndarray of bool
        True inside or on the boundary; False outside and for NaN points.

    Notes
    -----
    ``shapely.intersects_xy`` on a prepared polygon (GEOS indexed point-in-area locator),
    vectorised over the points. Vertex order does not matter.
    """
    x = np.asarray(east_m, dtype=float)
    y = np.asarray(north_m, dtype=float)
    inside = np.asarray(shapely.intersects_xy(polygon(boundary), x, y), dtype=bool)
    return inside & np.isfinite(x) & np.isfinite(y)


# --------------------------------------------------------------------------------------------
# ellipse margins


def _outline_count(semi_major_m):
    n = math.ceil(2.0 * math.pi * semi_major_m / OUTLINE_SPACING_M)
    return int(min(max(n, OUTLINE_MIN), OUTLINE_MAX))


def ellipse_margin_m(boundary, center_east_m, center_north_m, semi_major_m, semi_minor_m,
                     orientation_deg):
    """Signed distance from a filled ellipse to the range boundary. [m]

    Parameters
    ----------
    boundary : (east, north) tuple or shapely.Polygon
        See :func:`polygon`. [m]
    center_east_m, center_north_m : float
        Ellipse centre on the pad's tangent plane. [m]
    semi_major_m, semi_minor_m : float
        Semi-axes (>= 0; zero gives a segment or a point). [m]
    orientation_deg : float
        Azimuth of the major axis, clockwise from north. [deg]

    Returns
    -------
    float
        Positive (or 0): the ellipse lies wholly inside the closed polygon P, and this is the
        smallest distance from it to the boundary line. Negative: the ellipse crosses or leaves
        the boundary, and this is minus the largest distance by which it reaches outside,
        ``-max over x in E of dist(x, P)``. A zero-size ellipse is its centre point: the distance
        to the boundary line, or minus the distance to the range.

    Notes
    -----
    The ellipse is replaced by the polygon of n points of its outline at equal steps of the
    eccentric anomaly, n = 2 pi a / 0.5 m clipped to [64, 65536] (a = semi-major axis). That
    polygon is inscribed and lies within a (1 - cos(pi/n)) of the true ellipse (the chord
    sagitta of the unit circle, scaled by the affine map onto the ellipse; below 1 mm for a up
    to 100 km), so:

    - inside: the GEOS distance between the polygon and the boundary line is exact for the
      polygon; error <= a (1 - cos(pi/n)).
    - outside: the overshoot is the largest distance of the n outline points from P (GEOS
      point-polygon distance). Distance to P is 1-Lipschitz, so missing the edge between two
      samples costs at most half an edge, a sin(pi/n): |error| <= a sin(pi/n) + a (1 - cos(pi/n)),
      i.e. <= 0.25 m while a <= 5.2 km and <= pi a / 65536 beyond (0.5 m at 10 km, 4.8 m at
      100 km). An outline polygon that crosses the boundary only between two samples gives minus
      that bound (never 0 or more).
    - The farthest point can also lie inside the ellipse, not on its outline, when the outside of
      P reaches into the ellipse from several sides (a bay of the outside enclosed by it). Every
      result is checked: the ellipse must be covered by P grown by the overshoot plus the bound
      (GEOS buffer, 64 segments per quarter circle, inscribed, so grown by a factor
      1 / cos(pi/256) = 1 + 7.5e-5 to be sure). If it is not, the overshoot is found by bisection
      on r for "the ellipse lies within P buffered by r", to 0.01 m and the same 7.5e-5.

    Shapely 2 / GEOS: ``shapely.distance``, ``covers``, ``buffer``.
    """
    poly = polygon(boundary)
    a, b = sorted((abs(float(semi_major_m)), abs(float(semi_minor_m))), reverse=True)
    ce, cn = float(center_east_m), float(center_north_m)
    if not all(map(math.isfinite, (a, b, ce, cn, float(orientation_deg)))):
        return float("nan")
    if a == 0.0:
        pt = shapely.Point(ce, cn)
        if poly.covers(pt):
            return float(shapely.distance(poly.exterior, pt))
        return -float(shapely.distance(poly, pt))

    n = _outline_count(a)
    th = math.radians(orientation_deg)
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ca, sb = a * np.cos(t), b * np.sin(t)
    # major axis along (sin th, cos th) (east, north), minor axis along (-cos th, sin th)
    east = ce + ca * math.sin(th) - sb * math.cos(th)
    north = cn + ca * math.cos(th) + sb * math.sin(th)
    xy = np.column_stack([east, north])
    if b > 0.0:
        shape = shapely.Polygon(xy)
        if not shape.is_valid:  # so thin that rounding folds it: treat as the major axis
            shape = None
    else:
        shape = None
    if shape is None:
        u = np.array([a * math.sin(th), a * math.cos(th)])
        shape = shapely.LineString([(ce - u[0], cn - u[1]), (ce + u[0], cn + u[1])])
    outline = shape.exterior if isinstance(shape, shapely.Polygon) else shape

    if poly.covers(shape):
        return float(shapely.distance(poly.exterior, outline))

    over = float(np.max(shapely.distance(poly, shapely.points(xy))))
    half_edge = a * math.sin(math.pi / n) + a * (1.0 - math.cos(math.pi / n))
    if over == 0.0:  # crosses between two samples: by at most the error bound, kept negative
        return -half_edge
    cos_arc = math.cos(math.pi / (4 * _QUAD_SEGS))
    hi = (over + half_edge) / cos_arc + 1e-6
    if poly.buffer(hi, quad_segs=_QUAD_SEGS).covers(shape):
        return -over
    # The farthest point is inside the ellipse: bisection. Any point of E is within b of the
    # outline, so the overshoot is below over + b (+ the outline error).
    return -_overshoot(poly, shape, over, (over + b + half_edge) / cos_arc + 1e-6)


def _overshoot(poly, shape, lo, hi):
    """The least r in [lo, hi] for which ``poly`` grown by r covers ``shape``, to 0.01 m
    (bisection; ``hi`` must cover it). [m]"""
    while hi - lo > 0.01:
        mid = 0.5 * (lo + hi)
        if poly.buffer(mid, quad_segs=_QUAD_SEGS).covers(shape):
            hi = mid
        else:
            lo = mid
    return hi


def shape_margin_m(boundary, shape):
    """Signed distance from a polygonal region (a landing zone) to the range boundary. [m]

    Parameters
    ----------
    boundary : (east, north) tuple or shapely.Polygon
        See :func:`polygon`. [m]
    shape : shapely (Multi)Polygon
        The region, on the pad's tangent plane. [m]

    Returns
    -------
    float or None
        As :func:`ellipse_margin_m`: positive (or 0), the region lies wholly inside and this is
        its smallest distance to the boundary line (GEOS, exact for the polygons); negative,
        minus the largest distance by which it reaches outside: the largest distance of its
        vertices from the range, checked by covering the region with the range grown by that
        much (GEOS buffer, grown by 1 / cos(pi/256) to be sure of the arcs) and otherwise found
        by bisection to 0.01 m (a point inside an edge or inside the region can lie farther out
        than every vertex when the outside reaches in). None for an empty region.
    """
    poly = polygon(boundary)
    if shape is None or shape.is_empty:
        return None
    if poly.covers(shape):
        return float(shapely.distance(poly.exterior, shape))
    xy = shapely.get_coordinates(shape)
    over = float(np.max(shapely.distance(poly, shapely.points(xy))))
    cos_arc = math.cos(math.pi / (4 * _QUAD_SEGS))
    if over > 0.0 and poly.buffer(over / cos_arc + 1e-6, quad_segs=_QUAD_SEGS).covers(shape):
        return -over
    x0, y0, x1, y1 = shape.bounds
    return -_overshoot(poly, shape, over, (over + math.hypot(x1 - x0, y1 - y0)) / cos_arc + 1e-6)


# --------------------------------------------------------------------------------------------
# validation at load


def _latlon_text(east, north, pad):
    lat, lon, _ = geo.enu_to_geodetic(east, north, 0.0, *pad)
    return f"[{float(lat):.5f}, {float(lon):.5f}]"


def _crossing_edges(xy, index):
    """First pair of edges of the closed ring ``xy`` (V, 2) that meet other than at a shared
    vertex, as a text naming the user's point numbers ``index``; None when none is found."""
    v = len(xy)
    edges = shapely.linestrings(np.stack([xy, np.roll(xy, -1, axis=0)], axis=1))
    tree = shapely.STRtree(edges)
    left, right = tree.query(edges, predicate="intersects")
    for i, j in zip(left.tolist(), right.tolist()):
        if j <= i:
            continue
        adjacent = j == i + 1 or (i == 0 and j == v - 1)
        if adjacent and shapely.intersection(edges[i], edges[j]).geom_type == "Point":
            continue  # the shared vertex
        def name(k):
            return f"point {index[k]} to point {index[(k + 1) % v]}"
        verb = "overlaps" if adjacent else "crosses"
        return f"the edge from {name(i)} {verb} the edge from {name(j)}"
    return None


def validate(points_deg, pad_lat_deg, pad_lon_deg, pad_elevation_m, where=KEY):
    """Check a range boundary; raise ConfigError (one line starting with ``where``) if it is bad.

    Parameters
    ----------
    points_deg : sequence of (float, float)
        ``[latitude_deg, longitude_deg]`` vertices as given (finite numbers). [deg]
    pad_lat_deg, pad_lon_deg, pad_elevation_m : float
        The site's pad. [deg, deg, m]
    where : str
        Prefix of the message, e.g. ``"sites/x.toml: [range] `boundary_deg`"``.

    Raises
    ------
    ConfigError
        Fewer than 3 distinct points; latitude outside [-90, 90] or longitude outside
        [-180, 360]; vertices that look like [longitude, latitude] pairs (a latitude beyond 90
        whose swapped pair is valid, or a pad outside the polygon but inside the swapped one);
        zero area (collinear points); a polygon that is not simple (edges crossing or touching:
        says which edges and where, with GEOS's reason); the pad outside the closed polygon
        (with its distance to the boundary).

    Notes
    -----
    A closing vertex equal to the first, and a vertex repeated consecutively, are dropped.
    Either vertex order is fine. Validity is OGC simple-feature validity as GEOS checks it
    (``shapely.validation.explain_validity``) on the polygon projected on the pad's plane.
    """
    swap_hint = "looks like [longitude, latitude] pairs; give [latitude_deg, longitude_deg]"
    pts = np.asarray(points_deg, dtype=float).reshape(-1, 2)
    index = np.arange(len(pts))
    keep = np.any(pts != np.roll(pts, 1, axis=0), axis=1)  # drop consecutive repeats, and closing
    if not keep.any():
        keep[0] = True
    pts, index = pts[keep], index[keep]
    distinct = len(np.unique(pts, axis=0))
    if distinct < 3:
        raise ConfigError(f"{where} must have at least 3 distinct [latitude_deg, longitude_deg] "
                          f"points, got {distinct}")

    lat, lon = pts[:, 0], pts[:, 1]
    bad_lat = np.abs(lat) > 90.0
    bad_lon = (lon < -180.0) | (lon > 360.0)
    if bad_lat.any() or bad_lon.any():
        k = int(index[np.argmax(bad_lat | bad_lon)])
        if bad_lat.any() and np.all(np.abs(lon) <= 90.0) and np.all(np.abs(lat) <= 360.0):
            raise ConfigError(f"{where} {swap_hint} (point {k} has latitude "
                              f"{points_deg[k][0]!r}, beyond 90)")
        raise ConfigError(f"{where} point {k} must have |latitude| <= 90 and longitude in "
                          f"[-180, 360], got {list(points_deg[k])!r}")

    pad = (float(pad_lat_deg), float(pad_lon_deg), float(pad_elevation_m))

    far = geo.great_circle_km(pad[0], pad[1], lat, lon)
    if np.any(far > MAX_VERTEX_DISTANCE_KM):
        k = int(np.argmax(far))
        raise ConfigError(f"{where} point {int(index[k])} {list(points_deg[int(index[k])])!r} "
                          f"is {far[k]:,.0f} km from the pad, more than "
                          f"{MAX_VERTEX_DISTANCE_KM:,.0f} km: a typo (a sign, swapped "
                          f"latitude and longitude)?")
    east, north = enu_vertices(pts, *pad)
    xy = np.column_stack([east, north])
    hull = shapely.convex_hull(shapely.multipoints(xy))
    # Collinear in latitude/longitude is not exactly collinear on the plane (a meridian off the
    # pad projects to a slight curve), hence a width rather than an area test.
    if 2.0 * hull.area < MIN_WIDTH_M * hull.length:
        raise ConfigError(f"{where} encloses no area ({hull.area:.3g} m^2 for "
                          f"{hull.length / 2:.0f} m of length): its points lie on one line")

    poly = shapely.Polygon(xy)
    if not poly.is_valid:
        reason = explain_validity(poly)
        m = re.match(r"\s*([^\[]+?)\s*\[\s*(\S+)\s+(\S+)\s*\]", reason)
        what, at = reason, ""
        if m:
            what, at = m.group(1), f" near {_latlon_text(float(m.group(2)), float(m.group(3)), pad)}"
        edges = _crossing_edges(xy, index)
        raise ConfigError(f"{where} is not a simple polygon ({what}{at}"
                          + (f": {edges}" if edges else "")
                          + "); list the vertices in order around the boundary")

    origin = shapely.Point(0.0, 0.0)
    if not poly.covers(origin):
        if np.all(np.abs(lon) <= 90.0):
            se, sn = enu_vertices(pts[:, ::-1], *pad)
            swapped = shapely.Polygon(np.column_stack([se, sn]))
            if swapped.is_valid and swapped.covers(origin):
                raise ConfigError(f"{where} {swap_hint} (the pad is outside the polygon as "
                                  f"given, inside it with each pair swapped)")
        d = float(shapely.distance(poly, origin))
        raise ConfigError(f"{where} does not contain the pad ([site] latitude_deg, "
                          f"longitude_deg = {pad[0]:g}, {pad[1]:g}): the pad is {d:.0f} m "
                          f"outside the boundary")
