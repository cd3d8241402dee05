"""Separated bodies (issue 20): the rocket file's [[bodies]], their flights and their outputs."""

import dataclasses
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_flight import CALISTO_ON, PointMassReference, relerr, write_rocket, write_site

from dispersion import cli, config, flight
from dispersion.errors import ConfigError
from dispersion.flight import fly

ROOT = Path(__file__).resolve().parents[1]

PAYLOAD = """
[[bodies]]
name = "payload"
mass_kg = 1.5
release = "apogee"
delay_s = 1.0
free_cds_m2 = 0.01
cds_m2 = 0.5
deploy_altitude_m = 300
inflation_time_s = 0.5
"""


def _rocket(tmp_path, extra, src=ROOT / "configs" / "thesis-rocket.toml"):
    """The example rocket with ``extra`` appended, beside copies of the files it names."""
    text = src.read_text()
    for rel in re.findall(r'"(\.\./[^"]+)"', text):
        target = (src.parent / rel).resolve()
        shutil.copy(target, tmp_path / target.name)
        text = text.replace(rel, target.name)
    path = tmp_path / "rocket.toml"
    path.write_text(text + extra)
    return path


def _vary(text, line):
    """The rocket file's text with ``line`` added to its [uncertainty] table."""
    head, sep, tail = text.partition("[uncertainty]")
    first, nl, rest = tail.partition("\n")
    return head + sep + first + nl + line + "\n" + rest


# -- the rocket file ----------------------------------------------------------------------------


def test_a_body_loads_with_its_values_and_defaults(tmp_path):
    r = config.load_rocket(_rocket(tmp_path, PAYLOAD + """
[[bodies]]
name = "nose_cone"
mass_kg = 0.4
release = "time"
release_time_s = 12.0
free_cds_m2 = 0.02
"""))
    payload, nose = r.bodies
    assert payload == config.Body("payload", 1.5, "apogee", 0.01, 1.0, None, None, 0.5, 300.0,
                                  0.5)
    assert nose.release_time_s == 12.0 and nose.cds_m2 is None and nose.delay_s == 0.0
    assert r.scenarios == ("main", "drogue", "ballistic")  # the rocket's own, unchanged


def test_a_rocket_without_bodies_hashes_as_before(tmp_path):
    plain = config.load_rocket(_rocket(tmp_path, ""))
    assert plain.bodies == ()
    digest = config.digest(plain)
    with_body = config.load_rocket(_rocket(tmp_path, PAYLOAD))
    assert config.digest(with_body) != digest


def test_body_values_vary_nested_or_quoted(tmp_path):
    path = _rocket(tmp_path, PAYLOAD)
    # the file's [uncertainty] table comes before [[bodies]]: append entries to it
    base = _vary(path.read_text(), '"bodies.payload.cds_m2" = { dist = "normal", std = 0.05 }')
    base += """
[uncertainty.bodies.payload.mass_kg]
dist = "uniform"
low = 1.4
high = 1.6
"""
    path.write_text(base)
    r = config.load_rocket(path)
    u = {d.name: d for d in r.uncertainty}
    assert u["bodies.payload.mass_kg"].low == 1.4 and u["bodies.payload.cds_m2"].std == 0.05


@pytest.mark.parametrize("edit, key, words", [
    (('name = "payload"', 'name = "main"'), "name", "rocket's own scenarios"),
    (('name = "payload"', 'name = "pay load"'), "name", "letters, digits and _"),
    (('mass_kg = 1.5', 'mass_kg = 50.0'), "mass_kg", "less than the rocket's dry mass"),
    (('mass_kg = 1.5', 'mass_kg = -1.0'), "mass_kg", "must be positive"),
    (('release = "apogee"', 'release = "separation"'), "release", "must be one of"),
    (('release = "apogee"', 'release = "altitude"'), "release_altitude_m", "is missing"),
    (('release = "apogee"', 'release = "time"'), "release_time_s", "is missing"),
    (('delay_s = 1.0', 'delay_s = 1.0\nrelease_time_s = 3.0'), "release_time_s",
     'only meaningful with release = "time"'),
    (('cds_m2 = 0.5\n', ''), "deploy_altitude_m", "needs a parachute"),
    (('free_cds_m2 = 0.01\n', ''), "free_cds_m2", "is missing"),
    (('free_cds_m2 = 0.01', 'free_cds_m2 = 0.01\ncolour = "red"'), "colour", "not a known key"),
])
def test_a_bad_body_names_file_table_and_key(tmp_path, edit, key, words):
    path = _rocket(tmp_path, PAYLOAD.replace(*edit))
    with pytest.raises(ConfigError) as err:
        config.load_rocket(path)
    msg = str(err.value)
    assert str(path) in msg and "[[bodies]] #1" in msg and f"`{key}`" in msg and words in msg


