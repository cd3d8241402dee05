"""Wind profiles, wind files, soundings and turbulence."""

import math
from pathlib import Path

import numpy as np
import pytest

from dispersion.atmosphere import Atmosphere
from dispersion.errors import ConfigError
from dispersion.wind import (
    KNOT_MPS,
    WindProfile,
    components_from,
    constant,
    draw_turbulence,
    load_profile_csv,
    load_wyoming,
    perturb,
    power_law,
    speed_from,
)

DATA = Path(__file__).parent / "data" / "wind"
SOUNDING = DATA / "17130-2026-09-15-00Z.html"


# --- direction convention ---------------------------------------------------------------------

def test_wind_from_west_blows_east():
    east, north = components_from(10.0, 270.0)
    assert east == pytest.approx(10.0)
    assert north == pytest.approx(0.0, abs=1e-12)


def test_wind_from_north_blows_south():
    east, north = components_from(10.0, 0.0)
    assert east == pytest.approx(0.0, abs=1e-12)
    assert north == pytest.approx(-10.0)


def test_speed_from_inverts_components_from():
    speed = np.array([0.5, 3.0, 12.0, 7.0])
    direction = np.array([0.0, 90.0, 225.0, 359.0])
    s, d = speed_from(*components_from(speed, direction))
    np.testing.assert_allclose(s, speed)
    np.testing.assert_allclose(d, direction, atol=1e-9)
    assert speed_from(0.0, 0.0)[1] == 0.0
    assert speed_from(*components_from(5.0, -90.0))[1] == pytest.approx(270.0)


def test_perturb_scales_and_turns_the_from_direction():
    speed = np.array([4.0, 4.0, 10.0])
    direction = np.array([300.0, 0.0, 90.0])
    scale = np.array([1.5, 1.0, 0.0])
    offset = np.array([20.0, 90.0, -45.0])
    got = perturb(*components_from(speed, direction), scale, offset)
    want = components_from(speed * scale, direction + offset)
    np.testing.assert_allclose(got, want, atol=1e-12)


# --- profiles ---------------------------------------------------------------------------------

def test_profile_interpolates_components_and_holds_ends():
    profile = WindProfile(np.array([0.0, 100.0]), np.array([0.0, 10.0]), np.array([10.0, 0.0]))
    east, north = profile.east_north(np.array([-5.0, 50.0, 100.0, 5000.0]))
    np.testing.assert_allclose(east, [0.0, 5.0, 10.0, 10.0])
    np.testing.assert_allclose(north, [10.0, 5.0, 0.0, 0.0])


def test_profile_rejects_non_increasing_altitudes():
    with pytest.raises(ConfigError, match="strictly increasing"):
        WindProfile(np.array([0.0, 10.0, 10.0]), np.zeros(3), np.zeros(3))


def test_constant_wind_everywhere():
    east, north = constant(5.0, 270.0).east_north(np.array([0.0, 10.0, 1e4]))
    np.testing.assert_allclose(east, 5.0)
    np.testing.assert_allclose(north, 0.0, atol=1e-12)
    with pytest.raises(ConfigError, match="speed_mps"):
        constant(-1.0, 0.0)


def test_power_law_values():
    profile = power_law(4.0, 10.0, 0.14, 300.0, top_m=30000.0)
    h = np.array([0.0, 10.0, 2.0, 100.0, 1000.0, 25000.0, 30000.0, 50000.0])
    speed, direction = profile.speed_direction(h)
    exact = 4.0 * (np.minimum(h, 30000.0) / 10.0) ** 0.14
    assert speed[0] == 0.0
    assert speed[1] == pytest.approx(4.0, rel=1e-12)  # the reference height is a node
    np.testing.assert_allclose(speed[2:], exact[2:], rtol=1e-4)
    np.testing.assert_allclose(direction[1:], 300.0)
    # exact at every node
    nodes = profile.altitude_agl_m
    node_speed, _ = profile.speed_direction(nodes)
    np.testing.assert_allclose(node_speed[1:], 4.0 * (nodes[1:] / 10.0) ** 0.14, rtol=1e-6)
    # close anywhere between nodes: 2e-5 relative over the whole profile
    h = np.geomspace(0.05, 30000.0, 5001)
    np.testing.assert_allclose(profile.speed_direction(h)[0], 4.0 * (h / 10.0) ** 0.14, rtol=2e-5)


