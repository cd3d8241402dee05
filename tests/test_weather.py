"""Gridded weather files (dispersion.weather, issue 12 items 1 and 2): both ERA5 layouts read,
interpolation in space and time, geopotential to height, the direction convention, the GFS
naming, errors (exit 2 naming the file), and runs flying a reanalysis instant.

The three ERA5 files in tests/data/weather are copies of shared/data/weather (RocketPy's public
data, MIT licence): Bella Lui 2020 and EuRoC 2023 in the older NetCDF3 layout (packed shorts),
EuRoC 2025 in the current NetCDF4 one.
"""

import builtins
import json
import math
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from dispersion import atmosphere, cli, config, runner, weather, windinfo
from dispersion.errors import ConfigError

from conftest_post import CALM, PONTE_DE_SOR, err_line, site_file

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data" / "weather"
BELLA = DATA / "bella_lui_weather_data_ERA5.nc"
EUROC23 = DATA / "euroc_2023_all_windows.nc"
EUROC25 = DATA / "hedy_euroc_2025_weather_data.nc"
ROCKET = ROOT / "configs" / "calisto.toml"


def raw(path, name, *index):
    """A variable's values read with the NetCDF library, packing undone by hand."""
    with netCDF4.Dataset(path) as ds:
        var = ds.variables[name]
        var.set_auto_maskandscale(False)
        values = np.asarray(var[index], dtype=float)
        if hasattr(var, "scale_factor"):
            assert var.dtype == np.int16  # the older layout's packed shorts
            values = values * float(var.scale_factor) + float(var.add_offset)
        return values


# ---------------------------------------------------------------------------------------------
# both layouts, against the raw file


def test_netcdf3_layout_on_a_grid_point_is_the_file_unpacked():
    # 39.5 N, 8.5 W is a grid point (row 2, column 2); 2023-10-13T12:00Z is step 15
    p = weather.read_profile(EUROC23, 39.5, -8.5, 0.0, "2023-10-13T12:00Z")
    assert p.time == "2023-10-13T12:00:00Z" and p.number is None
    assert p.grid_points == ({"latitude_deg": 39.5, "longitude_deg": -8.5, "weight": 1.0},)
    assert p.time_steps == ({"time": "2023-10-13T12:00:00Z", "weight": 1.0},)
    levels_hpa = raw(EUROC23, "level")
    assert levels_hpa[0] == 1 and levels_hpa[-1] == 1000  # ascending in the older layout
    order = np.argsort(-levels_hpa)  # the profile runs upwards: 1000 hPa first
    np.testing.assert_array_equal(p.pressure_pa, levels_hpa[order] * 100.0)
    for name, got in (("u", p.east_mps), ("v", p.north_mps), ("t", p.temperature_k)):
        np.testing.assert_allclose(got, raw(EUROC23, name, 15, slice(None), 2, 2)[order],
                                   rtol=0, atol=1e-9)
    np.testing.assert_allclose(p.geopotential_height_m,
                               raw(EUROC23, "z", 15, slice(None), 2, 2)[order] / 9.80665,
                               rtol=0, atol=1e-9)
    # a real value, not only self-consistency: 850 hPa near 1.5 km, 250 hPa near 10.6 km
    i850 = list(p.pressure_pa).index(85000.0)
    assert 1300 < p.geopotential_height_m[i850] < 1700
    assert 10000 < p.height_msl_m[list(p.pressure_pa).index(25000.0)] < 11200


def test_netcdf4_layout_on_a_grid_point_with_number_and_expver():
    p = weather.read_profile(EUROC25, 39.5, -8.5, 0.0, "2025-10-12T17:00Z")
    assert p.number == 0 and p.expver == "0005"
    with netCDF4.Dataset(EUROC25) as ds:
        lat = list(ds["latitude"][:]).index(39.5)
        lon = list(ds["longitude"][:]).index(-8.5)
        assert ds["pressure_level"][0] == 1000  # descending in the current layout
    levels = raw(EUROC25, "pressure_level")
    np.testing.assert_array_equal(p.pressure_pa, levels * 100.0)
    for name, got in (("u", p.east_mps), ("v", p.north_mps), ("t", p.temperature_k)):
        np.testing.assert_allclose(got, raw(EUROC25, name, 2, slice(None), lat, lon), rtol=0,
                                   atol=1e-12)
    assert weather.file_members(EUROC25) == [0]
    assert weather.file_times(EUROC25)[0] == "2025-10-12T15:00:00Z"
    assert len(weather.file_times(EUROC23)) == 44