def test_two_bodies_of_one_name_or_too_heavy_together(tmp_path):
    path = _rocket(tmp_path, PAYLOAD + PAYLOAD)
    with pytest.raises(ConfigError, match=r"\[\[bodies\]\] #2 \('payload'\) `name`.*earlier"):
        config.load_rocket(path)
    dry = config.load_rocket(_rocket(tmp_path, "")).dry_mass_kg
    heavy = PAYLOAD.replace("mass_kg = 1.5", f"mass_kg = {0.6 * dry}")
    path = _rocket(tmp_path, heavy + heavy.replace('"payload"', '"second"'))
    with pytest.raises(ConfigError, match=r"#2 \('second'\) `mass_kg`.*bodies' mass"):
        config.load_rocket(path)


def test_varying_what_a_body_lacks_or_an_unknown_body_is_refused(tmp_path):
    nochute = PAYLOAD.replace("cds_m2 = 0.5\n", "").replace("deploy_altitude_m = 300\n", "")
    nochute = nochute.replace("inflation_time_s = 0.5\n", "")
    path = _rocket(tmp_path, nochute)
    text = _vary(path.read_text(), '"bodies.payload.cds_m2" = { dist = "normal", std = 0.05 }')
    path.write_text(text)
    with pytest.raises(ConfigError, match="body 'payload' has no `cds_m2`"):
        config.load_rocket(path)
    path.write_text(text.replace("bodies.payload.cds_m2", "bodies.cansat.mass_kg"))
    with pytest.raises(ConfigError, match=r"`bodies.cansat.mass_kg` is not a body's value.*"
                                          r"bodies: payload"):
        config.load_rocket(path)
    with pytest.raises(ConfigError, match="must be an array of tables"):
        path = _rocket(tmp_path, "")
        path.write_text('bodies = "payload"\n' + path.read_text())
        config.load_rocket(path)


# -- the flight: against outside references ----------------------------------------------------
# The rocket of test_flight's solve_ivp tests (Calisto's drag tables, point mass, ISA, still air,
# vertical rail, no Coriolis) with one body; PointMassReference is that file's independent
# solution of the same equations.

DROGUE = {"cds_m2": 1.0, "deploy": "apogee", "delay_s": 1.5}
MAIN = {"cds_m2": 10.0, "deploy_altitude_m": 800.0, "delay_s": 1.0, "inflation_time_s": 1.0}
BODY = config.Body("payload", 1.5, "apogee", 0.01, cds_m2=0.5, deploy_altitude_m=300.0,
                   inflation_time_s=0.5)


def _with(vehicle, *bodies):
    return dataclasses.replace(vehicle, bodies=tuple(bodies))


def _point_mass_rocket(tmp_path):
    return write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956, drogue=DROGUE,
                        main=MAIN)


def _body_chutes(body, deploy=None):
    """The reference's canopies of a body: its free-fall area at once, then its parachute."""
    return [(body.free_cds_m2, 0.0, None, 0.0),
            (body.cds_m2, 0.0, deploy, body.inflation_time_s)]


def _rocket_chutes(vehicle, scenario):
    return [(c.cds_m2, c.delay_s, None if c.deploy == "apogee" else c.deploy_altitude_m,
             c.inflation_time_s) for c in vehicle.scenario_chutes(scenario)]


def _body_reference(vehicle, env, body):
    """The reference for a body: its mass, and no motor (a body released in the burn has no
    thrust)."""
    ref = PointMassReference(dataclasses.replace(vehicle, dry_mass_kg=body.mass_kg), env)
    ref.t_burn = -math.inf
    return ref


def _lighter(vehicle, kg):
    return dataclasses.replace(vehicle, dry_mass_kg=vehicle.dry_mass_kg - kg)


