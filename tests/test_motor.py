"""Tests for dispersion.motor: loading good and malformed files; thrust, impulse and mass laws.

The motor files under tests/data/motors are copies of shared/data/motors, so the tests run on a
clean clone anywhere.
"""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from dispersion.errors import ConfigError
from dispersion.motor import Motor, load_motor, motor_names

MOTORS = Path(__file__).resolve().parent / "data" / "motors"


def trapezoid(y, x):
    """Independent reference integral (numpy 2 renamed trapz to trapezoid)."""
    f = getattr(np, "trapezoid", None) or np.trapz
    return float(f(y, x))


def raw_rasp_points(path):
    """Time and thrust columns of a single-motor RASP file, parsed independently of motor.py."""
    rows = []
    for line in path.read_text(encoding="utf-8-sig").splitlines():
        fields = line.split(";")[0].split()
        if len(fields) == 2:
            rows.append([float(x) for x in fields])
    t, f = np.array(rows).T
    if t[0] > 0:
        t, f = np.r_[0.0, t], np.r_[0.0, f]
    return t, f


def write(tmp_path, name, text, encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return p


def raises_config_error(path, *fragments, **kwargs):
    """Load ``path``; the ConfigError must be one line naming the file and every fragment."""
    with pytest.raises(ConfigError) as info:
        load_motor(path, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg
    for fragment in fragments:
        assert re.search(fragment, msg), (fragment, msg)
    return msg


# --------------------------------------------------------------------------------------------
# The shipped files


# file -> (header name, propellant kg, total kg, diameter m, length m)
GOOD_FILES = {
    "AeroTech_K828FJ.eng": ("K828FJ", 1.45, 2.255, 0.054, 0.579),
    "AeroTech_L1940X.eng": ("L1940X", 1.8234318, 3.855515, 0.075, 0.5604),
    "AeroTech_M1845NT.eng": ("M1845", 3.772, 6.682, 0.098, 0.597),
    "AeroTech_M1939W.eng": ("M1939W", 5.656, 8.98822, 0.098, 0.732),
    "Cesaroni_1997K650-21A.eng": ("1997-K650-PK-21", 1.0651, 1.71, 0.054, 0.488),
    "Cesaroni_3618L995-P.eng": ("L995-RL", 1.996, 3.591, 0.075, 0.486),
    "Cesaroni_4263L1350-P.eng": ("4263-L1350-CS-P", 2.0245, 3.5707, 0.075, 0.486),
    "Cesaroni_4895L1395-P.eng": ("L1395-BS", 2.475, 4.323, 0.075, 0.621),
    "Cesaroni_7579M1520-P.eng": ("M1520-BS", 3.737, 6.718, 0.098, 0.548),
    "Cesaroni_8088M1790-P.eng": ("M1790-SK", 4.817, 8.298, 0.098, 0.702),
    "Cesaroni_M1670.eng": ("M1670-BS", 3.101, 5.231, 0.075, 0.757),
    "ProjetoJupiter_Keron.eng": ("Keron", 1.409, 1.410, 0.051, 0.750),
}


def test_every_shipped_file_is_covered():
    covered = set(GOOD_FILES) | {
        "Cesaroni_M1101.eng",
        "ProjetoJupiter_keron_thrust_curve.csv",
        "rse_motor_example_file.rse",
    }
    assert {p.name for p in MOTORS.iterdir()} == covered


@pytest.mark.parametrize("filename", sorted(GOOD_FILES))
def test_shipped_rasp_files_load(filename):
    name, mp, mt, d, length = GOOD_FILES[filename]
    m = load_motor(MOTORS / filename)
    assert m.name == name
    assert m.propellant_mass_kg == pytest.approx(mp, rel=1e-12)
    assert m.total_mass_kg == pytest.approx(mt, rel=1e-12)
    assert m.diameter_m == pytest.approx(d, rel=1e-12)
    assert m.length_m == pytest.approx(length, rel=1e-12)
    assert m.source == MOTORS / filename
    t, f = raw_rasp_points(MOTORS / filename)
    np.testing.assert_array_equal(m.time_s, t)
    np.testing.assert_array_equal(m.thrust_n, f)
    assert m.time_s[0] == 0.0 and m.thrust_n[0] == 0.0 and m.thrust_n[-1] == 0.0
    assert m.burn_time_s == t[-1]
    assert m.total_impulse_ns == pytest.approx(trapezoid(f, t), rel=1e-12)


# Cesaroni's designation starts with the certified total impulse [N s]: a published value.
@pytest.mark.parametrize(
    "filename, impulse_ns",
    [
        ("Cesaroni_1997K650-21A.eng", 1997),
        ("Cesaroni_3618L995-P.eng", 3618),
        ("Cesaroni_4263L1350-P.eng", 4263),
        ("Cesaroni_4895L1395-P.eng", 4895),
        ("Cesaroni_7579M1520-P.eng", 7579),
        ("Cesaroni_8088M1790-P.eng", 8088),
    ],
)
def test_cesaroni_impulse_matches_designation(filename, impulse_ns):
    # The digitised curves reproduce the designation to 0.4 % (4263L1350 gives 4280 N s).
    assert load_motor(MOTORS / filename).total_impulse_ns == pytest.approx(impulse_ns, rel=5e-3)


def test_m1845nt_total_impulse():
    m = load_motor(MOTORS / "AeroTech_M1845NT.eng")
    # Independent: numpy's trapezoid over the file's points with the implicit (0, 0) start.
    t, f = raw_rasp_points(MOTORS / "AeroTech_M1845NT.eng")
    assert m.total_impulse_ns == pytest.approx(trapezoid(f, t), rel=1e-12)
    # The file gives 8093.46 N s (not the ~6,600-6,700 sometimes quoted: 6.682 is the file's
    # loaded mass in kg). It is an M motor (5120-10240 N s) whose mean thrust over the burn,
    # 8093 N s / 4.729 s = 1711 N, is consistent with the designation's 1845 N (AeroTech
    # averages over a shorter, thresholded burn time).
    assert m.total_impulse_ns == pytest.approx(8093.458732, rel=1e-9)
    assert 5120.0 < m.total_impulse_ns <= 10240.0
    assert 1600.0 < m.total_impulse_ns / m.burn_time_s < 1845.0
    # Specific impulse of an ammonium-perchlorate composite: 200-230 s.
    assert 200.0 < m.total_impulse_ns / (m.propellant_mass_kg * 9.80665) < 230.0


def test_m1939w_file_integrates_just_above_m_class():
    # Surprising but true of the data: this "M" curve integrates to 10369 N s, an N impulse.
    m = load_motor(MOTORS / "AeroTech_M1939W.eng")
    assert m.total_impulse_ns == pytest.approx(10368.56, rel=1e-6)


def test_cesaroni_m1101_without_header_needs_propellant_mass():
    path = MOTORS / "Cesaroni_M1101.eng"
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")  # UTF-8 BOM, and no header line
    msg = raises_config_error(path, "no header line", "`propellant_mass_kg`", r"\[motor\]")
    assert "line 1" in msg
    m = load_motor(path, propellant_mass_kg=4.0)
    assert m.propellant_mass_kg == 4.0
    assert m.name == "Cesaroni_M1101"
    assert m.diameter_m is None and m.length_m is None and m.total_mass_kg is None
    # The file starts with an explicit "0 0": no implicit point is added on top of it.
    assert m.time_s[:3].tolist() == [0.0, 0.003, 0.05]
    assert m.thrust_n[-1] == 0.0 and m.burn_time_s == 4.736
    assert 5120.0 < m.total_impulse_ns < 10240.0  # it is an M
    assert load_motor(path, name="M1101", propellant_mass_kg=4.0).name == "M1101"


def test_keron_csv_needs_propellant_mass_and_matches_eng():
    path = MOTORS / "ProjetoJupiter_keron_thrust_curve.csv"
    raises_config_error(path, "`propellant_mass_kg`")
    m = load_motor(path, propellant_mass_kg=1.409)
    assert m.name == "ProjetoJupiter_keron_thrust_curve"
    # The CSV starts at t = 0 with 3.8 N and ends at 5.89 N: both kept as they are.
    assert m.time_s[0] == 0.0 and m.thrust_n[0] == 3.8
    assert m.thrust_n[-1] == 5.89 and m.burn_time_s == 5.274
    data = np.loadtxt(path, delimiter=",")
    assert m.total_impulse_ns == pytest.approx(trapezoid(data[:, 1], data[:, 0]), rel=1e-12)
    # The .eng rewrite of the same curve (see its header comment): 1415.1 N s for both.
    eng = load_motor(MOTORS / "ProjetoJupiter_Keron.eng")
    assert m.total_impulse_ns == pytest.approx(1415.1, abs=0.1)
    assert eng.total_impulse_ns == pytest.approx(m.total_impulse_ns, rel=1e-3)


def test_rse_example_file():
    m = load_motor(MOTORS / "rse_motor_example_file.rse")
    assert m.name == "E18"
    assert m.diameter_m == pytest.approx(0.024)
    assert m.length_m == pytest.approx(0.070)
    assert m.propellant_mass_kg == pytest.approx(0.0207)
    assert m.total_mass_kg == pytest.approx(0.057)
    assert m.time_s.tolist() == [0.0, 0.04, 0.4, 0.8, 1.2, 1.6, 2.0, 2.2]
    assert m.thrust_n.tolist() == [0.0, 31.0, 30.0, 26.7, 19.1, 8.0, 2.2, 0.0]
    assert m.total_impulse_ns == pytest.approx(39.78, abs=1e-9)  # the file's Itot attribute
    # RockSim's own mass column m [g] is impulse-proportional too: our law reproduces it.
    m_file_g = [20.7, 20.3774, 14.6638, 8.7629, 3.99638, 1.17602, 0.11448, 0.0]
    np.testing.assert_allclose(m.propellant_mass(m.time_s) * 1000.0, m_file_g, atol=1e-4)


def test_propellant_mass_argument_overrides_header():
    m = load_motor(MOTORS / "AeroTech_M1845NT.eng", propellant_mass_kg=3.5)
    assert m.propellant_mass_kg == 3.5
    assert m.total_mass_kg == 6.682
    assert load_motor(MOTORS / "rse_motor_example_file.rse", propellant_mass_kg=0.02)\
        .propellant_mass_kg == 0.02
    # An override above the file's loaded-motor mass is almost surely a unit slip (g for kg).
    raises_config_error(MOTORS / "AeroTech_M1845NT.eng", "line 1", "total mass 6.682",
                        "`propellant_mass_kg`", propellant_mass_kg=7.0)


# --------------------------------------------------------------------------------------------
# Thrust, impulse and mass laws


@pytest.fixture
def m1845():
    return load_motor(MOTORS / "AeroTech_M1845NT.eng")


def test_thrust_is_the_linear_curve(m1845):
    m = m1845
    np.testing.assert_array_equal(m.thrust(m.time_s), m.thrust_n)
    mid = 0.5 * (m.time_s[:-1] + m.time_s[1:])
    np.testing.assert_allclose(m.thrust(mid), 0.5 * (m.thrust_n[:-1] + m.thrust_n[1:]), rtol=1e-14)
    assert m.thrust(-1e-9) == 0.0 and m.thrust(-5.0) == 0.0
    assert m.thrust(m.burn_time_s + 1e-9) == 0.0 and m.thrust(1e3) == 0.0


def test_impulse_at_knots_and_total(m1845):
    m = m1845
    cum = [trapezoid(m.thrust_n[: k + 1], m.time_s[: k + 1]) for k in range(m.time_s.size)]
    np.testing.assert_allclose(m.impulse(m.time_s), cum, rtol=1e-12, atol=1e-9)
    assert m.impulse(-1.0) == 0.0
    assert m.impulse(m.burn_time_s) == pytest.approx(m.total_impulse_ns, rel=1e-14)
    assert m.impulse(100.0) == pytest.approx(m.total_impulse_ns, rel=1e-14)


@pytest.mark.parametrize("filename", ["AeroTech_M1845NT.eng", "AeroTech_K828FJ.eng",
                                      "rse_motor_example_file.rse"])
def test_impulse_derivative_is_thrust(filename):
    m = load_motor(MOTORS / filename)
    rng = np.random.default_rng(1)
    n = 2000
    s = rng.uniform(0.8, 1.2, n)
    b = rng.uniform(0.8, 1.2, n)
    t = rng.uniform(-0.5, 1.1 * m.burn_time_s * 1.2, n)
    h = 1e-6
    # Central differences are exact for a quadratic; skip the few points straddling a knot.
    knots = np.concatenate((m.time_s * b[:, None], np.full((n, 1), -np.inf)), axis=1)
    clear = np.min(np.abs(t[:, None] - knots), axis=1) > 2 * h * b.max()
    dI = (m.impulse(t + h, s, b) - m.impulse(t - h, s, b)) / (2 * h)
    F = m.thrust(t, s, b)
    scale = m.thrust_n.max()
    np.testing.assert_allclose(dI[clear], F[clear], rtol=0, atol=1e-6 * scale)
    assert clear.sum() > 0.95 * n


def test_impulse_is_exact_within_a_segment(m1845):
    # Against a fine independent trapezoid of thrust() itself: converges to the exact value.
    m = m1845
    for t_end in (0.05, 1.2, 3.0, 4.6):
        tt = np.linspace(0.0, t_end, 200_001)
        ref = trapezoid(m.thrust(tt), tt)
        assert m.impulse(t_end) == pytest.approx(ref, rel=1e-8)


def test_propellant_mass_falls_from_full_to_zero(m1845):
    m = m1845
    t = np.linspace(-1.0, m.burn_time_s + 1.0, 20_001)
    mass = m.propellant_mass(t)
    assert mass[0] == m.propellant_mass_kg
    assert m.propellant_mass(0.0) == m.propellant_mass_kg
    assert m.propellant_mass(m.burn_time_s) == 0.0
    assert np.all(mass[t >= m.burn_time_s] == 0.0)
    assert np.all(mass >= 0.0)
    # Monotone (to rounding: the quadratic and the knot sums may differ by an ulp).
    assert np.all(np.diff(mass) <= 1e-12 * m.propellant_mass_kg)
    np.testing.assert_allclose(
        mass, m.propellant_mass_kg * (1 - m.impulse(t) / m.total_impulse_ns), atol=1e-12
    )


def test_thrust_scale_multiplies_thrust_and_impulse(m1845):
    m = m1845
    t = np.linspace(0.0, 6.0, 601)
    np.testing.assert_allclose(m.thrust(t, thrust_scale=1.1), 1.1 * m.thrust(t), rtol=1e-14)
    np.testing.assert_allclose(m.impulse(t, thrust_scale=1.1), 1.1 * m.impulse(t), rtol=1e-14)
    assert m.impulse(10.0, 0.9) == pytest.approx(0.9 * m.total_impulse_ns, rel=1e-14)
    # The propellant load does not scale with thrust: same mass history.
    np.testing.assert_array_equal(m.propellant_mass(t, 1.1), m.propellant_mass(t))


def test_burn_time_scale_stretches_time_at_constant_impulse(m1845):
    m = m1845
    b = 1.25
    tb = m.burn_time_s
    t = np.linspace(0.0, tb, 401)
    np.testing.assert_allclose(m.thrust(b * t, burn_time_scale=b), m.thrust(t) / b, rtol=1e-13)
    np.testing.assert_allclose(m.impulse(b * t, burn_time_scale=b), m.impulse(t), rtol=1e-13)
    assert m.impulse(100.0, burn_time_scale=b) == pytest.approx(m.total_impulse_ns, rel=1e-14)
    # Thrust lasts exactly b * tb: burnout where the stretched curve ends.
    assert m.thrust(b * tb * (1 - 1e-6), burn_time_scale=b) > 0.0
    assert m.thrust(b * tb * (1 + 1e-9), burn_time_scale=b) == 0.0
    assert m.propellant_mass(b * tb * (1 - 1e-3), burn_time_scale=b) > 0.0
    assert m.propellant_mass(b * tb, burn_time_scale=b) == 0.0


def test_laws_broadcast_over_rockets(m1845):
    m = m1845
    n = 7
    s = np.linspace(0.9, 1.1, n)
    b = np.linspace(0.95, 1.05, n)
    t = np.linspace(0.0, 5.0, n)
    for law in (m.thrust, m.impulse, m.propellant_mass):
        assert law(t, s, b).shape == (n,)
        assert law(2.0, s, b).shape == (n,)
        assert law(t, 1.0, 1.0).shape == (n,)
        assert law(2.0, s, 1.0).shape == (n,)
        assert np.ndim(law(2.0)) == 0
        # Per-rocket values equal scalar calls rocket by rocket.
        expected = [law(t[i], s[i], b[i]) for i in range(n)]
        np.testing.assert_allclose(law(t, s, b), expected, rtol=1e-14, atol=1e-12)


def test_laws_do_not_mutate_inputs(m1845):
    t = np.array([0.5, 1.0, 9.0])
    s = np.array([1.0, 1.1, 0.9])
    before = (t.copy(), s.copy())
    for law in (m1845.thrust, m1845.impulse, m1845.propellant_mass):
        law(t, s, s)
    np.testing.assert_array_equal(t, before[0])
    np.testing.assert_array_equal(s, before[1])


def test_motor_is_frozen_and_read_only(m1845):
    with pytest.raises(dataclasses.FrozenInstanceError):
        m1845.name = "x"
    with pytest.raises(ValueError):
        m1845.thrust_n[3] = 0.0


def test_motor_constructor_validates():
    with pytest.raises(ConfigError, match="strictly increase"):
        Motor("x", 0.1, 0.5, 1.0, 2.0, np.array([0.0, 2.0, 1.0]), np.array([0.0, 5.0, 0.0]),
              Path("x.eng"))
    with pytest.raises(ConfigError, match="propellant mass"):
        Motor("x", 0.1, 0.5, 0.0, 2.0, np.array([0.0, 1.0]), np.array([5.0, 0.0]),
              Path("x.eng"))


# --------------------------------------------------------------------------------------------
# Synthetic files: formats and malformed input

TWO_MOTORS = """\
; two motors in one file
A100 54 400 P 1.0 2.0 XX ; first
0.1 100
1.0 100
1.1 0

B200 75 500 0-6 2.0 3.5 YY
0 0
0.5 200
2.0 0.0
"""


def test_multi_motor_file_selection(tmp_path):
    p = write(tmp_path, "two.eng", TWO_MOTORS)
    assert motor_names(p) == ("A100", "B200")
    # no silent default: without a name, a file of several motors is an error listing them
    raises_config_error(p, "holds 2 motors", r"\('A100', 'B200'\)", "`name`", r"\[motor\]")
    a = load_motor(p, name="A100")
    assert a.name == "A100" and a.propellant_mass_kg == 1.0
    assert a.time_s.tolist() == [0.0, 0.1, 1.0, 1.1]  # implicit (0, 0) start
    b = load_motor(p, name="B200")
    assert b.name == "B200" and b.diameter_m == 0.075 and b.total_mass_kg == 3.5
    assert b.time_s.tolist() == [0.0, 0.5, 2.0]  # explicit start kept once
    assert b.total_impulse_ns == pytest.approx(0.5 * 0.5 * 200 + 1.5 * 100)
    raises_config_error(p, "'C300'", "'A100', 'B200'", name="C300")


def test_a_designation_given_twice_is_ambiguous(tmp_path):
    p = write(tmp_path, "twice.eng", TWO_MOTORS.replace("B200", "A100"))
    assert motor_names(p) == ("A100", "A100")
    raises_config_error(p, "2 motors are called 'A100'", "ambiguous", name="A100")


def test_crlf_bom_no_trailing_newline_and_trailing_comments(tmp_path):
    text = "\ufeff; c\r\nX1 29 100 5 0.05 0.1 ZZ ; trailing\r\n0.2 10 ; c\r\n0.5 0"
    m = load_motor(write(tmp_path, "x.eng", text))
    assert m.name == "X1" and m.time_s.tolist() == [0.0, 0.2, 0.5]


def test_last_thrust_nonzero_is_accepted_without_appending(tmp_path):
    m = load_motor(write(tmp_path, "x.eng", "X 29 100 5 0.05 0.1 Z\n0.2 10\n0.5 8\n"))
    assert m.time_s.tolist() == [0.0, 0.2, 0.5] and m.thrust_n[-1] == 8.0
    assert m.thrust(0.5) == 8.0 and m.thrust(0.5 + 1e-12) == 0.0
    assert m.propellant_mass(0.5) == 0.0


def test_csv_with_header_and_implicit_start(tmp_path):
    p = write(tmp_path, "curve.csv", "time_s, thrust_n\n0.5, 100\n1.5, 100\n2.0, 0\n")
    m = load_motor(p, propellant_mass_kg=0.1)
    assert m.time_s.tolist() == [0.0, 0.5, 1.5, 2.0]
    assert m.total_impulse_ns == pytest.approx(25 + 100 + 25)
    q = write(tmp_path, "noheader.CSV", "0,0\n1,10\n2,0\n")
    assert load_motor(q, propellant_mass_kg=0.1).total_impulse_ns == pytest.approx(10.0)


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("X 29 100 5 0.05 0.1 Z\n0.2 10\n0.3 -1\n0.5 0\n", ["line 3", "-1", "negative"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 10\n0.1 5\n0.5 0\n", ["line 3", "0.1", "increasing"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 10\n0.2 5\n0.5 0\n", ["line 3", "increasing"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 10\n0.3 lots\n0.5 0\n",
         ["line 3", "'0.3 lots'", "two numbers"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 10 3\n", ["line 2", "'0.2 10 3'"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 nan\n0.5 0\n", ["line 2"]),
        ("X 29 100 5 0.05 0.1 Z\n-0.1 5\n0.5 0\n", ["line 2", "negative"]),
        ("X 29 abc 5 0.05 0.1 Z\n0.2 10\n0.5 0\n", ["line 1", "length_mm", "'abc'"]),
        ("X 29 100 5 -0.05 0.1 Z\n0.2 10\n0.5 0\n", ["line 1", "propellant_kg"]),
        ("X 29 100 5 0.05 0.01 Z\n0.2 10\n0.5 0\n", ["line 1", "total mass"]),
        ("X 29 100 5 0 0.1 Z\n0.2 10\n0.5 0\n",
         ["line 1", "propellant mass", "propellant_mass_kg"]),
        ("; no data\nX 29 100 5 0.05 0.1 Z\n", ["line 2", "no thrust data"]),
        ("X 29 100 5 0.05 0.1 Z\n0.2 0\n0.5 0\n", ["line 1", "zero thrust"]),
        ("0.2 10\n0.5 0\nX 29 100 5 0.05 0.1 Z\n0.2 10\n", ["line 3", "header"]),
        ("", ["no motor found"]),
        ("; only a comment\n\n", ["no motor found"]),
    ],
)
def test_malformed_eng(tmp_path, text, fragments):
    raises_config_error(write(tmp_path, "bad.eng", text), *fragments)


def test_headerless_eng_error_wording(tmp_path):
    p = write(tmp_path, "bare.eng", "; comment\n0.1 5\n0.4 0\n")
    msg = raises_config_error(p)
    assert msg.endswith(
        "the file has no header line (line 2 is already thrust data) so `propellant_mass_kg`"
        " must be given in the rocket file's [motor] table"
    )
    assert load_motor(p, propellant_mass_kg=0.01).time_s.tolist() == [0.0, 0.1, 0.4]


def test_not_utf8(tmp_path):
    p = write(tmp_path, "latin.eng", b"; \xb0C\nX 29 100 5 0.05 0.1 Z\n0.2 10\n0.5 0\n")
    raises_config_error(p, "line 1", "UTF-8")


def test_missing_file_and_directory(tmp_path):
    raises_config_error(tmp_path / "nope.eng", "not found")
    raises_config_error(tmp_path / "nope.rse", "not found")
    d = tmp_path / "dir.eng"
    d.mkdir()
    raises_config_error(d, "directory")


@pytest.mark.parametrize("name", ["motor.txt", "motor", "motor.eng.bak", "motor.xml"])
def test_wrong_suffix(tmp_path, name):
    p = write(tmp_path, name, TWO_MOTORS)
    raises_config_error(p, r"\.eng \(RASP\)", r"\.rse", r"\.csv")


@pytest.mark.parametrize("value", [-1.0, 0.0, float("nan"), float("inf"), "3.7", True])
def test_bad_propellant_mass_argument(value):
    raises_config_error(MOTORS / "AeroTech_M1845NT.eng", "propellant_mass_kg",
                        propellant_mass_kg=value)


RSE = """<engine-database>
  <engine-list>
    <engine code="{code}" dia="24." len="70." propWt="20.7" initWt="57." mfg="X">
      <data>
        <eng-data t="0." f="0." m="20.7"/>
        <eng-data t="0.5" f="{f}" m="10"/>
        <eng-data t="1.0" f="0." m="0."/>
      </data>
    </engine>
    <engine code="E2" dia="29." len="100." propWt="30" initWt="70">
      <data><eng-data t="0.2" f="10"/><eng-data t="0.4" f="0"/></data>
    </engine>
  </engine-list>
</engine-database>
"""


def test_rse_selection_and_implicit_start(tmp_path):
    p = write(tmp_path, "x.rse", RSE.format(code="E1", f="20"))
    assert motor_names(p) == ("E1", "E2")
    raises_config_error(p, "holds 2 motors", r"\('E1', 'E2'\)", "`name`")
    assert load_motor(p, name="E1").name == "E1"
    e2 = load_motor(p, name="E2")
    assert e2.time_s.tolist() == [0.0, 0.2, 0.4] and e2.diameter_m == pytest.approx(0.029)
    assert e2.propellant_mass_kg == pytest.approx(0.030)
    raises_config_error(p, "'E3'", "'E1', 'E2'", name="E3")


@pytest.mark.parametrize(
    "text, fragments",
    [
        (RSE.format(code="E1", f="-3"), ["line 6", "negative"]),
        (RSE.format(code="E1", f="abc"), ["line 6", "f='abc'"]),
        (RSE.format(code="E1", f="20").replace('t="0.5"', 't="1.5"'), ["line 7", "increasing"]),
        (RSE.format(code="E1", f="20").replace(' dia="24."', ""), ["line 3", "'dia'"]),
        (RSE.format(code="E1", f="20").replace(' code="E1"', ""), ["line 3", "'code'"]),
        (RSE.format(code="E1", f="20").replace("</data>", "", 1), ["line 9", "XML"]),
        ("<engine-database></engine-database>", ["no <engine>"]),
        ("", ["line 1", "XML"]),
        ("not xml at all", ["line 1", "XML"]),
    ],
)
def test_malformed_rse(tmp_path, text, fragments):
    raises_config_error(write(tmp_path, "bad.rse", text), *fragments, name="E1")


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("time,thrust\n0,1\n1,abc\n", ["line 3", "'1,abc'"]),
        ("time,thrust\nunits,here\n0,1\n", ["line 2"]),
        ("0,1,2\n", ["line 1"]),
        ("0,1\n1,5\n0.5,0\n", ["line 3", "increasing"]),
        ("0,1\n1,-5\n", ["line 2", "negative"]),
        ("time,thrust\n", ["no thrust data"]),
        ("", ["no thrust data"]),
    ],
)
def test_malformed_csv(tmp_path, text, fragments):
    raises_config_error(write(tmp_path, "bad.csv", text), *fragments, propellant_mass_kg=1.0)
