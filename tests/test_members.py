"""Weather members (dispersion.members, issue 12 item 3): every rocket flies one member's whole
profile, looked up by its member index.

- the engine: a rocket flying member j lands where the same rocket lands in an environment
  holding member j alone (the member tables' 10 m grid against the 1 m one);
- the draw: seeded from the chunk's SeedSequence child, stratified, the other draws unchanged,
  independent of --jobs;
- the sets: time steps in a window, ensemble members at an instant, several wind files;
- the record: the Parquet column, the manifest block, resume;
- bad requests exit 2 with one line and write nothing.
"""

import dataclasses
import json
import shutil
from pathlib import Path

import netCDF4
import numpy as np
import pyarrow.parquet as pq
import pytest

from dispersion import cli, config, flight, members, runner
from dispersion.errors import ConfigError

from conftest_post import err_line, site_file

ROOT = Path(__file__).resolve().parents[1]
WEATHER = Path(__file__).resolve().parent / "data" / "weather"
WIND = Path(__file__).resolve().parent / "data" / "wind"
EUROC23 = WEATHER / "euroc_2023_all_windows.nc"
ROCKET = ROOT / "configs" / "calisto.toml"
WINDOW = "2023-10-13T08:00Z/2023-10-13T11:00Z"  # four hourly steps



def run_cli(tmp_path, *extra, site=None, run_id="r"):
    argv = ["run", str(ROCKET), str(site or site_file(tmp_path)), "-n", "24", "--chunk-size",
            "8", "--seed", "11", "--out", str(tmp_path / "runs"), "--run-id", run_id,
            "--no-report", *map(str, extra)]
    return cli.main(argv), tmp_path / "runs" / run_id


def table(run_dir):
    return pq.read_table(sorted((run_dir / "samples").glob("part-*.parquet"))).to_pandas()


# ---------------------------------------------------------------------------------------------
# the engine


def test_each_rocket_flies_its_own_member(tmp_path):
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), EUROC23, None, [], WINDOW)
    env = inputs.env
    assert [m.label for m in env.members] == [f"2023-10-13T{h:02d}:00:00Z" for h in (8, 9, 10, 11)]
    assert env.member_step_m == 10.0
    n = 24
    params, turbulence = runner.draw_chunk(inputs, 3, 0, n, "random")
    member = runner.chunk_members(inputs, 3, 0, 0, n)
    both = flight.fly(inputs.vehicle, env, params, turbulence, n=n, member=member)
    for j, m in enumerate(env.members):
        alone = dataclasses.replace(env, atmosphere=m.atmosphere, wind=m.wind, members=())
        sel = member == j
        own = flight.fly(inputs.vehicle, alone, {k: v[sel] for k, v in params.items()}, n=int(sel.sum()))
        np.testing.assert_allclose(both.columns["apogee_altitude_m"][sel],
                                   own.columns["apogee_altitude_m"], atol=0.02)
        for s in ("main", "drogue", "ballistic"):
            for axis in ("east", "north"):
                c = f"landing_{s}_{axis}_m"
                np.testing.assert_allclose(both.columns[c][sel], own.columns[c], atol=0.2)
    # and the members differ enough for the test to mean something
    means = [both.columns["landing_main_east_m"][member == j].mean() for j in range(4)]
    assert np.ptp(means) > 50.0


def test_member_indices_are_checked(tmp_path):
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), EUROC23, None, [], WINDOW)
    with pytest.raises(ValueError, match="0..3"):
        flight.fly(inputs.vehicle, inputs.env, n=2, member=np.array([0, 4]))
    plain = runner.load_inputs(ROCKET, site_file(tmp_path))
    with pytest.raises(ValueError, match="no weather members"):
        flight.fly(plain.vehicle, plain.env, n=1, member=np.array([0]))


def test_member_grid_follows_the_closest_nodes(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("altitude_m,speed_mps,from_deg\n0,2,270\n3,4,270\n500,8,280\n")
    b = WIND / "hisar-september.csv"  # nodes 10 m apart at the ground
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), None, None, [a, b])
    assert inputs.env.member_step_m == 2.0  # the coarsest step within 3 m
    assert inputs.env.member_tables().shape == (2, 6, 43001)


