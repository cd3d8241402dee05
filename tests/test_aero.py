"""Tests for dispersion.aero: the Fleeman build-up, drag tables and their loader."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from dispersion.aero import (
    FLEEMAN_K,
    DragTable,
    FleemanDrag,
    FleemanGeometry,
    TableDrag,
    base_cd,
    body_friction_cd,
    body_friction_cd_published,
    body_wave_cd,
    fin_friction_cd,
    fin_friction_cd_published,
    fin_wave_cd,
    fleeman_cd,
    load_drag_table,
    transonic_weight,
)
from dispersion.errors import ConfigError

DRAG = Path(__file__).resolve().parent / "data" / "drag"

# U.S. Standard Atmosphere 1976 sea level.
P0, RHO0, MU0, A0 = 101325.0, 1.225, 1.7894e-5, 340.294
GAMMA = 1.4


@pytest.fixture
def thesis():
    """The seed thesis rocket (SPEC 3.2)."""
    return FleemanGeometry(
        diameter_m=0.120,
        length_m=2.50,
        nose_length_m=0.60,
        nozzle_exit_diameter_m=0.075,
        fin_count=4,
        fin_root_chord_m=0.30,
        fin_tip_chord_m=0.10,
        fin_span_m=0.15,
        fin_sweep_rad=math.radians(54.0),
        fin_thickness_m=0.002,
        fin_le_half_angle_rad=math.radians(10.0),
    )


def sea_level_reynolds_per_m(mach):
    return RHO0 * A0 * np.asarray(mach) / MU0


# --- geometry -------------------------------------------------------------------------------


def test_geometry_derived(thesis):
    assert thesis.reference_area_m2 == pytest.approx(math.pi * 0.12**2 / 4, rel=1e-15)
    assert thesis.nozzle_exit_area_m2 == pytest.approx(math.pi * 0.075**2 / 4, rel=1e-15)
    assert thesis.wing_count == 2.0
    assert thesis.wing_area_m2 == pytest.approx(2 * 0.5 * (0.30 + 0.10) * 0.15, rel=1e-15)
    assert thesis.wing_span_m == pytest.approx(0.30)
    # 2/3 (cr + ct - cr ct / (cr + ct)) = 2/3 (0.4 - 0.075) = 0.21667
    assert thesis.mean_aerodynamic_chord_m == pytest.approx(0.65 / 3, rel=1e-14)
    assert thesis.thickness_at_mac_m == 0.002


def test_geometry_rectangular_fin_mac_is_chord(thesis):
    g = dataclasses.replace(thesis, fin_tip_chord_m=0.30)
    assert g.mean_aerodynamic_chord_m == pytest.approx(0.30, rel=1e-14)


@pytest.mark.parametrize(
    "field, value",
    [
        ("diameter_m", 0.0),
        ("length_m", -1.0),
        ("nose_length_m", 3.0),
        ("nozzle_exit_diameter_m", 0.2),
        ("fin_count", 2.5),
        ("fin_span_m", 0.0),
        ("fin_sweep_rad", math.radians(95)),
        ("fin_thickness_m", float("nan")),
    ],
)
def test_geometry_rejects_bad_values(thesis, field, value):
    with pytest.raises(ConfigError, match=field):
        dataclasses.replace(thesis, **{field: value})


# --- skin friction --------------------------------------------------------------------------


def test_k_constant_and_flat_plate_law():
    p0_psf = P0 / 47.880259
    expected = RHO0 * A0 / (0.5 * GAMMA * p0_psf * MU0) * 0.3048
    assert FLEEMAN_K == pytest.approx(expected, rel=1e-12)
    assert FLEEMAN_K == pytest.approx(4793.36, rel=1e-5)
    # Fleeman's body fit is the turbulent flat plate 0.074 Re^-0.2 on the wetted area 4 l/d:
    assert 0.053 * FLEEMAN_K**0.2 == pytest.approx(4 * 0.074, rel=0.03)
    assert 0.0133 * FLEEMAN_K**0.2 == pytest.approx(0.074, rel=0.03)


def english_units_friction(mach, geometry):
    """The published formulas, computed in lbf/ft^2 and ft at sea level."""
    p0_psf = P0 / 47.880259
    q_psf = 0.5 * GAMMA * p0_psf * mach**2
    l_ft = geometry.length_m / 0.3048
    c_ft = geometry.mean_aerodynamic_chord_m / 0.3048
    body = 0.053 * (geometry.length_m / geometry.diameter_m) * (mach / (q_psf * l_ft)) ** 0.2
    s_ratio = 2 * geometry.wing_area_m2 / (math.pi * geometry.diameter_m**2 / 4)
    fins = 2.0 * 0.0133 * (mach / (q_psf * c_ft)) ** 0.2 * s_ratio
    return body, fins


def test_reynolds_form_equals_published_form_at_sea_level(thesis):
    mach = np.array([0.05, 0.3, 0.8, 1.0, 1.5, 2.5])
    body_en, fins_en = english_units_friction(mach, thesis)
    re = sea_level_reynolds_per_m(mach)
    np.testing.assert_allclose(body_friction_cd(re, thesis), body_en, rtol=1e-3)
    np.testing.assert_allclose(fin_friction_cd(re, thesis), fins_en, rtol=1e-3)


def test_published_q_form_functions(thesis):
    mach = np.array([0.05, 0.3, 0.8, 1.0, 1.5, 2.5])
    body_en, fins_en = english_units_friction(mach, thesis)
    q_pa = 0.5 * GAMMA * P0 * mach**2
    np.testing.assert_allclose(body_friction_cd_published(mach, q_pa, thesis), body_en, rtol=1e-12)
    np.testing.assert_allclose(fin_friction_cd_published(mach, q_pa, thesis), fins_en, rtol=1e-12)


def test_friction_follows_viscosity_and_is_finite_at_rest(thesis):
    re = np.array([2.0e7, 1.0e7])
    body = body_friction_cd(re, thesis)
    np.testing.assert_allclose(body[1] / body[0], 2.0**0.2, rtol=1e-12)
    at_rest = fleeman_cd(np.zeros(3), np.zeros(3), thesis, np.array([True, False, True]))
    assert np.all(np.isfinite(at_rest))


# --- base drag ------------------------------------------------------------------------------

BASE_MACH = np.array([0.0, 0.3, 0.8, 0.99, 1.0, 1.01, 1.5, 2.0, 3.0])


def test_base_drag_coasting_exact(thesis):
    expected = np.where(BASE_MACH < 1, 0.12 + 0.13 * BASE_MACH**2, 0.25 / np.maximum(BASE_MACH, 1))
    np.testing.assert_allclose(base_cd(BASE_MACH, thesis, False), expected, rtol=1e-12)
    assert base_cd(np.array([0.5]), thesis, False)[0] == pytest.approx(0.1525, rel=1e-12)
    assert base_cd(np.array([2.0]), thesis, False)[0] == pytest.approx(0.125, rel=1e-12)


def test_base_drag_powered_exact_and_broadcast(thesis):
    factor = 1 - 0.075**2 / 0.120**2
    coasting = base_cd(BASE_MACH, thesis, False)
    np.testing.assert_allclose(base_cd(BASE_MACH, thesis, True), coasting * factor, rtol=1e-12)
    powered = np.arange(BASE_MACH.size) % 2 == 0
    mixed = base_cd(BASE_MACH, thesis, powered)
    np.testing.assert_allclose(mixed, np.where(powered, coasting * factor, coasting), rtol=1e-12)


# --- wave drag and the transonic blend --------------------------------------------------------


def published_body_wave(mach, g):
    return (1.586 + 1.834 / mach**2) * math.atan(0.5 / (g.nose_length_m / g.diameter_m)) ** 1.69


def published_fin_wave(mach, g):
    m = mach * math.cos(g.fin_sweep_rad)
    brace = ((GAMMA + 1) * m**2 / 2) ** (GAMMA / (GAMMA - 1)) * (
        (GAMMA + 1) / (2 * GAMMA * m**2 - (GAMMA - 1))
    ) ** (1 / (GAMMA - 1)) - 1
    return (
        2.0 * (2 / (GAMMA * m**2)) * brace * math.sin(g.fin_le_half_angle_rad) ** 2
        * math.cos(g.fin_sweep_rad) * 0.002 * 0.30 / g.reference_area_m2
    )


def test_transonic_weight():
    x = np.array([0.0, 0.8, 0.9, 1.0, 1.1, 1.2, 2.0])
    np.testing.assert_allclose(transonic_weight(x), [0, 0, 0.15625, 0.5, 0.84375, 1, 1], rtol=1e-12)


def test_body_wave_exact_outside_blend(thesis):
    sub = np.linspace(0.0, 0.8, 9)
    assert np.all(body_wave_cd(sub, thesis) == 0.0)
    sup = np.array([1.2, 1.5, 2.0, 3.0, 5.0])
    np.testing.assert_allclose(body_wave_cd(sup, thesis), published_body_wave(sup, thesis), rtol=1e-12)


def test_fin_wave_exact_outside_blend(thesis):
    cos_sweep = math.cos(thesis.fin_sweep_rad)
    sub = np.linspace(0.0, 0.8, 9) / cos_sweep
    assert np.all(fin_wave_cd(sub, thesis) == 0.0)
    sup = np.array([1.2, 1.5, 2.0, 3.0]) / cos_sweep
    np.testing.assert_allclose(fin_wave_cd(sup, thesis), published_fin_wave(sup, thesis), rtol=1e-12)


def test_total_cd_is_continuous(thesis):
    def max_step(h, powered):
        mach = np.arange(0.01, 3.0, h)
        cd = fleeman_cd(mach, sea_level_reynolds_per_m(mach), thesis, powered)
        return np.max(np.abs(np.diff(cd)))

    for powered in (False, True):
        fine = max_step(1e-4, powered)
        # Steepest at M = 0.01, where friction ~ M^-0.2 (smooth); a jump would be >= 2e-3
        # (the fin wave term alone jumps by 2.4e-3 at M_LE = 1 unblended).
        assert fine < 1.5e-3
        # Continuity, not just a small jump: halving the spacing halves the largest step.
        assert max_step(5e-5, powered) < 0.55 * fine


def test_unblended_jump_would_be_detected(thesis):
    # Guards the continuity test: the published (unblended) wave terms jump at 1.
    assert published_body_wave(1.0, thesis) > 0.03
    assert published_fin_wave(1.0 / math.cos(thesis.fin_sweep_rad), thesis) > 2e-3


# --- total ----------------------------------------------------------------------------------


def test_total_is_sum_of_terms_and_broadcasts(thesis):
    mach = np.array([0.3, 0.8, 1.0, 1.5, 2.5])
    re = sea_level_reynolds_per_m(mach)
    powered = np.array([True, False, True, False, True])
    terms = (
        body_friction_cd(re, thesis) + base_cd(mach, thesis, powered) + body_wave_cd(mach, thesis)
        + fin_friction_cd(re, thesis) + fin_wave_cd(mach, thesis)
    )
    np.testing.assert_allclose(fleeman_cd(mach, re, thesis, powered), terms, rtol=1e-12)
    np.testing.assert_allclose(FleemanDrag(thesis).cd(mach, re, powered), terms, rtol=1e-12)
    scalar = fleeman_cd(0.3, sea_level_reynolds_per_m(0.3), thesis, False)
    assert np.shape(scalar) == ()
    mach_in = mach.copy()
    fleeman_cd(mach_in, re, thesis, powered)
    np.testing.assert_array_equal(mach_in, mach)


def test_thesis_rocket_sanity(thesis):
    mach = np.array([0.3, 0.8, 1.0, 1.5])
    re = sea_level_reynolds_per_m(mach)
    coasting = fleeman_cd(mach, re, thesis, False)
    powered = fleeman_cd(mach, re, thesis, True)
    print("thesis rocket Cd, sea level, M", mach, "coasting", coasting, "powered", powered)
    assert 0.35 < coasting[0] < 0.6
    assert np.all(powered < coasting)
    # Regression pins (values of this implementation, reviewed by hand in the report):
    np.testing.assert_allclose(coasting, [0.43511, 0.45256, 0.52320, 0.43558], rtol=1e-4)


def test_no_fins():
    g = FleemanGeometry(0.1, 1.0, 0.3, 0.05, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mach = np.array([0.5, 3.0])
    re = sea_level_reynolds_per_m(mach)
    np.testing.assert_array_equal(fin_friction_cd(re, g), 0.0)
    np.testing.assert_array_equal(fin_wave_cd(mach, g), 0.0)
    assert np.all(np.isfinite(fleeman_cd(mach, re, g, False)))


# --- drag tables ----------------------------------------------------------------------------

GOOD_TABLES = [
    "astra_drag_sorted.csv",
    "bella_lui_drag.csv",
    "calisto_powerOffDragCurve.csv",
    "calisto_powerOnDragCurve.csv",
    "cavour_drag_power_off.csv",
    "cavour_drag_power_on.csv",
    "genesis_drag_coefficient_power_off.csv",
    "genesis_drag_coefficient_power_on.csv",
    "juno3_drag_curve.csv",
    "lince_drag_coefficient_power_off.csv",
    "lince_drag_coefficient_power_on.csv",
    "ndrt_drag_constant.csv",
    "prometheus_drag_power_off.csv",
    "prometheus_drag_power_on.csv",
    "valetudo_Cd_PowerOff_RASAero.csv",
    "valetudo_Cd_PowerOn_RASAero.csv",
    "valkyrie_drag_constant.csv",
]


def test_every_data_file_is_classified():
    bad = {"astra_drag_coefficient.csv", "polito_drag_coefficient_power_off.csv",
           "polito_drag_coefficient_power_on.csv", "rasaero_synthetic_export.csv"}
    assert {p.name for p in DRAG.iterdir()} == set(GOOD_TABLES) | bad


@pytest.mark.parametrize("name", GOOD_TABLES)
def test_good_tables_load(name):
    table = load_drag_table(DRAG / name)
    assert table.mach.size >= 2
    assert np.all(np.diff(table.mach) > 0)
    assert np.all(table.cd_values >= 0)
    assert table.source == DRAG / name


def test_header_and_headerless_tables():
    cavour = load_drag_table(DRAG / "cavour_drag_power_off.csv")  # header mach,cd
    assert cavour.mach[0] == 0.0 and cavour.cd_values[0] == 0.571
    calisto = load_drag_table(DRAG / "calisto_powerOffDragCurve.csv")  # no header
    assert calisto.mach[0] == 0.01 and calisto.cd_values[0] == pytest.approx(0.333865758)


def test_valetudo_leading_zero_numbers():
    table = load_drag_table(DRAG / "valetudo_Cd_PowerOff_RASAero.csv")
    assert table.mach[1] == 0.02 and table.cd_values[1] == 1.05  # written `01.05`
    assert table.mach.size == 153


def test_two_row_tables_and_constant_extrapolation():
    table = load_drag_table(DRAG / "genesis_drag_coefficient_power_off.csv")
    np.testing.assert_array_equal(table.mach, [0.0, 1.0])
    np.testing.assert_array_equal(table.cd(np.array([-1.0, 0.5, 1.0, 7.0])), 0.55)
    ndrt = load_drag_table(DRAG / "ndrt_drag_constant.csv")
    np.testing.assert_array_equal(ndrt.cd(np.array([0.0, 1.0, 5.0])), 0.44)


def test_interpolation_and_extrapolation():
    table = DragTable(np.array([0.0, 1.0, 2.0]), np.array([0.4, 0.8, 0.6]), "x")
    np.testing.assert_allclose(table.cd(np.array([0.5, 1.5, 2.5, -0.1])), [0.6, 0.7, 0.6, 0.4])


def test_astra_fails_naming_line():
    with pytest.raises(ConfigError) as info:
        load_drag_table(DRAG / "astra_drag_coefficient.csv")
    msg = str(info.value)
    assert "astra_drag_coefficient.csv" in msg and "\n" not in msg
    assert "at line 2 is not greater than" in msg and "at line 1" in msg


@pytest.mark.parametrize(
    "name, mach",
    [("polito_drag_coefficient_power_off.csv", "0.082"),
     ("polito_drag_coefficient_power_on.csv", "0.011")],
)
def test_polito_repeated_mach_fails_naming_line(name, mach):
    with pytest.raises(ConfigError) as info:
        load_drag_table(DRAG / name)
    msg = str(info.value)
    assert name in msg and "\n" not in msg
    assert f"Mach {mach} at line 2 is not greater than {mach} at line 1" in msg
    assert "repeated" in msg


def test_rasaero_export_by_column_name():
    path = DRAG / "rasaero_synthetic_export.csv"
    off = load_drag_table(path)
    np.testing.assert_array_equal(off.mach, [0.01, 0.5, 1.0, 1.5])
    np.testing.assert_array_equal(off.cd_values, [0.52, 0.45, 0.70, 0.60])
    np.testing.assert_array_equal(load_drag_table(path, "power_off").cd_values, off.cd_values)
    on = load_drag_table(path, column="power_on")
    np.testing.assert_array_equal(on.cd_values, [0.47, 0.40, 0.62, 0.55])


def test_rasaero_columns_found_by_name_not_position(tmp_path):
    path = tmp_path / "reordered.csv"
    path.write_text(
        "CD Power-On,Alpha,Mach Number,CD Power-Off\n"
        "0.5,0,0.1,0.6\n0.9,4,0.1,0.99\n0.4,0,0.9,0.45\n"
    )
    np.testing.assert_array_equal(load_drag_table(path).cd_values, [0.6, 0.45])
    np.testing.assert_array_equal(load_drag_table(path, "power_on").cd_values, [0.5, 0.4])


def test_rasaero_missing_column(tmp_path):
    path = tmp_path / "partial.csv"
    path.write_text("Mach,Alpha,CD,CD Power-Off\n0.1,0,0.5,0.5\n0.2,0,0.5,0.5\n")
    assert load_drag_table(path).mach.size == 2
    with pytest.raises(ConfigError, match=r"line 1: .*CD Power-On"):
        load_drag_table(path, column="power_on")


@pytest.mark.parametrize(
    "text",
    ["0.1;0.5\n0.5;0.6\n", "0.1 0.5\n0.5   0.6\n", "Mach; Cd\n0.1; 0.5\n0.5; 0.6\n",
     "\ufeffmach,cd\r\n0.1,0.5\r\n\r\n0.5,0.6\r\n"],
)
def test_other_separators(tmp_path, text):
    path = tmp_path / "t.csv"
    path.write_text(text, encoding="utf-8")
    table = load_drag_table(path)
    np.testing.assert_array_equal(table.mach, [0.1, 0.5])
    np.testing.assert_array_equal(table.cd_values, [0.5, 0.6])


@pytest.mark.parametrize(
    "text, where, what",
    [
        ("mach,cd\n0.1,0.5\n", None, "at least 2"),
        ("", None, "empty"),
        ("0.1,0.5\n0.2,abc\n", "line 2", "not a number"),
        ("0.1,0.5\n0.2,-0.1\n", "line 2", "negative"),
        ("0.1,0.5\n-0.2,0.1\n", "line 2", "negative"),
        ("0.1,0.5\n0.2,nan\n", "line 2", "finite"),
        ("0.1,0.5\n0.2,0.4,0.3\n", "line 2", "expected 2"),
        ("mach,cd\n0.1,0.5\n\n0.30,0.4\n0.30,0.4\n", "Mach 0.30 at line 5", "0.30 at line 4"),
        ("0.1,0.5\n0.5,0.4\n0.2,0.4\n", "Mach 0.2 at line 3", "0.5 at line 2"),
        ("0,1;0,5\n0,2;0,6\n", "line 1", "not a number"),
        ("Mach,Alpha,CD Power-Off,CD Power-On\n0.1,2,0.5,0.5\n0.2,2,0.5,0.5\n", None, "Alpha"),
    ],
)
def test_bad_tables(tmp_path, text, where, what):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_drag_table(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and "\n" not in msg
    if where:
        assert where in msg
    assert what in msg


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_drag_table(tmp_path / "nope.csv")
    with pytest.raises(ConfigError):
        load_drag_table(tmp_path)  # a directory
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"0.1,0.5\n\xff\xfe,0.3\n")
    with pytest.raises(ConfigError, match="UTF-8"):
        load_drag_table(binary)
    with pytest.raises(ConfigError, match="power_off"):
        load_drag_table(DRAG / "bella_lui_drag.csv", column="sideways")


def test_drag_table_validates_arrays():
    with pytest.raises(ConfigError, match="strictly increasing"):
        DragTable(np.array([0.0, 1.0, 1.0]), np.array([0.3, 0.3, 0.3]), "x")
    with pytest.raises(ConfigError):
        DragTable(np.array([0.0]), np.array([0.3]), "x")
    table = DragTable([0.0, 1.0], [0.3, 0.4], "x")
    with pytest.raises(ValueError):
        table.mach[0] = 5.0  # read-only


# --- drag models ----------------------------------------------------------------------------


def test_table_drag_power_on_and_off():
    off = DragTable(np.array([0.0, 2.0]), np.array([0.5, 0.5]), "off")
    on = DragTable(np.array([0.0, 2.0]), np.array([0.4, 0.4]), "on")
    mach = np.array([0.1, 0.5, 1.0])
    powered = np.array([True, False, True])
    np.testing.assert_array_equal(TableDrag(off, on).cd(mach, None, powered), [0.4, 0.5, 0.4])
    np.testing.assert_array_equal(TableDrag(off).cd(mach, np.ones(3), powered), 0.5)


def test_models_share_one_call(thesis):
    models = [FleemanDrag(thesis), TableDrag(load_drag_table(DRAG / "cavour_drag_power_off.csv"))]
    mach = np.linspace(0.1, 2.0, 7)
    for model in models:
        cd = model.cd(mach, sea_level_reynolds_per_m(mach), np.zeros(7, dtype=bool))
        assert cd.shape == (7,) and np.all(np.isfinite(cd))


def test_table_lookup_equals_numpy_interp_everywhere():
    """The cell-indexed lookup is an optimisation of np.interp and must not change a value:
    at random points, on every knot, an ulp either side of it, and outside the table."""
    rng = np.random.default_rng(3)
    for path in sorted(DRAG.glob("*.csv")):
        try:
            table = load_drag_table(path)
        except ConfigError:
            continue
        k = table.mach
        x = np.concatenate([rng.uniform(-1.0, 1.3 * k[-1], 5000), k, np.nextafter(k, -np.inf),
                            np.nextafter(k, np.inf)])
        np.testing.assert_array_equal(table.cd(x), np.interp(x, k, table.cd_values))
    assert np.isnan(table.cd(np.array([np.nan]))[0])
