"""The wind flown, for the record: station facts, CSV headers, the profile table, and the
warnings for wind data that cannot describe the flight (issue 9 items 1 and 2, SPEC 3.3)."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from dispersion import cli, geo, runner, windinfo
from dispersion.atmosphere import geometric_from_geopotential
from dispersion.flight.forces import PointMassForces
from dispersion.wind import KNOT_MPS, components_from, load_profile_csv, load_wyoming

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "wind"
SOUNDING = DATA / "17130-2026-09-15-00Z.html"
SPACEPORT = ROOT / "sites" / "spaceport-america.toml"
AKSARAY = ROOT / "sites" / "aksaray.toml"
ROCKET = ROOT / "configs" / "thesis-rocket.toml"
ANKARA = (39.95, 32.88)  # the station block of SOUNDING

SCHEMA = {"description", "source", "kind", "path", "sha256", "station", "weather", "header",
          "top_agl_m", "bottom_agl_m", "profile", "warnings"}
STATION = {"id", "number", "name", "latitude_deg", "longitude_deg", "elevation_m", "time"}
PROFILE = {"height_agl_m", "speed_mps", "from_deg", "temperature_k", "pressure_pa", "node"}


def haversine_km(lat1, lon1, lat2, lon2, radius_km=6371.0088):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    a = (math.sin((p2 - p1) / 2) ** 2
         + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2) ** 2)
    return 2 * radius_km * math.asin(math.sqrt(a))


def site_file(tmp_path, lat, lon, elevation, wind='model = "power_law"\nspeed_mps = 4.0\n'
              'reference_height_m = 10.0\nexponent = 0.14\nfrom_deg = 300', name="site.toml"):
    path = tmp_path / name
    path.write_text(f"""[site]
name = "Test pad"
latitude_deg = {lat}
longitude_deg = {lon}
elevation_m = {elevation}

[launch]
rail_length_m = 6.0
elevation_deg = 85
azimuth_deg = 0

[wind]
{wind}