# ---------------------------------------------------------------------------------------------
# the draw


def test_draw_is_stratified_seeded_and_leaves_the_other_draws_alone(tmp_path):
    site = site_file(tmp_path)
    inputs = runner.load_inputs(ROCKET, site, EUROC23, None, [], WINDOW)
    plain = runner.load_inputs(ROCKET, site, EUROC23, "2023-10-13T08:00Z")
    counts = np.zeros(4, int)
    for k in range(5):
        m = runner.chunk_members(inputs, 9, k, 7 * k, 7)
        np.testing.assert_array_equal(m, runner.chunk_members(inputs, 9, k, 7 * k, 7))
        counts += np.bincount(m, minlength=4)
        a, _ = runner.draw_chunk(inputs, 9, k, 7, "lhs")
        b, _ = runner.draw_chunk(plain, 9, k, 7, "lhs")
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    assert counts.tolist() == [9, 9, 9, 8]  # 35 rockets: every member within one
    assert not np.array_equal(runner.chunk_members(inputs, 9, 0, 0, 7),
                              runner.chunk_members(inputs, 10, 0, 0, 7))
    assert runner.chunk_members(plain, 9, 0, 0, 7) is None


@pytest.mark.slow
def test_members_run_is_independent_of_jobs_and_records_the_member(tmp_path):
    code1, one = run_cli(tmp_path, "--wind", EUROC23, "--wind-members", "--wind-window", WINDOW,
                         run_id="one")
    code2, two = run_cli(tmp_path, "--wind", EUROC23, "--wind-members", "--wind-window", WINDOW,
                         "--jobs", "2", run_id="two")
    assert code1 == code2 == 0
    a, b = table(one), table(two)
    assert a.drop(columns=[]).equals(b)
    labels = json.loads((one / "manifest.json").read_text())["wind"]["members"]["labels"]
    assert set(a["wind_member"]) == set(labels) and len(labels) == 4
    assert a["wind_member"].value_counts().tolist() == [6, 6, 6, 6]
    assert list(a.columns).index("wind_member") < list(a.columns).index("apogee_altitude_m")


# ---------------------------------------------------------------------------------------------
# the sets and their record


def test_manifest_records_members_and_their_envelope(members_run):
    # conftest's session run: the members of WINDOW, the nominal flight at 10:00 (read only)
    run_dir = members_run
    man = json.loads((run_dir / "manifest.json").read_text())
    block = man["wind"]["members"]
    assert block["kind"] == "time" and block["count"] == 4
    assert block["nominal"] == "2023-10-13T10:00:00Z" == man["wind_members"]["nominal"]
    assert block["window"] == ["2023-10-13T08:00:00Z", "2023-10-13T11:00:00Z"]
    speeds = np.array(block["profiles"]["speed_mps"])
    env = block["envelope"]
    assert speeds.shape == (4, len(block["profiles"]["height_agl_m"]))
    np.testing.assert_allclose(env["speed_min_mps"], speeds.min(axis=0))
    np.testing.assert_allclose(env["speed_max_mps"], speeds.max(axis=0))
    # each member's profile as read from the file, on the report's heights
    from dispersion import weather
    p = weather.read_profile(EUROC23, 39.3897, -8.288964, 160.0, "2023-10-13T09:00Z")
    h = np.array(block["profiles"]["height_agl_m"])
    e, n = p.wind_profile().east_north(h)
    np.testing.assert_allclose(speeds[1], np.hypot(e, n), atol=0.05)
    assert [r["time"] for r in block["records"]] == block["labels"]
    # the nominal flight flew 10:00
    assert man["wind"]["weather"]["time"] == "2023-10-13T10:00:00Z"