def test_bilinear_in_space_and_linear_in_time_by_hand():
    lat, lon, when = 47.213476, 9.003336, "2020-02-22T09:00Z"  # between 06Z and 12Z
    p = weather.read_profile(BELLA, lat, lon, 407.0, when)
    # Bella Lui: latitudes 48 .. 46 descending (47.25 at row 3, 47.0 at row 4), longitudes
    # 8 .. 10 ascending (9.0 at column 4, 9.25 at column 5); times 00, 06, 12, 13, 18Z
    fy = (47.25 - lat) / 0.25  # weight of row 4
    fx = (lon - 9.0) / 0.25  # weight of column 5
    assert p.time_steps == ({"time": "2020-02-22T06:00:00Z", "weight": 0.5},
                            {"time": "2020-02-22T12:00:00Z", "weight": 0.5})
    w = {(3, 4): (1 - fy) * (1 - fx), (3, 5): (1 - fy) * fx, (4, 4): fy * (1 - fx),
         (4, 5): fy * fx}
    got = {(pt["latitude_deg"], pt["longitude_deg"]): pt["weight"] for pt in p.grid_points}
    lats, lons = raw(BELLA, "latitude"), raw(BELLA, "longitude")
    assert got == pytest.approx({(lats[i], lons[j]): v for (i, j), v in w.items()}, abs=1e-12)
    for name, values in (("u", p.east_mps), ("t", p.temperature_k)):
        cube = raw(BELLA, name)  # (time, level, lat, lon), level ascending 600 .. 1000 hPa
        by_hand = sum(v * 0.5 * (cube[1, :, i, j] + cube[2, :, i, j]) for (i, j), v in w.items())
        np.testing.assert_allclose(values, by_hand[::-1], rtol=0, atol=1e-9)


def test_several_requests_from_one_opening_are_the_single_reads():
    times = ["2023-10-12T08:00Z", "2023-10-13T12:30Z", "2023-10-15T18:00Z"]
    lat, lon, elev = PONTE_DE_SOR
    many = weather.read_profiles(EUROC23, lat, lon, elev, [(t, None) for t in times])
    assert [p.time for p in many] == [weather.format_time(weather.parse_time(t)) for t in times]
    for t, p in zip(times, many):
        one = weather.read_profile(EUROC23, lat, lon, elev, t)
        np.testing.assert_array_equal(p.east_mps, one.east_mps)
        np.testing.assert_array_equal(p.height_msl_m, one.height_msl_m)
    assert not np.allclose(many[0].east_mps, many[2].east_mps)  # real weather changes


def test_geopotential_to_geometric_height_is_the_formula():
    lat = 39.3897
    p = weather.read_profile(EUROC23, lat, -8.288964, 160.0, "2023-10-13T12:00Z")
    a, b = 6378137.0, 6378137.0 * (1 - 1 / 298.257223563)
    phi = math.radians(lat)
    r = math.sqrt(((a * a * math.cos(phi)) ** 2 + (b * b * math.sin(phi)) ** 2)
                  / ((a * math.cos(phi)) ** 2 + (b * math.sin(phi)) ** 2))
    h = p.geopotential_height_m
    np.testing.assert_allclose(p.height_msl_m, r * h / (r - h), rtol=1e-13)
    np.testing.assert_allclose(p.height_agl_m, p.height_msl_m - 160.0, rtol=1e-13)
    assert weather.geocentric_radius(0.0) == pytest.approx(6378137.0, abs=1e-6)
    assert weather.geocentric_radius(90.0) == pytest.approx(6356752.314, abs=1e-3)
    # 10 km geopotential is 15.7 m higher geometrically; USSA 1976's r0 gives nearly the same
    z = weather.geometric_from_geopotential_height(10000.0, lat)
    assert z - 10000.0 == pytest.approx(10000.0**2 / (r - 10000.0), rel=1e-12)
    assert abs(z - atmosphere.geometric_from_geopotential(10000.0)) < 0.05


# ---------------------------------------------------------------------------------------------
# a synthetic GFS-as-THREDDS file: the name map, Pa levels, 0-360 longitudes, direction


