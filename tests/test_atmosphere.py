"""U.S. Standard Atmosphere 1976, the shifted standard, and the sounding atmosphere."""

import numpy as np
import pytest

from dispersion.atmosphere import (
    Atmosphere,
    dynamic_viscosity,
    geometric_from_geopotential,
    geopotential_from_geometric,
    speed_of_sound,
    us76,
)
from dispersion.errors import ConfigError

# U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562, NOAA/NASA/USAF), Table I, geometric
# altitude, metric units, pp. 53-67: T [K], p [mb], rho [kg/m^3] as printed. Rows cover all seven
# layers (b = 0..6): 47.4 km is the first printed row inside the 47-51 km isothermal layer and
# 55 km one inside 51-71 km; the 85 km row lies in the top layer.
TABLE_I = [
    # z [m], T [K], p [mb], rho [kg/m^3]
    (0, 288.150, 1.01325e3, 1.2250e0),
    (1000, 281.651, 8.9876e2, 1.1117e0),
    (5000, 255.676, 5.4048e2, 7.3643e-1),
    (10000, 223.252, 2.6499e2, 4.1351e-1),
    (11000, 216.774, 2.2699e2, 3.6480e-1),
    (15000, 216.650, 1.2111e2, 1.9476e-1),
    (20000, 216.650, 5.5293e1, 8.8910e-2),
    (25000, 221.552, 2.5492e1, 4.0084e-2),
    (32000, 228.490, 8.8906e0, 1.3555e-2),
    (40000, 250.350, 2.8714e0, 3.9957e-3),
    (47400, 270.650, 1.1022e0, 1.4187e-3),
    (50000, 270.650, 7.9779e-1, 1.0269e-3),
    (55000, 260.771, 4.2525e-1, 5.6810e-4),
    (60000, 247.021, 2.1958e-1, 3.0968e-4),
    (70000, 219.585, 5.2209e-2, 8.2829e-5),
    (75000, 208.399, 2.3881e-2, 3.9921e-5),
    (80000, 198.639, 1.0524e-2, 1.8458e-5),
    (85000, 188.893, 4.4568e-3, 8.2196e-6),
]


@pytest.mark.parametrize("z, t_ref, p_mb, rho_ref", TABLE_I)
def test_us76_matches_table_i(z, t_ref, p_mb, rho_ref):
    t, p, rho = us76(float(z))
    np.testing.assert_allclose(t, t_ref, rtol=1e-4)
    np.testing.assert_allclose(p, p_mb * 100.0, rtol=1e-4)
    np.testing.assert_allclose(rho, rho_ref, rtol=1e-4)


def test_us76_is_vectorised_and_matches_scalar_calls():
    z = np.array([row[0] for row in TABLE_I], dtype=float)
    t, p, rho = us76(z)
    assert t.shape == p.shape == rho.shape == z.shape
    for i, zi in enumerate(z):
        assert (t[i], p[i], rho[i]) == tuple(float(v) for v in us76(zi))


def test_us76_is_continuous_at_layer_bases():
    bases_h = np.array([11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0])
    z = geometric_from_geopotential(bases_h)
    below, above = us76(z - 1e-6), us76(z + 1e-6)
    for lo, hi in zip(below, above):
        np.testing.assert_allclose(lo, hi, rtol=1e-9)


def test_us76_outside_range_is_finite_and_monotone():
    z = np.array([-5000.0, 86000.0, 90000.0, 100000.0, 150000.0])
    t, p, rho = us76(z)
    assert np.all(np.isfinite(t)) and np.all(t > 0)
    assert np.all(np.diff(p) < 0) and np.all(np.diff(rho) < 0)
    # Table I, -5 km: 320.676 K, 1.7776e3 mb, 1.9311 kg/m^3 (first layer extrapolated)
    np.testing.assert_allclose([t[0], p[0], rho[0]], [320.676, 1.7776e5, 1.9311], rtol=1e-4)
    # Table I, 86 km: 6.958e-6 kg/m^3
    np.testing.assert_allclose(rho[1], 6.958e-6, rtol=2e-4)
    # isothermal continuation: t held at its 86 km value
    assert t[2] == t[1] == t[4]