[range]
boundary_deg = [[{lat + 0.1}, {lon - 0.1}], [{lat + 0.1}, {lon + 0.1}], [{lat - 0.1}, {lon + 0.1}], [{lat - 0.1}, {lon - 0.1}]]
""")
    return path


def truncated_sounding(tmp_path):
    """SOUNDING without the levels above 700 hPa (3048 gpm, 3049.5 m geometric)."""
    lines = SOUNDING.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("  654.0"))
    end = next(i for i, line in enumerate(lines) if line.startswith("</PRE>"))
    path = tmp_path / "17130-to-700hPa.html"
    path.write_text("\n".join(lines[:first] + lines[end:]) + "\n")
    return path


# --- metadata --------------------------------------------------------------------------------

def test_sounding_station_metadata_from_a_real_file():
    s = load_wyoming(SOUNDING)
    assert (s.station_id, s.station, s.station_name) == ("LTAC", "17130", "Ankara Central")
    assert (s.latitude_deg, s.longitude_deg, s.station_elevation_m) == (39.95, 32.88, 891.0)
    assert s.observation_time == "2026-09-15T00:00:00Z"  # "260915/0000"


def test_sounding_metadata_missing_is_none_not_an_error(tmp_path):
    text = SOUNDING.read_text()
    no_block = tmp_path / "no-block.html"
    no_block.write_text(text[:text.index("<H3>")] + "</PRE></BODY></HTML>\n")
    s = load_wyoming(no_block)
    # the title still gives number, identifier, name and time
    assert (s.station, s.station_id, s.station_name) == ("17130", "LTAC", "Ankara Central")
    assert s.observation_time == "2026-09-15T00:00:00Z"
    assert s.latitude_deg is None and s.longitude_deg is None and s.station_elevation_m is None
    bare = tmp_path / "bare.txt"
    table = text[text.index("<PRE>") + 5:text.index("</PRE>")]
    bare.write_text(table)
    s = load_wyoming(bare)
    assert (s.title, s.station, s.station_id, s.station_name, s.latitude_deg,
            s.observation_time) == (None,) * 6
    assert s.wind_height_msl_m.size == 20


def test_sounding_title_without_identifier_and_bad_time(tmp_path):
    text = SOUNDING.read_text().replace("17130 LTAC Ankara Central", "17130 Ankara Central")
    text = text.replace("260915/0000", "sometime")
    text = text.replace("Station identifier: LTAC", "Station identifier: ")
    path = tmp_path / "s.html"
    path.write_text(text)
    s = load_wyoming(path)
    assert (s.station_id, s.station_name, s.station) == (None, "Ankara Central", "17130")
    assert s.observation_time == "2026-09-15T00:00:00Z"  # from the title instead


def test_csv_header_and_comments_kept(tmp_path):
    assert load_profile_csv(DATA / "hisar-september.csv").header == (
        "# Hisar range, Aksaray: September climatological wind, AGL (illustrative)\n"
        "altitude_m,speed_mps,from_deg")
    path = tmp_path / "w.csv"
    path.write_text("altitude_m,speed_mps,from_deg\n0,1,0\n# late comment\n10,2,0\n")
    assert load_profile_csv(path).header == "altitude_m,speed_mps,from_deg"


# --- the block -------------------------------------------------------------------------------

def test_power_law_block_and_profile_against_the_law():
    inputs = runner.load_inputs(ROCKET, AKSARAY)
    block = windinfo.describe(inputs, 3000.0)
    assert set(block) == SCHEMA and set(block["profile"]) == PROFILE
    assert block["warnings"] == []
    assert (block["source"], block["kind"], block["path"], block["sha256"], block["station"],
            block["header"], block["top_agl_m"], block["bottom_agl_m"]) == (
        "site", "power_law", None, None, None, None, None, None)
    assert block["description"] == ("power law 4 m/s at 10 m from 300 deg, exponent 0.14; "
                                    "turbulence 1 m/s, correlation 400 m")
    prof = block["profile"]
    h = np.array(prof["height_agl_m"])
    assert h[0] == 0.0 and h[-1] >= 1.25 * 3000.0
    steps = h[np.array(prof["node"]) == "step"]  # even steps, and the ground's heights below
    assert 25 <= steps.size <= 61 and np.all(np.diff(steps) == steps[1] - steps[0])
    assert np.all(h[np.array(prof["node"]) != "step"] < steps[1])
    # the law itself: 4 (h / 10)^0.14, nodes 1.9 % apart (within 2e-5), from 300 deg
    np.testing.assert_allclose(prof["speed_mps"][1:], 4.0 * (h[1:] / 10.0) ** 0.14, rtol=1e-4)
    assert prof["speed_mps"][0] == 0.0
    np.testing.assert_allclose(prof["from_deg"][1:], 300.0, atol=1e-9)
    assert prof["temperature_k"] is None and prof["pressure_pa"] is None  # standard air


def test_profile_table_is_the_engine_lookup():
    """The table is what the integrator interpolates for a nominal rocket, sounding and all."""
    inputs = runner.load_inputs(ROCKET, SPACEPORT, SOUNDING)
    block = windinfo.describe(inputs, 3000.0)
    prof = block["profile"]
    h = np.array(prof["height_agl_m"])
    _, _, we, wn = PointMassForces(inputs.vehicle, inputs.env).lookup(h)[:4]
    e, n = components_from(np.array(prof["speed_mps"]), np.array(prof["from_deg"]))
    np.testing.assert_allclose(e, we, atol=1e-9)
    np.testing.assert_allclose(n, wn, atol=1e-9)
    # and it is the sounding: at 500 hPa (5600 gpm) 33 kn from 275 deg, 1 m grid aside
    s = load_wyoming(SOUNDING)
    e_ref, n_ref = s.wind_profile(1400.0).east_north(h)
    np.testing.assert_allclose(e, e_ref, atol=2e-3)
    np.testing.assert_allclose(n, n_ref, atol=2e-3)
    t_ref, p_ref, _ = inputs.env.atmosphere.state(1400.0 + h)
    np.testing.assert_allclose(prof["temperature_k"], t_ref)
    np.testing.assert_allclose(prof["pressure_pa"], p_ref)
    assert 280.0 < prof["temperature_k"][0] < 300.0  # interpolated 1400 m MSL, not ISA 278 K


def test_ankara_sounding_at_spaceport_america_warns_with_distance():
    inputs = runner.load_inputs(ROCKET, SPACEPORT, SOUNDING)
    block = windinfo.describe(inputs, 3000.0)
    assert block["source"] == "file" and block["kind"] == "sounding"
    assert block["path"] == str(SOUNDING.resolve())
    assert block["station"] == {"id": "LTAC", "number": "17130", "name": "Ankara Central",
                                "latitude_deg": 39.95, "longitude_deg": 32.88,
                                "elevation_m": 891.0, "time": "2026-09-15T00:00:00Z"}
    import hashlib
    assert block["sha256"] == hashlib.sha256(SOUNDING.read_bytes()).hexdigest()
    # levels: lowest wind 891 gpm, highest 26630 gpm, MSL, minus the 1400 m pad
    assert block["bottom_agl_m"] == pytest.approx(geometric_from_geopotential(891.0) - 1400.0)
    assert block["top_agl_m"] == pytest.approx(geometric_from_geopotential(26630.0) - 1400.0)
    (warning,) = block["warnings"]
    assert warning.startswith(str(SOUNDING.resolve()))
    assert "17130 LTAC Ankara Central" in warning
    km = float(re.search(r"is ([\d,]+) km from the site", warning).group(1).replace(",", ""))
    expected = haversine_km(*ANKARA, 32.990254, -106.974998)
    assert 10_800 < expected < 11_000
    assert km == pytest.approx(expected, abs=1.0)
    assert geo.great_circle_km(*ANKARA, 32.990254, -106.974998) == pytest.approx(expected)


def test_near_station_and_normal_profile_give_no_warning(tmp_path):
    near = site_file(tmp_path, 39.90, 32.90, 900)  # 6 km from the station
    inputs = runner.load_inputs(ROCKET, near, SOUNDING)
    assert windinfo.describe(inputs, 3000.0)["warnings"] == []
    block = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, DATA / "hisar-september.csv"),
                              3000.0)
    assert block["warnings"] == []
    assert (block["kind"], block["source"], block["top_agl_m"], block["bottom_agl_m"]) == (
        "profile", "file", 10000.0, 0.0)
    assert block["header"].startswith("# Hisar range")
    assert block["station"] is None


def test_sounding_below_the_apogee_warns_what_is_assumed(tmp_path):
    short = truncated_sounding(tmp_path)
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path, 39.9, 32.9, 900), short)
    block = windinfo.describe(inputs, 3000.0)
    top = geometric_from_geopotential(3048.0) - 900.0
    assert block["top_agl_m"] == pytest.approx(top)
    (warning,) = block["warnings"]
    assert warning.startswith(str(short.resolve()))
    assert f"reaches {top:.0f} m above the pad, below the apogee of 3000 m" in warning
    # held at the 700 hPa level: 19 kn from 295 deg
    assert f"{19 * KNOT_MPS:.1f} m/s from 295 deg" in warning and "standard atmosphere" in warning
    assert windinfo.describe(inputs, 2000.0)["warnings"] == []
    # after the run, with the highest apogee
    ok = windinfo.describe(inputs, 2000.0)
    assert windinfo.coverage_warning(ok, 2000.0) is None
    late = windinfo.coverage_warning(ok, 2500.0)
    assert late is not None and "below the apogee of 2500 m" in late


def test_sounding_wholly_below_the_pad_warns(tmp_path):
    """The issue's case: a sounding topping out near 3,050 m MSL flown from a 4,000 m pad."""
    short = truncated_sounding(tmp_path)
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path, 39.9, 32.9, 4000), short)
    block = windinfo.describe(inputs, 3000.0)
    below = 4000.0 - geometric_from_geopotential(3048.0)
    (warning,) = block["warnings"]
    assert f"wholly below the pad (its highest wind level is {below:.0f} m below it)" in warning
    # what the engine flies: the top level's wind everywhere
    np.testing.assert_allclose(block["profile"]["speed_mps"], 19 * KNOT_MPS, rtol=1e-12)
    np.testing.assert_allclose(block["profile"]["from_deg"], 295.0, atol=1e-9)
    assert windinfo.coverage_warning(block, None) == warning  # whatever the apogee