def gfs_file(path, u=5.0, v=0.0, times_h=(0.0, 6.0)):
    """GFS 0.25 deg naming as THREDDS serves it: `time1`, `isobaric` [Pa], `lat`, `lon` 0-360,
    `Geopotential_height_isobaric` [gpm]."""
    with netCDF4.Dataset(path, "w", format="NETCDF4") as ds:
        levels = np.array([100000.0, 85000.0, 70000.0, 50000.0])
        heights = np.array([100.0, 1500.0, 3000.0, 5600.0])
        ds.createDimension("time1", len(times_h))
        ds.createDimension("isobaric", 4)
        ds.createDimension("lat", 3)
        ds.createDimension("lon", 3)
        t = ds.createVariable("time1", "f8", ("time1",))
        t.units = "Hour since 2023-10-13T00:00:00Z"
        t[:] = times_h
        iso = ds.createVariable("isobaric", "f4", ("isobaric",))
        iso.units = "Pa"
        iso[:] = levels
        la = ds.createVariable("lat", "f4", ("lat",))
        la.units = "degrees_north"
        la[:] = [40.0, 39.5, 39.0]
        lo = ds.createVariable("lon", "f4", ("lon",))
        lo.units = "degrees_east"
        lo[:] = [351.0, 351.5, 352.0]  # 9.0 .. 8.0 W
        dims = ("time1", "isobaric", "lat", "lon")
        shape = (len(times_h), 4, 3, 3)
        for name, value in (("u-component_of_wind_isobaric", u),
                            ("v-component_of_wind_isobaric", v)):
            ds.createVariable(name, "f4", dims)[:] = np.full(shape, value)
        ds.createVariable("Temperature_isobaric", "f4", dims)[:] = np.broadcast_to(
            (288.0 - 0.0065 * heights)[None, :, None, None], shape)
        gh = ds.createVariable("Geopotential_height_isobaric", "f4", dims)
        gh.units = "gpm"
        gh[:] = np.broadcast_to(heights[None, :, None, None], shape)
    return path


@pytest.mark.parametrize("u, v, expected", [(5.0, 0.0, 270.0), (0.0, 5.0, 180.0),
                                            (-5.0, 0.0, 90.0), (0.0, -5.0, 0.0)])
def test_from_direction_convention_and_gfs_names(tmp_path, u, v, expected):
    path = gfs_file(tmp_path / "gfs.nc", u=u, v=v)
    p = weather.read_profile(path, 39.3897, -8.288964, 160.0, "2023-10-13T03:00Z")
    speed, from_deg = p.speed_direction()
    np.testing.assert_allclose(speed, 5.0, rtol=1e-6)
    np.testing.assert_allclose(from_deg, expected, atol=1e-6)  # u > 0 blows FROM the west
    assert p.variables == {"u": "u-component_of_wind_isobaric",
                           "v": "v-component_of_wind_isobaric", "t": "Temperature_isobaric",
                           "gh": "Geopotential_height_isobaric"}
    np.testing.assert_array_equal(p.pressure_pa, [100000.0, 85000.0, 70000.0, 50000.0])
    # gpm taken as geopotential height (not divided by g0 again)
    np.testing.assert_allclose(p.geopotential_height_m, [100.0, 1500.0, 3000.0, 5600.0],
                               rtol=1e-6)
    assert p.longitude_deg == pytest.approx(360.0 - 8.288964)  # brought to the file's 0-360


# ---------------------------------------------------------------------------------------------
# errors: exit 2 through the CLI, naming the file


def fly(argv, capsys):
    code = cli.main(["fly", str(ROCKET), *map(str, argv)])
    return code, (err_line(capsys) if code else None)


def test_site_outside_the_grid_exits_2(tmp_path, capsys):
    code, line = fly([site_file(tmp_path, CALM), "--wind", BELLA, "--wind-time",
                      "2020-02-22T12:00Z"], capsys)
    assert code == 2
    assert str(BELLA) in line and "outside the file's grid" in line and "46 to 48" in line


def test_time_outside_the_file_exits_2(tmp_path, capsys):
    code, line = fly([site_file(tmp_path, CALM), "--wind", EUROC23, "--wind-time",
                      "2023-10-12T07:59Z"], capsys)
    assert code == 2
    assert str(EUROC23) in line and "2023-10-12T07:59:00Z is outside the file" in line
    assert "2023-10-12T08:00:00Z to 2023-10-15T18:00:00Z" in line


def test_several_times_need_wind_time(tmp_path, capsys):
    code, line = fly([site_file(tmp_path, CALM), "--wind", EUROC23], capsys)
    assert code == 2 and str(EUROC23) in line and "--wind-time" in line and "44 time steps" in line


