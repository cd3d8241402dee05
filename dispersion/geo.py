"""WGS84 geodetic <-> local East-North-Up (ENU) coordinates near the pad.

The run works in a flat ENU frame at the pad (east, north in metres, up = height above the pad);
maps, KML and GeoJSON need WGS84 latitude/longitude. The conversions here are exact (through
Earth-centred Earth-fixed coordinates), not a flat-Earth approximation, so they hold for any
distance a sounding rocket can reach.

Notes
-----
WGS84 ellipsoid: a = 6378137 m, f = 1 / 298.257223563 (NIMA TR8350.2, 3rd ed., 2000).
Geodetic latitude from ECEF: Bowring's method (Bowring, "The accuracy of geodetic latitude and
height equations", Survey Review 28, 1985), iterated three times; for points within a few hundred
km of the surface the error is far below 1 mm (checked by round trip in tests/test_geo.py).
Heights are ellipsoidal, not above the geoid: only height *differences* near the pad matter here.
"""

import numpy as np

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
WGS84_EP2 = WGS84_E2 / (1.0 - WGS84_E2)  # second eccentricity squared

__all__ = [
    "geodetic_to_ecef",
    "ecef_to_geodetic",
    "enu_to_geodetic",
    "geodetic_to_enu",
    "WGS84_A",
    "WGS84_F",
    "EARTH_MEAN_RADIUS_KM",
    "great_circle_km",
]


def geodetic_to_ecef(lat_deg, lon_deg, h_m):
    """Geodetic WGS84 coordinates to ECEF.

    Parameters
    ----------
    lat_deg, lon_deg : array_like, broadcastable
        Geodetic latitude and longitude. [deg]
    h_m : array_like
        Height above the ellipsoid. [m]

    Returns
    -------
    x, y, z : ndarray
        Earth-centred Earth-fixed coordinates. [m]
    """
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    h = np.asarray(h_m, dtype=float)
    sin_lat = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sin_lat**2)  # prime vertical radius
    x = (n + h) * np.cos(lat) * np.cos(lon)
    y = (n + h) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * sin_lat
    return x, y, z