def ensemble_file(path, numbers=(0, 1, 2), times=(1697155200, 1697176800)):
    """An ERA5-layout (NetCDF4) file with an ensemble `number` dimension: member k blows
    5 + 3 k m/s from the west at every level."""
    with netCDF4.Dataset(path, "w", format="NETCDF4") as ds:
        levels = np.array([1000.0, 850.0, 700.0, 500.0])
        heights = np.array([100.0, 1500.0, 3000.0, 5600.0])
        for name, size in (("number", len(numbers)), ("valid_time", len(times)),
                           ("pressure_level", 4),
                           ("latitude", 3), ("longitude", 3)):
            ds.createDimension(name, size)
        ds.createVariable("number", "i8", ("number",))[:] = numbers
        t = ds.createVariable("valid_time", "i8", ("valid_time",))
        t.units = "seconds since 1970-01-01"
        t[:] = times  # default 2023-10-13T00:00Z, 06:00Z
        ds.createVariable("pressure_level", "f8", ("pressure_level",))[:] = levels
        ds.variables["pressure_level"].units = "hPa"
        ds.createVariable("latitude", "f8", ("latitude",))[:] = [40.0, 39.5, 39.0]
        ds.createVariable("longitude", "f8", ("longitude",))[:] = [-9.0, -8.5, -8.0]
        dims = ("number", "valid_time", "pressure_level", "latitude", "longitude")
        shape = (len(numbers), len(times), 4, 3, 3)
        u = np.broadcast_to((5.0 + 3.0 * np.arange(len(numbers)))[:, None, None, None, None], shape)
        ds.createVariable("u", "f4", dims)[:] = u
        ds.createVariable("v", "f4", dims)[:] = np.zeros(shape)
        ds.createVariable("t", "f4", dims)[:] = np.broadcast_to(
            (288.0 - 0.0065 * heights)[None, None, :, None, None], shape)
        ds.createVariable("z", "f4", dims)[:] = np.broadcast_to(
            (9.80665 * heights)[None, None, :, None, None], shape)
    return path


def test_ensemble_members_at_one_instant(tmp_path):
    path = ensemble_file(tmp_path / "ens.nc")
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), path, None, [],
                                "2023-10-13T03:00Z/2023-10-13T03:00Z")
    assert inputs.members_kind == "number"
    assert [m.label for m in inputs.env.members] == [f"2023-10-13T03:00:00Z #{k}" for k in range(3)]
    speeds = [float(np.hypot(*m.wind.east_north(1000.0))) for m in inputs.env.members]
    np.testing.assert_allclose(speeds, [5.0, 8.0, 11.0], rtol=1e-6)
    # the whole file: 2 steps x 3 numbers
    both = runner.load_inputs(ROCKET, site_file(tmp_path), path, None, [])
    assert len(both.env.members) == 6 and both.members_kind == "time_number"


def test_several_wind_files_are_members(tmp_path):
    csv = tmp_path / "gusty.csv"
    csv.write_text("altitude_m,speed_mps,from_deg\n0,6,90\n100,9,90\n3000,15,100\n")
    sounding = WIND / "17130-2026-09-15-00Z.html"
    code, run_dir = run_cli(tmp_path, "--wind-members", WIND / "hisar-september.csv", csv,
                            sounding)
    assert code == 0
    man = json.loads((run_dir / "manifest.json").read_text())
    block = man["wind"]["members"]
    assert block["kind"] == "file"
    assert block["labels"] == ["hisar-september.csv", "gusty.csv", sounding.name]
    roles = {e["role"] for e in man["inputs"]}
    assert {"wind_member_0", "wind_member_1", "wind_member_2"} <= roles
    assert set(table(run_dir)["wind_member"]) == set(block["labels"])
    # the CSVs fly the site's air; the sounding its own
    t = np.array(block["profiles"]["temperature_k"])
    assert t[0, 0] == pytest.approx(t[1, 0]) and abs(t[2, 0] - t[0, 0]) > 0.5