def test_wind_time_without_a_weather_file_and_bad_time_exit_2(tmp_path, capsys):
    site = site_file(tmp_path, CALM)
    code, line = fly([site, "--wind-time", "2023-10-13T12:00Z"], capsys)
    assert code == 2 and "--wind-time" in line and "NetCDF" in line
    code, line = fly([site, "--wind", EUROC23, "--wind-time", "13/10/2023 noon"], capsys)
    assert code == 2 and "--wind-time" in line and "not a UTC time" in line


def test_no_such_variables_lists_the_file_s(tmp_path, capsys):
    path = tmp_path / "other.nc"
    with netCDF4.Dataset(path, "w") as ds:
        ds.createDimension("x", 2)
        ds.createVariable("precipitation", "f4", ("x",))[:] = [1.0, 2.0]
    code, line = fly([site_file(tmp_path, CALM), "--wind", path], capsys)
    assert code == 2 and str(path) in line
    assert "no u (one of u, u-component_of_wind_isobaric" in line
    assert "the file has: precipitation('x',)" in line


@pytest.mark.parametrize("source, keep", [(EUROC23, 100_000), (EUROC23, 588_571),
                                          (EUROC25, 300_000)])
def test_truncated_files_exit_2_and_write_nothing(tmp_path, capsys, source, keep):
    cut = tmp_path / "cut.nc"
    cut.write_bytes(source.read_bytes()[:keep])
    out = tmp_path / "results"
    code = cli.main(["run", str(ROCKET), str(site_file(tmp_path, CALM)), "-n", "2",
                     "--wind", str(cut), "--wind-time", "2025-10-12T17:00Z", "--out", str(out)])
    line = err_line(capsys)
    assert code == 2 and str(cut) in line
    assert ("truncated or damaged" in line) or ("not a readable NetCDF file" in line)
    assert not out.exists()


def test_missing_extra_says_how_to_install(tmp_path, capsys, monkeypatch):
    real_import = builtins.__import__

    def no_netcdf4(name, *args, **kwargs):
        if name == "netCDF4" or name.startswith("netCDF4."):
            raise ImportError("No module named 'netCDF4'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_netcdf4)
    code, line = fly([site_file(tmp_path, CALM), "--wind", EUROC23, "--wind-time",
                      "2023-10-13T12:00Z"], capsys)
    assert code == 2 and str(EUROC23) in line
    assert "pip install 'dispersion[weather]'" in line


# ---------------------------------------------------------------------------------------------
# the engine and the run's record


def test_environment_flies_the_profile_wind_and_air(tmp_path):
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path, CALM), EUROC23, "2023-10-13T12:30Z")
    p = weather.read_profile(EUROC23, *PONTE_DE_SOR, "2023-10-13T12:30Z")
    env = inputs.env
    np.testing.assert_array_equal(env.wind.altitude_agl_m, p.height_agl_m)
    east, north = env.wind.east_north(p.height_agl_m[5])
    assert (float(east), float(north)) == (p.east_mps[5], p.north_mps[5])
    t, pr, _ = env.atmosphere.state(p.height_msl_m[3:8])
    np.testing.assert_allclose(t, p.temperature_k[3:8], rtol=1e-12)
    np.testing.assert_allclose(pr, p.pressure_pa[3:8], rtol=1e-12)
    assert inputs.wind_time == "2023-10-13T12:30:00Z"


