"""`dispersion fly` says what it flew and why (issue 9, item 7): the parachute openings in the
event table, the reason a rocket never left the rail, and no silent pick from a file of several
motors. Everything runs in-process through ``cli.main(argv)``.
"""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dispersion import cli

ROOT = Path(__file__).resolve().parents[1]
MOTORS = Path(__file__).resolve().parent / "data" / "motors"
M1845 = MOTORS / "AeroTech_M1845NT.eng"
M1670 = MOTORS / "Cesaroni_M1670.eng"
NUMBER = r"(-?[\d.]+)"


def rocket_file(tmp_path, motor=M1845, name="rocket", extra_motor_keys="", **replace):
    """configs/thesis-rocket.toml in tmp_path with its motor made absolute and keys replaced
    (``replace``: a regex on a whole line -> its new text)."""
    text = (ROOT / "configs" / "thesis-rocket.toml").read_text()
    text, count = re.subn(r'(?m)^file = ".*$', f'file = "{Path(motor).as_posix()}"'
                         f'{extra_motor_keys}', text)
    assert count == 1
    for pattern, line in replace.items():
        text, count = re.subn(rf"(?m)^{pattern}.*$", line, text)
        assert count == 1, pattern
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def fly(capsys, *argv):
    code = cli.main(["fly", *map(str, argv)])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def event(text, name):
    """(time, details) of an event-table row."""
    m = re.search(rf"^{name}\s+(\S+)\s+(.*)$", text, re.M)
    assert m, (name, text)
    return float(m.group(1)), m.group(2)


def raw_eng_points(path):
    """(time, thrust) columns of a single-motor .eng file, parsed independently of motor.py."""
    rows = [[float(x) for x in line.split(";")[0].split()]
            for line in path.read_text().splitlines() if len(line.split(";")[0].split()) == 2]
    return np.array(rows).T


# --------------------------------------------------------------------------------------------
# parachute openings: time and altitude, consistent with the trajectory


def check_opening(frame, text, name, phase):
    """The row's time is where the trajectory's phase first becomes ``phase``, and the row's
    altitude and position are the trajectory's there; returns that altitude."""
    t, details = event(text, name)
    alt, east, north = map(float, re.match(
        rf"at {NUMBER} m AGL, {NUMBER} m E, {NUMBER} m N$", details).groups())
    first = frame.index[frame["phase"] == phase][0]
    # the opening is a time event: a step ends on it, so a recorded sample lies on it and is
    # the first one labelled with the canopy
    assert frame["time_s"][first] == pytest.approx(t, abs=0.005)
    assert frame["phase"][first - 1] != phase
    for value, column in ((alt, "altitude_m"), (east, "east_m"), (north, "north_m")):
        assert frame[column][first] == pytest.approx(value, abs=0.05), column
    return frame["altitude_m"][first]


def test_event_table_shows_drogue_and_main_openings(tmp_path, capsys):
    out = tmp_path / "t.csv"
    code, text, _ = fly(capsys, "--out", out)
    assert code == 0
    frame = pd.read_csv(out)
    t_apo, details = event(text, "apogee")
    apogee = float(details.split()[0])
    t_d, _ = event(text, "drogue opens")
    assert t_d == pytest.approx(t_apo + 1.0, abs=0.011)  # thesis rocket: drogue 1 s after apogee
    h_d = check_opening(frame, text, "drogue opens", "drogue")
    assert apogee - 20 < h_d < apogee  # a second after apogee the rocket has barely fallen
    h_m = check_opening(frame, text, "main opens", "main")
    # no delay: the main opens where the descent crosses its 450 m trigger (located in the step)
    assert h_m == pytest.approx(450.0, abs=0.05)
    assert text.index("drogue opens") < text.index("main opens")


def test_drogue_at_an_altitude_with_a_delay(tmp_path, capsys):
    rocket = rocket_file(tmp_path, **{
        r'deploy = "apogee"': 'deploy = "altitude"\ndeploy_altitude_m = 2000',
        r"delay_s = 1\.0": "delay_s = 2.0",
        r"deploy_altitude_m = 450": "deploy_altitude_m = 300"})
    out = tmp_path / "t.parquet"
    code, text, _ = fly(capsys, rocket, "--out", out)
    assert code == 0
    frame = pd.read_parquet(out)
    h_d = check_opening(frame, text, "drogue opens", "drogue")
    t_d, _ = event(text, "drogue opens")
    # 2 s after crossing 2000 m on the way down, falling at the crossing's speed v or a little
    # faster (gravity against a drag that grows with it): a drop of about 2 v
    descent = frame[frame["time_s"] > event(text, "apogee")[0]]
    crossing = np.interp(-2000.0, -descent["altitude_m"].to_numpy(), descent["time_s"].to_numpy())
    assert t_d == pytest.approx(crossing + 2.0, abs=0.01)
    v = np.interp(crossing, descent["time_s"], descent["speed_mps"])
    assert 100 < v < 200 and 2 * v - 5 < 2000 - h_d < 2 * v + 2 * 9.81
    assert check_opening(frame, text, "main opens", "main") == pytest.approx(300.0, abs=0.05)


# --------------------------------------------------------------------------------------------
# no liftoff: thrust-to-weight, and why