def test_a_body_released_at_apogee_lands_as_solve_ivp_says_and_so_does_its_rocket(tmp_path):
    """Released at apogee (no delay): the body's descent from the apogee state with its own mass
    and drag areas, and each of the rocket's descents with the reduced mass, against solve_ivp:
    landing times and speeds to 1e-4 (observed below 2e-5). Sharp: the rocket flown as if it
    kept the body misses its own reference by more than 10 times the tolerance."""
    vehicle = _point_mass_rocket(tmp_path)
    env = write_site(tmp_path)
    res = fly(_with(vehicle, BODY), env)
    c = {k: v[0] for k, v in res.columns.items()}
    assert res.status_names("payload").tolist() == ["ok"]
    t_apo, y_apo, *_ = PointMassReference(vehicle, env).apogee()
    assert relerr(c["apogee_altitude_m"], y_apo[2]) < 1e-5  # released after it: unchanged
    assert c["release_payload_time_s"] == pytest.approx(c["apogee_time_s"], abs=1e-12)
    body_ref = _body_reference(vehicle, env, BODY)
    t, y, _ = body_ref.land(t_apo, y_apo, _body_chutes(BODY, BODY.deploy_altitude_m))
    assert relerr(c["landing_payload_time_s"], t) < 1e-4
    assert relerr(c["landing_payload_speed_mps"], np.linalg.norm(y[3:])) < 1e-4
    kept = fly(vehicle, env).columns
    lighter = PointMassReference(_lighter(vehicle, BODY.mass_kg), env)
    for scenario in vehicle.scenarios:
        t, y, _ = lighter.land(t_apo, y_apo, _rocket_chutes(vehicle, scenario))
        assert relerr(c[f"landing_{scenario}_time_s"], t) < 1e-4, scenario
        assert relerr(c[f"landing_{scenario}_speed_mps"], np.linalg.norm(y[3:])) < 1e-4
        if scenario != "ballistic":  # (ballistic: a 1.5 kg change moves it less)
            assert relerr(kept[f"landing_{scenario}_time_s"][0], t) > 1e-3, scenario


def test_a_body_released_during_the_burn_lightens_the_ascent_as_solve_ivp_says(tmp_path):
    """Released 2 s after liftoff, still burning: the apogee of the lighter rocket against a
    solve_ivp flight that drops the mass there (1e-5; the rocket that kept it misses by 10x
    more), the release state, and the landing of the body (a part without a parachute) from
    it (1e-4)."""
    vehicle = _point_mass_rocket(tmp_path)
    env = write_site(tmp_path)
    body = dataclasses.replace(BODY, mass_kg=3.0, release="time", release_time_s=2.0,
                               free_cds_m2=0.02, cds_m2=None, deploy_altitude_m=None)
    res = fly(_with(vehicle, body), env)
    c = {k: v[0] for k, v in res.columns.items()}
    ref = PointMassReference(vehicle, env)
    t_drop = ref.liftoff() + 2.0
    assert t_drop < vehicle.motor.burn_time_s
    ref.drop = (t_drop, body.mass_kg)
    t_apo, y_apo, *_ = ref.apogee()
    assert relerr(c["apogee_altitude_m"], y_apo[2]) < 1e-5
    assert relerr(c["apogee_time_s"], t_apo) < 1e-5
    kept = fly(vehicle, env).columns["apogee_altitude_m"][0]
    assert relerr(kept, y_apo[2]) > 1e-4
    t_rel, y_rel, *_ = PointMassReference(vehicle, env).apogee(until=t_drop)
    assert c["release_payload_time_s"] == pytest.approx(t_drop, abs=1e-9)
    assert relerr(c["release_payload_altitude_m"], y_rel[2]) < 1e-5
    body_ref = _body_reference(vehicle, env, body)
    t, y, _ = body_ref.land(t_rel, y_rel, _body_chutes(body)[:1])
    assert relerr(c["landing_payload_time_s"], t) < 1e-4
    assert relerr(c["landing_payload_speed_mps"], np.linalg.norm(y[3:])) < 1e-4
    # the rocket's main descent from its own (lighter) apogee
    t, y, _ = ref.land(t_apo, y_apo, _rocket_chutes(vehicle, "main"))
    assert relerr(c["landing_main_time_s"], t) < 1e-4