def test_csv_first_height_at_site_elevation_warns_msl(tmp_path):
    csv = tmp_path / "msl.csv"
    csv.write_text("altitude_m,speed_mps,from_deg\n919,3,300\n1919,8,290\n12000,20,270\n")
    block = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)
    (warning,) = block["warnings"]  # not also "lowest level above the pad"
    assert warning.startswith(str(csv.resolve()))
    assert "equals the site's elevation (919 m)" in warning and "MSL" in warning


def test_profile_starting_above_the_pad_warns(tmp_path):
    csv = tmp_path / "high.csv"
    csv.write_text("altitude_m,speed_mps,from_deg\n200,3,300\n12000,20,270\n")
    (warning,) = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)["warnings"]
    assert "lowest wind level is 200 m above the pad" in warning
    assert "3.0 m/s from 300 deg" in warning


def test_site_profile_is_source_site(tmp_path):
    csv = tmp_path / "w.csv"
    csv.write_text("# ours\naltitude_m,speed_mps,from_deg\n0,3,300\n5000,9,280\n")
    site = site_file(tmp_path, 38.4, 33.7, 919, wind=f'model = "profile"\nprofile = "{csv}"')
    block = windinfo.describe(runner.load_inputs(ROCKET, site), 3000.0)
    assert (block["source"], block["kind"], block["path"], block["header"]) == (
        "site", "profile", str(csv), "# ours\naltitude_m,speed_mps,from_deg")
    assert block["description"] == "profile w.csv" and block["warnings"] == []


