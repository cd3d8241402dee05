"""ENU <-> WGS84 conversions (dispersion.geo)."""

import numpy as np
import pytest
from scipy.integrate import quad

from dispersion import geo

LAT0, LON0, H0 = 38.398, 33.711, 919.0  # Hisar range, Aksaray


def meridian_arc_m(lat_deg):
    """Meridian arc length from the equator, Helmert's series in the third flattening n
    (truncated at n^4: error well below 1 mm on Earth)."""
    n = geo.WGS84_F / (2.0 - geo.WGS84_F)
    phi = np.radians(lat_deg)
    return geo.WGS84_A / (1.0 + n) * (
        (1.0 + n**2 / 4.0 + n**4 / 64.0) * phi
        - 1.5 * (n - n**3 / 8.0) * np.sin(2 * phi)
        + 15.0 / 16.0 * (n**2 - n**4 / 4.0) * np.sin(4 * phi)
        - 35.0 / 48.0 * n**3 * np.sin(6 * phi)
        + 315.0 / 512.0 * n**4 * np.sin(8 * phi)
    )


def test_meridian_series_matches_integral():
    # The reference formula itself, checked against direct integration of the meridian radius.
    e2 = geo.WGS84_E2

    def radius(phi):
        return geo.WGS84_A * (1 - e2) / (1 - e2 * np.sin(phi) ** 2) ** 1.5

    arc, _ = quad(radius, np.radians(37.5), np.radians(38.5), epsabs=1e-9)
    assert meridian_arc_m(38.5) - meridian_arc_m(37.5) == pytest.approx(arc, abs=1e-4)
    assert 110_900 < arc < 111_100  # ~110.99 km per degree at 38 N


def test_round_trip_50_km():
    rng = np.random.default_rng(1)
    east = rng.uniform(-50e3, 50e3, 2000)
    north = rng.uniform(-50e3, 50e3, 2000)
    up = rng.uniform(-1e3, 30e3, 2000)
    lat, lon, h = geo.enu_to_geodetic(east, north, up, LAT0, LON0, H0)
    e2, n2, u2 = geo.geodetic_to_enu(lat, lon, h, LAT0, LON0, H0)
    np.testing.assert_allclose(e2, east, rtol=0, atol=1e-4)
    np.testing.assert_allclose(n2, north, rtol=0, atol=1e-4)
    np.testing.assert_allclose(u2, up, rtol=0, atol=1e-4)


def test_ecef_round_trip_high_latitudes_and_heights():
    lat = np.array([-89.9, -45.0, 0.0, 38.398, 60.0, 89.99])
    lon = np.array([-179.0, -30.0, 0.0, 33.711, 120.0, 10.0])
    h = np.array([0.0, 5000.0, -100.0, 919.0, 100e3, 3000.0])
    lat2, lon2, h2 = geo.ecef_to_geodetic(*geo.geodetic_to_ecef(lat, lon, h))
    # 1e-9 deg of latitude is 0.1 mm
    np.testing.assert_allclose(lat2, lat, atol=1e-9)
    np.testing.assert_allclose(lon2, lon, atol=1e-9)
    np.testing.assert_allclose(h2, h, atol=1e-4)


def test_pad_maps_to_origin():
    lat, lon, h = geo.enu_to_geodetic(0.0, 0.0, 0.0, LAT0, LON0, H0)
    assert lat == pytest.approx(LAT0, abs=1e-12)
    assert lon == pytest.approx(LON0, abs=1e-12)
    assert h == pytest.approx(H0, abs=1e-6)


def test_north_offset_is_meridian_arc():
    # A point 0.01 deg north at pad height: its tangent-plane north component equals the meridian
    # arc to ~s^3 / (6 R^2) = 5e-9 m, so 1 mm is a loose bound set by nothing but float noise.
    # (On the ellipsoid, h = 0: at height h the arc grows by (M + h) / M.)
    e, n, u = geo.geodetic_to_enu(LAT0 + 0.01, LON0, 0.0, LAT0, LON0, 0.0)
    arc = meridian_arc_m(LAT0 + 0.01) - meridian_arc_m(LAT0)
    assert n == pytest.approx(arc, abs=1e-3)
    assert e == pytest.approx(0.0, abs=1e-6)
    assert u < 0  # the ellipsoid curves away below the tangent plane


def test_one_degree_of_latitude_at_38n():
    # Over 1 deg (111 km) the chord is shorter than the arc by ~ s^3 / (24 R^2) = 1.4 m.
    e, n, u = geo.geodetic_to_enu(38.5, LON0, 0.0, 37.5, LON0, 0.0)
    chord = np.sqrt(e**2 + n**2 + u**2)
    arc = meridian_arc_m(38.5) - meridian_arc_m(37.5)
    # Published degree lengths: 110.852 km at 30 N, 111.132 km at 45 N; 38 N lies between.
    assert 110_852 < arc < 111_132
    sag = arc**3 / (24 * 6.36e6**2)
    assert arc - chord == pytest.approx(sag, rel=0.05)


def test_landing_on_flat_ground_keeps_lat_lon_of_tangent_point():
    # up = 0: the flight engine's landing points. 1 km east is ~0.01144 deg of longitude at 38.4 N.
    lat, lon, h = geo.enu_to_geodetic(np.array([1000.0]), np.array([0.0]), 0.0, LAT0, LON0, H0)
    n_radius = geo.WGS84_A / np.sqrt(1 - geo.WGS84_E2 * np.sin(np.radians(LAT0)) ** 2)
    # radius of the parallel through the pad, at the pad's ellipsoidal height
    dlon = np.degrees(1000.0 / ((n_radius + H0) * np.cos(np.radians(LAT0))))
    assert lon[0] - LON0 == pytest.approx(dlon, rel=1e-6)
    assert h[0] - H0 == pytest.approx(1000.0**2 / (2 * 6.37e6), rel=0.01)
    assert lat.shape == (1,)
