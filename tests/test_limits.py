"""`dispersion limits`: the launch-commit wind table (issue 11, item 1).

The thesis rocket at a copy of the Aksaray site whose rail is vertical, whose wind is constant
and whose range is a 24-gon of radius 2.5 km around the pad (a symmetric case), with the site's
own uncertainty (rail, wind speed and direction, turbulence) kept. Small N and few cells, so the
bounds are loose (``--max-outside 0.2``) but the counts are real.
"""

import contextlib
import io
import json
import math
import re
import shlex
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from dispersion import cli, config, limits, report, runner, sequential, stats, wind
from dispersion.errors import ConfigError

RADIUS_M = 2500.0


def _site_text(radius_m=RADIUS_M, model="constant", boundary=True):
    src = config.default_site_path().read_text()
    lat0, lon0 = 38.398, 33.711
    pts = []
    for k in range(24):
        a = 2 * math.pi * k / 24
        pts.append([round(lat0 + radius_m * math.cos(a) / 111200.0, 6),
                    round(lon0 + radius_m * math.sin(a) / (111200.0 * math.cos(
                        math.radians(lat0))), 6)])
    src = re.sub(r"boundary_deg = .*", "boundary_deg = " + str(pts) if boundary else "", src)
    if model == "constant":
        src = src.replace('model = "power_law"', 'model = "constant"')
        src = src.replace("reference_height_m = 10.0\nexponent = 0.14\n", "")
    return src.replace("elevation_deg = 85", "elevation_deg = 90")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    path = tmp_path_factory.mktemp("site") / "ring.toml"
    path.write_text(_site_text())
    return path


@pytest.fixture(scope="module")
def table(site, tmp_path_factory):
    """One small grid, flown once: from 0 and 90 deg at 0, 4, 8, 12 m/s, 50 rockets a cell."""
    out = tmp_path_factory.mktemp("out")
    run_dir, result = limits.limits(None, site, directions="0,90", speeds="0:12:4", n=50,
                                    seed=7, out_dir=out, run_id="grid", max_outside=0.2)
    return run_dir, result


def _by_cell(result):
    cells = {}
    for e in result["cells"]:
        cells.setdefault((e["direction_deg"], e["speed_mps"]), {})[e["scenario"]] = e
    return cells


def test_json_and_parquet_carry_the_spec_names(table):
    run_dir, result = table
    on_disk = json.loads((run_dir / "limits.json").read_text())
    assert on_disk == result
    for key in ("directions_deg", "speeds_mps", "cells", "max_go_speed_mps", "bound"):
        assert key in on_disk
    assert on_disk["directions_deg"] == [0.0, 90.0]
    assert on_disk["speeds_mps"] == [0.0, 4.0, 8.0, 12.0]
    assert on_disk["bound"] == "clopper-pearson"
    assert set(on_disk["max_go_speed_mps"]) == {"0", "90"}
    assert len(on_disk["cells"]) == 2 * 4 * 3
    for e in on_disk["cells"]:
        assert {"direction_deg", "speed_mps", "scenario", "n", "outside_count", "upper_95",
                "go", "margin_99_m"} <= set(e)
        assert e["n"] == 50
        # the fixed-N bound is Clopper-Pearson's, and GO is that bound against --max-outside
        assert e["upper_95"] == pytest.approx(stats.clopper_pearson_upper(e["outside_count"],
                                                                          50), rel=1e-12)
        assert e["go"] == (e["upper_95"] <= 0.2)
    frame = pq.read_table(run_dir / "limits.parquet").to_pandas()
    assert len(frame) == 24
    assert frame["outside_count"].tolist() == [e["outside_count"] for e in on_disk["cells"]]
    assert (frame["bound"] == "clopper-pearson").all()
    units = json.loads(pq.read_schema(run_dir / "limits.parquet").metadata[
        b"dispersion.units"])
    assert units["margin_99_m"] == "m"
    page = (run_dir / "limits.html").read_text()
    assert "data:image/png;base64," in page and "<table>" in page
    assert len(list((run_dir / "cells").glob("cell-*.json"))) == 8