def test_fly_warnings_printed(capsys):
    inputs = runner.load_inputs(ROCKET, SPACEPORT, SOUNDING)
    got = windinfo.warn(inputs, 3000.0)
    err = capsys.readouterr().err
    assert len(got) == 1 and err == f"dispersion: warning: {got[0]}\n"


def test_run_records_wind_and_warns_on_stderr(tmp_path, capsys):
    rc = cli.main(["run", str(ROCKET), str(SPACEPORT), "-n", "4", "--seed", "1", "--out",
                   str(tmp_path), "--run-id", "ankara", "--wind", str(SOUNDING), "--no-report"])
    err = capsys.readouterr().err
    assert rc == 0
    manifest = json.loads((tmp_path / "ankara" / "manifest.json").read_text())
    wind = manifest["wind"]
    assert set(wind) == SCHEMA and set(wind["station"]) == STATION
    assert set(wind["profile"]) == PROFILE
    assert wind["station"]["id"] == "LTAC" and wind["kind"] == "sounding"
    assert manifest["site"]["config"]["wind"] == wind["description"] == (
        "from file 17130-2026-09-15-00Z.html")
    apogee = manifest["nominal"]["apogee_altitude_m"]
    assert wind["profile"]["height_agl_m"][-1] >= 1.25 * apogee
    (warning,) = wind["warnings"]
    assert warning in manifest["warnings"] and "km from the site" in warning
    assert f"dispersion: warning: {warning}\n" in err


def test_one_row_profile_at_the_pad_is_held_above(tmp_path):
    csv = tmp_path / "one.csv"
    csv.write_text("altitude_m,speed_mps,from_deg\n0,5,90\n")
    (warning,) = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)["warnings"]
    assert "reaches 0 m above the pad, below the apogee of 3000 m" in warning
    assert "5.0 m/s from 90 deg" in warning


def test_no_apogee_no_coverage_check_and_analytic_never():
    inputs = runner.load_inputs(ROCKET, AKSARAY)
    block = windinfo.describe(inputs, math.nan)  # e.g. a rocket that never lifts off
    assert block["warnings"] == [] and block["profile"]["height_agl_m"][-1] == 3000.0
    assert windinfo.coverage_warning(block, 1e6) is None


# --- the profile sampled where it changes (issue 23 item 3) -----------------------------------

def _flown_on_the_grid(inputs, top):
    """The environment's own table (what the engine flies) on its 1 m grid, to ``top``."""
    grid = inputs.env.grid()
    keep = grid <= top
    return grid[keep], inputs.env.table[4][keep], inputs.env.table[5][keep]


def _chord(prof, z):
    """The recorded profile between its heights as the report draws it: components linear."""
    e, n = components_from(np.array(prof["speed_mps"]), np.array(prof["from_deg"]))
    h = np.array(prof["height_agl_m"])
    return np.interp(z, h, e), np.interp(z, h, n)


