"""WGS84 normal gravity and the Coriolis term."""

import numpy as np
import pytest

from dispersion.gravity import EARTH_ROTATION_RAD_S, coriolis_enu, normal_gravity

# NIMA TR8350.2 (3rd ed., 2000), Table 3.3: normal gravity at the equator and at the poles.
GAMMA_EQUATOR = 9.7803253359
GAMMA_POLE = 9.8321849378


def test_normal_gravity_at_equator_and_pole():
    assert normal_gravity(0.0, 0.0) == pytest.approx(GAMMA_EQUATOR, rel=1e-12)
    assert normal_gravity(np.pi / 2, 0.0) == pytest.approx(GAMMA_POLE, rel=1e-10)


def test_free_air_gradient():
    lat = np.radians(np.array([0.0, 38.398, 45.0, 90.0]))
    gradient = (normal_gravity(lat, 1.0) - normal_gravity(lat, -1.0)) / 2.0
    # about -3.086e-6 s^-2 (the textbook free-air gradient 0.3086 mGal/m)
    np.testing.assert_allclose(gradient, -3.086e-6, rtol=2e-3)
    assert gradient[0] < gradient[-1]  # the gradient is a little steeper at the equator


def test_second_order_height_term():
    lat, h = np.radians(38.4), 10000.0
    g0 = normal_gravity(lat, 0.0)
    first = (normal_gravity(lat, h) + normal_gravity(lat, -h)) / 2.0 - g0
    assert first == pytest.approx(g0 * 3.0 * h**2 / 6378137.0**2, rel=1e-9)


def test_normal_gravity_broadcasts():
    g = normal_gravity(np.radians(38.4), np.array([0.0, 1000.0, 3000.0]))
    assert g.shape == (3,)
    assert np.all(np.diff(g) < 0)


def test_coriolis_components():
    phi = np.radians(38.4)
    two_omega = 2.0 * EARTH_ROTATION_RAD_S
    # rising: deflected west by 2 omega cos(phi) v_u
    a = coriolis_enu(phi, 0.0, 0.0, 100.0)
    np.testing.assert_allclose(a, (-two_omega * np.cos(phi) * 100.0, 0.0, 0.0), atol=1e-15)
    # moving north in the northern hemisphere: deflected east (to the right)
    a = coriolis_enu(phi, 0.0, 10.0, 0.0)
    np.testing.assert_allclose(a, (two_omega * np.sin(phi) * 10.0, 0.0, 0.0), atol=1e-15)
    # moving east: deflected south and up (Eotvos)
    a = coriolis_enu(phi, 10.0, 0.0, 0.0)
    np.testing.assert_allclose(a, (0.0, -two_omega * np.sin(phi) * 10.0,
                                   two_omega * np.cos(phi) * 10.0), atol=1e-15)


def test_coriolis_is_minus_two_omega_cross_v():
    rng = np.random.default_rng(5)
    phi = rng.uniform(-np.pi / 2, np.pi / 2, 50)
    v = rng.normal(0.0, 100.0, (3, 50))
    omega = EARTH_ROTATION_RAD_S * np.stack([np.zeros(50), np.cos(phi), np.sin(phi)])
    expected = -2.0 * np.cross(omega.T, v.T).T
    np.testing.assert_allclose(np.stack(coriolis_enu(phi, *v)), expected, rtol=1e-12, atol=1e-18)
    # perpendicular to the velocity: does no work
    np.testing.assert_allclose(np.sum(np.stack(coriolis_enu(phi, *v)) * v, axis=0), 0.0, atol=1e-12)