def test_outside_grows_with_speed_and_the_limit_follows(table):
    _, result = table
    cells = _by_cell(result)
    for d in (0.0, 90.0):
        worst = [max(e["outside_count"] for e in cells[(d, s)].values())
                 for s in (0.0, 4.0, 8.0, 12.0)]
        assert worst == sorted(worst), worst  # monotone in speed (symmetric case)
        assert worst[0] == 0 and worst[-1] >= 10  # calm is inside, 12 m/s blows many out
        # the limit by its definition: largest speed with it and every smaller speed GO
        limit = None
        for s in (0.0, 4.0, 8.0, 12.0):
            if not all(e["go"] for e in cells[(d, s)].values()):
                break
            limit = s
        assert result["max_go_speed_mps"][f"{d:g}"] == limit
        assert limit is not None and limit < 12.0


def test_common_random_numbers(table):
    _, result = table
    cells = _by_cell(result)
    # calm air: the direction cannot matter, and with the same rockets it does not, exactly
    assert cells[(0.0, 0.0)] == {s: {**e, "direction_deg": 0.0}
                                 for s, e in cells[(90.0, 0.0)].items()}
    # the ballistic mean landing moves steadily away from the calm one as the wind grows
    for d in (0.0, 90.0):
        c0 = np.array([cells[(d, 0.0)]["ballistic"]["center_east_m"],
                       cells[(d, 0.0)]["ballistic"]["center_north_m"]])
        shift = [np.hypot(cells[(d, s)]["ballistic"]["center_east_m"] - c0[0],
                          cells[(d, s)]["ballistic"]["center_north_m"] - c0[1])
                 for s in (4.0, 8.0, 12.0)]
        assert shift == sorted(shift) and shift[0] > 100.0
        # about linear in the speed: each 4 m/s step moves it by a similar distance
        steps = np.diff([0.0, *shift])
        assert steps.max() < 1.6 * steps.min(), steps
    # margins shrink as the ballistic ellipse is blown towards the boundary
    m = [cells[(0.0, s)]["ballistic"]["margin_99_m"] for s in (0.0, 4.0, 8.0, 12.0)]
    assert m == sorted(m, reverse=True) and m[0] > 0 > m[-1]


def test_max_go_speed_does_not_assume_monotonicity():
    cells = [{"direction_deg": 0.0, "speed_mps": s, "go": g}
             for s, g in ((0.0, True), (2.0, True), (4.0, False), (6.0, True))]
    cells += [{"direction_deg": 90.0, "speed_mps": s, "go": g}
              for s, g in ((0.0, False), (2.0, True), (4.0, True), (6.0, True))]
    cells += [{"direction_deg": 180.0, "speed_mps": s, "go": True} for s in (0.0, 2.0, 4.0, 6.0)]
    assert limits.max_go_speeds(cells, [0.0, 90.0, 180.0], [0.0, 2.0, 4.0, 6.0]) == {
        "0": 2.0, "90": None, "180": 6.0}


def test_cell_winds_have_the_cell_surface_wind(tmp_path):
    inputs = runner.load_inputs()  # Aksaray: power law, 4 m/s at 10 m from 300 deg
    w = limits.cell_wind(inputs, 135.0, 7.0)
    speed, direction = w.speed_direction(np.array([10.0, 1000.0]))
    assert speed[0] == pytest.approx(7.0, rel=1e-4) and direction[0] == pytest.approx(135.0)
    assert speed[1] == pytest.approx(7.0 * 100 ** 0.14, rel=1e-3)  # the site's exponent
    profile = tmp_path / "veer.csv"
    profile.write_text("altitude_m,speed_mps,from_deg\n0,2,200\n10,3,210\n1000,9,250\n")
    inputs = runner.load_inputs(wind_file=profile)
    w = limits.cell_wind(inputs, 30.0, 6.0)  # turned by -180 deg, scaled by 2
    speed, direction = w.speed_direction(np.array([10.0, 1000.0]))
    assert speed == pytest.approx([6.0, 18.0], rel=1e-9)
    assert direction == pytest.approx([30.0, 70.0], abs=1e-9)  # the veer is kept
    assert limits.cell_wind(inputs, 30.0, 0.0).speed_direction(500.0)[0] == 0.0


def test_until_decided_stops_easy_cells_early(site, tmp_path):
    run_dir, result = limits.limits(None, site, directions="0", speeds="0,12", n=400,
                                    chunk_size=20, seed=7, out_dir=tmp_path, run_id="seq",
                                    max_outside=0.2, until_decided=True, report=False)
    assert result["bound"] == "anytime-valid"
    cells = _by_cell(result)
    calm, windy = cells[(0.0, 0.0)], cells[(0.0, 12.0)]
    assert all(e["go"] for e in calm.values()) and calm["main"]["n"] < 400
    assert not all(e["go"] for e in windy.values()) and windy["main"]["n"] < 400
    rec = json.loads((run_dir / "cells" / "cell-000-12.json").read_text())
    assert rec["decision"] == "no-go"
    for e in [*calm.values(), *windy.values()]:
        assert e["n"] % 20 == 0
        upper = sequential.confidence_sequence(e["outside_count"], e["n"], 0.05 / 3, 0.2)[1]
        assert e["upper_95"] == pytest.approx(upper, rel=1e-12)