def test_power_law_profile_has_the_reference_and_the_ground_ladder():
    """The site's own reference wind (4 m/s at 10 m) is a recorded height, and near the ground
    the heights follow 1, 2, 5, 10, 20, 50 m below the first even step."""
    block = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY), 3000.0)
    prof = block["profile"]
    h = prof["height_agl_m"]
    assert h[:8] == [0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
    assert prof["speed_mps"][h.index(10.0)] == pytest.approx(4.0, rel=1e-4)
    nodes = dict(zip(h, prof["node"]))
    assert nodes[10.0] == "reference" and nodes[5.0] == "ground" and nodes[0.0] == nodes[100.0] == "step"


def test_power_law_reference_off_the_ladder_is_recorded(tmp_path):
    site = site_file(tmp_path, 38.4, 33.7, 919, wind='model = "power_law"\nspeed_mps = 6.0\n'
                     'reference_height_m = 33.0\nexponent = 0.2\nfrom_deg = 90')
    prof = windinfo.describe(runner.load_inputs(ROCKET, site), 3000.0)["profile"]
    i = prof["height_agl_m"].index(33.0)
    assert prof["node"][i] == "reference" and prof["speed_mps"][i] == pytest.approx(6.0, rel=1e-4)


@pytest.mark.parametrize("wind_file, tol", [(None, 0.065), (DATA / "hisar-september.csv", 1e-6),
                                            (SOUNDING, 2e-3)],
                         ids=["power-law", "csv", "sounding"])
def test_recorded_profile_draws_the_flown_wind_not_a_chord(wind_file, tol):
    """Interpolated between its recorded heights (as the report's plot draws it), the profile
    is the engine's own 1 m table within ``tol`` at every metre from the pad to its top: the
    power law's curve within 0.065 m/s (0.059 on the chord from 20 to 50 m), a wind file's
    levels exactly (the 1 m grid aside). Before, the power law was drawn as a chord from 0 to
    100 m (3.4 m/s off at 10 m)."""
    site = SPACEPORT if wind_file == SOUNDING else AKSARAY
    inputs = runner.load_inputs(ROCKET, site, wind_file)
    prof = windinfo.describe(inputs, 3000.0)["profile"]
    z, e, n = _flown_on_the_grid(inputs, prof["height_agl_m"][-1])
    ce, cn = _chord(prof, z)
    assert np.max(np.hypot(ce - e, cn - n)) < tol


def test_every_data_level_in_the_table_is_recorded():
    inputs = runner.load_inputs(ROCKET, SPACEPORT, SOUNDING)
    prof = windinfo.describe(inputs, 3000.0)["profile"]
    h = np.array(prof["height_agl_m"])
    levels = inputs.env.wind.altitude_agl_m
    inside = levels[(levels >= 0) & (levels <= h[-1])]
    assert inside.size >= 3
    for level in inside:
        i = int(np.argmin(np.abs(h - level)))
        assert h[i] == pytest.approx(level, abs=1e-9) and prof["node"][i] == "data"
    assert np.all(np.diff(h) > 0)


def test_constant_wind_keeps_its_even_steps(tmp_path):
    site = site_file(tmp_path, 38.4, 33.7, 919, wind='model = "constant"\nspeed_mps = 5\nfrom_deg = 10')
    prof = windinfo.describe(runner.load_inputs(ROCKET, site), 3000.0)["profile"]
    h = np.array(prof["height_agl_m"])
    assert np.all(np.diff(h) == 100.0) and set(prof["node"]) == {"step"}


# --- unit mistakes that would pass (issue 23 item 7, in part) ----------------------------------

FEET_KNOTS = ("altitude_m,speed_mps,from_deg\n0,12,270\n3000,25,275\n6000,35,280\n9000,45,285\n"
              "12000,50,290\n15000,55,295\n")  # feet and knots under a header of metres and m/s


def _csv(tmp_path, text, name="w.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_in_feet_warns_its_top_is_far_above_the_apogee(tmp_path):
    csv = _csv(tmp_path, FEET_KNOTS)
    (warning,) = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)["warnings"]
    assert warning.startswith(str(csv.resolve()))
    assert "reaches 15,000 m above the pad, 5.0 times the apogee of 3,000 m" in warning
    assert "feet" in warning and "3.28" in warning


def test_csv_in_knots_near_the_ground_warns(tmp_path):
    csv = _csv(tmp_path, "altitude_m,speed_mps,from_deg\n0,45,270\n100,50,275\n3000,55,280\n")
    (warning,) = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)["warnings"]
    assert warning.startswith(str(csv.resolve()))
    assert "reaches 50.0 m/s at 100 m above the pad" in warning
    assert "more than 40 m/s in the lowest 100 m" in warning and "knots" in warning
    assert "32.7 m/s" in warning  # Beaufort 12


