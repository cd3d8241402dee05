"""`dispersion aim`: the wind weighting and the aimed rail setting (issue 11, item 2).

The thesis rocket at a copy of the Aksaray site with a constant wind (no turbulence, no
uncertainty), so that every flight here is the nominal rocket's.
"""

import dataclasses
import json

import numpy as np
import pytest

from dispersion import aim, cli, config, flight, runner, wind

from conftest_post import err_line

SITE = """\
[site]
name = "Aim test site"
latitude_deg = 38.398
longitude_deg = 33.711
elevation_m = 919

[launch]
rail_length_m = 6.0
elevation_deg = 85
azimuth_deg = 0

[atmosphere]
model = "isa"

[wind]
model = "constant"
speed_mps = {speed}
from_deg = {from_deg}
{boundary}
"""
BOUNDARY = """
[range]
boundary_deg = [[38.46, 33.62], [38.46, 33.80], [38.33, 33.80], [38.33, 33.62]]
"""


def _site(tmp_path, name, speed, from_deg, boundary=True):
    path = tmp_path / f"{name}.toml"
    path.write_text(SITE.format(speed=speed, from_deg=from_deg,
                                boundary=BOUNDARY if boundary else ""))
    return path


@pytest.fixture(scope="module")
def sites(tmp_path_factory):
    d = tmp_path_factory.mktemp("aim-sites")
    return {"still": _site(d, "still", 0.0, 0.0), "cross": _site(d, "cross", 6.0, 270.0),
            "bare": _site(d, "bare", 0.0, 0.0, boundary=False)}


