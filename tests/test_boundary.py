"""The range boundary (dispersion.boundary, SPEC 3.3 config rules, SPEC 3.5 ellipse margins).

Bad boundaries are ConfigErrors naming the file and ``[range] `boundary_deg```, and exit 2 from
``dispersion run`` with nothing written; landings are counted against the closed polygon whatever
the vertex order, concavities included; ellipse margins are checked against analytic values.
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import shapely

from dispersion import boundary, cli, config, geo, stats
from dispersion.errors import ConfigError

from conftest_post import AKSARAY_BOUNDARY, PAD, make_run

ROOT = Path(__file__).resolve().parents[1]
SITE_TEXT = (ROOT / "sites" / "aksaray.toml").read_text()
OLD_BOUNDARY = "boundary_deg = [[38.46, 33.62], [38.46, 33.80], [38.33, 33.80], [38.33, 33.62]]"
PAD_LAT, PAD_LON, PAD_H = PAD["latitude_deg"], PAD["longitude_deg"], PAD["elevation_m"]
KEY = re.escape("[range] `boundary_deg`")


def site_with(tmp_path, points, name="site.toml"):
    assert OLD_BOUNDARY in SITE_TEXT
    path = tmp_path / name
    path.write_text(SITE_TEXT.replace(OLD_BOUNDARY, f"boundary_deg = {json.dumps(points)}"))
    return path


def parallel_m(dlon_deg, lat_deg=PAD_LAT):
    """Length of dlon along the parallel at lat on the WGS84 ellipsoid (N cos(lat) dlon). [m]"""
    phi = math.radians(lat_deg)
    n = geo.WGS84_A / math.sqrt(1.0 - geo.WGS84_F * (2.0 - geo.WGS84_F) * math.sin(phi) ** 2)
    return n * math.cos(phi) * math.radians(dlon_deg)


BOX = AKSARAY_BOUNDARY  # 38.33..38.46 N, 33.62..33.80 E around the pad 38.398 N 33.711 E
BAD = {
    "two distinct points": ([[38.46, 33.62], [38.46, 33.80], [38.46, 33.62], [38.46, 33.80]],
                            r"at least 3 distinct .* got 2"),
    # vertices 0, 2, 1, 3 of the box: the diagonals 0-1 and 2-3 cross (at the box's centre)
    "bow tie": ([BOX[0], BOX[2], BOX[1], BOX[3]],
                r"is not a simple polygon \(Self-intersection near \[38\.39\d*, 33\.71\d*\]: "
                r"the edge from point 0 to point 1 crosses the edge from point 2 to point 3\)"),
    # a figure eight through one vertex given twice (points 2 and 5)
    "touches itself": ([[38.46, 33.62], [38.46, 33.80], [38.40, 33.71], [38.33, 33.80],
                        [38.33, 33.62], [38.40, 33.71]],
                       r"is not a simple polygon \(Ring Self-intersection near \[38\.4000\d, "
                       r"33\.7100\d\]"),
    "collinear": ([[38.30, 33.711], [38.40, 33.711], [38.50, 33.711]], r"encloses no area"),
    "pad outside": ([[38.46, 33.72], [38.46, 33.80], [38.33, 33.80], [38.33, 33.72]],
                    r"does not contain the pad .*: the pad is (\d+) m outside the boundary"),
    "swapped": ([[lon, lat] for lat, lon in BOX],
                r"looks like \[longitude, latitude\] pairs; give \[latitude_deg, longitude_deg\]"),
    "latitude beyond 90, swapped": ([[33.62, 38.46], [133.80, 38.46], [33.80, 38.33]],
                                    r"looks like \[longitude, latitude\] pairs.*point 1 has "
                                    r"latitude 133\.8"),
    "latitude beyond 90": ([[38.46, 133.62], [98.46, 133.80], [38.33, 133.80]],
                           r"point 1 must have \|latitude\| <= 90"),
    # a dropped minus sign: 33.62 W instead of E, 5,800 km away
    "vertex far away": ([[38.46, 33.62], [38.46, 33.80], [38.33, 33.80], [38.33, -33.62]],
                        r"point 3 \[38\.33, -33\.62\] is 5,\d{3} km from the pad, more than "
                        r"1,000 km"),
    "longitude beyond 360": ([[38.46, 33.62], [38.46, 433.80], [38.33, 33.80]],
                             r"point 1 must have \|latitude\| <= 90 and longitude in \[-180, 360\]"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_boundary_is_a_config_error_naming_file_and_key(tmp_path, case):
    points, pattern = BAD[case]
    path = site_with(tmp_path, points)
    with pytest.raises(ConfigError) as info:
        config.load_site(path)
    message = str(info.value)
    assert "\n" not in message
    assert re.match(re.escape(f"{path.resolve()}: ") + KEY + " ", message), message
    found = re.search(pattern, message)
    assert found, message
    if case == "pad outside":
        # the pad is 0.009 deg of longitude west of the west edge (33.72 E)
        assert float(found.group(1)) == pytest.approx(parallel_m(33.72 - PAD_LON), abs=1.0)


@pytest.mark.parametrize("case", list(BAD))
def test_bad_boundary_run_is_exit_2_and_writes_nothing(tmp_path, capsys, case):
    site = site_with(tmp_path, BAD[case][0])
    out = tmp_path / "out"
    code = cli.main(["run", str(ROOT / "configs" / "thesis-rocket.toml"), str(site), "-n", "4",
                     "--out", str(out)])
    assert code == 2
    _, err = capsys.readouterr()
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "site.toml" in lines[0] and "[range] `boundary_deg`" in lines[0], err
    assert not out.exists()


@pytest.mark.parametrize("points", [BOX, BOX[::-1], BOX + [BOX[0]], BOX[::-1] + [BOX[-1]],
                                    [BOX[0], BOX[1], BOX[1], BOX[2], BOX[3]]],
                         ids=["clockwise", "counterclockwise", "closed", "counterclockwise closed",
                              "repeated vertex"])
def test_good_boundaries_load_as_given(tmp_path, points):
    site = config.load_site(site_with(tmp_path, points))
    assert site.boundary_deg == tuple(tuple(p) for p in points)


# --------------------------------------------------------------------------------------------
# point in polygon


def test_contains_closed_polygon_nan_outside_and_either_order():
    sq = (np.array([0.0, 10.0, 10.0, 0.0]), np.array([0.0, 0.0, 10.0, 10.0]))
    x = np.array([5.0, 15.0, -1.0, 5.0, 9.99, np.nan, 10.0, 0.0, 5.0])
    y = np.array([5.0, 5.0, 5.0, 11.0, 0.01, 5.0, 5.0, 0.0, np.inf])
    want = [True, False, False, False, True, False, True, True, False]  # on an edge = inside
    np.testing.assert_array_equal(boundary.contains(sq, x, y), want)
    np.testing.assert_array_equal(boundary.contains((sq[0][::-1], sq[1][::-1]), x, y), want)
    np.testing.assert_array_equal(stats.points_in_polygon(x, y, *sq), want)


# A U-shaped range in the pad's plane [km]: x in [-5, 5], y in [-2, 8], minus the notch
# x in (-1, 1), y in (1, 8] that opens to the north. The pad (0, 0) is in the base.
U_KM = [(-5, -2), (5, -2), (5, 8), (1, 8), (1, 1), (-1, 1), (-1, 8), (-5, 8)]
U_POINTS_KM = {(0, 4): False, (0, 7.5): False, (-3, 4): True, (3, 4): True, (0, 0): True,
               (0, 1.5): False, (0, 0.5): True, (-3, 8.5): False, (6, 0): False, (-1.5, 7.9): True}


def u_boundary_deg():
    e, n = (np.array(c, dtype=float) * 1e3 for c in zip(*U_KM))
    lat, lon, _ = geo.enu_to_geodetic(e, n, 0.0, PAD_LAT, PAD_LON, PAD_H)
    return [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lat, lon)]


def test_u_shaped_range_counts_the_notch_outside(tmp_path):
    points = u_boundary_deg()
    config.load_site(site_with(tmp_path, points))  # a valid boundary, pad inside
    bnd = stats.boundary_enu(dict(PAD, boundary_deg=points))
    np.testing.assert_allclose(np.column_stack(bnd), np.array(U_KM) * 1e3, atol=0.02)
    xy = np.array(list(U_POINTS_KM), dtype=float) * 1e3
    want = list(U_POINTS_KM.values())
    for ring in (bnd, (bnd[0][::-1], bnd[1][::-1])):
        np.testing.assert_array_equal(boundary.contains(ring, xy[:, 0], xy[:, 1]), want)

    # the same through summarize: 10 rockets at each test point, for both vertex orders
    e = np.repeat(xy[:, 0], 10)
    n = np.repeat(xy[:, 1], 10)
    outside_want = 10 * sum(not v for v in want)
    blocks = []
    for i, ring in enumerate((points, points[::-1])):
        run = make_run(tmp_path, n=e.size, boundary=ring, run_id=f"u{i}",
                       landings={s: (e, n) for s in ("main", "drogue", "ballistic")})
        blocks.append(stats.summarize(run)["landing"]["main"])
    assert blocks[0]["outside_range"]["count"] == blocks[1]["outside_range"]["count"] == outside_want
    assert blocks[0]["boundary_margin_m"] == blocks[1]["boundary_margin_m"]


def test_vertex_order_does_not_change_counts_or_margins(tmp_path):
    # the Aksaray box, with a cloud that spills over its east edge (7.8 km east of the pad)
    rng = np.random.default_rng(7)
    e = rng.normal(6500.0, 1000.0, 3000)
    n = rng.normal(0.0, 800.0, 3000)
    got = []
    for i, ring in enumerate((BOX, BOX[::-1], BOX[::-1] + [BOX[-1]])):
        run = make_run(tmp_path, n=e.size, boundary=ring, run_id=f"o{i}",
                       landings={s: (e, n) for s in ("main", "drogue", "ballistic")})
        blk = stats.summarize(run)["landing"]["main"]
        got.append((blk["outside_range"]["count"], blk["boundary_margin_m"]))
    assert got[0] == got[1] == got[2]
    bnd = stats.boundary_enu(dict(PAD, boundary_deg=BOX))
    # the east edge, vertices 1 and 2 (not due north: meridians converge); no other edge is near
    (x1, x2), (y1, y2) = bnd[0][1:3], bnd[1][1:3]
    assert np.all((n > y2) & (n < y1))
    assert got[0][0] == int(np.count_nonzero(e > x1 + (n - y1) * (x2 - x1) / (y2 - y1)))
    assert got[0][0] > 100 and got[0][1]["ellipse_99"] < 0 and got[0][1]["three_sigma"] < 0


# --------------------------------------------------------------------------------------------
# ellipse margins

H = 5000.0  # half-side of the square range [-H, H]^2
SQUARE = (np.array([-H, H, H, -H]), np.array([-H, -H, H, H]))


def outline_bound(a):
    """The documented error bound of ellipse_margin_m outside (sampling + inscribed polygon). [m]"""
    n = min(max(math.ceil(2 * math.pi * a / boundary.OUTLINE_SPACING_M), boundary.OUTLINE_MIN),
            boundary.OUTLINE_MAX)
    return a * math.sin(math.pi / n) + a * (1 - math.cos(math.pi / n))


def support(a, b, orientation_deg, direction):
    """Support function of a centred ellipse: max over it of x . direction. [m]"""
    th = math.radians(orientation_deg)
    u = np.array([math.sin(th), math.cos(th)])
    w = np.array([-math.cos(th), math.sin(th)])
    return math.hypot(a * np.dot(u, direction), b * np.dot(w, direction))


def test_circle_centred_in_a_square_is_half_side_minus_radius():
    for r in (0.0, 1.0, 1000.0, 4999.0):
        assert boundary.ellipse_margin_m(SQUARE, 0, 0, r, r, 0) == pytest.approx(H - r, abs=1e-6 * H)


def test_circle_crossing_one_edge_overshoots_negative():
    # centre 500 m inside the east edge, radius 1000: reaches 500 m beyond it
    got = boundary.ellipse_margin_m(SQUARE, H - 500, 0, 1000, 1000, 0)
    assert got == pytest.approx(-500.0, abs=outline_bound(1000))
    assert got < 0
    # either order of the square's vertices
    assert boundary.ellipse_margin_m((SQUARE[0][::-1], SQUARE[1][::-1]), H - 500, 0, 1000, 1000,
                                     0) == got


def test_ellipse_rotated_90_deg():
    # a = 3000 along north (orientation 0) reaches 3000 + 3000 = 6000 > H: 1000 m over
    assert boundary.ellipse_margin_m(SQUARE, 0, 3000, 3000, 1000, 0) == pytest.approx(
        -1000.0, abs=outline_bound(3000))
    # turned to east: it reaches 4000 north (1000 m short of the north edge), 3000 east
    assert boundary.ellipse_margin_m(SQUARE, 0, 3000, 3000, 1000, 90) == pytest.approx(
        1000.0, abs=1e-3)


def test_rotated_ellipse_inside_matches_support_functions():
    c = np.array([500.0, -300.0])
    a, b, orient = 3000.0, 1000.0, 30.0
    want = min(H - np.dot(c, d) - support(a, b, orient, d)
               for d in (np.array(v, dtype=float) for v in ((1, 0), (-1, 0), (0, 1), (0, -1))))
    got = boundary.ellipse_margin_m(SQUARE, *c, a, b, orient)
    assert want > 0
    assert got == pytest.approx(want, abs=a * (1 - math.cos(math.pi / 16384)) + 1e-6)


def test_large_ellipse_outside_matches_dense_outline():
    # convex range: the farthest point is on the outline; 10^6 outline points, exact
    # point-to-square distance, as the reference
    ce, cn, a, b, orient = 1000.0, -500.0, 10_000.0, 5000.0, 30.0
    th = math.radians(orient)
    t = np.linspace(0, 2 * np.pi, 1_000_000, endpoint=False)
    e = ce + a * np.cos(t) * math.sin(th) - b * np.sin(t) * math.cos(th)
    n = cn + a * np.cos(t) * math.cos(th) + b * np.sin(t) * math.sin(th)
    want = -np.max(np.hypot(np.maximum(np.abs(e) - H, 0), np.maximum(np.abs(n) - H, 0)))
    got = boundary.ellipse_margin_m(SQUARE, ce, cn, a, b, orient)
    assert got == pytest.approx(want, abs=outline_bound(a) + a * math.pi / 1e6)


def test_zero_size_and_zero_width_ellipses():
    assert boundary.ellipse_margin_m(SQUARE, 100, 200, 0, 0, 0) == pytest.approx(H - 200)
    assert boundary.ellipse_margin_m(SQUARE, H + 1000, H + 1000, 0, 0, 0) == pytest.approx(
        -1000 * math.sqrt(2))
    # a segment of half-length 6000 along east overshoots by 1000; at 45 deg it fits
    assert boundary.ellipse_margin_m(SQUARE, 0, 0, 6000, 0, 90) == pytest.approx(-1000, abs=1e-3)
    assert boundary.ellipse_margin_m(SQUARE, 0, 0, 6000, 0, 45) == pytest.approx(
        H - 6000 / math.sqrt(2), abs=1e-3)


def test_outside_reaching_into_the_ellipse_uses_its_interior():
    # A bay of the outside: a neck 400 m wide from the north edge down to a 4 km square bulb
    # around the centre. A circle of radius 3500 covers the bulb; its outline crosses only
    # the neck (at most 200 m from the range) but its centre is 2000 m from the range.
    bx = [-H, H, H, 200, 200, 2000, 2000, -2000, -2000, -200, -200, -H]
    by = [-H, -H, H, H, 2000, 2000, -2000, -2000, 2000, 2000, H, H]
    bottle = (np.array(bx, float), np.array(by, float))
    assert shapely.Polygon(np.column_stack(bottle)).is_valid
    assert boundary.ellipse_margin_m(bottle, 0, 0, 3500, 3500, 0) == pytest.approx(-2000, abs=0.02)


def test_margin_never_increases_as_the_ellipse_grows():
    got = [boundary.ellipse_margin_m(SQUARE, 2000, 1000, k * 1500, k * 600, 70)
           for k in np.linspace(0, 4, 17)]
    assert np.all(np.diff(got) <= 1e-9) and got[0] > 0 > got[-1]


# --------------------------------------------------------------------------------------------
# summary: boundary_margin_m


def test_summary_margins_of_a_real_run(default_run):
    # conftest's session run of the embedded default: 30 rockets in two chunks, read only
    summary = json.loads((default_run / "summary.json").read_text())
    manifest = json.loads((default_run / "manifest.json").read_text())
    bnd = stats.boundary_enu(manifest["site"]["config"])
    poly = shapely.Polygon(np.column_stack(bnd))
    checked = 0
    for s in summary["scenarios"]:
        blk = summary["landing"][s]
        if not blk["n"]:
            continue
        margins = blk["boundary_margin_m"]
        assert set(margins) == {"ellipse_99", "three_sigma"}
        e99 = next(e for e in blk["ellipses"] if e["p"] == 0.99)
        three = blk["three_sigma"]
        for key, ell in (("ellipse_99", e99), ("three_sigma", three)):
            direct = boundary.ellipse_margin_m(bnd, ell["center_east_m"], ell["center_north_m"],
                                               ell["semi_major_m"], ell["semi_minor_m"],
                                               ell["orientation_deg"])
            assert margins[key] == direct
            if margins[key] >= 0:  # no farther than its centre's distance minus the semi-minor
                centre = shapely.Point(ell["center_east_m"], ell["center_north_m"])
                assert margins[key] <= poly.exterior.distance(centre) - ell["semi_minor_m"] + 1e-6
        # concentric, same axes ratio: the larger ellipse has the smaller margin
        if e99["mahalanobis_radius"] >= 3:
            assert margins["ellipse_99"] <= margins["three_sigma"]
        else:
            assert margins["ellipse_99"] >= margins["three_sigma"]
        checked += 1
    assert checked >= 2
    # the Aksaray box holds the main-parachute landings of this small run with room to spare
    assert summary["landing"]["main"]["outside_range"]["count"] == 0
    assert summary["landing"]["main"]["boundary_margin_m"]["ellipse_99"] > 0


def test_summary_margins_none_without_boundary_or_landings(tmp_path):
    nob = stats.summarize(make_run(tmp_path, n=50, boundary=None, run_id="nob"))
    assert all(nob["landing"][s]["boundary_margin_m"] is None for s in ("main", "drogue", "ballistic"))
    one = stats.summarize(make_run(tmp_path, n=50, scenarios=("main", "ballistic"), run_id="one"))
    assert one["landing"]["drogue"]["n"] == 0
    assert one["landing"]["drogue"]["boundary_margin_m"] == {"ellipse_99": None, "three_sigma": None}
    assert isinstance(one["landing"]["main"]["boundary_margin_m"]["three_sigma"], float)


def test_constant_cloud_margin_is_the_point_distance(tmp_path):
    n = 20
    e, nn = np.full(n, 1000.0), np.full(n, -2000.0)
    run = make_run(tmp_path, n=n, landings={s: (e, nn) for s in ("main", "drogue", "ballistic")},
                   run_id="pt")
    blk = stats.summarize(run)["landing"]["main"]
    bnd = stats.boundary_enu(dict(PAD, boundary_deg=BOX))
    want = shapely.Polygon(np.column_stack(bnd)).exterior.distance(shapely.Point(1000, -2000))
    assert blk["three_sigma"]["semi_major_m"] == 0
    assert blk["boundary_margin_m"]["ellipse_99"] == pytest.approx(want, abs=1e-6)
    assert blk["boundary_margin_m"]["three_sigma"] == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize("points", [BOX, BOX[::-1], BOX + [BOX[0]], u_boundary_deg()[::-1]],
                         ids=["clockwise", "counterclockwise", "closed", "U counterclockwise"])
def test_export_ring_is_closed_counterclockwise_lon_lat(points):
    from dispersion import export

    ring = export._boundary_ring({"boundary_deg": points})
    assert ring[0] == ring[-1] and len(ring) == len({tuple(p) for p in points}) + 1
    assert {tuple(p) for p in ring} == {(lon, lat) for lat, lon in points}  # [lon, lat] order
    lr = shapely.LinearRing(ring)
    assert lr.is_ccw and shapely.Polygon(lr).is_valid  # RFC 7946 3.1.6 right-hand rule