def test_site_power_law_of_a_storm_warns_naming_the_site(tmp_path):
    site = site_file(tmp_path, 38.4, 33.7, 919, wind='model = "power_law"\nspeed_mps = 45.0\n'
                     'reference_height_m = 10.0\nexponent = 0.14\nfrom_deg = 300')
    (warning,) = windinfo.describe(runner.load_inputs(ROCKET, site), 3000.0)["warnings"]
    assert warning.startswith(f"{site}: [wind]")
    speed_100 = 45.0 * 10.0 ** 0.14
    assert f"reaches {speed_100:.1f} m/s at 100 m above the pad" in warning


def test_plausible_winds_and_tall_data_do_not_warn(tmp_path):
    """40 m/s exactly, a CSV to 3.7 times the apogee, one to 1,000 m for a 200 m flight, and a
    sounding (or weather file) to 26 km for a 3 km flight: no unit warning."""
    calm40 = _csv(tmp_path, "altitude_m,speed_mps,from_deg\n0,30,270\n100,40,275\n11000,60,280\n")
    assert windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, calm40), 3000.0)["warnings"] == []
    low = _csv(tmp_path, "altitude_m,speed_mps,from_deg\n0,3,270\n1000,8,280\n", name="low.csv")
    assert windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, low), 200.0)["warnings"] == []
    near = site_file(tmp_path, 39.90, 32.90, 900)
    block = windinfo.describe(runner.load_inputs(ROCKET, near, SOUNDING), 3000.0)
    assert block["top_agl_m"] > 8 * 3000.0 and block["warnings"] == []


def test_unit_warnings_reach_the_manifest_and_stderr(tmp_path, capsys):
    csv = _csv(tmp_path, FEET_KNOTS)
    assert cli.main(["run", str(ROCKET), str(AKSARAY), "-n", "2", "--seed", "1", "--out",
                     str(tmp_path), "--run-id", "ft", "--wind", str(csv), "--no-report"]) == 0
    err = capsys.readouterr().err
    manifest = json.loads((tmp_path / "ft" / "manifest.json").read_text())
    (warning,) = [w for w in manifest["wind"]["warnings"] if "feet" in w]
    assert warning in manifest["warnings"] and f"dispersion: warning: {warning}\n" in err


def test_each_member_file_is_checked_for_units(tmp_path):
    good = _csv(tmp_path, "altitude_m,speed_mps,from_deg\n0,3,270\n5000,9,280\n", name="a.csv")
    feet = _csv(tmp_path, FEET_KNOTS, name="b.csv")
    inputs = runner.load_inputs(ROCKET, AKSARAY, None, None, [good, feet])
    (warning,) = windinfo.describe(inputs, 3000.0)["warnings"]
    assert warning.startswith(str(feet.resolve())) and "feet" in warning


def test_many_data_levels_are_thinned_evenly(tmp_path):
    rows = "\n".join(f"{h},{5 + h / 1000:.3f},270" for h in range(0, 4000, 5))
    csv = _csv(tmp_path, "altitude_m,speed_mps,from_deg\n" + rows + "\n")
    prof = windinfo.describe(runner.load_inputs(ROCKET, AKSARAY, csv), 3000.0)["profile"]
    data = [h for h, n in zip(prof["height_agl_m"], prof["node"]) if n == "data"]
    assert len(data) == windinfo.MAX_DATA_LEVELS and data[0] == 0.0
    assert max(np.diff(data)) <= 25.0  # evenly: every 4th or 5th of the 5 m levels
