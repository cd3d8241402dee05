"""Gravity and Earth rotation: WGS84 normal gravity with height, Coriolis in local ENU.

Pure functions of latitude and height, vectorised over numpy arrays of shape (N,) and
broadcasting with scalars. Angles in radians.

Source: NIMA TR8350.2, *Department of Defense World Geodetic System 1984*, 3rd edition
(2000): Table 3.1 (defining parameters), Table 3.3 (derived constants), eq. 4-1 (Somigliana)
and eq. 4-3 (normal gravity above the ellipsoid, second-order Taylor series in height).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "WGS84_A_M",
    "WGS84_F",
    "EARTH_ROTATION_RAD_S",
    "normal_gravity",
    "coriolis_enu",
]

WGS84_A_M = 6378137.0  # semi-major axis a [m]
WGS84_F = 1.0 / 298.257223563  # flattening f [-]
EARTH_ROTATION_RAD_S = 7.292115e-5  # omega, angular velocity of the Earth [rad/s]
WGS84_GAMMA_E = 9.7803253359  # normal gravity at the equator [m/s^2]
WGS84_GAMMA_P = 9.8321849378  # normal gravity at the poles [m/s^2]
WGS84_K = 0.00193185265241  # Somigliana constant k = (b gamma_p) / (a gamma_e) - 1 [-]
WGS84_E2 = 0.00669437999013  # first eccentricity squared e^2 [-]
WGS84_M = 0.00344978650684  # m = omega^2 a^2 b / (GM) [-]


def normal_gravity(latitude_rad, height_m):
    """WGS84 normal gravity at a geodetic latitude and height above the ellipsoid.

    Parameters
    ----------
    latitude_rad : array_like, shape (N,) or scalar
        Geodetic latitude. [rad]
    height_m : array_like, shape (N,) or scalar
        Height above the ellipsoid (the pad's elevation plus altitude AGL is close enough:
        the geoid undulation changes g by about 3e-6 m/s^2 per 10 m). [m]

    Returns
    -------
    ndarray, shape (N,)
        Magnitude of normal gravity, directed along the ellipsoid normal (down). [m/s^2]

    Notes
    -----
    Somigliana's closed form on the ellipsoid (TR8350.2 eq. 4-1),
    gamma_0 = gamma_e (1 + k sin^2 phi) / sqrt(1 - e^2 sin^2 phi), with gamma_e = 9.7803253359,
    gamma_p = 9.8321849378 m/s^2, k = 0.00193185265241, e^2 = 0.00669437999013; then the
    second-order free-air correction (eq. 4-3),
    gamma_h = gamma_0 [1 - 2/a (1 + f + m - 2 f sin^2 phi) h + 3 h^2 / a^2],
    a = 6378137 m, f = 1/298.257223563, m = 0.00344978650684. Normal gravity includes the
    centrifugal acceleration of the rotating Earth, so the integrator adds only Coriolis
    (:func:`coriolis_enu`). The free-air gradient is about -3.086e-6 s^-2 at mid-latitudes.
    """
    sin2 = np.sin(np.asarray(latitude_rad, dtype=float)) ** 2
    h_m = np.asarray(height_m, dtype=float)
    gamma_0 = WGS84_GAMMA_E * (1.0 + WGS84_K * sin2) / np.sqrt(1.0 - WGS84_E2 * sin2)
    first_order = 2.0 / WGS84_A_M * (1.0 + WGS84_F + WGS84_M - 2.0 * WGS84_F * sin2) * h_m
    return gamma_0 * (1.0 - first_order + 3.0 * h_m**2 / WGS84_A_M**2)


def coriolis_enu(latitude_rad, v_east, v_north, v_up):
    """Coriolis acceleration -2 Omega x v in the local East-North-Up frame.

    Parameters
    ----------
    latitude_rad : array_like, shape (N,) or scalar
        Geodetic latitude of the pad. [rad]
    v_east, v_north, v_up : array_like, shape (N,) or scalar
        Velocity relative to the rotating Earth, ENU components. [m/s]

    Returns
    -------
    a_east, a_north, a_up : ndarray, shape (N,)
        Coriolis acceleration components. [m/s^2]

    Notes
    -----
    Omega_ENU = omega (0, cos phi, sin phi) with omega = 7.292115e-5 rad/s (TR8350.2
    Table 3.1), so -2 Omega x v =
    2 omega (v_n sin phi - v_u cos phi, -v_e sin phi, v_e cos phi).
    The frame is the pad's flat ENU (the same phi for the whole flight), adequate for
    ranges of tens of kilometres.
    """
    phi = np.asarray(latitude_rad, dtype=float)
    two_omega = 2.0 * EARTH_ROTATION_RAD_S
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)
    v_east = np.asarray(v_east, dtype=float)
    a_east = two_omega * (np.asarray(v_north, dtype=float) * sin_phi
                          - np.asarray(v_up, dtype=float) * cos_phi)
    a_north = -two_omega * v_east * sin_phi
    a_up = two_omega * v_east * cos_phi
    return a_east, a_north, a_up