def test_power_law_pushes_rocket_downwind():
    east, north = power_law(4.0, 10.0, 0.14, 300.0).east_north(10.0)
    # from 300 deg (WNW): towards ESE
    assert east > 0 and north < 0
    assert np.hypot(east, north) == pytest.approx(4.0)


# --- CSV profile ------------------------------------------------------------------------------

def test_load_profile_csv():
    profile = load_profile_csv(DATA / "hisar-september.csv")
    np.testing.assert_allclose(profile.altitude_agl_m[[0, 1, -1]], [0.0, 10.0, 10000.0])
    speed, direction = profile.speed_direction(np.array([10.0, 10000.0]))
    np.testing.assert_allclose(speed, [4.0, 28.0])
    np.testing.assert_allclose(direction, [300.0, 265.0])


def test_csv_columns_by_name_bom_and_directions_0_to_360(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("\ufefffrom_deg, altitude_m ,note,speed_mps\n270,0,calm,2\n360,100,,3\n"
                    "0,200,,4\n", encoding="utf-8")
    profile = load_profile_csv(path)
    speed, direction = profile.speed_direction(np.array([0.0, 100.0, 200.0]))
    np.testing.assert_allclose(speed, [2.0, 3.0, 4.0])
    np.testing.assert_allclose(direction, [270.0, 0.0, 0.0])  # 360 is north


@pytest.mark.parametrize("value", ["400", "-90", "360.5"])
def test_csv_direction_outside_0_to_360_names_file_line_and_column(tmp_path, value):
    """400 was flown as 40 and -90 as 270 (issue 23): a slip is refused, never wrapped."""
    path = tmp_path / "w.csv"
    path.write_text(f"altitude_m,speed_mps,from_deg\n0,2,300\n100,3,{value}\n")
    with pytest.raises(ConfigError) as excinfo:
        load_profile_csv(path)
    assert str(excinfo.value) == (f"{path}: line 3: column from_deg is {float(value)!r}; "
                                  f"expected a direction in [0, 360] deg, clockwise from true "
                                  f"north")


def test_csv_non_increasing_altitude_names_file_and_line():
    path = DATA / "bad-altitude-order.csv"
    with pytest.raises(ConfigError) as excinfo:
        load_profile_csv(path)
    message = str(excinfo.value)
    assert str(path) in message and "line 4" in message and "400.0" in message
    assert "increasing" in message and "\n" not in message


@pytest.mark.parametrize("text, line, words", [
    ("altitude_m,speed_mps\n0,1\n", 1, "from_deg"),
    ("altitude_m,speed_mps,from_deg\n0,1,0\n10,-2,0\n", 3, ">= 0"),
    ("altitude_m,speed_mps,from_deg\n0,1,0\n10,fast,0\n", 3, "'fast'"),
    ("altitude_m,speed_mps,from_deg\n0,1,0\n10,1\n", 3, "from_deg"),
    ("altitude_m,speed_mps,from_deg\n", 1, "no data"),
    ("", 1, "empty"),
])
def test_csv_malformed(tmp_path, text, line, words):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError) as excinfo:
        load_profile_csv(path)
    message = str(excinfo.value)
    assert message.startswith(f"{path}: line {line}:") and words in message


# --- Wyoming sounding -------------------------------------------------------------------------

def test_load_wyoming_reads_by_column():
    s = load_wyoming(SOUNDING)
    assert s.title == "17130 LTAC Ankara Central Observations at 00Z 15 Sep 2026"
    assert s.station == "17130"
    assert s.station_elevation_m == 891.0
    # 26 rows, 2 (1000 and 925 hPa, below ground) without temperature
    assert s.height_msl_m.size == 24
    np.testing.assert_allclose(s.pressure_pa[[0, -1]], [91100.0, 1000.0])
    np.testing.assert_allclose(s.temperature_k[[0, -1]], [17.4 + 273.15, -42.3 + 273.15])
    # geopotential -> geometric: z = r0 H / (r0 - H)
    r0 = 6356766.0
    np.testing.assert_allclose(s.height_msl_m[[0, -1]],
                               [r0 * 891 / (r0 - 891), r0 * 31220 / (r0 - 31220)])
    assert s.height_msl_m[-1] - 31220.0 == pytest.approx(154.1, abs=0.1)
    # 4 temperature rows have no wind: skipped for the wind only
    assert s.wind_height_msl_m.size == 20
    np.testing.assert_allclose(s.wind_speed_mps[0], 6 * KNOT_MPS)
    assert s.wind_from_deg[0] == 340.0