@pytest.mark.slow
def test_resume_skips_finished_cells(site, tmp_path, capsys):
    argv = ["limits", str(config.default_rocket_path()), str(site), "--directions", "0",
            "--speeds", "0,8", "-n", "20", "--seed", "3", "--out", str(tmp_path),
            "--run-id", "r", "--max-outside", "0.2", "--no-report"]
    assert cli.main(argv) == 0
    assert "limit [m/s]" in capsys.readouterr().out
    cells = tmp_path / "r" / "cells"
    first = json.loads((cells / "cell-000-08.json").read_text())
    (cells / "cell-000-08.json").unlink()
    # a finished cell is not flown again: mark it, and the mark must survive the resume
    kept = json.loads((cells / "cell-000-00.json").read_text())
    kept["scenarios"]["main"]["outside_count"] = 17
    (cells / "cell-000-00.json").write_text(json.dumps(kept))
    assert cli.main(["limits", "--resume", "--run-id", "r", "--out", str(tmp_path),
                     "--directions", "0", "--speeds", "0,8", "--max-outside", "0.2",
                     "--no-report", "--jobs", "2"]) == 0
    assert "1 cell(s) done, 1 to fly" in capsys.readouterr().err
    assert json.loads((cells / "cell-000-08.json").read_text()) == first  # same with --jobs 2
    result = json.loads((tmp_path / "r" / "limits.json").read_text())
    assert result["cells"][0]["outside_count"] == 17
    # a resume with another plan is refused
    assert cli.main(["limits", "--resume", "--run-id", "r", "--out", str(tmp_path), "-n",
                     "30"]) == 2
    assert "cannot resume" in capsys.readouterr().err