def test_site_file_asks_for_members(tmp_path):
    wind = (f'model = "reanalysis"\nfile = "{EUROC23.as_posix()}"\nmembers = true\n'
            f'window = "{WINDOW}"')
    site = site_file(tmp_path, wind, name="members.toml")
    from_site = runner.load_inputs(ROCKET, site)
    from_flags = runner.load_inputs(ROCKET, site_file(tmp_path), EUROC23, None, [], WINDOW)
    assert [m.label for m in from_site.env.members] == [m.label for m in from_flags.env.members]
    np.testing.assert_array_equal(from_site.env.member_tables(), from_flags.env.member_tables())
    files = site_file(tmp_path, 'model = "members"\nfiles = ["a.csv", "b.csv"]', name="f.toml")
    for name in ("a.csv", "b.csv"):
        (tmp_path / name).write_text("altitude_m,speed_mps,from_deg\n0,3,0\n1000,6,10\n")
    assert config.load_site(files).wind.files == (tmp_path / "a.csv", tmp_path / "b.csv")
    assert len(runner.load_inputs(ROCKET, files).env.members) == 2


@pytest.mark.parametrize("wind, message", [
    ('model = "constant"\nspeed_mps = 1.0\nfrom_deg = 0.0\nmembers = true',
     'only used with model = "reanalysis"'),
    ('model = "constant"\nspeed_mps = 1.0\nfrom_deg = 0.0\nwindow = "2023-10-13T08:00Z/2023-10-13T09:00Z"',
     "only used with members = true"),
    ('model = "members"\nfiles = ["only.csv"]', "at least two"),
    ('model = "members"\nfiles = ["a.csv", "nowhere.csv"]', "is not a file"),
    ('model = "reanalysis"\nfile = "{f}"\nmembers = "yes"', "true or false"),
    ('model = "reanalysis"\nfile = "{f}"\nmembers = true\nwindow = "2023-10-13T09:00Z/2023-10-13T08:00Z"',
     "before it starts"),
])
def test_site_member_keys_are_checked(tmp_path, wind, message):
    (tmp_path / "a.csv").write_text("altitude_m,speed_mps,from_deg\n0,3,0\n1000,6,10\n")
    path = site_file(tmp_path, wind.replace("{f}", EUROC23.as_posix()))
    with pytest.raises(ConfigError, match=message):
        config.load_site(path)


@pytest.mark.parametrize("extra, message", [
    (["--wind", EUROC23, "--wind-members", "--wind-window", "2024-01-01T00:00Z/2024-01-02T00:00Z"],
     "no time step of the file lies in the window"),
    (["--wind", EUROC23, "--wind-window", WINDOW], "only used with --wind-members"),
    (["--wind-members"], "name the weather file"),
    (["--wind", WIND / "hisar-september.csv", "--wind-members"], "not one"),
    (["--wind-members", WIND / "hisar-september.csv"], "at least two"),
    (["--wind", EUROC23, "--wind-members", WIND / "hisar-september.csv", WIND / "hisar-september.csv"],
     "replace --wind"),
    (["--wind-members", WIND / "hisar-september.csv", WIND / "hisar-september.csv"], "twice"),
    (["--wind-members", WIND / "hisar-september.csv", WIND / "nowhere.csv"], "no such file"),
    (["--wind-members", WIND / "hisar-september.csv", WIND / "bad-altitude-order.csv"],
     "bad-altitude-order.csv"),
    (["--wind", EUROC23, "--wind-members", "--wind-window", "yesterday/today"], "not a UTC time"),
])
def test_bad_member_requests_exit_2_and_write_nothing(tmp_path, capsys, extra, message):
    code, run_dir = run_cli(tmp_path, *extra)
    assert code == 2
    assert message in err_line(capsys)
    assert not (tmp_path / "runs").exists()


def test_resume_keeps_the_members_and_refuses_others(members_run, tmp_path, capsys):
    # a copy of conftest's session run of the members of WINDOW (three chunks of 8)
    run_dir = Path(shutil.copytree(members_run, tmp_path / "runs" / "r"))
    before = table(run_dir)
    part = sorted((run_dir / "samples").glob("part-*.parquet"))[1]
    part.unlink()
    code = cli.main(["run", "--resume", "--run-id", "r", "--out", str(tmp_path / "runs"),
                     "--no-report"])
    assert code == 0
    assert table(run_dir).equals(before)
    capsys.readouterr()
    code = cli.main(["run", "--resume", "--run-id", "r", "--out", str(tmp_path / "runs"),
                     "--no-report", "--wind-members", "--wind-window",
                     "2023-10-13T08:00Z/2023-10-13T09:00Z"])
    assert code == 2
    assert "weather members" in err_line(capsys)


