"""Atmosphere: the U.S. Standard Atmosphere 1976 below 86 km, shifted or from a sounding.

Everything here is a pure function of geometric altitude above mean sea level, vectorised over
numpy arrays of shape (N,) and broadcasting with scalars.

- :func:`us76` is the standard atmosphere itself (seven layers, -5 km to 86 km).
- :func:`speed_of_sound` and :func:`dynamic_viscosity` are the USSA 1976 formulas in temperature.
- :class:`Atmosphere` is what the integrator holds: the standard atmosphere shifted to a site's
  ground temperature and pressure (:meth:`Atmosphere.standard`), or a radiosonde sounding with
  the shifted standard atmosphere above its top (:meth:`Atmosphere.from_sounding`).

Constants are those of *U.S. Standard Atmosphere, 1976* (NOAA-S/T 76-1562, NOAA/NASA/USAF,
Washington D.C., 1976), section 1.2 and Table 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dispersion.errors import ConfigError

__all__ = [
    "EARTH_RADIUS_US76_M",
    "G0_MPS2",
    "GAS_CONSTANT_AIR",
    "GAMMA_AIR",
    "geopotential_from_geometric",
    "geometric_from_geopotential",
    "us76",
    "speed_of_sound",
    "dynamic_viscosity",
    "Atmosphere",
]

# --- USSA 1976 defining constants (section 1.2) ----------------------------------------------
EARTH_RADIUS_US76_M = 6356766.0  # r0, effective Earth radius for geopotential altitude [m]
G0_MPS2 = 9.80665  # g0, standard gravity [m/s^2]
UNIVERSAL_GAS_CONSTANT = 8.31432  # R*, as USSA 1976 defines it (not CODATA) [J/(mol K)]
MOLAR_MASS_AIR = 0.0289644  # M0, sea-level mean molar mass of air [kg/mol]
GAS_CONSTANT_AIR = UNIVERSAL_GAS_CONSTANT / MOLAR_MASS_AIR  # R = 287.05287... [J/(kg K)]
GAMMA_AIR = 1.4  # ratio of specific heats [-]
SUTHERLAND_BETA = 1.458e-6  # [kg/(m s K^0.5)]
SUTHERLAND_S_K = 110.4  # Sutherland's constant [K]
SEA_LEVEL_TEMPERATURE_K = 288.15
SEA_LEVEL_PRESSURE_PA = 101325.0

_GMR = G0_MPS2 * MOLAR_MASS_AIR / UNIVERSAL_GAS_CONSTANT  # hydrostatic constant [K/m]

# Layer bases in geopotential altitude [m] and lapse rates [K/m] (USSA 1976 Table 4). The eighth
# "layer" starts at 86 km geometric (84852.05 m geopotential) and is isothermal: our extension
# above the model's top, see us76 Notes.
_TOP_GEOMETRIC_M = 86000.0
_TOP_GEOPOTENTIAL_M = EARTH_RADIUS_US76_M * _TOP_GEOMETRIC_M / (EARTH_RADIUS_US76_M + _TOP_GEOMETRIC_M)
_H_BASE_M = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, _TOP_GEOPOTENTIAL_M])
_LAPSE_K_PER_M = np.array([-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0, 0.0]) * 1e-3
_ISOTHERMAL = _LAPSE_K_PER_M == 0.0
# g0 M0 / (R* L), the exponent of the gradient-layer pressure law; unused (set 0) where L = 0.
_EXPONENT = np.where(_ISOTHERMAL, 0.0, _GMR / np.where(_ISOTHERMAL, 1.0, _LAPSE_K_PER_M))


def _base_temperatures(sea_level_temperature_k: float) -> np.ndarray:
    """Molecular-scale temperature at each layer base [K], shape (8,)."""
    rise = np.concatenate(([0.0], np.cumsum(_LAPSE_K_PER_M[:-1] * np.diff(_H_BASE_M))))
    return sea_level_temperature_k + rise


def _layer_pressure(dh_m, t_base_k, p_base_pa, lapse_k_per_m, exponent, isothermal):
    """Hydrostatic pressure a height dh_m above a layer base; arrays broadcast elementwise."""
    t_k = t_base_k + lapse_k_per_m * dh_m
    # Both branches are evaluated everywhere; the unused one is made harmless, not skipped.
    ratio = np.where(isothermal, 1.0, t_base_k / np.where(isothermal, 1.0, t_k))
    gradient = p_base_pa * ratio**exponent
    isothermal_p = p_base_pa * np.exp(-_GMR * dh_m / t_base_k)
    return t_k, np.where(isothermal, isothermal_p, gradient)


def _base_pressures(t_base_k: np.ndarray, sea_level_pressure_pa: float) -> np.ndarray:
    """Pressure at each layer base [Pa], shape (8,), integrating up from sea level.

    A loop over the eight layers, run once per profile (at import, or when an Atmosphere is
    built), never per altitude.
    """
    p_base = np.empty_like(t_base_k)
    p_base[0] = sea_level_pressure_pa
    for i in range(1, len(t_base_k)):
        _, p_base[i] = _layer_pressure(
            _H_BASE_M[i] - _H_BASE_M[i - 1], t_base_k[i - 1], p_base[i - 1],
            _LAPSE_K_PER_M[i - 1], _EXPONENT[i - 1], _ISOTHERMAL[i - 1],
        )
    return p_base


_T_BASE_K = _base_temperatures(SEA_LEVEL_TEMPERATURE_K)
_P_BASE_PA = _base_pressures(_T_BASE_K, SEA_LEVEL_PRESSURE_PA)


def geopotential_from_geometric(z_m):
    """Geopotential altitude from geometric altitude.

    Parameters
    ----------
    z_m : array_like, shape (N,) or scalar
        Geometric altitude above mean sea level. [m]

    Returns
    -------
    ndarray, shape (N,)
        Geopotential altitude H = r0 z / (r0 + z). [m]

    Notes
    -----
    r0 = 6356766 m (USSA 1976, eq. 18).
    """
    z_m = np.asarray(z_m, dtype=float)
    return EARTH_RADIUS_US76_M * z_m / (EARTH_RADIUS_US76_M + z_m)


def geometric_from_geopotential(h_m):
    """Geometric altitude from geopotential altitude.

    Parameters
    ----------
    h_m : array_like, shape (N,) or scalar
        Geopotential altitude above mean sea level. [m]

    Returns
    -------
    ndarray, shape (N,)
        Geometric altitude z = r0 H / (r0 - H). [m]

    Notes
    -----
    The inverse of :func:`geopotential_from_geometric`, r0 = 6356766 m (USSA 1976). Used to
    convert radiosonde heights (reported in geopotential metres) to geometric altitude.
    """
    h_m = np.asarray(h_m, dtype=float)
    return EARTH_RADIUS_US76_M * h_m / (EARTH_RADIUS_US76_M - h_m)


def _layered_state(z_m, t_base_k, p_base_pa):
    """(T, p, rho) of a seven-layer profile with the given base temperatures and pressures."""
    h_m = geopotential_from_geometric(z_m)
    layer = np.clip(np.searchsorted(_H_BASE_M, h_m, side="right") - 1, 0, len(_H_BASE_M) - 1)
    t_k, p_pa = _layer_pressure(
        h_m - _H_BASE_M[layer], t_base_k[layer], p_base_pa[layer],
        _LAPSE_K_PER_M[layer], _EXPONENT[layer], _ISOTHERMAL[layer],
    )
    rho = p_pa / (GAS_CONSTANT_AIR * t_k)
    return np.asarray(t_k)[()], np.asarray(p_pa)[()], np.asarray(rho)[()]


def us76(altitude_m):
    """U.S. Standard Atmosphere 1976 at a geometric altitude.

    Parameters
    ----------
    altitude_m : array_like, shape (N,) or scalar
        Geometric altitude above mean sea level, valid -5 km to 86 km (see Notes). [m]

    Returns
    -------
    temperature_k : ndarray, shape (N,)
        Molecular-scale temperature. [K]
    pressure_pa : ndarray, shape (N,)
        Static pressure. [Pa]
    density_kgm3 : ndarray, shape (N,)
        Density p / (R T). [kg/m^3]

    Notes
    -----
    *U.S. Standard Atmosphere, 1976*, NOAA/NASA/USAF, section 1.2: seven layers in geopotential
    altitude H = r0 z / (r0 + z), bases 0, 11, 20, 32, 47, 51, 71 km with lapse rates
    -6.5, 0, +1, +2.8, 0, -2.8, -2.0 K/km; T = T_b + L (H - H_b) and the hydrostatic law
    p = p_b (T_b / T)^(g0 M0 / (R* L)), or p = p_b exp(-g0 M0 (H - H_b) / (R* T_b)) where L = 0.
    Constants: r0 = 6356766 m, g0 = 9.80665 m/s^2, R* = 8.31432 J/(mol K),
    M0 = 0.0289644 kg/mol, R = R*/M0 = 287.05287 J/(kg K), T0 = 288.15 K, p0 = 101325 Pa.
    Base pressures are computed once at import from these constants.

    The temperature returned is the molecular-scale temperature T_M, which equals the kinetic
    temperature below 80 km; from 80 to 86 km the tabulated kinetic temperature is
    T_M M/M0 with M/M0 falling to 0.999579, i.e. up to 0.04 % lower. Pressure and density are
    those of the standard (which uses T_M) at all altitudes.

    Outside the model's range: below -5 km the first layer is extrapolated. Above 86 km the
    atmosphere is continued isothermally at T(86 km) = 186.95 K with hydrostatic pressure, which
    stays within about 10 % of the tabulated density up to 100 km (the real 1976 model is close
    to isothermal from 86 to 91 km and warms above); rockets this tool flies barely reach it.
    """
    return _layered_state(altitude_m, _T_BASE_K, _P_BASE_PA)


def speed_of_sound(temperature_k):
    """Speed of sound in dry air.

    Parameters
    ----------
    temperature_k : array_like, shape (N,) or scalar
        Temperature. [K]

    Returns
    -------
    ndarray, shape (N,)
        sqrt(gamma R T). [m/s]

    Notes
    -----
    USSA 1976 eq. 50, gamma = 1.4, R = R*/M0 = 287.05287 J/(kg K); 340.294 m/s at 288.15 K.
    """
    return np.sqrt(GAMMA_AIR * GAS_CONSTANT_AIR * np.asarray(temperature_k, dtype=float))


def dynamic_viscosity(temperature_k):
    """Dynamic viscosity of air by Sutherland's law.

    Parameters
    ----------
    temperature_k : array_like, shape (N,) or scalar
        Temperature. [K]

    Returns
    -------
    ndarray, shape (N,)
        beta T^1.5 / (T + S). [Pa s]

    Notes
    -----
    USSA 1976 eq. 51: beta = 1.458e-6 kg/(m s K^0.5), S = 110.4 K; 1.7894e-5 Pa s at 288.15 K.
    """
    t_k = np.asarray(temperature_k, dtype=float)
    return SUTHERLAND_BETA * t_k**1.5 / (t_k + SUTHERLAND_S_K)


def _shifted_bases(anchor_altitude_m, anchor_temperature_k, anchor_pressure_pa, what):
    """Layer-base (T, p) of the standard shifted by a constant dT, through a given (z, T, p).

    T(z) = T_std(z) + dT everywhere, and pressure is the hydrostatic solution for that
    temperature profile, scaled (the hydrostatic equation is linear in p) to pass exactly
    through the anchor pressure.
    """
    t_std, _, _ = us76(anchor_altitude_m)
    t_base = _T_BASE_K + (anchor_temperature_k - float(t_std))
    if np.min(t_base) <= 0.0:
        raise ConfigError(
            f"{what}: temperature {anchor_temperature_k!r} K at {anchor_altitude_m!r} m makes the "
            f"shifted standard atmosphere fall below 0 K aloft; expected a realistic temperature"
        )
    p_base = _base_pressures(t_base, SEA_LEVEL_PRESSURE_PA)
    _, p_here, _ = _layered_state(anchor_altitude_m, t_base, p_base)
    return _readonly(t_base), _readonly(p_base * (anchor_pressure_pa / float(p_here)))


def _readonly(values) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


def _check_positive(value, name):
    if value is None:
        return None
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ConfigError(f"Atmosphere: `{name}` must be a positive finite number, got {value!r}")
    return value


@dataclass(frozen=True, eq=False)
class Atmosphere:
    """The atmosphere a flight sees: temperature, pressure and density by altitude MSL.

    Build it with :meth:`standard` or :meth:`from_sounding`; call :meth:`state`.

    Attributes
    ----------
    ground_elevation_m : float
        Pad (ground) elevation above mean sea level. [m]
    ground_temperature_k, ground_pressure_pa : float
        The model's temperature [K] and pressure [Pa] at ``ground_elevation_m``.
    source : str
        ``"us76"`` or the sounding's description, for reports.
    level_altitude_m, level_temperature_k, level_pressure_pa : ndarray, shape (K,)
        Sounding levels (geometric altitude MSL, increasing); empty for a standard atmosphere.
    """

    ground_elevation_m: float
    ground_temperature_k: float
    ground_pressure_pa: float
    source: str = "us76"
    level_altitude_m: np.ndarray = field(default_factory=lambda: _readonly([]), repr=False)
    level_temperature_k: np.ndarray = field(default_factory=lambda: _readonly([]), repr=False)
    level_pressure_pa: np.ndarray = field(default_factory=lambda: _readonly([]), repr=False)
    # Layer bases of the shifted standard used above the sounding's top (or everywhere), and
    # below its bottom; computed in __post_init__.
    _upper: tuple = field(init=False, repr=False)
    _lower: tuple = field(init=False, repr=False)

    def __post_init__(self):
        z = self.level_altitude_m
        if z.size == 0:
            bases = _shifted_bases(self.ground_elevation_m, self.ground_temperature_k,
                                   self.ground_pressure_pa, self.source)
            object.__setattr__(self, "_upper", bases)
            object.__setattr__(self, "_lower", bases)
            return
        if np.any(np.diff(z) <= 0.0):
            raise ConfigError(f"{self.source}: sounding altitudes must be strictly increasing")
        t, p = self.level_temperature_k, self.level_pressure_pa
        object.__setattr__(self, "_upper", _shifted_bases(z[-1], t[-1], p[-1], self.source))
        object.__setattr__(self, "_lower", _shifted_bases(z[0], t[0], p[0], self.source))

    @classmethod
    def standard(cls, ground_elevation_m, ground_temperature_k=None, ground_pressure_pa=None):
        """The 1976 standard atmosphere, optionally shifted to a site's ground conditions.

        Parameters
        ----------
        ground_elevation_m : float
            Ground (pad) elevation above mean sea level. [m]
        ground_temperature_k : float, optional
            Measured ground temperature; default the standard value at that elevation. [K]
        ground_pressure_pa : float, optional
            Measured ground (station, not sea-level-reduced) pressure; default the standard
            value at that elevation. [Pa]

        Returns
        -------
        Atmosphere

        Notes
        -----
        Shift model: the temperature profile keeps the standard's lapse rates and is offset by
        the constant dT = T_ground - T_std(elevation) at all altitudes; pressure is the exact
        hydrostatic solution for that warmer or colder profile (the same layer formulas with
        base temperatures T_b + dT), scaled to equal p_ground at the ground; density follows
        from the ideal gas law. The result is hydrostatic everywhere and reproduces the given
        ground temperature and pressure exactly. With neither given it is the standard itself.
        A temperature given alone leaves the ground pressure at its standard value, i.e. only
        the pressure lapse aloft changes.
        """
        elevation = float(ground_elevation_m)
        if not np.isfinite(elevation):
            raise ConfigError(f"Atmosphere: `ground_elevation_m` must be finite, got {elevation!r}")
        t_std, p_std, _ = us76(elevation)
        t_ground = _check_positive(ground_temperature_k, "ground_temperature_k")
        p_ground = _check_positive(ground_pressure_pa, "ground_pressure_pa")
        shifted = t_ground is not None or p_ground is not None
        return cls(
            ground_elevation_m=elevation,
            ground_temperature_k=float(t_std) if t_ground is None else t_ground,
            ground_pressure_pa=float(p_std) if p_ground is None else p_ground,
            source="us76 (shifted)" if shifted else "us76",
        )

    @classmethod
    def from_sounding(cls, sounding, ground_elevation_m=None):
        """The atmosphere of a radiosonde sounding, with the shifted standard above its top.

        Parameters
        ----------
        sounding : dispersion.wind.Sounding
            Any object with ``height_msl_m`` (geometric, increasing), ``temperature_k`` and
            ``pressure_pa`` arrays of shape (K,), K >= 1; ``source`` or ``title`` names it.
        ground_elevation_m : float, optional
            Pad elevation MSL; default the sounding's lowest level. [m]

        Returns
        -------
        Atmosphere

        Notes
        -----
        Between levels temperature is linear and log-pressure is linear in geometric altitude
        (log-pressure linear is the exact hydrostatic solution for an isothermal slab and
        close for any thin one). Above the top level, and below the bottom one, the standard
        atmosphere shifted (as in :meth:`standard`) to pass through that level's temperature
        and pressure, so the profile is continuous there.
        """
        z = _readonly(sounding.height_msl_m)
        t = _readonly(sounding.temperature_k)
        p = _readonly(sounding.pressure_pa)
        source = str(getattr(sounding, "source", None) or getattr(sounding, "title", None)
                     or "sounding")
        if z.size == 0 or z.shape != t.shape or z.shape != p.shape:
            raise ConfigError(f"{source}: a sounding needs at least one level with height, "
                              f"temperature and pressure, got shapes {z.shape}, {t.shape}, {p.shape}")
        if not (np.all(np.isfinite(z)) and np.all(t > 0.0) and np.all(p > 0.0)):
            raise ConfigError(f"{source}: sounding levels must be finite with T > 0 K and p > 0 Pa")
        elevation = float(z[0]) if ground_elevation_m is None else float(ground_elevation_m)
        upper = _shifted_bases(z[-1], t[-1], p[-1], source)
        lower = _shifted_bases(z[0], t[0], p[0], source)
        t_ground, p_ground, _ = _profile_state(elevation, upper, lower, z, t, p)
        return cls(elevation, float(t_ground), float(p_ground), source, z, t, p)

    def state(self, altitude_msl_m):
        """Temperature, pressure and density at a geometric altitude above mean sea level.

        Parameters
        ----------
        altitude_msl_m : array_like, shape (N,) or scalar
            Geometric altitude above mean sea level. [m]

        Returns
        -------
        temperature_k : ndarray, shape (N,)
            [K]
        pressure_pa : ndarray, shape (N,)
            [Pa]
        density_kgm3 : ndarray, shape (N,)
            [kg/m^3]

        Notes
        -----
        See :meth:`standard` and :meth:`from_sounding` for the model; ideal gas with
        R = 287.05287 J/(kg K) (USSA 1976).
        """
        return _profile_state(altitude_msl_m, self._upper, self._lower, self.level_altitude_m,
                              self.level_temperature_k, self.level_pressure_pa)


def _profile_state(altitude_msl_m, upper, lower, levels_m, levels_t_k, levels_p_pa):
    """(T, p, rho): sounding levels interpolated, shifted standards above and below them."""
    z = np.asarray(altitude_msl_m, dtype=float)
    t, p, rho = _layered_state(z, *upper)
    if levels_m.size == 0:
        return t, p, rho
    t_low, p_low, _ = _layered_state(z, *lower)
    t_mid = np.interp(z, levels_m, levels_t_k)
    p_mid = np.exp(np.interp(z, levels_m, np.log(levels_p_pa)))
    below, above = z < levels_m[0], z > levels_m[-1]
    t = np.where(below, t_low, np.where(above, t, t_mid))
    p = np.where(below, p_low, np.where(above, p, p_mid))
    rho = p / (GAS_CONSTANT_AIR * t)
    return t[()], p[()], rho[()]
