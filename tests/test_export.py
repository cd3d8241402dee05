"""KML and GeoJSON landing zones (dispersion.export)."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely
from test_stats import without_zone, without_zones

from dispersion import export, stats

from conftest_post import make_run

NS = {"k": "http://www.opengis.net/kml/2.2"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    run = make_run(tmp_path_factory.mktemp("exp"), n=3000, rocket_name="<b>R&D</b> \"rocket\"", site_name="Hisar & <range>")
    return run, stats.write_summary(run)


def _ring_area(ring):
    x = np.array([p[0] for p in ring])
    y = np.array([p[1] for p in ring])
    return 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])


def test_kml_parses_with_one_folder_per_scenario(run):
    run_dir, summary = run
    path = export.write_kml(run_dir, summary)
    assert path == run_dir / "landing.kml"
    root = ET.parse(path).getroot()
    doc = root.find("k:Document", NS)
    folders = doc.findall("k:Folder", NS)
    assert len(folders) == 3
    names = [f.find("k:name", NS).text for f in folders]
    assert names == [export.SCENARIO_LABELS[s] for s in ("main", "drogue", "ballistic")]
    for f in folders:
        polys = f.findall("k:Placemark/k:Polygon", NS)
        assert len(polys) == 5  # 4 containment + 3-sigma
        for poly in polys:
            text = poly.find("k:outerBoundaryIs/k:LinearRing/k:coordinates", NS).text.split()
            pts = [tuple(map(float, t.split(","))) for t in text]
            assert len(pts) == 73 and pts[0] == pts[-1]
            for lon, lat, h in pts:  # lon,lat order, not lat,lon
                assert 33.6 < lon < 33.8 and 38.3 < lat < 38.5 and h == 0
        pm = f.findall("k:Placemark/k:MultiGeometry", NS)
        assert len(pm) == 1 and len(pm[0]) <= 500
    pad = doc.find("k:Placemark/k:Point/k:coordinates", NS).text.split(",")
    assert float(pad[0]) == pytest.approx(33.711) and float(pad[1]) == pytest.approx(38.398)


def test_kml_escapes_user_text(run):
    run_dir, summary = run
    text = export.write_kml(run_dir, summary).read_text()
    assert "<b>" not in text and "&lt;b&gt;R&amp;D&lt;/b&gt;" in text
    assert "Hisar &amp; &lt;range&gt;" in text
    ET.fromstring(text.encode())


def test_kml_boundary_polygon(run):
    run_dir, summary = run
    root = ET.parse(export.write_kml(run_dir, summary, points=False)).getroot()
    pms = root.findall("k:Document/k:Placemark", NS)
    bnd = [p for p in pms if p.find("k:name", NS).text == "Range boundary"]
    assert len(bnd) == 1
    coords = bnd[0].find(".//k:coordinates", NS).text.split()
    assert len(coords) == 5 and coords[0] == coords[-1]
    names = [pm.find("k:name", NS).text for pm in root.iter(f"{{{NS['k']}}}Placemark")]
    assert not [x for x in names if "landings" in x]  # points=False: no landing points


def test_geojson_rfc7946_structure(run):
    run_dir, summary = run
    path = export.write_geojson(run_dir, summary)
    doc = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict {c}"))
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("pad") == 1 and kinds.count("boundary") == 1 and kinds.count("ellipse") == 15
    for f in doc["features"]:
        assert f["type"] == "Feature"
        g = f["geometry"]
        if g["type"] == "Polygon":
            ext = g["coordinates"][0]
            assert len(ext) >= 4 and ext[0] == ext[-1]
            assert _ring_area(ext) > 0  # counterclockwise exterior (right-hand rule)
            for lon, lat in ext:
                assert 33.6 <= lon <= 33.8 and 38.3 <= lat <= 38.5
        elif g["type"] == "Point":
            lon, lat = g["coordinates"]
            assert lon == pytest.approx(33.711) and lat == pytest.approx(38.398)
    e = [f for f in doc["features"] if f["properties"]["kind"] == "ellipse"]
    props = e[0]["properties"]
    assert set(props) >= {"scenario", "p", "semi_major_m", "semi_minor_m", "orientation_deg", "center_lat_deg", "center_lon_deg"}
    assert {f["properties"]["p"] for f in e} == {0.5, 0.9, 0.95, 0.99, "three_sigma"}
    # the ellipse's centre property matches the mean landing point
    main95 = next(f for f in e if f["properties"]["scenario"] == "main" and f["properties"]["p"] == 0.95)
    ring = np.array(main95["geometry"]["coordinates"][0][:-1])
    assert ring[:, 0].mean() == pytest.approx(main95["properties"]["center_lon_deg"], abs=1e-6)
    assert ring[:, 1].mean() == pytest.approx(main95["properties"]["center_lat_deg"], abs=1e-6)


def test_clockwise_boundary_is_reoriented(tmp_path):
    cw = [[38.46, 33.62], [38.46, 33.80], [38.33, 33.80], [38.33, 33.62]]  # N edge W->E: clockwise
    run = make_run(tmp_path, n=100, boundary=cw)
    doc = json.loads(export.write_geojson(run).read_text())
    b = next(f for f in doc["features"] if f["properties"]["kind"] == "boundary")
    assert _ring_area(b["geometry"]["coordinates"][0]) > 0


def test_degenerate_clouds_export_valid_geometries(tmp_path):
    n = 200
    t = np.linspace(-100, 100, n)
    run = make_run(tmp_path, n=n, landings={"main": (t, t), "drogue": (np.full(n, 5.0), np.full(n, 7.0))})
    summary = stats.write_summary(run)
    doc = json.loads(export.write_geojson(run, summary).read_text())
    types = {(f["properties"].get("scenario"), f["geometry"]["type"]) for f in doc["features"] if f["properties"]["kind"] == "ellipse"}
    assert ("main", "LineString") in types and ("drogue", "Point") in types and ("ballistic", "Polygon") in types
    ET.parse(export.write_kml(run, summary))


def test_one_parachute_and_no_boundary(tmp_path):
    run = make_run(tmp_path, n=100, scenarios=("main", "ballistic"), boundary=None)
    summary = stats.write_summary(run)
    root = ET.parse(export.write_kml(run, summary)).getroot()
    assert len(root.findall("k:Document/k:Folder", NS)) == 2
    doc = json.loads(export.write_geojson(run, summary).read_text())
    assert not [f for f in doc["features"] if f["properties"]["kind"] == "boundary"]
    assert {f["properties"].get("scenario") for f in doc["features"] if f["properties"]["kind"] == "ellipse"} == {"main", "ballistic"}


def test_summary_defaults_to_summary_json(tmp_path):
    run = make_run(tmp_path, n=50)
    export.write_kml(run)  # no summary.json yet: computed
    export.write_geojson(run, path=tmp_path / "x.geojson")
    assert (run / "landing.kml").exists() and (tmp_path / "x.geojson").exists()
    assert not list(run.glob(".landing*"))


# ------------------------------------------------------------------------------ landing zones


def _kml_ring(ring):
    pts = [tuple(map(float, c.split(","))) for c in ring.find("k:LinearRing/k:coordinates", NS).text.split()]
    assert pts[0] == pts[-1] and all(h == 0 for _, _, h in pts)
    return [(lon, lat) for lon, lat, _ in pts]


def test_kml_zones_folder_per_scenario(run):
    run_dir, summary = run
    root = ET.parse(export.write_kml(run_dir, summary)).getroot()
    doc = root.find("k:Document", NS)
    assert doc.find("k:Style[@id='zone']/k:PolyStyle/k:fill", NS).text == "1"
    for s, folder in zip(("main", "drogue", "ballistic"), doc.findall("k:Folder", NS)):
        zf = folder.findall("k:Folder", NS)
        assert [f.find("k:name", NS).text for f in zf] == ["zones"]
        pms = zf[0].findall("k:Placemark", NS)
        zones = summary["landing"][s]["zones"]
        assert [pm.find("k:name", NS).text for pm in pms] == [
            f"{s} {int(round(100 * z['p']))} % zone (95 % confidence)" for z in zones]
        assert f"{s} 99 % zone (95 % confidence)" in [pm.find("k:name", NS).text for pm in pms]
        for pm, z in zip(pms, zones):
            assert pm.find("k:styleUrl", NS).text == "#zone"
            desc = pm.find("k:description", NS).text
            assert f"area {z['area_m2'] / 1e6:.3f} km²" in desc
            assert f"{100 * z['containment_in_sample']:.2f} %" in desc
            polys = pm.findall("k:MultiGeometry/k:Polygon", NS)
            assert len(polys) == z["polygon_count"] >= 1
            outer = [_kml_ring(poly.find("k:outerBoundaryIs", NS)) for poly in polys]
            for ring in outer:  # lon,lat order, within the range
                assert all(33.6 < lon < 33.8 and 38.3 < lat < 38.5 for lon, lat in ring)
            # the outline is the summary's (its [lat, lon] as lon,lat)
            area = sum(shapely.Polygon(r).area for r in outer)
            ref = sum(shapely.Polygon(np.asarray(r)[:, ::-1]).area for r in z["polygons_deg"])
            assert area == pytest.approx(ref, rel=1e-6)


def test_geojson_zones_are_oriented_multipolygons(run):
    run_dir, summary = run
    doc = json.loads(export.write_geojson(run_dir, summary).read_text())
    zones = [f for f in doc["features"] if f["properties"]["kind"] == "zone"]
    assert len(zones) == sum(len(summary["landing"][s]["zones"]) for s in summary["scenarios"]) == 12
    assert all(f["properties"]["kind"] == "ellipse" for f in doc["features"]
               if "semi_major_m" in f["properties"])
    for f in zones:
        props, geom = f["properties"], f["geometry"]
        assert geom["type"] == "MultiPolygon"
        z = next(z for z in summary["landing"][props["scenario"]]["zones"] if z["p"] == props["p"])
        assert props["confidence"] == 0.95 and props["area_m2"] == z["area_m2"]
        assert props["containment_in_sample"] == z["containment_in_sample"]
        assert props["name"] == f"{props['scenario']} {int(round(100 * z['p']))} % zone (95 % confidence)"
        shape = shapely.geometry.shape(geom)
        assert shape.is_valid and len(shape.geoms) == z["polygon_count"]
        for poly, rings in zip(shape.geoms, geom["coordinates"]):
            assert poly.exterior.is_ccw  # RFC 7946: outer rings counterclockwise
            assert not any(r.is_ccw for r in poly.interiors)  # holes clockwise
            assert rings[0][0] == rings[0][-1]
            assert all(33.6 < lon < 33.8 and 38.3 < lat < 38.5 for lon, lat in rings[0])
        # [lon, lat] positions: the zone lies around the scenario's mean landing point
        blk = summary["landing"][props["scenario"]]
        if z["p"] == 0.99:
            assert shape.contains(shapely.Point(blk["center_lon_deg"], blk["center_lat_deg"]))


def test_zone_holes_are_exported_clockwise(run, tmp_path):
    run_dir, summary = run
    s = json.loads(json.dumps(summary))
    lat0, lon0 = 38.40, 33.71


    def square(r, ccw):  # a [lat, lon] ring, counterclockwise or not in the (lon, lat) plane
        xy = [(-r, -r), (r, -r), (r, r), (-r, r), (-r, -r)]
        return [[lat0 + y, lon0 + x] for x, y in (xy if ccw else xy[::-1])]

    # both rings the wrong way round for RFC 7946: the export must turn them
    z = dict(s["landing"]["main"]["zones"][0], polygons_deg=[square(0.01, False)],
             holes_deg=[[square(0.002, True)]], polygon_count=1)
    s["landing"]["main"]["zones"] = [z]
    doc = json.loads(export.write_geojson(run_dir, s, path=tmp_path / "z.geojson").read_text())
    f = next(f for f in doc["features"] if f["properties"]["kind"] == "zone")
    outer, hole = f["geometry"]["coordinates"][0]
    assert _ring_area(outer) > 0 > _ring_area(hole)
    poly = shapely.geometry.shape(f["geometry"]).geoms[0]
    assert poly.exterior.is_ccw and not poly.interiors[0].is_ccw
    assert poly.area == pytest.approx(0.02**2 - 0.004**2)
    root = ET.parse(export.write_kml(run_dir, s, path=tmp_path / "z.kml")).getroot()
    poly = root.find(".//k:Folder[k:name='zones']/k:Placemark/k:MultiGeometry/k:Polygon", NS)
    inner = poly.findall("k:innerBoundaryIs", NS)
    assert len(inner) == 1 and len(_kml_ring(inner[0])) == 5


def test_exports_without_zones_or_without_a_99_zone(run, tmp_path):
    run_dir, summary = run
    old = without_zones(summary)  # a summary written before the zones
    root = ET.parse(export.write_kml(run_dir, old, path=tmp_path / "old.kml")).getroot()
    assert not root.findall(".//k:Folder[k:name='zones']", NS)
    assert "landing zones" not in root.find("k:Document/k:description", NS).text
    doc = json.loads(export.write_geojson(run_dir, old, path=tmp_path / "old.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert "zone" not in kinds and kinds.count("ellipse") == 15
    for legacy in (False, True):
        s = without_zone(summary, "main", 0.99, legacy=legacy)
        root = ET.parse(export.write_kml(run_dir, s, path=tmp_path / "n.kml")).getroot()
        main_zones = root.find("k:Document/k:Folder/k:Folder[k:name='zones']", NS)
        assert "No zone at 99 %: too few landings (test)" in main_zones.find("k:description", NS).text
        assert len(main_zones.findall("k:Placemark", NS)) == 3
        doc = json.loads(export.write_geojson(run_dir, s, path=tmp_path / "n.geojson").read_text())
        ps = {f["properties"]["p"] for f in doc["features"]
              if f["properties"]["kind"] == "zone" and f["properties"]["scenario"] == "main"}
        assert ps == {0.5, 0.9, 0.95}


def test_small_run_exports_only_the_zones_it_has(tmp_path):
    run = make_run(tmp_path, n=400)  # about 200 calibrate: no 99 % zone (299 needed)
    summary = stats.write_summary(run)
    doc = json.loads(export.write_geojson(run, summary).read_text())
    ps = sorted({f["properties"]["p"] for f in doc["features"] if f["properties"]["kind"] == "zone"})
    assert ps and 0.99 not in ps
    root = ET.parse(export.write_kml(run, summary)).getroot()
    for folder in root.findall("k:Document/k:Folder/k:Folder[k:name='zones']", NS):
        assert "No zone at 99 %: too few landings" in folder.find("k:description", NS).text