def test_geopotential_round_trip():
    z = np.linspace(-5000.0, 100000.0, 11)
    np.testing.assert_allclose(geometric_from_geopotential(geopotential_from_geometric(z)), z,
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(geopotential_from_geometric(86000.0), 84852.05, atol=0.01)


def test_speed_of_sound_and_viscosity_at_sea_level():
    # USSA 1976 Table III, sea level: 340.294 m/s, 1.7894e-5 Pa s
    np.testing.assert_allclose(speed_of_sound(288.15), 340.294, rtol=1e-6)
    np.testing.assert_allclose(dynamic_viscosity(288.15), 1.7894e-5, rtol=1e-4)
    # Table III at 10 km (223.252 K): 299.53 m/s, 1.4577e-5 Pa s
    t, _, _ = us76(np.array([10000.0]))
    np.testing.assert_allclose(speed_of_sound(t), [299.53], rtol=1e-4)
    np.testing.assert_allclose(dynamic_viscosity(t), [1.4577e-5], rtol=1e-4)


def test_standard_without_shift_is_us76():
    atm = Atmosphere.standard(919.0)
    z = np.linspace(0.0, 40000.0, 41)
    for got, want in zip(atm.state(z), us76(z)):
        np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("t_ground, p_ground", [(295.0, 90800.0), (270.0, None), (None, 92500.0)])
def test_shifted_standard_reproduces_ground_conditions(t_ground, p_ground):
    elevation = 919.0
    atm = Atmosphere.standard(elevation, ground_temperature_k=t_ground, ground_pressure_pa=p_ground)
    t_std, p_std, _ = us76(elevation)
    t, p, rho = atm.state(elevation)
    assert t == pytest.approx(t_ground if t_ground is not None else t_std, rel=1e-12)
    assert p == pytest.approx(p_ground if p_ground is not None else p_std, rel=1e-12)
    assert rho == pytest.approx(p / (287.05287 * t), rel=1e-6)


def test_shifted_standard_is_hydrostatic():
    # dp/dz = -rho g: with USSA 1976's geopotential, g = g0 (r0 / (r0 + z))^2
    atm = Atmosphere.standard(919.0, ground_temperature_k=300.0, ground_pressure_pa=90000.0)
    z = np.linspace(1000.0, 60000.0, 60)
    dz = 0.01
    _, p_hi, _ = atm.state(z + dz)
    _, p_lo, _ = atm.state(z - dz)
    _, _, rho = atm.state(z)
    g = 9.80665 * (6356766.0 / (6356766.0 + z)) ** 2
    np.testing.assert_allclose((p_hi - p_lo) / (2 * dz), -rho * g, rtol=1e-5)
    t_shift = atm.state(z)[0] - us76(z)[0]
    np.testing.assert_allclose(t_shift, 300.0 - float(us76(919.0)[0]), rtol=1e-10)


def test_standard_rejects_nonphysical_values():
    with pytest.raises(ConfigError, match="ground_pressure_pa"):
        Atmosphere.standard(0.0, ground_pressure_pa=-1.0)
    with pytest.raises(ConfigError, match="0 K"):
        Atmosphere.standard(0.0, ground_temperature_k=20.0)


class _Levels:
    source = "test sounding"

    def __init__(self, z, t, p):
        self.height_msl_m, self.temperature_k, self.pressure_pa = z, t, p


def test_sounding_atmosphere_interpolates_and_continues_at_the_top():
    z = np.array([900.0, 1500.0, 5000.0])
    t = np.array([295.0, 290.0, 265.0])
    p = np.array([91000.0, 85000.0, 55000.0])
    atm = Atmosphere.from_sounding(_Levels(z, t, p))
    tt, pp, rr = atm.state(z)
    np.testing.assert_allclose(tt, t, rtol=1e-12)
    np.testing.assert_allclose(pp, p, rtol=1e-12)
    # linear T and log-linear p between levels
    tm, pm, _ = atm.state(1200.0)
    assert tm == pytest.approx(292.5)
    assert pm == pytest.approx(np.sqrt(91000.0 * 85000.0))
    # continuous through the top and the bottom
    for edge in (z[0], z[-1]):
        lo, hi = atm.state(edge - 1e-6), atm.state(edge + 1e-6)
        np.testing.assert_allclose(lo, hi, rtol=1e-8)
    # above the top: standard lapse rates, offset to match the top level
    dt = 265.0 - float(us76(5000.0)[0])
    assert atm.state(9000.0)[0] == pytest.approx(float(us76(9000.0)[0]) + dt)
    assert atm.ground_elevation_m == 900.0
    assert atm.ground_temperature_k == pytest.approx(295.0)


def test_sounding_atmosphere_rejects_bad_levels():
    with pytest.raises(ConfigError, match="increasing"):
        Atmosphere.from_sounding(_Levels(np.array([1000.0, 900.0]), np.array([290.0, 291.0]),
                                         np.array([90000.0, 91000.0])))
    with pytest.raises(ConfigError, match="at least one level"):
        Atmosphere.from_sounding(_Levels(np.array([]), np.array([]), np.array([])))