def test_wyoming_blank_cells_do_not_shift_columns():
    s = load_wyoming(SOUNDING)
    # "  780.0   2177    8.2                         305     15": no DWPT/RELH/MIXR;
    # splitting on whitespace would read 305 as the dewpoint
    i = int(np.argmin(np.abs(s.pressure_pa - 78000.0)))
    assert s.temperature_k[i] == pytest.approx(8.2 + 273.15)
    j = int(np.argmin(np.abs(s.wind_height_msl_m - s.height_msl_m[i])))
    assert s.wind_height_msl_m[j] == s.height_msl_m[i]
    assert s.wind_from_deg[j] == 305.0
    assert s.wind_speed_mps[j] == pytest.approx(15 * KNOT_MPS)
    # the 50 hPa level: DRCT 90 in a row with no moisture columns
    k = int(np.argmin(np.abs(s.wind_height_msl_m - 20770.0)))
    assert s.wind_from_deg[k] == 90.0


def test_wyoming_plain_text_without_html(tmp_path):
    text = SOUNDING.read_text()
    start, stop = text.index("<PRE>") + len("<PRE>\n"), text.index("</PRE>")
    body = text[start:stop] + "\nStation information and sounding indices\n" \
        "                             Station number: 17130\n"
    path = tmp_path / "plain.txt"
    path.write_text("17130 LTAC Ankara Central Observations at 00Z 15 Sep 2026\n\n" + body)
    s = load_wyoming(path)
    ref = load_wyoming(SOUNDING)
    np.testing.assert_array_equal(s.height_msl_m, ref.height_msl_m)
    np.testing.assert_array_equal(s.wind_speed_mps, ref.wind_speed_mps)
    assert s.title == ref.title and s.station == "17130"


def test_wyoming_wind_profile_is_agl():
    s = load_wyoming(SOUNDING)
    profile = s.wind_profile(ground_elevation_m=891.0)
    np.testing.assert_allclose(profile.altitude_agl_m, s.wind_height_msl_m - 891.0)
    speed, direction = profile.speed_direction(s.wind_height_msl_m[0] - 891.0)
    assert speed == pytest.approx(6 * KNOT_MPS)
    assert direction == pytest.approx(340.0)
    # from 340 deg: the wind pushes south-south-east
    east, north = profile.east_north(0.5)
    assert east > 0 and north < 0


def test_wyoming_feeds_atmosphere():
    s = load_wyoming(SOUNDING)
    atm = Atmosphere.from_sounding(s)
    t, p, _ = atm.state(s.height_msl_m)
    np.testing.assert_allclose(t, s.temperature_k, rtol=1e-12)
    np.testing.assert_allclose(p, s.pressure_pa, rtol=1e-12)
    t_top, p_top, _ = atm.state(s.height_msl_m[-1] + np.array([0.0, 10000.0]))
    assert p_top[1] < p_top[0] and np.isfinite(t_top).all()


def test_wyoming_malformed_cell_names_file_and_line():
    path = DATA / "bad-cell-17130.html"
    with pytest.raises(ConfigError) as excinfo:
        load_wyoming(path)
    message = str(excinfo.value)
    assert message == f"{path}: line 17: column TEMP is '1x.6'; expected a number or a blank cell"


def test_wyoming_without_header(tmp_path):
    path = tmp_path / "x.html"
    path.write_text("<HTML>\n<PRE>\nno sounding here\n</PRE>\n")
    with pytest.raises(ConfigError, match=r"x\.html: line 4: .*PRES HGHT TEMP"):
        load_wyoming(path)


def test_wyoming_wrong_units_and_descending_heights(tmp_path):
    lines = SOUNDING.read_text().splitlines()
    units = next(i for i, line in enumerate(lines) if "knot" in line)
    bad_units = list(lines)
    bad_units[units] = bad_units[units].replace("knot", " m/s")
    path = tmp_path / "units.html"
    path.write_text("\n".join(bad_units))
    with pytest.raises(ConfigError, match=rf"line {units + 1}: unit of column SKNT is 'm/s'"):
        load_wyoming(path)
    swapped = list(lines)
    a = next(i for i, line in enumerate(lines) if line.startswith("  850.0"))
    swapped[a], swapped[a + 1] = swapped[a + 1], swapped[a]
    path = tmp_path / "order.html"
    path.write_text("\n".join(swapped))
    with pytest.raises(ConfigError, match=rf"line {a + 2}: .*expected height increasing"):
        load_wyoming(path)