def test_a_body_under_its_parachute_drifts_with_the_wind(tmp_path):
    """A constant 5 m/s wind from the west; the body's parachute opens at release (apogee).
    Once it hangs at terminal speed (500 m below its release) it moves with the wind: its drift
    from there to the ground is W times the time it takes, the terminal-drift closed form, to
    0.5 m in about 2.5 km. Its north drift is nil."""
    vehicle = _point_mass_rocket(tmp_path)
    env = write_site(tmp_path, wind_speed_mps=5.0, wind_from_deg=270.0)
    body = dataclasses.replace(BODY, cds_m2=1.0, deploy_altitude_m=None, inflation_time_s=0.0)
    res = fly(_with(vehicle, body), env, record=True)
    c = {k: v[0] for k, v in res.columns.items()}
    track = res.trajectories[len(flight.SCENARIOS)]  # body 0 of rocket 0
    assert track["phase"][0] == "parachute" and track["phase"][-1] == "landed"
    k = np.argmax(track["altitude_m"] < c["release_payload_altitude_m"] - 500.0)
    t_k, east_k = track["time_s"][k], track["east_m"][k]
    drift = 5.0 * (c["landing_payload_time_s"] - t_k)
    moved = c["landing_payload_east_m"] - east_k
    assert moved > 2000.0
    assert abs(moved - drift) < 0.5, (moved, drift)
    assert abs(c["landing_payload_north_m"] - c["apogee_north_m"]) < 1.0


def test_mirrored_wind_mirrors_every_body(tmp_path):
    vehicle = _with(_point_mass_rocket(tmp_path), BODY,
                    dataclasses.replace(BODY, name="nose", release="burnout", delay_s=2.0,
                                        cds_m2=None, deploy_altitude_m=None))
    west = fly(vehicle, write_site(tmp_path, wind_speed_mps=6.0, wind_from_deg=270.0)).columns
    east = fly(vehicle, write_site(tmp_path, wind_speed_mps=6.0, wind_from_deg=90.0,
                                   name="site2")).columns
    for name in ("payload", "nose"):
        assert abs(west[f"landing_{name}_east_m"][0]) > 100.0
        assert west[f"landing_{name}_east_m"][0] == pytest.approx(
            -east[f"landing_{name}_east_m"][0], rel=1e-9, abs=1e-6)
        assert west[f"landing_{name}_north_m"][0] == pytest.approx(
            east[f"landing_{name}_north_m"][0], abs=1e-6)


def test_a_release_above_the_apogee_never_happens_and_the_body_lands_with_its_rocket(tmp_path):
    vehicle = _point_mass_rocket(tmp_path)
    env = write_site(tmp_path)
    high = dataclasses.replace(BODY, release="altitude", release_altitude_m=1e5)
    res = fly(_with(vehicle, high), env, {"dry_mass_kg": [16.241, 17.0]})
    assert res.status_names("payload").tolist() == ["not_released"] * 2
    plain = fly(vehicle, env, {"dry_mass_kg": [16.241, 17.0]})
    for q in ("time_s", "east_m", "north_m", "speed_mps"):
        np.testing.assert_array_equal(res.columns[f"landing_payload_{q}"],
                                      plain.columns[f"landing_main_{q}"])
    for name in flight.OUTPUT_COLUMNS:  # the rocket carried it all the way: as without it
        np.testing.assert_array_equal(res.columns[name], plain.columns[name], err_msg=name)
    assert np.isnan(res.columns["release_payload_time_s"]).all()


def test_a_release_altitude_on_the_way_down_releases_there(tmp_path):
    vehicle = _point_mass_rocket(tmp_path)
    body = dataclasses.replace(BODY, release="altitude", release_altitude_m=1200.0, delay_s=0.0,
                               deploy_altitude_m=None)
    c = fly(_with(vehicle, body), write_site(tmp_path)).columns
    assert c["release_payload_altitude_m"][0] == pytest.approx(1200.0, abs=1e-6)
    assert c["release_payload_time_s"][0] > c["apogee_time_s"][0]


def test_bodies_fly_the_same_in_a_batch_as_alone(tmp_path):
    vehicle = _with(_point_mass_rocket(tmp_path), BODY,
                    dataclasses.replace(BODY, name="early", release="time", release_time_s=1.0))
    env = write_site(tmp_path, wind_speed_mps=4.0, wind_from_deg=200.0)
    params = {"dry_mass_kg": np.array([16.0, 16.5, 17.0]),
              "bodies.payload.mass_kg": np.array([1.2, 1.5, 1.8]),
              "bodies.early.delay_s": np.array([0.0, 0.5, 1.0])}
    batch = fly(vehicle, env, params)
    for i in range(3):
        alone = fly(vehicle, env, {k: v[i:i + 1] for k, v in params.items()})
        for name, col in batch.columns.items():
            np.testing.assert_allclose(col[i:i + 1], alone.columns[name], rtol=1e-12,
                                       atol=1e-9, err_msg=name)
    assert len(set(batch.columns["landing_payload_time_s"].round(3))) == 3