def ecef_to_geodetic(x, y, z):
    """ECEF to geodetic WGS84 coordinates (Bowring's method, three iterations).

    Parameters
    ----------
    x, y, z : array_like, broadcastable
        Earth-centred Earth-fixed coordinates. [m]

    Returns
    -------
    lat_deg, lon_deg, h_m : ndarray
        Geodetic latitude, longitude [deg] and height above the ellipsoid [m].
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    # Parametric (reduced) latitude as the starting point, then Bowring's update.
    beta = np.arctan2(z, (1.0 - WGS84_F) * p)
    for _ in range(3):
        sb, cb = np.sin(beta), np.cos(beta)
        lat = np.arctan2(z + WGS84_EP2 * WGS84_B * sb**3, p - WGS84_E2 * WGS84_A * cb**3)
        beta = np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat))
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    # Height formula valid at all latitudes, poles included (no division by cos(lat)).
    h = p * cos_lat + z * sin_lat - WGS84_A * np.sqrt(1.0 - WGS84_E2 * sin_lat**2)
    return np.degrees(lat), np.degrees(lon), h


def _enu_basis(lat0_deg, lon0_deg):
    lat0 = np.radians(float(lat0_deg))
    lon0 = np.radians(float(lon0_deg))
    sl, cl = np.sin(lat0), np.cos(lat0)
    so, co = np.sin(lon0), np.cos(lon0)
    east = np.array([-so, co, 0.0])
    north = np.array([-sl * co, -sl * so, cl])
    up = np.array([cl * co, cl * so, sl])
    return east, north, up


def enu_to_geodetic(east_m, north_m, up_m, lat0_deg, lon0_deg, h0_m):
    """Local ENU coordinates about a reference point to geodetic WGS84.

    Parameters
    ----------
    east_m, north_m, up_m : array_like, broadcastable, e.g. shape (N,)
        Position east, north and up of the reference point, along the local tangent-plane axes
        (up along the ellipsoid normal at the reference point). [m]
    lat0_deg, lon0_deg : float
        Geodetic latitude and longitude of the reference point (the pad). [deg]
    h0_m : float
        Ellipsoidal height of the reference point. [m]

    Returns
    -------
    lat_deg, lon_deg, h_m : ndarray
        Geodetic latitude, longitude [deg] and ellipsoidal height [m] of each point.

    Notes
    -----
    Exact (no small-distance approximation). A landing point on flat ground at pad elevation is
    ``up_m = 0``: it lies in the tangent plane, so its ellipsoidal height rises slightly with
    distance (about d^2 / (2 R), 0.2 m at 1.6 km) while its latitude and longitude are those of the
    point directly below it on the tangent plane.
    """
    e_hat, n_hat, u_hat = _enu_basis(lat0_deg, lon0_deg)
    x0, y0, z0 = geodetic_to_ecef(lat0_deg, lon0_deg, h0_m)
    e = np.asarray(east_m, dtype=float)
    n = np.asarray(north_m, dtype=float)
    u = np.asarray(up_m, dtype=float)
    x = x0 + e * e_hat[0] + n * n_hat[0] + u * u_hat[0]
    y = y0 + e * e_hat[1] + n * n_hat[1] + u * u_hat[1]
    z = z0 + e * e_hat[2] + n * n_hat[2] + u * u_hat[2]
    return ecef_to_geodetic(x, y, z)


def geodetic_to_enu(lat_deg, lon_deg, h_m, lat0_deg, lon0_deg, h0_m):
    """Geodetic WGS84 coordinates to local ENU about a reference point (inverse of
    :func:`enu_to_geodetic`).

    Parameters
    ----------
    lat_deg, lon_deg : array_like, broadcastable
        Geodetic latitude and longitude of the points. [deg]
    h_m : array_like
        Ellipsoidal height of the points. [m]
    lat0_deg, lon0_deg, h0_m : float
        The reference point (the pad). [deg, deg, m]

    Returns
    -------
    east_m, north_m, up_m : ndarray
        Position along the local tangent-plane axes at the reference point. [m]
    """
    e_hat, n_hat, u_hat = _enu_basis(lat0_deg, lon0_deg)
    x0, y0, z0 = geodetic_to_ecef(lat0_deg, lon0_deg, h0_m)
    x, y, z = geodetic_to_ecef(lat_deg, lon_deg, h_m)
    dx, dy, dz = x - x0, y - y0, z - z0
    east = dx * e_hat[0] + dy * e_hat[1] + dz * e_hat[2]
    north = dx * n_hat[0] + dy * n_hat[1] + dz * n_hat[2]
    up = dx * u_hat[0] + dy * u_hat[1] + dz * u_hat[2]
    return east, north, up


#: Mean Earth radius R1 = (2a + b) / 3 of GRS 80 (Moritz, "Geodetic Reference System 1980",
#: Bull. Geodesique 54, 1980) [km]. The sphere's great-circle distance is within 0.5 % of the
#: ellipsoid's, plenty for a warning.
EARTH_MEAN_RADIUS_KM = 6371.0088


def great_circle_km(lat1_deg, lon1_deg, lat2_deg, lon2_deg):
    """Great-circle distance on the mean-radius sphere, by the haversine formula.

    Parameters
    ----------
    lat1_deg, lon1_deg, lat2_deg, lon2_deg : array_like, shape (N,) or scalar
        Latitudes (north positive) and longitudes (east positive). [deg]

    Returns
    -------
    ndarray, shape (N,)
        Distance. [km]

    Notes
    -----
    d = 2 R asin sqrt(sin^2(dphi/2) + cos phi1 cos phi2 sin^2(dlambda/2)) (Sinnott, "Virtues of
    the haversine", Sky and Telescope 68, 1984, p. 159), R = :data:`EARTH_MEAN_RADIUS_KM`.
    """
    p1, p2 = np.radians(lat1_deg), np.radians(lat2_deg)
    dp, dl = p2 - p1, np.radians(np.asarray(lon2_deg, float) - np.asarray(lon1_deg, float))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return (2.0 * EARTH_MEAN_RADIUS_KM * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0))))[()]