def test_no_liftoff_says_why(tmp_path, capsys):
    rocket = rocket_file(tmp_path, **{"dry_mass_kg = 24": "dry_mass_kg = 300.0"})
    out = tmp_path / "t.csv"
    code, text, _ = fly(capsys, rocket, "--out", out)
    # a valid input whose flight is impossible: a status, as in `run`, explained; not an error
    assert code == 0
    assert text.splitlines()[0].endswith(": no_liftoff")
    line = next(x for x in text.splitlines() if x.startswith("NO LIFTOFF"))
    ratio, peak, t_peak, weight, mass, g = map(float, re.search(
        rf"thrust-to-weight {NUMBER} \(peak thrust {NUMBER} N at {NUMBER} s over the weight at "
        rf"ignition, {NUMBER} N = {NUMBER} kg x {NUMBER} m/s\^2\)", line).groups())
    t, f = raw_eng_points(M1845)
    assert peak == pytest.approx(f.max(), abs=0.5)
    assert t_peak == pytest.approx(t[np.argmax(f)], abs=0.005)
    assert mass == pytest.approx(300.0 + 3.772, abs=0.05)
    assert 9.79 < g < 9.81  # normal gravity at 38.4 deg N, 919 m
    assert weight == pytest.approx(mass * g, abs=1.0)
    assert ratio == pytest.approx(f.max() / (303.772 * g), abs=0.005) and ratio < 1
    assert "never exceeds the weight along the 85 deg rail" in line
    assert "event" not in text  # no table of dashes
    frame = pd.read_csv(out)
    assert (frame["altitude_m"] == 0).all() and (frame["speed_mps"] == 0).all()


def test_no_liftoff_after_a_kick_too_short_for_the_rail(tmp_path, capsys):
    kick = tmp_path / "kick.eng"
    # 400 N for 0.05 s lifts 24.4 kg (239 N) off the rail's foot, but stops it a few cm up:
    # thrust-to-weight 400 / (24.401 kg x 9.797 m/s^2) = 1.67
    kick.write_text("KICK 98 500 0 0.001 2.0 TEST\n0.0 400.0\n0.05 400.0\n0.051 0.0\n")
    code, text, _ = fly(capsys, rocket_file(tmp_path, motor=kick))
    assert code == 0 and text.splitlines()[0].endswith(": no_liftoff")
    line = text.splitlines()[1]
    assert line.startswith("NO LIFTOFF: the rocket never left the rail: thrust-to-weight 1.67 ")
    assert "only from 0.00 s, too late or too briefly" in line


def test_a_rocket_that_flies_shows_its_thrust_to_weight(capsys):
    code, text, _ = fly(capsys)
    assert code == 0
    _, details = event(text, "rail exit")
    ratio, peak, weight = map(float, re.search(
        rf"thrust-to-weight {NUMBER} \(peak thrust {NUMBER} N over the weight at ignition, "
        rf"{NUMBER} N\)", details).groups())
    assert peak == pytest.approx(raw_eng_points(M1845)[1].max(), abs=0.5)
    assert weight == pytest.approx((24.4 + 3.772) * 9.80, rel=1e-3)
    assert ratio == pytest.approx(peak / weight, abs=0.05)


# --------------------------------------------------------------------------------------------
# a file of several motors: `name` is required and must match one


@pytest.fixture
def two_motor_file(tmp_path):
    """Two real motor files in one, as thrustcurve.org serves a search's results."""
    path = tmp_path / "motors" / "two.eng"
    path.parent.mkdir()
    path.write_text(M1845.read_text() + "\n" + M1670.read_text())
    return path


def one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_several_motors_without_name_is_an_error(tmp_path, capsys, two_motor_file):
    rocket = rocket_file(tmp_path, motor=two_motor_file)
    code, out, err = fly(capsys, rocket)
    assert code == 2 and out == ""
    line = one_error_line(err)
    assert line.startswith(f"dispersion: error: {rocket}: [motor] `name` is required: ")
    assert f"{two_motor_file} holds 2 motors ('M1845', 'M1670-BS')" in line


def test_name_matching_no_motor_lists_them(tmp_path, capsys, two_motor_file):
    rocket = rocket_file(tmp_path, motor=two_motor_file, extra_motor_keys='\nname = "M1850"')
    code, _, err = fly(capsys, rocket)
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"dispersion: error: {rocket}: [motor] `name` = 'M1850' is none of")
    assert line.endswith(f"{two_motor_file}: 'M1845', 'M1670-BS'")


def test_the_named_motor_is_flown(tmp_path, capsys, two_motor_file):
    """The second motor of the file, named, flies exactly as the same motor from its own file
    (and not as the first one)."""
    apogees = {}
    for label, motor, keys in (("named", two_motor_file, '\nname = "M1670-BS"'),
                               ("alone", M1670, ""), ("first", M1845, "")):
        code, text, _ = fly(capsys, rocket_file(tmp_path, motor=motor, name=label,
                                                extra_motor_keys=keys))
        assert code == 0
        apogees[label] = float(event(text, "apogee")[1].split()[0])
    assert apogees["named"] == apogees["alone"]
    assert abs(apogees["named"] - apogees["first"]) > 100


def test_a_drogue_whose_delay_outlasts_the_fall(tmp_path, capsys):
    rocket = rocket_file(tmp_path, **{r"delay_s = 1\.0": "delay_s = 200.0"})
    out = tmp_path / "t.csv"
    code, text, _ = fly(capsys, rocket, "--out", out)
    assert code == 0
    assert re.search(r"^drogue opens\s+-\s+not before landing$", text, re.M), text
    frame = pd.read_csv(out)
    assert "drogue" not in set(frame["phase"])
    # the main still opens at its trigger, from a ballistic fall
    assert check_opening(frame, text, "main opens", "main") == pytest.approx(450.0, abs=0.05)