def test_a_run_records_the_file_hash_grid_point_and_time(tmp_path, capsys):
    import hashlib

    site, out = site_file(tmp_path, CALM), tmp_path / "results"
    argv = ["run", str(ROCKET), str(site), "-n", "3", "--chunk-size", "3", "--seed", "5",
            "--wind", str(EUROC23), "--wind-time", "2023-10-13T12:30Z", "--out", str(out),
            "--run-id", "era5", "--no-report"]
    assert cli.main(argv) == 0
    m = json.loads((out / "era5" / "manifest.json").read_text())
    w = m["wind"]
    assert w["kind"] == "reanalysis" and w["source"] == "file" and w["path"] == str(EUROC23)
    assert set(w["weather"]) == {"time", "number", "latitude_deg", "longitude_deg",
                                 "grid_points", "time_steps", "expver", "variables"}
    assert w["sha256"] == hashlib.sha256(EUROC23.read_bytes()).hexdigest()
    assert m["wind_file"]["time"] == m["wind_time"] == w["weather"]["time"] == "2023-10-13T12:30:00Z"
    assert [s["time"] for s in w["weather"]["time_steps"]] == ["2023-10-13T12:00:00Z",
                                                               "2023-10-13T13:00:00Z"]
    pts = w["weather"]["grid_points"]
    assert len(pts) == 4 and sum(p["weight"] for p in pts) == pytest.approx(1.0, abs=1e-12)
    assert {p["latitude_deg"] for p in pts} == {39.25, 39.5}
    assert {p["longitude_deg"] for p in pts} == {-8.5, -8.25}
    assert w["weather"]["latitude_deg"] == 39.3897
    assert "2023-10-13T12:30:00Z" in w["description"] and "39.25-39.5 N" in w["description"]
    assert w["profile"]["temperature_k"] is not None  # the file's air is flown too
    assert any(e["role"] == "wind_file" for e in m["inputs"])
    capsys.readouterr()
    # resuming at another instant is refused, before anything is flown
    code = cli.main(argv[:-1] + ["--resume", "--wind-time", "2023-10-13T13:00Z"])
    line = err_line(capsys)
    assert code == 2 and "--wind-time differs" in line


def test_site_file_names_the_file_and_time(tmp_path):
    wind = f'model = "reanalysis"\nfile = "{EUROC23.as_posix()}"\ntime = "2023-10-13T12:30Z"'
    site = config.load_site(site_file(tmp_path, wind))
    assert site.wind.file == EUROC23 and site.wind.time == "2023-10-13T12:30:00Z"
    from_site = runner.load_inputs(ROCKET, site.path)
    from_flag = runner.load_inputs(ROCKET, site_file(tmp_path, CALM, name="calm.toml"), EUROC23,
                                   "2023-10-13T12:30Z")
    np.testing.assert_array_equal(from_site.env.table, from_flag.env.table)
    block = windinfo.describe(from_site, 3000.0)
    assert block["kind"] == "reanalysis" and block["source"] == "site"
    assert block["weather"]["time"] == "2023-10-13T12:30:00Z"
    assert ("weather_file", EUROC23) in runner.input_files(from_site)
    # --wind-time replaces the site's time
    later = runner.load_inputs(ROCKET, site.path, None, "2023-10-14T12:00Z")
    assert windinfo.describe(later)["weather"]["time"] == "2023-10-14T12:00:00Z"


@pytest.mark.parametrize("wind, message", [
    ('model = "reanalysis"', "[wind] `file` is missing"),
    ('model = "reanalysis"\nfile = "nowhere.nc"', "is not a file"),
    ('model = "reanalysis"\nfile = "{f}"\ntime = "noon"', "[wind] `time`: 'noon' is not a UTC time"),
    ('model = "reanalysis"\nfile = "{f}"\nspeed_mps = 3.0', '`speed_mps` is not used with model = "reanalysis"'),
    ('model = "constant"\nspeed_mps = 1.0\nfrom_deg = 0.0\nfile = "{f}"', 'only used with model = "reanalysis"'),
])
def test_site_wind_keys_are_checked(tmp_path, wind, message):
    path = site_file(tmp_path, wind.replace("{f}", EUROC23.as_posix()))
    with pytest.raises(ConfigError) as exc:
        config.load_site(path)
    assert str(path) in str(exc.value) and message in str(exc.value)


def test_reanalysis_with_site_air_values_is_refused(tmp_path):
    wind = f'model = "reanalysis"\nfile = "{EUROC23.as_posix()}"'
    path = site_file(tmp_path, wind, extra='[atmosphere]\nmodel = "isa"\nground_pressure_pa = 99000.0\n')
    with pytest.raises(ConfigError, match="temperature and pressure come from its `file`"):
        config.load_site(path)


def test_warning_when_the_file_stops_below_the_apogee(tmp_path):
    # Bella Lui's file tops out at 600 hPa, about 4.2 km: below a 10 km apogee
    site = site_file(tmp_path, CALM, lat=47.213476, lon=9.003336, elevation=407.0)
    inputs = runner.load_inputs(ROCKET, site, BELLA, "2020-02-22T13:00Z")
    block = windinfo.describe(inputs, 10000.0)
    (top,) = [w for w in block["warnings"] if "below the apogee" in w]
    assert str(BELLA) in top and "weather profile reaches" in top
    assert "1976 standard atmosphere" in top  # its air is also the file's, shifted above
    assert 3500 < block["top_agl_m"] < 4500