@pytest.fixture(scope="module")
def _still_aimed(sites):
    """aim.aim in still air, and the wind weighting it flew on the way (kept, not flown again)."""
    inputs = runner.load_inputs(None, sites["still"])
    flown, weighting = [], aim.weighting

    def keep(*args):
        flown.append(weighting(*args))
        return flown[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(aim, "weighting", keep)
        r = aim.aim(inputs)
    (w,) = flown
    return inputs, r, w


@pytest.fixture(scope="module")
def still(_still_aimed):
    inputs, r, _ = _still_aimed
    return inputs, r


@pytest.fixture(scope="module")
def cross(sites):
    inputs = runner.load_inputs(None, sites["cross"])
    return inputs, aim.aim(inputs)


def _landing(inputs, elevation_deg, azimuth_deg, scenario="ballistic"):
    """One independent nominal flight at a rail setting: its landing (east, north) [m]."""
    res = flight.fly(inputs.vehicle, inputs.env, {"rail_elevation_deg": elevation_deg,
                                                  "rail_azimuth_deg": azimuth_deg}, n=1)
    return np.array([res.columns[f"landing_{scenario}_east_m"][0],
                     res.columns[f"landing_{scenario}_north_m"][0]])


def test_layer_edges_cover_the_apogee_and_shapes_sum_to_one():
    edges = aim.layer_edges(3167.0)
    np.testing.assert_array_equal(edges, [0, 100, 300, 600, 1000, 1500, 2000, 2500, 3000, 4000])
    assert aim.layer_edges(50.0)[-1] == 1000.0
    grid = np.arange(0.0, 4020.0, aim.PERTURBATION_STEP_M)
    shapes = aim.layer_shapes(grid, edges)
    total = shapes.sum(axis=0)
    np.testing.assert_array_equal(total[grid < 4000.0], 1.0)  # a uniform 1 m/s, exactly
    assert total[-1] == 0.0 and shapes[1, grid == 100.0] == 0.5 and shapes[0, 0] == 1.0
    assert shapes[0, grid == 150.0] == 0.0  # confined to its layer but for one node


def test_still_air_has_no_wind_effect_and_keeps_the_site_setting(still):
    inputs, r = still
    assert r["elevation_deg"] == 85.0 and r["azimuth_deg"] == 0.0
    assert r["iterations"] == 0 and r["within_limits"] and r["converged"]
    assert r["miss_m"] < 1e-6
    for layer in r["layers"]:
        assert layer["wind_east_mps"] == 0.0 and layer["wind_north_mps"] == 0.0
        assert layer["contribution_east_m"] == 0.0 and layer["contribution_north_m"] == 0.0
    assert r["ballistic_wind"]["speed_mps"] == 0.0 and r["ballistic_wind"]["from_deg"] is None
    assert np.hypot(*r["wind_effect"]["full_model"].values()) < 1e-6
    # the target is the still-air impact: 5 deg of tilt north carry it about 1.2 km north
    assert r["target"] == "nominal"
    assert abs(r["target_east_m"]) < 30 and 1000 < r["target_north_m"] < 1400
    # the rocket still has its sensitivities: it weathercocks into the low winds (lands
    # upwind), and most of the ballistic weight is in the lowest 100 m
    uwe = [layer["unit_effect_m_per_mps"] for layer in r["layers"]]
    assert uwe[0] < -100 and r["layers"][0]["weight"] > 0.6
    assert sum(layer["weight"] for layer in r["layers"]) == pytest.approx(1.0)


def test_layer_effects_add_up_to_a_uniform_wind(_still_aimed):
    """The layers' winds sum to a uniform 1 m/s; to first order, so do their effects."""
    inputs, _, w = _still_aimed  # aim.weighting(inputs.vehicle, inputs.env) of still air
    uniform = dataclasses.replace(aim.still_air(inputs.env), wind=wind.constant(1.0, 270.0))
    res = flight.fly(inputs.vehicle, uniform, n=1)  # 1 m/s from the west at every height
    for s in inputs.vehicle.scenarios:
        flown = np.array([res.columns[f"landing_{s}_east_m"][0],
                          res.columns[f"landing_{s}_north_m"][0]]) - w.still_air[s]
        summed = w.jacobians[s][:, :, 0].sum(axis=0)  # every layer's effect of 1 m/s east
        assert np.hypot(*(flown - summed)) < 0.05 * np.hypot(*flown) + 0.5, s
    assert np.hypot(*w.jacobians["ballistic"][:, :, 0].sum(axis=0)) > 100  # not trivially 0


def test_crosswind_aim_puts_the_ballistic_impact_back_on_target(cross):
    inputs, r = cross
    target = np.array([r["target_east_m"], r["target_north_m"]])
    off = np.array(list(r["site_setting"]["predicted"]["ballistic"].values()))
    assert np.hypot(*(off - target)) > 500  # the wind moves the unaimed impact far away
    assert r["within_limits"] and r["converged"] and r["miss_m"] < 3.0
    # an independent flight at the recommended setting lands where aim says, on the target
    flown = _landing(inputs, r["elevation_deg"], r["azimuth_deg"])
    assert np.hypot(*(flown - target)) < 3.0
    pred = r["predicted"]["ballistic"]
    assert np.hypot(flown[0] - pred["east_m"], flown[1] - pred["north_m"]) < 1e-6
    # a wind from the west makes the rocket weathercock west: the rail leans east to compensate
    tilt = aim.tilt_vector(r["elevation_deg"], r["azimuth_deg"])
    assert tilt[0] > 2.0 and 0 < r["azimuth_deg"] < 180
    # the weighting's linear estimate of the wind effect matches the full model within 10 %
    lin = np.array(list(r["wind_effect"]["linear"].values()))
    full = np.array(list(r["wind_effect"]["full_model"].values()))
    assert np.hypot(*(lin - full)) < 0.1 * np.hypot(*full)
    bw = r["ballistic_wind"]
    assert bw["speed_mps"] == pytest.approx(6.0, rel=1e-6) and bw["from_deg"] == pytest.approx(270)
    assert bw["well_defined"]  # ballistic: the layers push the impact the same way (upwind)


def test_unreachable_target_is_clamped_to_the_limit(cross):
    inputs, r = cross
    target = np.array([r["target_east_m"], r["target_north_m"]])
    sol = aim.solve_setting(inputs.vehicle, inputs.env, "ballistic", target, max_tilt_deg=1.0)
    assert not sol["within_limits"]
    assert sol["tilt_deg"] == pytest.approx(1.0) and sol["elevation_deg"] == pytest.approx(89.0)
    assert sol["miss_m"] > 100
    # the best the limit allows: other azimuths on the limit land farther from the target
    az = sol["azimuth_deg"] + np.array([-30.0, 30.0])
    res = flight.fly(inputs.vehicle, inputs.env, {"rail_elevation_deg": np.full(2, 89.0),
                                                  "rail_azimuth_deg": az}, n=2)
    other = np.hypot(res.columns["landing_ballistic_east_m"] - target[0],
                     res.columns["landing_ballistic_north_m"] - target[1])
    assert (other > sol["miss_m"] + 1.0).all()
    # the aimed setting leans the same way as the unconstrained one
    assert abs(sol["azimuth_deg"] - r["azimuth_deg"]) < 15


def test_centre_and_point_targets(cross, sites):
    inputs, _ = cross
    centre = aim.boundary_centre(inputs.site)
    assert np.hypot(*centre) < 2000  # the box around the pad
    assert aim.parse_target(" 120,-300") == ("point", (120.0, -300.0))
    assert aim.parse_target("Center") == ("centre", None)
    sol = aim.solve_setting(inputs.vehicle, inputs.env, "main", (120.0, -300.0))
    p = sol["predicted"]["main"]
    assert np.hypot(p[0] - 120.0, p[1] + 300.0) < 3.0 and sol["within_limits"]
    assert flight.fly(inputs.vehicle, inputs.env, {"rail_elevation_deg": sol["elevation_deg"],
                                                   "rail_azimuth_deg": sol["azimuth_deg"]},
                      n=1).columns["landing_main_east_m"][0] == pytest.approx(p[0], abs=1e-6)


@pytest.mark.slow
def test_json_and_run_at_the_aimed_setting(sites, tmp_path, capsys):
    code = cli.main(["aim", str(config.default_rocket_path()), str(sites["cross"]), "--json",
                     "--run", "-n", "4", "--seed", "3", "--out", str(tmp_path), "--run-id",
                     "aimed", "--no-report"])
    out = capsys.readouterr().out
    assert code == 0
    r = json.loads(out)  # stdout is the one JSON object, --run included
    for key, kind in (("elevation_deg", float), ("azimuth_deg", float), ("scenario", str),
                      ("target_east_m", float), ("target_north_m", float),
                      ("within_limits", bool), ("predicted", dict), ("layers", list)):
        assert isinstance(r[key], kind), key
    assert r["scenario"] == "ballistic" and set(r["predicted"]) == {"main", "drogue", "ballistic"}
    assert set(r["predicted"]["main"]) >= {"east_m", "north_m"}
    edges = [(layer["bottom_m"], layer["top_m"]) for layer in r["layers"]]
    assert edges[0][0] == 0.0 and all(a[1] == b[0] for a, b in zip(edges, edges[1:]))
    for layer in r["layers"]:
        assert {"bottom_m", "top_m", "wind_east_mps", "wind_north_mps", "weight"} <= set(layer)
        assert layer["wind_east_mps"] == pytest.approx(6.0)  # from 270: blowing east
    run_dir = tmp_path / "aimed"
    assert r["run_dir"] == str(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    rec = manifest["aim"]
    assert rec["elevation_deg"] == r["elevation_deg"] and rec["site_elevation_deg"] == 85.0
    assert rec["site_path"] == str(sites["cross"].resolve()) and rec["target"] == "nominal"
    # the run reads its kept, aimed copy of the site file (so that --resume finds it)
    kept = config.load_site(manifest["site"]["path"])
    assert manifest["site"]["path"].startswith(str(run_dir / "inputs"))
    assert (kept.launch.elevation_deg, kept.launch.azimuth_deg) == (r["elevation_deg"],
                                                                   r["azimuth_deg"])
    assert kept.wind == runner.load_inputs(None, sites["cross"]).site.wind
    # the run's own nominal flight (the rocket's uncertainties at nominal) is aim's prediction
    pred = r["predicted"]["main"]
    assert manifest["nominal"]["landing_main_east_m"] == pytest.approx(pred["east_m"], abs=1e-6)
    assert manifest["nominal"]["landing_main_north_m"] == pytest.approx(pred["north_m"], abs=1e-6)
    assert len(list((run_dir / "samples").glob("part-*.parquet"))) == 1
    # the report says the rail was aimed, to what and from what
    from dispersion import report

    html = report.write_report(run_dir, exports=False).read_text()
    assert "Rail aimed" in html and "dispersion aim" in html
    assert f"{r['elevation_deg']:g} deg (the site's 85 deg)" in html


def test_text_table(cross):
    inputs, r = cross
    text = aim.format_aim(r, inputs.rocket.name, inputs.site.name)
    assert "AIMED RAIL SETTING: elevation" in text and "ballistic wind: 6.0 m/s from 270" in text
    assert text.count("\n") > len(r["layers"]) + 8
    assert f"elevation {r['elevation_deg']:.2f} deg, azimuth {r['azimuth_deg']:.1f} deg" in text


@pytest.mark.parametrize("flags, message", [
    (["--target", "north"], "--target"),
    (["--target", "1,2,3"], "--target"),
    (["--target", "nan,5"], "--target"),
    (["--max-tilt-deg", "90"], "--max-tilt-deg"),
    (["--max-tilt-deg", "-1"], "--max-tilt-deg"),
    (["--scenario", "parachute"], "--scenario"),
    (["--run", "--run-id", "../x"], "--run-id"),
])
def test_bad_flags_exit_2(flags, message, sites, capsys):
    code = cli.main(["aim", str(config.default_rocket_path()), str(sites["still"]), *flags])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_centre_without_boundary_exits_2(sites, capsys):
    code = cli.main(["aim", str(config.default_rocket_path()), str(sites["bare"]),
                     "--target", "centre"])
    err = capsys.readouterr().err
    assert code == 2 and "boundary_deg" in err and str(sites["bare"]) in err


def test_aimed_site_toml_round_trips(tmp_path):
    site = config.load_site(config.default_site_path())
    text = aim.aimed_site_toml(site, 84.25, 71.5, "a note\non two lines")
    path = tmp_path / "aimed.toml"
    path.write_text(text)
    again = config.load_site(path)
    assert (again.launch.elevation_deg, again.launch.azimuth_deg) == (84.25, 71.5)
    a, b = config.to_dict(site), config.to_dict(again)
    for d in (a, b):
        d.pop("path"), d.pop("launch")
    assert a == b
    assert text.startswith("# a note\n# on two lines\n")


def test_aimed_site_keeps_the_files_it_names(tmp_path):
    """A relative wind profile still resolves from the copy written elsewhere."""
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "prof.csv").write_text("altitude_m,speed_mps,from_deg\n0,3,250\n"
                                             "2000,12,280\n")
    src = tmp_path / "a" / "site.toml"
    src.write_text(SITE.format(speed=0, from_deg=0, boundary="").replace(
        'model = "constant"\nspeed_mps = 0\nfrom_deg = 0', 'model = "profile"\n'
        'profile = "prof.csv"'))
    site = config.load_site(src)
    (tmp_path / "b").mkdir()
    copy = tmp_path / "b" / "aimed.toml"
    copy.write_text(aim.aimed_site_toml(site, 88.0, 200.0, "aimed"))
    again = config.load_site(copy)
    assert again.wind.profile == (tmp_path / "a" / "prof.csv").resolve()
    assert again.launch.azimuth_deg == 200.0


# --------------------------------------------------------------------------------------------
# issue 23, item 8: a target outside the range is refused by name; "NOT converged" says why

# A "C" open to the west around the pad (38.398, 33.711), which lies in its eastern bar: the
# centroid falls in the notch, outside the range.
C_SHAPED = """
[range]
boundary_deg = [[38.46, 33.50], [38.46, 33.72], [38.33, 33.72], [38.33, 33.50], [38.35, 33.50],
                [38.35, 33.70], [38.44, 33.70], [38.44, 33.50]]
"""
# 500 m either side of the pad: the still-air ballistic impact (1.2 km north) lies outside
SMALL = """
[range]
boundary_deg = [[38.4025, 33.7053], [38.4025, 33.7167], [38.3935, 33.7167], [38.3935, 33.7053]]
"""


def _aim_error(capsys, site, *flags):
    assert cli.main(["aim", str(config.default_rocket_path()), str(site), *flags]) == 2
    return err_line(capsys)


def test_a_target_outside_the_range_is_refused_naming_it(sites, capsys):
    line = _aim_error(capsys, sites["still"], "--target", "20000,0")  # was: exit 0, 16 km off
    # the eastern edge, longitude 33.80, is 0.089 deg = 7.77 km east of the pad at 38.4 N
    assert line.endswith(f"--target 20000,0: the point 20000.0 E, 0.0 N m, lies 12,224 m "
                         f"outside the range boundary ({sites['still'].resolve()}: [range] "
                         f"`boundary_deg`); give --target E,N inside the range"), line
    # on the boundary line is inside, as for the landings; a site without one is not checked
    edge = aim.range_polygon(config.load_site(sites["still"])).exterior.coords[0]
    aim.check_target_in_range(config.load_site(sites["still"]), "e", "point", edge, "ballistic")
    aim.check_target_in_range(config.load_site(sites["bare"]), "e", "point", (2e4, 0.0),
                              "ballistic")


def test_a_concave_ranges_centroid_outside_it_is_refused(tmp_path, capsys):
    site = tmp_path / "c.toml"
    site.write_text(SITE.format(speed=0.0, from_deg=0.0, boundary=C_SHAPED))
    line = _aim_error(capsys, site, "--target", "centre")
    assert "--target centre: the centroid of the range boundary (which is not convex)," in line
    assert "m outside the range boundary" in line and "give --target E,N inside" in line


def test_a_nominal_impact_outside_the_range_is_refused(tmp_path, capsys):
    site = tmp_path / "small.toml"
    site.write_text(SITE.format(speed=0.0, from_deg=0.0, boundary=SMALL))
    line = _aim_error(capsys, site)
    assert "--target nominal: the still-air ballistic impact at the site's rail setting," in line
    assert "give --target centre or E,N inside the range" in line


def test_the_closest_setting_on_the_limit_is_converged(sites):
    """Out of reach, the search along the limit flips between two neighbouring steps of its
    sweep: that is the optimum found, not "NOT converged" after every iteration allowed."""
    inputs = runner.load_inputs(None, sites["bare"])
    sol = aim.solve_setting(inputs.vehicle, inputs.env, "ballistic", (20000.0, 0.0))
    assert not sol["within_limits"] and sol["tilt_deg"] == pytest.approx(20.0)
    assert sol["converged"] and sol["not_converged_reason"] is None
    assert sol["iterations"] < aim.MAX_ITERATIONS


def test_not_converged_says_why(cross, monkeypatch):
    inputs, r = cross
    assert r["converged"] and r["not_converged_reason"] is None
    target = np.array([r["target_east_m"], r["target_north_m"]])
    monkeypatch.setattr(aim, "MAX_ITERATIONS", 1)
    sol = aim.solve_setting(inputs.vehicle, inputs.env, "ballistic", target)
    assert not sol["converged"] and sol["within_limits"]
    assert sol["not_converged_reason"].startswith(
        f"after 1 Newton iterations (the most it takes) the ballistic impact is still "
        f"{sol['miss_m']:.1f} m from the target, still closing in (")
    limited = aim.solve_setting(inputs.vehicle, inputs.env, "ballistic", target, max_tilt_deg=1.0)
    assert not limited["converged"] and not limited["within_limits"]
    assert limited["not_converged_reason"].startswith(
        "the target is beyond the launcher limit of 1 deg, and the closest setting on the limit "
        "had not settled after 1 iterations (it moved ")
    text = aim.format_aim({**r, **{k: sol[k] for k in ("converged", "not_converged_reason")}},
                          inputs.rocket.name, inputs.site.name)
    assert f"  not converged: {sol['not_converged_reason']}" in text.splitlines()