def test_wyoming_direction_outside_0_to_360_names_file_line_and_column(tmp_path):
    lines = SOUNDING.read_text().splitlines()
    a = next(i for i, line in enumerate(lines) if line.startswith("  850.0"))
    assert lines[a][42:49] == "    315"  # the DRCT cell, right-aligned under its header
    lines[a] = lines[a][:42] + "    415" + lines[a][49:]
    path = tmp_path / "drct.html"
    path.write_text("\n".join(lines))
    with pytest.raises(ConfigError) as excinfo:
        load_wyoming(path)
    assert str(excinfo.value) == (f"{path}: line {a + 1}: column DRCT is 415; expected a "
                                  f"direction in [0, 360] deg, clockwise from true north")


# --- turbulence -------------------------------------------------------------------------------

def test_turbulence_statistics():
    rng = np.random.default_rng(20260915)
    grid = np.arange(0.0, 3000.0, 50.0)
    std, length = 1.5, 400.0
    east, north = draw_turbulence(rng, 20000, grid, std, length)
    assert east.shape == north.shape == (20000, grid.size)
    n = east.shape[0]
    # standard error of a sample std ~ std / sqrt(2n) = 0.0075; of a mean ~ std / sqrt(n) = 0.011
    for comp in (east, north):
        np.testing.assert_allclose(comp.std(axis=0), std, atol=5 * std / np.sqrt(2 * n))
        np.testing.assert_allclose(comp.mean(axis=0), 0.0, atol=5 * std / np.sqrt(n))
    # stationary from the first level, and lag correlation exp(-dz/L); a correlation estimate
    # has standard error < 1/sqrt(n) = 0.007
    for lag in (1, 4, 8, 20):
        for start in (0, 30):
            r = np.corrcoef(east[:, start], east[:, start + lag])[0, 1]
            assert r == pytest.approx(np.exp(-lag * 50.0 / length), abs=5 / np.sqrt(n))
    # east and north independent
    assert abs(np.corrcoef(east[:, 10], north[:, 10])[0, 1]) < 5 / np.sqrt(n)


def test_turbulence_reproducible_and_independent_of_nothing_else():
    grid = np.linspace(0.0, 2000.0, 41)
    a = draw_turbulence(np.random.default_rng(7), 5, grid, 1.0, 300.0)
    b = draw_turbulence(np.random.default_rng(7), 5, grid, 1.0, 300.0)
    c = draw_turbulence(np.random.default_rng(8), 5, grid, 1.0, 300.0)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_turbulence_edge_cases():
    rng = np.random.default_rng(1)
    east, north = draw_turbulence(rng, 3, np.array([100.0]), 2.0, 400.0)
    assert east.shape == (3, 1)
    east, _ = draw_turbulence(rng, 4, np.arange(5.0), 0.0, 400.0)
    np.testing.assert_array_equal(east, 0.0)
    with pytest.raises(ConfigError, match="uniformly spaced"):
        draw_turbulence(rng, 2, np.array([0.0, 10.0, 30.0]), 1.0, 100.0)
    with pytest.raises(ConfigError, match="correlation_length_m"):
        draw_turbulence(rng, 2, np.arange(3.0), 1.0, 0.0)


@pytest.mark.parametrize("n, m, std, length", [(500, 600, 1.0, 400.0), (7, 1, 2.0, 50.0),
                                               (5, 2, 0.5, 1e-3), (3, 50, 1.5, 1e9)])
def test_turbulence_recursion_is_lfilter_bit_for_bit(n, m, std, length):
    """draw_turbulence runs the AR(1) recursion itself (importing scipy.signal cost 1.6 s of
    start-up); its values are scipy.signal.lfilter's on the same draws, exactly."""
    from scipy.signal import lfilter

    grid = np.arange(m) * 50.0
    east, north = draw_turbulence(np.random.default_rng(4), n, grid, std, length)
    noise = np.random.default_rng(4).standard_normal((2, n, m + 1))
    phi = math.exp(-50.0 / length) if m > 1 else 0.0
    gain = std * math.sqrt(1.0 - phi * phi)
    initial = phi * std * noise[:, :, :1]
    for c, got in enumerate((east, north)):
        want, _ = lfilter([gain], [1.0, -phi], noise[c, :, 1:], axis=1, zi=initial[c])
        assert np.array_equal(got, want)