def test_draw_function_is_balanced_over_any_split():
    ss = np.random.SeedSequence(5, spawn_key=(0,))
    m = members.draw(ss, 0, 100, 7)
    assert np.bincount(m, minlength=7).tolist() == [15, 15, 14, 14, 14, 14, 14]
    assert sorted(m.tolist()) == sorted((np.arange(100) % 7).tolist())


def test_members_whose_data_stop_below_the_apogee_are_named(tmp_path):
    low = tmp_path / "low.csv"
    low.write_text("altitude_m,speed_mps,from_deg\n0,3,0\n800,6,10\n")
    high = tmp_path / "high.csv"
    high.write_text("altitude_m,speed_mps,from_deg\n0,3,0\n9000,6,10\n")
    from dispersion import windinfo
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), None, None, [high, low])
    warnings = windinfo.describe(inputs, 3000.0)["warnings"]
    line = [w for w in warnings if "weather members" in w]
    assert len(line) == 1 and "1 of the 2" in line[0] and "low.csv (800 m)" in line[0]
    assert "high.csv" not in line[0]


def test_members_combine_with_turbulence(tmp_path):
    wind = (f'model = "reanalysis"\nfile = "{EUROC23.as_posix()}"\nmembers = true\n'
            f'window = "{WINDOW}"\n[wind.turbulence]\nstd_mps = 2.0\ncorrelation_length_m = 200.0')
    gusty = runner.load_inputs(ROCKET, site_file(tmp_path, wind, name="gusty.toml"))
    calm = runner.load_inputs(ROCKET, site_file(tmp_path), EUROC23, None, [], WINDOW)
    n = 16
    pg, tg = runner.draw_chunk(gusty, 4, 0, n, "random")
    pc, tc = runner.draw_chunk(calm, 4, 0, n, "random")
    member = runner.chunk_members(gusty, 4, 0, 0, n)
    np.testing.assert_array_equal(member, runner.chunk_members(calm, 4, 0, 0, n))
    a = flight.fly(gusty.vehicle, gusty.env, pg, tg, n=n, member=member).columns
    b = flight.fly(calm.vehicle, calm.env, pc, None, n=n, member=member).columns
    d = np.hypot(a["landing_main_east_m"] - b["landing_main_east_m"],
                 a["landing_main_north_m"] - b["landing_main_north_m"])
    assert np.all(np.isfinite(d)) and np.median(d) > 5.0


def test_a_single_instant_without_an_ensemble_is_refused(tmp_path, capsys):
    single = ensemble_file(tmp_path / "one.nc", numbers=(0,), times=(1697155200,))
    with pytest.raises(ConfigError, match="single instant and no ensemble"):
        runner.load_inputs(ROCKET, site_file(tmp_path), single, None, [])
    # one instant, three numbers: the ensemble; one number, two steps: the steps
    ens = ensemble_file(tmp_path / "ens.nc", times=(1697155200,))
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), ens, None, [])
    assert inputs.members_kind == "number" and len(inputs.env.members) == 3
    steps = ensemble_file(tmp_path / "steps.nc", numbers=(0,))
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), steps, None, [])
    assert inputs.members_kind == "time" and len(inputs.env.members) == 2
    # a window holding no step is refused
    code, _ = run_cli(tmp_path, "--wind", WEATHER / "bella_lui_weather_data_ERA5.nc",
                      "--wind-members", "--wind-window", "2020-02-22T14:00Z/2020-02-22T17:00Z")
    assert code == 2 and "no time step of the file lies in the window" in err_line(capsys)


def test_one_member_is_worded_as_one(tmp_path):
    inputs = runner.load_inputs(ROCKET, site_file(tmp_path), EUROC23, None, [],
                                "2023-10-13T08:00Z/2023-10-13T08:30Z")
    line = runner.describe_inputs(inputs)[-1]
    assert line.startswith("weather members: 1 time step in ") and "steps" not in line
    from dispersion import windinfo
    assert windinfo.describe(inputs, 3000.0)["description"].startswith(
        "1 weather member (time step) of euroc_2023_all_windows.nc")