# -- the commands -------------------------------------------------------------------------------

PAYLOAD_EXAMPLE = ROOT / "configs" / "calisto-payload.toml"
SPACEPORT = ROOT / "sites" / "spaceport-america.toml"


def test_fly_prints_each_bodys_release_and_landing(capsys):
    assert cli.main(["fly", str(PAYLOAD_EXAMPLE), str(SPACEPORT)]) == 0
    out = capsys.readouterr().out
    release = re.search(r"cansat released\s+([\d.]+)\s+([\d.]+) m AGL \(at apogee, 1 s later\)",
                        out)
    apogee = re.search(r"apogee\s+([\d.]+)\s+([\d.]+) m AGL", out)
    assert release and apogee, out
    assert float(release[1]) == pytest.approx(float(apogee[1]) + 1.0, abs=0.01)
    assert float(release[2]) < float(apogee[2])
    assert re.search(r"landing cansat\s+[\d.]+\s+", out)


def test_aim_and_limits_take_a_body_as_a_scenario(tmp_path, capsys):
    # (aim flying a body's scenario: test_aim_works_when_a_body_is_not_released_in_still_air)
    assert cli.main(["aim", str(PAYLOAD_EXAMPLE), str(SPACEPORT), "--scenario", "probe"]) == 2
    assert "no 'probe' scenario (it has main, drogue, ballistic, cansat)" in \
        capsys.readouterr().err
    assert cli.main(["limits", str(PAYLOAD_EXAMPLE), str(SPACEPORT), "--directions", "0",
                     "--speeds", "4", "-n", "40", "--seed", "3", "--out", str(tmp_path),
                     "--run-id", "l", "--no-report"]) == 0
    result = json.loads((tmp_path / "l" / "limits.json").read_text())
    assert result["scenarios"] == ["main", "drogue", "ballistic", "cansat"]
    assert {c["scenario"] for c in result["cells"]} == set(result["scenarios"])


def test_a_draw_that_leaves_the_rocket_no_mass_is_not_flown(tmp_path):
    vehicle = _with(_point_mass_rocket(tmp_path), BODY)
    res = fly(vehicle, write_site(tmp_path), {"bodies.payload.mass_kg": [1.5, 16.3]})
    assert res.status_names().tolist() == ["ok", "invalid_input"]
    assert res.status_names("payload").tolist() == ["ok", "invalid_input"]


def test_a_body_never_released_is_not_counted_outside_by_limits(tmp_path):
    """It landed with its rocket, whose scenarios count that landing: left out of the body's
    count and n, as stats.bounds does."""
    rocket = _rocket(tmp_path, "", src=PAYLOAD_EXAMPLE)
    rocket.write_text(rocket.read_text().replace(
        'release = "apogee"', 'release = "altitude"\nrelease_altitude_m = 9e4'))
    assert cli.main(["limits", str(rocket), str(SPACEPORT), "--directions", "0", "--speeds",
                     "2", "-n", "30", "--seed", "3", "--out", str(tmp_path), "--run-id", "l",
                     "--no-report"]) == 0
    cells = json.loads((tmp_path / "l" / "limits.json").read_text())["cells"]
    by = {c["scenario"]: c for c in cells}
    assert by["main"]["outside_count"] == 0 and by["cansat"]["outside_count"] == 0
    # left out of the body's n, as the summary's bound does: nothing is known of it
    assert by["main"]["n"] == 30 and by["cansat"]["n"] == 0 and by["cansat"]["upper_95"] == 1
    assert not by["cansat"]["go"]


# -- found in review: events at one instant, releases from the ground, duplicates ---------------


