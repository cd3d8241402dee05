"""KML and GeoJSON landing zones (dispersion.export)."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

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
    assert not root.findall(".//k:MultiGeometry", NS)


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