@pytest.mark.parametrize("flags, message", [
    (["--directions", "0:400:30"], "outside [0, 360)"),
    (["--directions", "30:0:30"], "start <= stop"),
    (["--directions", "a,b"], "not start:stop:step"),
    (["--speeds=-2,4"], "negative"),
    (["--speeds", "0:12"], "not start:stop:step"),
    (["-n", "0"], "-n"),
    (["--max-outside", "1.5"], "--max-outside"),
    (["--run-id", "../x"], "--run-id"),
])
def test_bad_flags_exit_2(flags, message, tmp_path, capsys):
    assert cli.main(["limits", "--out", str(tmp_path), *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_no_boundary_exits_2(tmp_path, capsys):
    site = tmp_path / "open.toml"
    site.write_text(_site_text(boundary=False).replace("[range]\n", ""))
    out = tmp_path / "out"
    assert cli.main(["limits", str(config.default_rocket_path()), str(site), "--out",
                     str(out)]) == 2
    assert "boundary_deg" in capsys.readouterr().err
    assert not out.exists()


def test_html_escapes_user_text(table):
    _, result = table
    page = limits.render_html({**result, "rocket": "<script>x</script>", "site": "A&B"})
    assert "<script>" not in page and "&lt;script&gt;" in page and "A&amp;B" in page


def test_calm_profile_cannot_be_scaled(tmp_path):
    profile = tmp_path / "calm.csv"
    profile.write_text("altitude_m,speed_mps,from_deg\n0,0,0\n50,0,0\n1000,5,250\n")
    inputs = runner.load_inputs(wind_file=profile)
    with pytest.raises(Exception, match="calm at 10 m"):
        limits.cell_wind(inputs, 0.0, 4.0)
    assert wind.constant(0.0, 0.0).east_mps[0] == 0.0


@pytest.mark.slow
@pytest.mark.dask
def test_a_dask_cluster_gives_the_same_table(site, tmp_path):
    """--backend dask (a local cluster of two workers) flies the cells as loky in-process does:
    the same cells, bit for bit."""
    pytest.importorskip("distributed")
    base = ["limits", str(config.default_rocket_path()), str(site), "--directions", "0,90",
            "--speeds", "4", "-n", "20", "--seed", "3", "--out", str(tmp_path),
            "--max-outside", "0.2", "--no-report"]
    assert cli.main(base + ["--run-id", "local"]) == 0
    assert cli.main(base + ["--run-id", "dask", "--backend", "dask", "--jobs", "2"]) == 0
    local, dask = (json.loads((tmp_path / r / "limits.json").read_text())["cells"]
                   for r in ("local", "dask"))
    assert local == dask


def test_limits_warns_of_the_wind_data_as_run_does(site, tmp_path, capsys):
    short = tmp_path / "short.csv"
    short.write_text("altitude_m,speed_mps,from_deg\n0,2,250\n10,3,250\n300,6,260\n")
    argv = ["limits", str(config.default_rocket_path()), str(site), "--wind", str(short),
            "--directions", "0", "--speeds", "4", "-n", "10", "--seed", "3", "--out",
            str(tmp_path), "--run-id", "w", "--max-outside", "0.2", "--no-report"]
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    warning = [x for x in err.splitlines() if x.startswith("dispersion: warning:")]
    assert any("short.csv" in x and "below the apogee" in x for x in warning), err


# ---------------------------------------------------------------------------------------------
# issue 23, item 1: a resumed `limits` flies its manifest's table


@pytest.fixture(scope="module")
def interrupted(site, tmp_path_factory):
    """A limits run of 0 and 90 deg at 0 m/s, 20 rockets a cell, --max-outside 0.2, stopped by
    Ctrl-C after its first cell: (out dir, what it printed on stderr)."""
    out = tmp_path_factory.mktemp("interrupted")
    fly = limits.fly_cell
    calls = []

    def fly_once(*args):
        if calls:
            raise KeyboardInterrupt
        calls.append(args)
        return fly(*args)

    err = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stderr(err):
        mp.setattr(limits, "fly_cell", fly_once)
        with pytest.raises(KeyboardInterrupt):
            limits.limits(None, site, directions="0,90", speeds="0", n=20, seed=3, out_dir=out,
                          run_id="lim2", max_outside=0.2, report=False)
    assert len(list((out / "lim2" / "cells").glob("cell-*.json"))) == 1
    return out, err.getvalue()


def test_resume_flies_the_table_of_its_manifest(interrupted, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(interrupted[0], out)
    before = json.loads((out / "lim2" / "manifest.json").read_text())
    run_dir, result = limits.limits(out_dir=out, run_id="lim2", resume=True, report=False)
    assert "1 cell(s) done, 1 to fly" in capsys.readouterr().err
    assert result["directions_deg"] == [0.0, 90.0] and result["speeds_mps"] == [0.0]
    assert (result["n"], result["seed_entropy"], result["max_outside"]) == (20, 3, 0.2)
    assert result["bound"] == "clopper-pearson"
    after = json.loads((run_dir / "manifest.json").read_text())
    assert {k: after[k] for k in ("plan", "directions_deg", "speeds_mps")} == {
        k: before[k] for k in ("plan", "directions_deg", "speeds_mps")}
    # the cell flown on resume is the first session's rockets: at 0 m/s the very same flights
    cells = _by_cell(result)
    assert cells[(90.0, 0.0)] == {s: {**e, "direction_deg": 90.0}
                                  for s, e in cells[(0.0, 0.0)].items()}


@pytest.mark.parametrize("given, flag", [
    ({"directions": "0,90,180"}, "--directions"),
    ({"speeds": "0,4"}, "--speeds"),
    ({"n": 30}, "-n"),
    ({"seed": 4}, "--seed"),
    ({"max_outside": 0.1}, "--max-outside"),
    ({"until_decided": True}, "--until-decided"),
    ({"chunk_size": 10}, "--chunk-size"),
    ({"sampler": "lhs"}, "--sampler"),
])
def test_resume_refuses_another_flag_by_name(interrupted, given, flag):
    out = interrupted[0]
    manifest = (out / "lim2" / "manifest.json").read_bytes()
    with pytest.raises(ConfigError, match=f"cannot resume: {flag} ") as info:
        limits.limits(out_dir=out, run_id="lim2", resume=True, report=False, **given)
    assert "\n" not in str(info.value)
    assert (out / "lim2" / "manifest.json").read_bytes() == manifest  # nothing written
    assert len(list((out / "lim2" / "cells").glob("cell-*.json"))) == 1


def test_the_printed_resume_command_finishes_the_table(interrupted, tmp_path, capsys):
    line = next(x for x in interrupted[1].splitlines() if "--resume" in x)
    argv = shlex.split(re.search(r"`(dispersion limits [^`]*)`", line).group(1))[1:]
    assert argv[argv.index("--out") + 1] == str(interrupted[0])
    shutil.copytree(interrupted[0], tmp_path / "out")
    argv[argv.index("--out") + 1] = str(tmp_path / "out")
    assert cli.main([*argv, "--no-report"]) == 0
    assert "1 cell(s) done, 1 to fly" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# issue 23, item 4: what limits.html and the printed table say


@pytest.fixture(scope="module")
def inputs():
    return runner.load_inputs()  # the thesis rocket at Aksaray: main, drogue, ballistic


def _record(d, s, upper, go, k=0, n=3000, decision=None, scenarios=("main", "drogue",
                                                                     "ballistic")):
    block = {"n": n, "outside_count": k, "probability": k / n, "upper_95": upper, "go": go,
             "margin_99_m": 500.0, "center_east_m": 0.0, "center_north_m": 0.0}
    return {"direction_deg": d, "speed_mps": s, "n": n, "decision": decision, "go": go,
            "scenarios": {sc: dict(block) for sc in scenarios}}


def _synthetic(inputs, records, *, n=3000, max_outside=1e-3, until_decided=False):
    """limits.json of made-up cell records (no flight)."""
    dirs = sorted({r["direction_deg"] for r in records})
    speeds = sorted({r["speed_mps"] for r in records})
    plan = limits.Plan(1, n, 1000, "random", max_outside, until_decided)
    return limits.build_result(inputs, plan, "syn", dirs, speeds, records)


def test_bounds_are_printed_to_three_significant_figures(inputs):
    zero = stats.clopper_pearson_upper(0, 3000)  # 9.98e-4: GO at 1e-3, but not 1e-3
    result = _synthetic(inputs, [_record(0.0, 0.0, zero, True),
                                 _record(0.0, 6.0, 1.0004e-3, False, k=1)])
    page, text = limits.render_html(result), limits.format_table(result)
    for shown in (page, text):
        assert "9.98e-04" in shown and "1.0e-03" not in shown
        # a bound that 3 figures would print as the threshold itself gets the figures it needs
        assert "1.0004e-03" in shown and "1.00e-03" not in shown


def test_a_limit_at_the_top_of_the_grid_says_it_is_not_reached(inputs):
    records = [_record(d, s, 1e-4, d == 0.0 or s < 12.0, k=0 if d == 0.0 or s < 12 else 99)
               for d in (0.0, 90.0) for s in (0.0, 6.0, 12.0)]
    result = _synthetic(inputs, records)
    assert result["max_go_speed_mps"] == {"0": 12.0, "90": 6.0}
    rows = {x.split("|")[0].strip(): x.split("|")[-1].strip()
            for x in limits.format_table(result).splitlines() if x.count("|") == 4}
    assert rows["0"] == "12 (grid top: not reached)" and rows["90"] == "6"
    page = limits.render_html(result)
    assert page.count("12 (grid top: not reached)") == 1 and "<b>6</b>" in page


def test_too_few_rockets_is_said_as_check_says_it(inputs):
    # fixed -n 1000 at 1e-3: NO-GO with none outside; the N check's verdict names
    summary = {"range": {"boundary": [[0, 0]]}, "scenarios": ["main"], "samples": 1000,
               "rows": 1000, "landing": {"main": {"n": 1000, "outside_range": {
                   "count": 0, "n": 1000, "probability": 0.0,
                   "upper_95": stats.clopper_pearson_upper(0, 1000)}}}}
    need = int(re.search(r"zero outside needs N >= (\d+)", stats.verdict(summary)[1][0])[1])
    assert need == 2995
    upper = stats.clopper_pearson_upper(0, 1000)
    result = _synthetic(inputs, [_record(0.0, 0.0, upper, False, n=1000),
                                 _record(90.0, 0.0, upper, False, n=1000),
                                 _record(0.0, 6.0, 0.01, False, k=3, n=1000),
                                 _record(90.0, 6.0, 0.01, False, k=3, n=1000)], n=1000)
    assert result["zero_outside_needs_n"] == need
    assert len(result["notes"]) == 1
    note = result["notes"][0]
    assert "too few rockets to show it: zero outside needs -n >= 2,995" in note
    assert "2 NO-GO cell(s) with no rocket outside" in note and "0 m/s" in note
    assert "6 m/s" not in note
    assert f"note: {note}" in limits.format_table(result)
    assert report.escape(note) in limits.render_html(result)
    # --until-decided -n 1000: not settled, NO-GO, none outside; the anytime-valid bound's N
    up = sequential.confidence_sequence(0, 1000, 0.05 / 3, 1e-3)[1]
    result = _synthetic(inputs, [_record(0.0, 0.0, up, False, n=1000),
                                 _record(0.0, 6.0, 0.5, False, k=20, n=40, decision="no-go")],
                        n=1000, until_decided=True)
    need = result["zero_outside_needs_n"]
    assert sequential.confidence_sequence(0, need, 0.05 / 3, 1e-3)[1] < 1e-3
    assert sequential.confidence_sequence(0, need - 1, 0.05 / 3, 1e-3)[1] >= 1e-3
    assert 6000 < need < 6200  # "about 6100" (sequential's docstring, README)
    (note,) = result["notes"]
    assert "1 cell(s) not settled after -n 1,000 rockets" in note and "0 m/s" in note
    assert f"zero outside needs -n >= {need:,}" in note and "6 m/s" not in note
    # GO everywhere, or enough rockets: nothing to note
    assert _synthetic(inputs, [_record(0.0, 0.0, 1e-4, True)])["notes"] == []


def _pixel(rgba, ax, direction_deg, speed_mps):
    """RGB of the drawn figure (``rgba``, its canvas) at a polar point of ``ax``."""
    x, y = ax.transData.transform((math.radians(direction_deg), speed_mps))
    return tuple(rgba[rgba.shape[0] - int(round(y)), int(round(x)), :3])


def test_polar_map_draws_only_the_flown_cells(inputs):
    records = [_record(d, s, 1e-4 if s < 12 else 0.5, s < 12, k=0 if s < 12 else 900)
               for d in (0.0, 90.0, 180.0, 270.0) for s in (0.0, 6.0, 12.0)]
    result = _synthetic(inputs, records)
    fig = limits.polar_figure(result)
    ax, bar = fig.axes[0], fig.axes[1]
    white = (255, 255, 255)
    try:
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        for d, s in ((5.0, 6.3), (95.0, 5.5), (265.0, 12.3), (185.0, 0.6)):
            assert _pixel(rgba, ax, d, s) != white, (d, s)  # a flown cell is coloured
        # between the directions and between the speeds flown, and past the top speed: blank
        # (points off the grid lines, at 45 deg and every 2 m/s)
        for d, s in ((35.0, 6.5), (130.0, 12.5), (10.0, 3.1), (10.0, 9.1), (100.0, 13.25)):
            assert _pixel(rgba, ax, d, s) == white, (d, s)
        assert ax.get_ylim()[1] < 14.0
        # the threshold is marked on the colour bar
        marks = [line for line in bar.lines if np.allclose(line.get_ydata(), 1e-3)]
        assert marks, [line.get_ydata() for line in bar.lines]
    finally:
        report.pyplot().close(fig)


@pytest.mark.parametrize("until_decided", [True, False])
def test_a_cell_flown_in_batches_of_chunks_is_the_cell_flown_chunk_by_chunk(
        site, until_decided, monkeypatch):
    """Issue 22, item 2: a cell flies several judging chunks in one engine batch (1, 2, 4 ...
    with --until-decided), judged chunk by chunk, so its record is the one flown a chunk at a
    time: the same rockets, counts, decision and margins."""
    inputs = runner.load_inputs(None, site)
    n = 700 if until_decided else 300  # without the rule the cell flies all of them
    plan = limits.Plan(5, n, 100, "random", 0.3, until_decided)
    batched = limits.fly_cell(inputs, plan, 45.0, 9.0)
    assert [len(b) for b in limits._batches(700, 100, True)] == [1, 2, 4]
    assert [len(b) for b in limits._batches(300, 100, False)] == [3]
    monkeypatch.setattr(limits.flight, "MAX_BATCH", 100)  # one chunk per batch, as before
    assert [len(b) for b in limits._batches(n, 100, until_decided)] == [1] * (n // 100)
    single = limits.fly_cell(inputs, plan, 45.0, 9.0)
    # counts and decisions exactly; the landings to rounding (vector kernels round the last
    # bit differently with the batch's length)
    assert {k: v for k, v in batched.items() if k != "scenarios"} == {
        k: v for k, v in single.items() if k != "scenarios"}
    for s, blk in batched["scenarios"].items():
        for key, value in blk.items():
            other = single["scenarios"][s][key]
            if isinstance(value, float):
                assert value == pytest.approx(other, rel=1e-12, abs=1e-9), (s, key)
            else:
                assert value == other, (s, key)
    if until_decided:
        assert batched["decision"] is not None and batched["n"] < 700