def test_a_release_at_the_mains_deployment_altitude_fires_both(tmp_path):
    """Two events at one instant (a body released where the main opens, two bodies at one
    height) both fire: once only the first did, and the other's trigger, met but never
    crossed, later sent the rocket's descent non-finite."""
    vehicle = write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956, main=MAIN)
    env = write_site(tmp_path)
    at_main = dataclasses.replace(BODY, release="altitude", release_altitude_m=800.0,
                                  deploy_altitude_m=None)
    twin = dataclasses.replace(at_main, name="twin")
    params = {"dry_mass_kg": np.linspace(15.5, 17.5, 12)}
    res = fly(_with(vehicle, at_main, twin), env, params)
    for s in ("main", "ballistic", "payload", "twin"):
        assert (res.status_names(s) == "ok").all(), s
    for name in ("payload", "twin"):
        np.testing.assert_allclose(res.columns[f"release_{name}_altitude_m"], 800.0, atol=1e-6)
    np.testing.assert_allclose(res.columns["main_deploy_time_s"] - MAIN["delay_s"],
                               res.columns["release_payload_time_s"], atol=1e-9)


def test_nothing_is_released_by_a_rocket_that_never_leaves_and_a_body_on_the_ground_lands(
        tmp_path):
    vehicle = _point_mass_rocket(tmp_path)
    env = write_site(tmp_path)
    res = fly(_with(vehicle, dataclasses.replace(BODY, release="burnout")), env,
              {"thrust_scale": [0.01]})
    assert res.status_names("payload").tolist() == ["no_liftoff"]
    assert np.isnan(res.columns["release_payload_time_s"]).all()
    # (the rocket file refuses release_time_s = 0; the engine still never sinks a body)
    res = fly(_with(vehicle, dataclasses.replace(BODY, release="time", release_time_s=0.0)),
              env, record=True)
    assert res.columns["landing_payload_time_s"][0] == res.columns["release_payload_time_s"][0]
    assert res.trajectories[len(flight.SCENARIOS)]["altitude_m"].min() >= 0.0


def test_a_body_value_varied_twice_is_refused(tmp_path):
    path = _rocket(tmp_path, PAYLOAD + """
[uncertainty.bodies.payload.cds_m2]
dist = "normal"
std = 0.05
""")
    path.write_text(_vary(path.read_text(),
                          '"bodies.payload.cds_m2" = { dist = "uniform", low = 0.4, high = 0.6 }'))
    with pytest.raises(ConfigError, match=r"`bodies.payload.cds_m2` is given twice"):
        config.load_rocket(path)
    with pytest.raises(ConfigError, match="release_time_s` must be positive"):
        config.load_rocket(_rocket(tmp_path, PAYLOAD.replace(
            'release = "apogee"', 'release = "time"\nrelease_time_s = 0')))


def test_aim_works_when_a_body_is_not_released_in_still_air(tmp_path, capsys):
    """The body's scenario is aimed like any (its impact is its rocket's here, which carried
    it down), and the rocket's own are not refused because of it."""
    rocket = _rocket(tmp_path, "", src=PAYLOAD_EXAMPLE)
    rocket.write_text(rocket.read_text().replace(
        'release = "apogee"', 'release = "altitude"\nrelease_altitude_m = 9e4'))
    assert cli.main(["aim", str(rocket), str(SPACEPORT), "--scenario", "cansat"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"the cansat impact is 0\.\d m from the target", out), out
    main = re.search(r"^main\s+(-?\d+) E\s+(-?\d+) N", out, re.M)
    cansat = re.search(r"^cansat\s+(-?\d+) E\s+(-?\d+) N", out, re.M)
    assert main and cansat and main.groups() == cansat.groups(), out


def test_until_decided_leaves_out_a_body_never_released_as_the_summary_does(tmp_path, capsys):
    """Stopping and the summary's bound agree: the rocket's scenarios settle, the body that
    no rocket released stays unknown (n = 0), so the run flies to its maximum and is NO-GO
    for that body alone."""
    rocket = _rocket(tmp_path, "", src=PAYLOAD_EXAMPLE)
    rocket.write_text(rocket.read_text().replace(
        'release = "apogee"', 'release = "altitude"\nrelease_altitude_m = 9e4'))
    code = cli.main(["run", str(rocket), str(SPACEPORT), "-n", "120", "--chunk-size", "40",
                     "--seed", "2", "--until-decided", "--max-outside", "0.5", "--out",
                     str(tmp_path), "--run-id", "u", "--no-report"])
    out = capsys.readouterr().out
    assert code == 0, out  # (run: flown; check gives the verdict's exit code)
    assert cli.main(["check", str(tmp_path / "u")]) == 3
    manifest = json.loads((tmp_path / "u" / "manifest.json").read_text())
    assert all(c["kept"]["cansat"] == c["rows"] for c in manifest["chunks"])
    assert "NO-GO cansat: no rocket released it" in out
    assert "NO-GO main" not in out
