"""Zero-lift drag: the Fleeman component build-up and user drag tables.

Two drag models serve the integrator through one call, ``model.cd(mach, reynolds_per_m,
powered)``:

- :class:`FleemanDrag`, the semi-empirical build-up of Fleeman, *Tactical Missile Design*
  (2nd ed., AIAA 2006, ch. 2) used by the seed thesis (section 2.3, appendix A.10): body skin
  friction, base drag (powered or coasting), body wave drag, fin skin friction and fin wave drag,
  in SI, with the friction written in Reynolds number and the wave terms blended smoothly through
  the transonic region;
- :class:`TableDrag`, a user's ``mach,cd`` table (power-off, optional power-on), e.g. exported
  from OpenRocket or RASAero II, read by :func:`load_drag_table`.

Every coefficient is referenced to ``S_ref = pi d^2 / 4``. Inputs are SI and radians; arrays
broadcast and are never mutated.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Protocol

import numpy as np

from dispersion.arrays import clip
from dispersion.errors import ConfigError

GAMMA = 1.4
"""Ratio of specific heats of air. [-]"""

# U.S. Standard Atmosphere 1976, sea level, and the exact English-unit conversions.
_P0_PA = 101325.0
_RHO0_KG_M3 = 1.225
_MU0_PA_S = 1.7894e-5
_A0_M_S = 340.294
FT_M = 0.3048
"""One foot. [m]"""
PSF_PA = 47.880259
"""One pound-force per square foot. [Pa]"""

FLEEMAN_K = PSF_PA * FT_M * _RHO0_KG_M3 * _A0_M_S / (0.5 * GAMMA * _P0_PA * _MU0_PA_S)
"""Fleeman's friction group at sea level: ``M / (q l) = FLEEMAN_K / Re_l`` (q in lbf/ft^2,
l in ft, Re_l = rho a M l / mu). About 4793.36 [ft/lbf].

With ``q = 0.5 gamma p M^2`` and ``Re_l = rho a M l / mu``::

    M / (q_psf l_ft) = (PSF_PA FT_M) M / (q_Pa l_m)
                     = (PSF_PA FT_M) / (0.5 gamma p M l_m)
                     = (PSF_PA FT_M) rho a / (0.5 gamma p mu) / Re_l

evaluated with the 1976 standard sea-level p, rho, a, mu."""

_BODY_FRICTION_COEF = 0.053 * FLEEMAN_K**0.2
"""0.053 K^0.2 = 0.2887: Fleeman's body fit equals ``Cf S_wet / S_ref`` with the turbulent
flat-plate law ``Cf = 0.074 Re^-0.2`` and ``S_wet / S_ref = 4 l / d`` (4 x 0.074 = 0.296)."""

_FIN_FRICTION_COEF = 0.0133 * FLEEMAN_K**0.2
"""0.0133 K^0.2 = 0.0724, i.e. the same turbulent flat-plate law 0.074 Re^-0.2."""

REYNOLDS_PER_M_MIN = 1.0e3
"""Floor on the unit Reynolds number rho V / mu in the friction terms. [1/m]

Only a guard: the friction coefficient grows like Re^-0.2 without bound as the speed goes to
zero (rocket at rest on the rail), and ``0 * inf`` would make the drag force NaN. The floor
acts below about 0.015 m/s at sea level, where the drag force is nil anyway."""

_BLEND_LOW = 0.8
_BLEND_HIGH = 1.2


# ---------------------------------------------------------------------------------------------
# Geometry


@dataclass(frozen=True)
class FleemanGeometry:
    """The external shape the Fleeman build-up needs. SI lengths [m], angles [rad].

    Parameters
    ----------
    diameter_m : float
        Body diameter; the reference area is ``pi d^2 / 4``. [m]
    length_m : float
        Body length, nose tip to base. [m]
    nose_length_m : float
        Nose cone length. [m]
    nozzle_exit_diameter_m : float
        Nozzle exit diameter (powered base drag). [m]
    fin_count : int
        Number of fin panels; ``fin_count / 2`` wings (a wing is a pair of opposite panels). [-]
    fin_root_chord_m, fin_tip_chord_m : float
        Panel root and tip chords. [m]
    fin_span_m : float
        Span of ONE panel, root to tip. [m]
    fin_sweep_rad : float
        Leading-edge sweep angle Lambda_LE. [rad]
    fin_thickness_m : float
        Panel thickness (flat plate: also the thickness at the mean aerodynamic chord). [m]
    fin_le_half_angle_rad : float
        Section wedge half-angle at the leading edge, delta_LE. [rad]

    Raises
    ------
    ConfigError
        If a value is not finite or outside its physical range.
    """

    diameter_m: float
    length_m: float
    nose_length_m: float
    nozzle_exit_diameter_m: float
    fin_count: int
    fin_root_chord_m: float
    fin_tip_chord_m: float
    fin_span_m: float
    fin_sweep_rad: float
    fin_thickness_m: float
    fin_le_half_angle_rad: float

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> ConfigError:
            return ConfigError(
                f"FleemanGeometry: `{name}` must be {expected}, got {getattr(self, name)!r}"
            )

        for name in (
            "diameter_m", "length_m", "nose_length_m", "nozzle_exit_diameter_m",
            "fin_root_chord_m", "fin_tip_chord_m", "fin_span_m", "fin_sweep_rad",
            "fin_thickness_m", "fin_le_half_angle_rad",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise bad(name, "a number")
            if not math.isfinite(value):
                raise bad(name, "finite")
        for name in ("diameter_m", "length_m", "nose_length_m"):
            if getattr(self, name) <= 0.0:
                raise bad(name, "positive")
        if self.nose_length_m > self.length_m:
            raise bad("nose_length_m", f"at most length_m = {self.length_m!r}")
        if not 0.0 <= self.nozzle_exit_diameter_m <= self.diameter_m:
            raise bad("nozzle_exit_diameter_m", f"in [0, diameter_m = {self.diameter_m!r}]")
        count = self.fin_count
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise bad("fin_count", "a non-negative integer")
        if count > 0:
            for name in ("fin_root_chord_m", "fin_span_m"):
                if getattr(self, name) <= 0.0:
                    raise bad(name, "positive when there are fins")
            for name in ("fin_tip_chord_m", "fin_thickness_m"):
                if getattr(self, name) < 0.0:
                    raise bad(name, "non-negative")
            if not 0.0 <= self.fin_sweep_rad < 0.5 * math.pi:
                raise bad("fin_sweep_rad", "in [0, pi/2) radians")
            if not 0.0 <= self.fin_le_half_angle_rad < 0.5 * math.pi:
                raise bad("fin_le_half_angle_rad", "in [0, pi/2) radians")

    @cached_property
    def reference_area_m2(self) -> float:
        """S_ref = pi d^2 / 4. [m^2]"""
        return 0.25 * math.pi * self.diameter_m**2

    @cached_property
    def nozzle_exit_area_m2(self) -> float:
        """A_e = pi d_e^2 / 4. [m^2]"""
        return 0.25 * math.pi * self.nozzle_exit_diameter_m**2

    @cached_property
    def wing_count(self) -> float:
        """n_w = fin_count / 2, the number of wings (pairs of opposite panels). [-]"""
        return 0.5 * self.fin_count

    @cached_property
    def wing_area_m2(self) -> float:
        """S_w, exposed planform area of one wing = 2 x one trapezoidal panel. [m^2]"""
        return (self.fin_root_chord_m + self.fin_tip_chord_m) * self.fin_span_m

    @cached_property
    def wing_span_m(self) -> float:
        """b = 2 x panel span. [m]"""
        return 2.0 * self.fin_span_m

    @cached_property
    def mean_aerodynamic_chord_m(self) -> float:
        """c_mac = 2/3 (c_r + c_t - c_r c_t / (c_r + c_t)) of the trapezoid. [m]"""
        cr, ct = self.fin_root_chord_m, self.fin_tip_chord_m
        if cr + ct == 0.0:
            return 0.0
        return 2.0 / 3.0 * (cr + ct - cr * ct / (cr + ct))

    @cached_property
    def thickness_at_mac_m(self) -> float:
        """t_mac: the panel thickness (flat plate). [m]"""
        return self.fin_thickness_m


# ---------------------------------------------------------------------------------------------
# The five Fleeman terms


def transonic_weight(x):
    """C1 smoothstep from 0 at x = 0.8 to 1 at x = 1.2.

    Parameters
    ----------
    x : array_like, shape (N,)
        Mach number (body) or leading-edge normal Mach number (fins). [-]

    Returns
    -------
    ndarray, shape (N,)
        ``s^2 (3 - 2 s)`` with ``s = clip((x - 0.8) / 0.4, 0, 1)``. [-]

    Notes
    -----
    Our choice, not Fleeman's: his wave terms jump on at Mach 1. We multiply the supersonic
    formula, evaluated at ``max(x, 1)``, by this weight, so the wave drag is zero for x <= 0.8,
    exactly Fleeman's for x >= 1.2, and continuous with a continuous slope in between.
    """
    s = np.clip((np.asarray(x, dtype=float) - _BLEND_LOW) / (_BLEND_HIGH - _BLEND_LOW), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _unit_reynolds_factor(reynolds_per_m):
    # (rho V / mu)^-0.2; times length^-0.2 it is Re_length^-0.2 (one power for both terms).
    return np.maximum(np.asarray(reynolds_per_m, dtype=float), REYNOLDS_PER_M_MIN) ** -0.2


def _body_friction_coef(geometry: FleemanGeometry) -> float:
    return _BODY_FRICTION_COEF * geometry.length_m / geometry.diameter_m


def _fin_friction_coef(geometry: FleemanGeometry) -> float:
    return (
        _FIN_FRICTION_COEF * geometry.wing_count * 2.0 * geometry.wing_area_m2
        / geometry.reference_area_m2
    )


def body_friction_cd(reynolds_per_m, geometry: FleemanGeometry):
    """Body skin-friction drag coefficient, Fleeman's fit in Reynolds-number form.

    Parameters
    ----------
    reynolds_per_m : array_like, shape (N,)
        Unit Reynolds number rho V / mu; multiplied by the body length here. [1/m]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        ``0.053 (l/d) (K / Re_l)^0.2`` with ``Re_l = reynolds_per_m * l``. [-]

    Notes
    -----
    Fleeman (2006) ch. 2 publishes ``0.053 (l/d) [M / (q l)]^0.2`` with q in lbf/ft^2 and l in
    ft. At sea level ``M / (q l) = K / Re_l`` with ``K = FLEEMAN_K`` = 4793.36 ft/lbf (derived
    from the 1976 standard atmosphere, 1 ft = 0.3048 m, 1 lbf/ft^2 = 47.880259 Pa), and
    ``0.053 K^0.2 = 0.289``, which is the turbulent flat-plate law ``0.074 Re^-0.2`` over the
    wetted area ``4 l / d S_ref``. The Reynolds form follows the viscosity at altitude; the
    published form (:func:`body_friction_cd_published`) silently assumes sea-level viscosity.
    Unit Reynolds numbers below ``REYNOLDS_PER_M_MIN`` are raised to it.
    """
    coef = _body_friction_coef(geometry) * geometry.length_m**-0.2
    return coef * _unit_reynolds_factor(reynolds_per_m)


def fin_friction_cd(reynolds_per_m, geometry: FleemanGeometry):
    """Fin skin-friction drag coefficient, Fleeman's fit in Reynolds-number form.

    Parameters
    ----------
    reynolds_per_m : array_like, shape (N,)
        Unit Reynolds number rho V / mu; multiplied by the mean aerodynamic chord here. [1/m]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        ``n_w 0.0133 (K / Re_c)^0.2 (2 S_w / S_ref)``, ``Re_c = reynolds_per_m * c_mac``. [-]

    Notes
    -----
    Fleeman (2006) ch. 2: ``n_w [0.0133 (M / (q c_mac))^0.2] (2 S_w / S_ref)`` in English
    units; see :func:`body_friction_cd` for K. ``0.0133 K^0.2 = 0.0724``, the turbulent
    flat-plate ``0.074 Re^-0.2``; ``2 S_w`` is the wetted area (both sides) of one wing.
    """
    reynolds_per_m = np.asarray(reynolds_per_m, dtype=float)
    if geometry.fin_count == 0:
        return np.zeros_like(reynolds_per_m)
    coef = _fin_friction_coef(geometry) * geometry.mean_aerodynamic_chord_m**-0.2
    return coef * _unit_reynolds_factor(reynolds_per_m)


def body_friction_cd_published(mach, dynamic_pressure_pa, geometry: FleemanGeometry):
    """Body skin friction exactly as published: ``0.053 (l/d) [M / (q l)]^0.2``, English units.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Mach number. [-]
    dynamic_pressure_pa : array_like, shape (N,)
        Dynamic pressure q; converted to lbf/ft^2 inside. [Pa]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        Drag coefficient. Infinite at M = 0. [-]

    Notes
    -----
    Reference only (Fleeman 2006, ch. 2): the simulator uses :func:`body_friction_cd`. q is
    converted with 1 lbf/ft^2 = 47.880259 Pa and l with 1 ft = 0.3048 m.
    """
    q_psf = np.asarray(dynamic_pressure_pa, dtype=float) / PSF_PA
    l_ft = geometry.length_m / FT_M
    with np.errstate(divide="ignore", invalid="ignore"):
        group = np.asarray(mach, dtype=float) / (q_psf * l_ft)
    return 0.053 * (geometry.length_m / geometry.diameter_m) * group**0.2


def fin_friction_cd_published(mach, dynamic_pressure_pa, geometry: FleemanGeometry):
    """Fin skin friction exactly as published: ``n_w 0.0133 [M/(q c_mac)]^0.2 (2 S_w/S_ref)``.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Mach number. [-]
    dynamic_pressure_pa : array_like, shape (N,)
        Dynamic pressure q; converted to lbf/ft^2 inside. [Pa]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        Drag coefficient. Infinite at M = 0. [-]

    Notes
    -----
    Reference only (Fleeman 2006, ch. 2), English units inside (see
    :func:`body_friction_cd_published`); the simulator uses :func:`fin_friction_cd`.
    """
    q_psf = np.asarray(dynamic_pressure_pa, dtype=float) / PSF_PA
    c_ft = geometry.mean_aerodynamic_chord_m / FT_M
    with np.errstate(divide="ignore", invalid="ignore"):
        group = np.asarray(mach, dtype=float) / (q_psf * c_ft)
    area_ratio = 2.0 * geometry.wing_area_m2 / geometry.reference_area_m2
    return geometry.wing_count * 0.0133 * group**0.2 * area_ratio


def _base(mach, powered, powered_factor: float):
    mach = np.asarray(mach, dtype=float)
    coasting = np.where(mach < 1.0, 0.12 + 0.13 * mach * mach, 0.25 / np.maximum(mach, 1.0))
    return np.where(powered, coasting * powered_factor, coasting)


def base_cd(mach, geometry: FleemanGeometry, powered):
    """Base drag coefficient, coasting or powered.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Mach number. [-]
    geometry : FleemanGeometry
    powered : array_like of bool, shape (N,)
        True while the motor thrusts; broadcast with ``mach``.

    Returns
    -------
    ndarray, shape (N,)
        Coasting ``0.12 + 0.13 M^2`` (M < 1) or ``0.25 / M`` (M >= 1); powered, that times
        ``(1 - A_e / S_ref)``. [-]

    Notes
    -----
    Fleeman (2006) ch. 2; thesis eqs. (2.8)-(2.11). Continuous at M = 1 (both give 0.25).
    """
    factor = 1.0 - geometry.nozzle_exit_area_m2 / geometry.reference_area_m2
    return _base(mach, powered, factor)


def _body_wave_coef(geometry: FleemanGeometry) -> float:
    return math.atan(0.5 / (geometry.nose_length_m / geometry.diameter_m)) ** 1.69


def _body_wave(mach, coef: float):
    mach = np.asarray(mach, dtype=float)
    if not np.any(mach > _BLEND_LOW):
        return np.zeros_like(mach)
    m = np.maximum(mach, 1.0)
    return transonic_weight(mach) * coef * (1.586 + 1.834 / (m * m))


def body_wave_cd(mach, geometry: FleemanGeometry):
    """Body (nose) wave drag coefficient, blended through the transonic region.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Mach number. [-]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        ``w(M) (1.586 + 1.834 / m^2) [atan(0.5 / (l_N / d))]^1.69`` with ``m = max(M, 1)`` and
        ``w`` the :func:`transonic_weight`: 0 for M <= 0.8, Fleeman's value for M >= 1.2. [-]

    Notes
    -----
    Fleeman (2006) ch. 2; thesis eq. (2.12). The arctangent is in radians.
    """
    return _body_wave(mach, _body_wave_coef(geometry))


def _fin_wave_coef(geometry: FleemanGeometry) -> float:
    if geometry.fin_count == 0:
        return 0.0
    return (
        geometry.wing_count
        * math.sin(geometry.fin_le_half_angle_rad) ** 2
        * math.cos(geometry.fin_sweep_rad)
        * geometry.thickness_at_mac_m
        * geometry.wing_span_m
        / geometry.reference_area_m2
    )


def _fin_wave(mach, cos_sweep: float, coef: float):
    mach_le = np.asarray(mach, dtype=float) * cos_sweep
    if not (coef and np.any(mach_le > _BLEND_LOW)):
        return np.zeros_like(mach_le)
    m2 = np.maximum(mach_le, 1.0) ** 2
    g = GAMMA
    # Rayleigh pitot ratio p0'/p (stagnation pressure behind a normal shock over static):
    # a^(gamma/(gamma-1)) b^(1/(gamma-1)); with gamma = 1.4 the exponents are 3.5 and 2.5,
    # written with sqrt, which is several times faster than general powers.
    a = 0.5 * (g + 1.0) * m2
    b = (g + 1.0) / (2.0 * g * m2 - (g - 1.0))
    pitot = a * a * a * np.sqrt(a) * b * b * np.sqrt(b)
    return transonic_weight(mach_le) * coef * (2.0 / (g * m2)) * (pitot - 1.0)


def fin_wave_cd(mach, geometry: FleemanGeometry):
    """Fin (wing) leading-edge wave drag coefficient, blended through the transonic region.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Free-stream Mach number; the leading-edge normal Mach is ``M cos(Lambda_LE)``. [-]
    geometry : FleemanGeometry

    Returns
    -------
    ndarray, shape (N,)
        ``w(M_LE) n_w [2/(gamma m^2)] {[((gamma+1) m^2/2)^(gamma/(gamma-1))
        ((gamma+1)/(2 gamma m^2 - (gamma-1)))^(1/(gamma-1))] - 1} sin^2(delta_LE)
        cos(Lambda_LE) t_mac b / S_ref`` with ``m = max(M_LE, 1)``: zero for M_LE <= 0.8,
        Fleeman's value for M_LE >= 1.2. [-]

    Notes
    -----
    Fleeman (2006) ch. 2; thesis eqs. (2.13)-(2.14), with angles in radians (the thesis code
    converts with ``*180/pi``, a bug). gamma = 1.4, b = two panel spans, t_mac = thickness.
    """
    return _fin_wave(mach, math.cos(geometry.fin_sweep_rad), _fin_wave_coef(geometry))


def fleeman_cd(mach, reynolds, geometry: FleemanGeometry, powered):
    """Total zero-lift drag coefficient: the sum of the five Fleeman terms.

    Parameters
    ----------
    mach : array_like, shape (N,)
        Mach number. [-]
    reynolds : array_like, shape (N,)
        Unit Reynolds number rho V / mu, the same array serving the body (times l) and the
        fins (times c_mac). [1/m]
    geometry : FleemanGeometry
    powered : array_like of bool, shape (N,)
        True while thrusting; broadcast with ``mach``.

    Returns
    -------
    ndarray, shape (N,)
        Drag coefficient referenced to S_ref = pi d^2 / 4. [-]

    Notes
    -----
    Fleeman, *Tactical Missile Design*, 2nd ed. (AIAA 2006), ch. 2; seed thesis section 2.3.
    See the term functions for the conversions and the transonic blend.
    """
    return FleemanDrag(geometry).cd(mach, reynolds, powered)


# ---------------------------------------------------------------------------------------------
# Drag models for the integrator


class DragModel(Protocol):
    """What the integrator calls: ``cd(mach, reynolds_per_m, powered) -> ndarray``."""

    def cd(self, mach, reynolds_per_m, powered) -> np.ndarray:
        """Drag coefficient, shape (N,): mach [-], reynolds_per_m [1/m], powered (bool)."""
        ...


@dataclass(frozen=True)
class FleemanDrag:
    """The Fleeman build-up for one geometry, its constants computed once.

    Parameters
    ----------
    geometry : FleemanGeometry
    """

    geometry: FleemanGeometry
    _friction_coef: float = field(init=False, repr=False, compare=False)
    _base_factor: float = field(init=False, repr=False, compare=False)
    _body_wave_coef: float = field(init=False, repr=False, compare=False)
    _cos_sweep: float = field(init=False, repr=False, compare=False)
    _fin_wave_coef: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        g = self.geometry
        friction = _body_friction_coef(g) * g.length_m**-0.2
        if g.fin_count > 0:
            friction += _fin_friction_coef(g) * g.mean_aerodynamic_chord_m**-0.2
        setattr_ = object.__setattr__
        setattr_(self, "_friction_coef", friction)
        setattr_(self, "_base_factor", 1.0 - g.nozzle_exit_area_m2 / g.reference_area_m2)
        setattr_(self, "_body_wave_coef", _body_wave_coef(g))
        setattr_(self, "_cos_sweep", math.cos(g.fin_sweep_rad))
        setattr_(self, "_fin_wave_coef", _fin_wave_coef(g))

    def cd(self, mach, reynolds_per_m, powered) -> np.ndarray:
        """Total drag coefficient, shape (N,).

        Parameters
        ----------
        mach : array_like, shape (N,)
            Mach number. [-]
        reynolds_per_m : array_like, shape (N,)
            Unit Reynolds number rho V / mu. [1/m]
        powered : array_like of bool, shape (N,)
            True while thrusting.

        Returns
        -------
        ndarray, shape (N,)
            Drag coefficient referenced to S_ref. [-]
        """
        mach = np.asarray(mach, dtype=float)
        total = _base(mach, powered, self._base_factor)
        total = total + self._friction_coef * _unit_reynolds_factor(reynolds_per_m)
        if np.any(mach > _BLEND_LOW):
            total = total + _body_wave(mach, self._body_wave_coef)
            total = total + _fin_wave(mach, self._cos_sweep, self._fin_wave_coef)
        return total


@dataclass(frozen=True, eq=False)
class DragTable:
    """A zero-lift drag coefficient tabulated against Mach number.

    Parameters
    ----------
    mach : ndarray, shape (K,)
        Mach numbers, strictly increasing, K >= 2. [-]
    cd : ndarray, shape (K,)
        Drag coefficients, non-negative. [-]
    source : Path or str
        Where the table came from (for messages).

    Raises
    ------
    ConfigError
        If the arrays are not 1-D, of equal length >= 2, finite, with Mach strictly increasing
        and Cd >= 0.
    """

    mach: np.ndarray
    cd_values: np.ndarray
    source: Path | str = "<table>"
    _cells: tuple | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        mach = np.array(self.mach, dtype=float)
        cd = np.array(self.cd_values, dtype=float)
        where = f"{self.source}"
        if mach.ndim != 1 or cd.shape != mach.shape or mach.size < 2:
            raise ConfigError(
                f"{where}: a drag table needs two 1-D arrays of the same length >= 2, "
                f"got shapes {mach.shape} and {cd.shape}"
            )
        if not (np.all(np.isfinite(mach)) and np.all(np.isfinite(cd))):
            raise ConfigError(f"{where}: drag table values must be finite")
        if np.any(np.diff(mach) <= 0.0):
            i = int(np.argmax(np.diff(mach) <= 0.0))
            raise ConfigError(
                f"{where}: Mach must be strictly increasing, got {mach[i + 1]!r} "
                f"after {mach[i]!r} (row {i + 2})"
            )
        if np.any(cd < 0.0):
            raise ConfigError(f"{where}: Cd must be non-negative, got {cd.min()!r}")
        mach.flags.writeable = False
        cd.flags.writeable = False
        object.__setattr__(self, "mach", mach)
        object.__setattr__(self, "cd_values", cd)
        # Segment lookup without a binary search: a uniform grid of cells half the narrowest
        # segment wide, each knowing the segment its left edge lies in; a query is then in that
        # segment or the next. Same values as np.interp, about 4x faster on 1e4 rockets.
        cell = 0.5 * float(np.min(np.diff(mach)))
        cells = int(np.ceil((mach[-1] - mach[0]) / cell)) + 1
        if cells <= 1_000_000:
            edges = mach[0] + np.arange(cells) * cell
            seg = np.clip(np.searchsorted(mach, edges, side="right") - 1, 0, mach.size - 2)
            object.__setattr__(self, "_cells", (1.0 / cell, seg, np.diff(cd) / np.diff(mach)))
        else:  # pathologically fine table: fall back to the binary search
            object.__setattr__(self, "_cells", None)

    def cd(self, mach) -> np.ndarray:
        """Linear interpolation in Mach; constant (end value) outside the table.

        Parameters
        ----------
        mach : array_like, shape (N,)
            Mach number. [-]

        Returns
        -------
        ndarray, shape (N,)
            Drag coefficient. [-]
        """
        if self._cells is None:
            return np.interp(mach, self.mach, self.cd_values)
        inv_cell, seg_of_cell, slope = self._cells
        knots = self.mach
        x = clip(mach, knots[0], knots[-1])
        # fmax: a NaN Mach (a rocket gone non-finite) must index the table, and stay NaN
        cell = np.minimum(np.fmax((x - knots[0]) * inv_cell, 0.0), seg_of_cell.size - 1)
        s = seg_of_cell.take(cell.astype(np.intp))
        s = np.minimum(s + (x >= knots.take(s + 1)), knots.size - 2)
        return self.cd_values.take(s) + slope.take(s) * (x - knots.take(s))


@dataclass(frozen=True)
class TableDrag:
    """Tabulated drag: the power-on table while thrusting, else the power-off one.

    Parameters
    ----------
    power_off : DragTable
    power_on : DragTable or None
        When None, the power-off table is used throughout.

    Notes
    -----
    The Reynolds number is ignored: tables are functions of Mach only.
    """

    power_off: DragTable
    power_on: DragTable | None = None

    def cd(self, mach, reynolds_per_m=None, powered=False) -> np.ndarray:
        """Drag coefficient, shape (N,). mach [-]; reynolds_per_m ignored; powered (bool)."""
        if self.power_on is None:
            return self.power_off.cd(mach)
        powered = np.asarray(powered)
        if not powered.any():
            return self.power_off.cd(mach)
        if powered.all():
            return np.broadcast_to(self.power_on.cd(mach), np.shape(mach)).copy()
        return np.where(powered, self.power_on.cd(mach), self.power_off.cd(mach))


# ---------------------------------------------------------------------------------------------
# Loading tables

_RASAERO_MACH = ("mach", "mach number")
_RASAERO_COLUMNS = {
    "power_off": ("cd power-off", "CD Power-Off"),
    "power_on": ("cd power-on", "CD Power-On"),
}
_MAX_SHOWN = 60


def _shown(text: str) -> str:
    text = text if len(text) <= _MAX_SHOWN else text[:_MAX_SHOWN] + "..."
    return repr(text)


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [cell.strip() for cell in line.split(delimiter)]


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def load_drag_table(path, column: str | None = None) -> DragTable:
    """Read a drag table file.

    Accepted forms:

    - two columns ``mach,cd``, with or without one header line; comma, semicolon or whitespace
      separated; numbers as Python ``float`` reads them (``01.05`` is 1.05);
    - a RASAero II aero export, read by column name: ``Mach`` (or ``Mach Number``), ``Alpha``
      (only rows with Alpha == 0 are kept), ``CD Power-Off`` and ``CD Power-On``.

    Blank lines are skipped; a UTF-8 byte-order mark is accepted.

    Parameters
    ----------
    path : str or Path
        The file.
    column : {'power_off', 'power_on'} or None
        Which RASAero column to read (default 'power_off'). A two-column table is read as it is.

    Returns
    -------
    DragTable
        With ``source`` = ``path``. Its ``cd`` holds the end values outside the Mach range.

    Raises
    ------
    ConfigError
        One line naming the file and the line (1-based in the file): missing or unreadable
        file, not UTF-8, missing columns, wrong number of cells, non-numeric or non-finite cells,
        negative Mach or Cd, fewer than two rows, or Mach not strictly increasing (a repeated
        Mach included).
    """
    path = Path(path)
    if column is None:
        column = "power_off"
    if column not in _RASAERO_COLUMNS:
        raise ConfigError(
            f"{path}: drag table column must be 'power_off' or 'power_on', got {column!r}"
        )
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise ConfigError(f"{path}: drag table file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read drag table: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: drag table is not UTF-8 text (byte {exc.start}); expected a CSV of numbers"
        ) from None

    lines = [(n, raw.rstrip("\r").strip()) for n, raw in enumerate(text.split("\n"), start=1)]
    lines = [(n, line) for n, line in lines if line]
    if not lines:
        raise ConfigError(f"{path}: drag table is empty; expected rows of mach,cd")

    first_no, first = lines[0]
    delimiter = ";" if ";" in first else "," if "," in first else None
    head = _split(first, delimiter)

    mach_col, cd_col, alpha_col = 0, 1, None
    width = 2
    rows = lines
    # A header names its columns; a first line of non-numbers without letters (e.g. decimal
    # commas, `0,1;0,5`) is a bad data line, reported as such below.
    if not all(_is_number(cell) for cell in head) and any(re.search("[A-Za-z]", c) for c in head):
        rows = lines[1:]
        names = [re.sub(r"\s+", " ", cell).lower() for cell in head]
        width = len(names)
        if width != 2:
            mach_col = next((names.index(n) for n in _RASAERO_MACH if n in names), None)
            wanted, wanted_label = _RASAERO_COLUMNS[column]
            missing = [
                label
                for label, ok in (
                    ("Mach", mach_col is not None),
                    ("Alpha", "alpha" in names),
                    (wanted_label, wanted in names),
                )
                if not ok
            ]
            if missing:
                raise ConfigError(
                    f"{path}: line {first_no}: header {_shown(first)} lacks column(s) "
                    f"{', '.join(missing)}; expected `mach,cd` or a RASAero II export with "
                    f"Mach, Alpha, CD Power-Off, CD Power-On"
                )
            alpha_col = names.index("alpha")
            cd_col = names.index(wanted)

    mach_values: list[float] = []
    cd_values: list[float] = []
    line_numbers: list[int] = []
    mach_texts: list[str] = []
    for n, line in rows:
        cells = _split(line, delimiter)
        if len(cells) != width:
            raise ConfigError(
                f"{path}: line {n}: found {len(cells)} cell(s) in {_shown(line)}, "
                f"expected {width}"
            )
        values = {}
        for name, col in (("Mach", mach_col), ("Cd", cd_col), ("Alpha", alpha_col)):
            if col is None:
                continue
            try:
                value = float(cells[col])
            except ValueError:
                raise ConfigError(
                    f"{path}: line {n}: {name} {_shown(cells[col])} is not a number"
                ) from None
            if not math.isfinite(value):
                raise ConfigError(
                    f"{path}: line {n}: {name} {_shown(cells[col])} is not a finite number"
                )
            values[name] = value
        if alpha_col is not None and values["Alpha"] != 0.0:
            continue
        if values["Mach"] < 0.0:
            raise ConfigError(
                f"{path}: line {n}: Mach {cells[mach_col]} is negative; expected >= 0"
            )
        if values["Cd"] < 0.0:
            raise ConfigError(f"{path}: line {n}: Cd {cells[cd_col]} is negative; expected >= 0")
        if mach_values and values["Mach"] <= mach_values[-1]:
            raise ConfigError(
                f"{path}: Mach {cells[mach_col]} at line {n} is not greater than "
                f"{mach_texts[-1]} at line {line_numbers[-1]}; Mach must be strictly increasing"
                + (" (repeated Mach)" if values["Mach"] == mach_values[-1] else "")
            )
        mach_values.append(values["Mach"])
        cd_values.append(values["Cd"])
        line_numbers.append(n)
        mach_texts.append(cells[mach_col])

    if len(mach_values) < 2:
        what = "rows with Alpha = 0" if alpha_col is not None else "data rows"
        raise ConfigError(
            f"{path}: found {len(mach_values)} {what}, expected at least 2 (mach,cd)"
        )
    return DragTable(np.array(mach_values), np.array(cd_values), path)


# ---------------------------------------------------------------------------------------------
# Normal-force slope and centre of pressure: the Barrowman method
#
# For the pitch/yaw attitude model: the normal force ``q A_ref CN_alpha(M) sin(alpha)`` acts at
# the centre of pressure. Components (nose, boat tail or flare, fins) are computed separately
# and summed by moments about the nose tip. Positions are measured from the nose tip, positive
# aft. Sources: Barrowman & Barrowman, "The theoretical prediction of the center of pressure",
# NARAM-8 R&D report (1966, Estes TIR-33); Barrowman, "The practical calculation of the
# aerodynamic characteristics of slender finned vehicles" (M.Sc. thesis, Catholic University
# of America, 1967); Niskanen, "Development of an open source model rocket simulation
# software" (M.Sc. thesis, Helsinki University of Technology, 2009) = the OpenRocket technical
# documentation, ch. 3 and appendix A, with its transonic choices as OpenRocket implements them
# (``FinSetCalc.java``).

BARROWMAN_NOSE_SHAPES = ("haack", "ogive", "conical", "parabolic", "elliptical")
"""Nose shapes :class:`BarrowmanGeometry` knows (the config's ``NOSE_SHAPES``)."""

FIN_CNA_SUBSONIC_MACH = 0.9
"""Upper end of the subsonic (Prandtl-Glauert) fin normal-force slope. [-]"""
FIN_CNA_SUPERSONIC_MACH = 1.5
"""Lower end of the supersonic (linear Busemann) fin normal-force slope. [-]"""
FIN_CP_SUBSONIC_MACH = 0.5
"""Up to this Mach the fin CP is at the quarter mean aerodynamic chord. [-]"""
FIN_CP_SUPERSONIC_MACH = 2.0
"""From this Mach the fin CP follows Fleeman's supersonic fit. [-]"""

_FIN_FIN_INTERFERENCE = {5: 0.948, 6: 0.913, 7: 0.854, 8: 0.810}
_FIN_FIN_INTERFERENCE_MANY = 0.750
# Fleeman's supersonic fin CP fit (X/c = (b - 0.67)/(2b - 1), b = AR beta) places the CP
# ahead of the quarter chord for b < 0.84 and is singular at b = 0.5; below this b we hold it.
_FIN_CP_MIN_AR_BETA = 0.84
_FLUSH_M = 1e-9


@dataclass(frozen=True)
class BarrowmanGeometry:
    """The external shape the Barrowman method needs. SI lengths [m], angles [rad].

    All positions are measured from the nose tip, positive towards the base.

    Parameters
    ----------
    diameter_m : float
        Body diameter, also the reference: ``A_ref = pi d^2 / 4``; the nose base and the fin
        body share it. [m]
    length_m : float
        Nose tip to base. [m]
    nose_shape : {'haack', 'ogive', 'conical', 'parabolic', 'elliptical'}
        'ogive' is the tangent ogive, 'parabolic' the full (tangent) parabola
        ``r = R (x/L) (2 - x/L)``, 'haack' the Haack series with parameter ``haack_c``
        (0: von Karman / LD-Haack, 1/3: LV-Haack), 'elliptical' the half ellipsoid.
    nose_length_m : float
        Nose length. [m]
    haack_c : float
        Haack series parameter C in [0, 2/3] (only for 'haack'). [-]
    fin_count : int
        Number of fin panels, 0 or at least 3, equally spaced. [-]
    fin_root_chord_m, fin_tip_chord_m : float
        Panel root and tip chords (trapezoidal panel, tip parallel to the body). [m]
    fin_span_m : float
        Span of ONE panel, from the body surface to the tip. [m]
    fin_sweep_rad : float
        Leading-edge sweep angle, in [0, pi/2). [rad]
    fin_position_m : float
        Leading edge of the root chord. NaN (default): the root trailing edge is flush with
        the base, or with the fore end of the tail if there is one. [m]
    tail_fore_diameter_m, tail_aft_diameter_m : float
        Diameters of a conical boat tail (aft < fore) or flare (aft > fore). The fore diameter
        defaults (NaN) to ``diameter_m``. [m]
    tail_length_m : float
        Tail length; 0 (default) means no tail. [m]
    tail_position_m : float
        Fore end of the tail. NaN (default): the tail ends at the base. [m]

    Raises
    ------
    ConfigError
        (a ValueError) naming the field: a value not finite or out of range, a nose longer
        than the body, fins on the nose, past the base or on the tail, a tail past the base or
        overlapping the nose, a fin count of 1 or 2 (whose normal force depends on roll), or a
        finless body whose normal-force slope is not positive.
    """

    diameter_m: float
    length_m: float
    nose_shape: str
    nose_length_m: float
    haack_c: float = 0.0
    fin_count: int = 0
    fin_root_chord_m: float = 0.0
    fin_tip_chord_m: float = 0.0
    fin_span_m: float = 0.0
    fin_sweep_rad: float = 0.0
    fin_position_m: float = math.nan
    tail_fore_diameter_m: float = math.nan
    tail_aft_diameter_m: float = math.nan
    tail_length_m: float = 0.0
    tail_position_m: float = math.nan

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> ConfigError:
            return ConfigError(
                f"BarrowmanGeometry: `{name}` must be {expected}, got {getattr(self, name)!r}"
            )

        if self.nose_shape not in BARROWMAN_NOSE_SHAPES:
            raise bad("nose_shape", f"one of {', '.join(BARROWMAN_NOSE_SHAPES)}")
        optional = ("fin_position_m", "tail_fore_diameter_m", "tail_aft_diameter_m",
                    "tail_position_m")
        for name in (
            "diameter_m", "length_m", "nose_length_m", "haack_c", "fin_root_chord_m",
            "fin_tip_chord_m", "fin_span_m", "fin_sweep_rad", "tail_length_m", *optional,
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise bad(name, "a number")
            if not (math.isfinite(value) or (name in optional and math.isnan(value))):
                raise bad(name, "finite")
        for name in ("diameter_m", "length_m", "nose_length_m"):
            if getattr(self, name) <= 0.0:
                raise bad(name, "positive")
        if self.nose_length_m > self.length_m:
            raise bad("nose_length_m", f"at most length_m = {self.length_m!r}")
        if not 0.0 <= self.haack_c <= 2.0 / 3.0:
            raise bad("haack_c", "in [0, 2/3]")

        if self.tail_length_m < 0.0:
            raise bad("tail_length_m", "non-negative")
        if self.has_tail:
            if not self.tail_fore_m > 0.0:
                raise bad("tail_fore_diameter_m", "positive")
            if not self.tail_aft_diameter_m >= 0.0:
                raise bad("tail_aft_diameter_m", "a non-negative number when there is a tail")
            if self.tail_start_m < self.nose_length_m - _FLUSH_M:
                raise bad("tail_position_m", f"at least nose_length_m = {self.nose_length_m!r}")
            if self.tail_start_m + self.tail_length_m > self.length_m + _FLUSH_M:
                raise bad("tail_position_m",
                          f"at most length_m - tail_length_m = "
                          f"{self.length_m - self.tail_length_m!r} (tail past the base)")

        count = self.fin_count
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise bad("fin_count", "a non-negative integer")
        if count in (1, 2):
            raise bad("fin_count", "0 or at least 3 (the slope of 1 or 2 fins depends on roll)")
        if count > 0:
            for name in ("fin_root_chord_m", "fin_span_m"):
                if getattr(self, name) <= 0.0:
                    raise bad(name, "positive when there are fins")
            if self.fin_tip_chord_m < 0.0:
                raise bad("fin_tip_chord_m", "non-negative")
            if not 0.0 <= self.fin_sweep_rad < 0.5 * math.pi:
                raise bad("fin_sweep_rad", "in [0, pi/2) radians")
            if self.fin_leading_edge_m < self.nose_length_m - _FLUSH_M:
                raise bad("fin_position_m",
                          f"at least nose_length_m = {self.nose_length_m!r} (fins on the nose)")
            aft_limit = self.tail_start_m if self.has_tail else self.length_m
            where = "the fore end of the tail" if self.has_tail else "the base"
            if self.fin_leading_edge_m + self.fin_root_chord_m > aft_limit + _FLUSH_M:
                raise bad("fin_position_m",
                          f"at most {aft_limit - self.fin_root_chord_m!r} (root chord past "
                          f"{where} at {aft_limit!r})")
        elif 2.0 + _tail_cn_alpha(self) <= 0.0:
            raise bad("tail_aft_diameter_m",
                      "such that a finless body keeps a positive normal-force slope")

    @property
    def has_tail(self) -> bool:
        """True if the body ends in a boat tail or flare (``tail_length_m > 0``)."""
        return self.tail_length_m > 0.0

    @property
    def tail_fore_m(self) -> float:
        """Fore diameter of the tail (``diameter_m`` unless given). [m]"""
        d = self.tail_fore_diameter_m
        return self.diameter_m if math.isnan(d) else d

    @property
    def tail_start_m(self) -> float:
        """Fore end of the tail from the nose tip (default: tail ends at the base). [m]"""
        x = self.tail_position_m
        return self.length_m - self.tail_length_m if math.isnan(x) else x

    @property
    def fin_leading_edge_m(self) -> float:
        """Root leading edge from the nose tip (default: root trailing edge flush aft). [m]"""
        if not math.isnan(self.fin_position_m):
            return self.fin_position_m
        aft = self.tail_start_m if self.has_tail else self.length_m
        return aft - self.fin_root_chord_m

    @property
    def reference_area_m2(self) -> float:
        """A_ref = pi d^2 / 4. [m^2]"""
        return 0.25 * math.pi * self.diameter_m**2

    @property
    def fin_area_m2(self) -> float:
        """A_fin, planform area of ONE panel, s (c_r + c_t) / 2. [m^2]"""
        return 0.5 * self.fin_span_m * (self.fin_root_chord_m + self.fin_tip_chord_m)

    @property
    def fin_aspect_ratio(self) -> float:
        """AR = 2 s^2 / A_fin (two panels make one wing). [-]"""
        return 2.0 * self.fin_span_m**2 / self.fin_area_m2

    @property
    def fin_tip_offset_m(self) -> float:
        """x_t, axial distance from the root leading edge to the tip leading edge. [m]"""
        return self.fin_span_m * math.tan(self.fin_sweep_rad)

    @property
    def fin_midchord_sweep_rad(self) -> float:
        """Gamma_c, sweep of the line joining the root and tip mid-chords. [rad]"""
        cr, ct, s = self.fin_root_chord_m, self.fin_tip_chord_m, self.fin_span_m
        return math.atan((self.fin_tip_offset_m + 0.5 * ct - 0.5 * cr) / s)

    @property
    def fin_mac_m(self) -> float:
        """Mean aerodynamic chord, 2/3 (c_r + c_t - c_r c_t / (c_r + c_t)). [m]"""
        cr, ct = self.fin_root_chord_m, self.fin_tip_chord_m
        return 2.0 / 3.0 * (cr + ct - cr * ct / (cr + ct))

    @property
    def fin_mac_leading_edge_m(self) -> float:
        """Leading edge of the MAC aft of the root leading edge, x_t (c_r + 2 c_t) /
        (3 (c_r + c_t)). [m]"""
        cr, ct = self.fin_root_chord_m, self.fin_tip_chord_m
        return self.fin_tip_offset_m * (cr + 2.0 * ct) / (3.0 * (cr + ct))

    @cached_property
    def _fin_constants(self) -> dict:
        return _compute_fin_constants(self)


def nose_cp_fraction(shape: str, fineness: float, haack_c: float = 0.0) -> float:
    """Centre of pressure of a nose cone as a fraction of its length, X_N / L.

    Parameters
    ----------
    shape : {'haack', 'ogive', 'conical', 'parabolic', 'elliptical'}
        As :class:`BarrowmanGeometry`.
    fineness : float
        L / d, nose length over base diameter; only the tangent ogive depends on it. [-]
    haack_c : float
        Haack parameter C. [-]

    Returns
    -------
    float
        ``X_N / L = 1 - V / (A_base L)``. [-]

    Notes
    -----
    Barrowman's volume formula at small alpha (Niskanen 2009, eq. 3.27):
    ``X = (l A(l) - V) / (A(l) - A(0))``, with A(0) = 0 for a pointed nose. Volumes in closed
    form: cone V/(A L) = 1/3 (X = 2/3 L); half ellipsoid 2/3 (X = 1/3 L); full tangent
    parabola ``r = R t (2 - t)``, t = x/L: integral of (2t - t^2)^2 = 8/15 (X = 7/15 L =
    0.4667 L); Haack series ``r^2 = R^2/pi (theta - sin(2 theta)/2 + C sin^3 theta)``,
    ``x = L (1 - cos theta)/2``: V/(A L) = (1 + 3C/8)/2 (X = (1/2 - 3C/16) L: 0.5 L von
    Karman, 0.4375 L LV-Haack); tangent ogive of radius rho = (R^2 + L^2)/(2R):
    ``V = pi (L rho^2 - L^3/3 - (rho - R) rho^2 asin(L/rho))``, which tends to 8/15 (X = 0.467
    L, Barrowman's 0.466 L) for slender noses. Barrowman's "parabola, 0.5 L" (TIR-33) is the
    paraboloid ``r ~ sqrt(x)``, not the tangent parabola.
    """
    if shape == "conical":
        return 2.0 / 3.0
    if shape == "elliptical":
        return 1.0 / 3.0
    if shape == "parabolic":
        return 7.0 / 15.0
    if shape == "haack":
        return 0.5 - 3.0 * haack_c / 16.0
    if shape == "ogive":
        r, length = 0.5 / fineness, 1.0  # in units of the nose length
        rho = (r * r + length * length) / (2.0 * r)
        volume = math.pi * (length * rho**2 - length**3 / 3.0
                            - (rho - r) * rho**2 * math.asin(length / rho))
        return 1.0 - volume / (math.pi * r * r * length)
    raise ValueError(f"nose_cp_fraction: unknown nose shape {shape!r}")


def nose_normal_force(geometry: BarrowmanGeometry) -> tuple[float, float]:
    """Normal-force slope and centre of pressure of the nose cone (constant in Mach).

    Parameters
    ----------
    geometry : BarrowmanGeometry

    Returns
    -------
    cn_alpha : float
        ``2 (d_base / d)^2 = 2``, referenced to A_ref. [1/rad]
    cp_m : float
        From the nose tip, :func:`nose_cp_fraction` times the nose length. [m]

    Notes
    -----
    Barrowman (1967), slender-body theory: ``CN_alpha = 2 (A(l) - A(0)) / A_ref``
    (Niskanen 2009, eq. 3.18), independent of the shape; the base diameter is the body's.
    OpenRocket holds body components' CN_alpha and CP at their subsonic values at all Mach
    numbers (Niskanen 2009, sec. 3.2.1); so do we. The Galejs body-lift term is quadratic in
    alpha and has no slope at alpha = 0.
    """
    fraction = nose_cp_fraction(geometry.nose_shape, geometry.nose_length_m / geometry.diameter_m,
                                geometry.haack_c)
    return 2.0, fraction * geometry.nose_length_m


def _tail_cn_alpha(geometry: BarrowmanGeometry) -> float:
    if not geometry.has_tail:
        return 0.0
    d = geometry.diameter_m
    return 2.0 * ((geometry.tail_aft_diameter_m / d) ** 2 - (geometry.tail_fore_m / d) ** 2)


def tail_normal_force(geometry: BarrowmanGeometry) -> tuple[float, float]:
    """Normal-force slope and centre of pressure of the conical boat tail or flare.

    Parameters
    ----------
    geometry : BarrowmanGeometry

    Returns
    -------
    cn_alpha : float
        ``2 ((d_aft/d)^2 - (d_fore/d)^2)``: negative for a boat tail, positive for a flare,
        0 without a tail. [1/rad]
    cp_m : float
        From the nose tip, ``x_T + l (r0 + 2 r1) / (3 (r0 + r1))`` with r0, r1 the fore and
        aft radii (see Notes); ``length_m`` without a tail (its weight is nil). [m]

    Notes
    -----
    Barrowman (1967); Niskanen (2009) eqs. 3.18 and 3.27. The frustum's volume
    ``pi l (r0^2 + r0 r1 + r1^2)/3`` in ``X = (l A1 - V)/(A1 - A0)`` gives
    ``X = l (r0 + 2 r1) / (3 (r0 + r1))`` aft of its fore end, which is Barrowman's
    ``l/3 [1 + (1 - d_F/d_R)/(1 - (d_F/d_R)^2)]`` (TIR-33). Constant in Mach, as OpenRocket.
    """
    if not geometry.has_tail:
        return 0.0, geometry.length_m
    r0, r1 = geometry.tail_fore_m, geometry.tail_aft_diameter_m
    length = geometry.tail_length_m
    return _tail_cn_alpha(geometry), geometry.tail_start_m + length * (r0 + 2.0 * r1) / (
        3.0 * (r0 + r1)
    )


def fin_interference_factor(geometry: BarrowmanGeometry) -> float:
    """Fin-body interference K_T(B) = 1 + r_t / (s + r_t). [-]

    Notes
    -----
    Barrowman & Barrowman (1966, TIR-33); Niskanen (2009) eq. 3.60; r_t = d / 2, the body
    radius at the fins, s the panel span. The lift the fins induce on the body is neglected.
    """
    r = 0.5 * geometry.diameter_m
    return 1.0 + r / (geometry.fin_span_m + r)


def fin_count_factor(fin_count: int) -> float:
    """Slope of N equally spaced fins over that of one panel, with fin-fin interference. [-]

    Returns
    -------
    float
        ``N/2`` for N = 3, 4; times 0.948, 0.913, 0.854, 0.810 for N = 5..8 and 0.75 above
        (0 for N = 0).

    Notes
    -----
    Niskanen (2009) sec. 3.2.2, eqs. 3.58-3.59: the sum of ``sin^2`` of the N dihedral angles
    is N/2 for N >= 3 at any roll angle; the reductions for 5-8 fins interpolate
    MIL-HDBK-762's 6- and 8-fin values (1.37 and 1.62 times four fins).
    """
    if fin_count == 0:
        return 0.0
    factor = _FIN_FIN_INTERFERENCE.get(fin_count, 1.0 if fin_count <= 4
                                       else _FIN_FIN_INTERFERENCE_MANY)
    return 0.5 * fin_count * factor


def _compute_fin_constants(g: BarrowmanGeometry) -> dict:
    s, area, ref = g.fin_span_m, g.fin_area_m2, g.reference_area_m2
    cos_gc = math.cos(g.fin_midchord_sweep_rad)
    sub_coef = 2.0 * math.pi * s * s / ref
    x2 = (s * s / (area * cos_gc)) ** 2
    sup_coef = area / ref

    # Transonic: the quartic OpenRocket fits between M1 = 0.9 and M2 = 1.5, in u = M - M1:
    # p(0) and p'(0) the subsonic value and slope at M1, p''(0) = 0, p(h) and p'(h) the
    # supersonic ones at M2.
    m1, m2 = FIN_CNA_SUBSONIC_MACH, FIN_CNA_SUPERSONIC_MACH
    h = m2 - m1
    sq = math.sqrt(1.0 + (1.0 - m1 * m1) * x2)
    a0 = sub_coef / (1.0 + sq)
    a1 = sub_coef * m1 * x2 / (sq * (1.0 + sq) ** 2)
    b2 = m2 * m2 - 1.0
    r1 = sup_coef * 2.0 / math.sqrt(b2) - a0 - a1 * h
    r2 = -sup_coef * 2.0 * m2 / b2**1.5 - a1
    a4 = (r2 - 3.0 * r1 / h) / h**3
    a3 = (r1 - a4 * h**4) / h**3

    # Fin CP along the MAC: 1/4 up to M 0.5, Fleeman's f(M) from M 2, and between them the
    # quintic with p(0.5) = 1/4, p'(0.5) = 0, p(2) = f(2), p'(2) = f'(2), p''(2) = p'''(2) = 0;
    # in v = 2 - M it is f(2) - f'(2) v + c4 v^4 + c5 v^5.
    ar = g.fin_aspect_ratio
    beta2 = math.sqrt(FIN_CP_SUPERSONIC_MACH**2 - 1.0)
    b = ar * beta2
    if b > _FIN_CP_MIN_AR_BETA:
        f2 = (b - 0.67) / (2.0 * b - 1.0)
        df2 = 0.34 * ar * FIN_CP_SUPERSONIC_MACH / (beta2 * (2.0 * b - 1.0) ** 2)
    else:
        f2, df2 = _fin_cp_supersonic(_FIN_CP_MIN_AR_BETA), 0.0
    hv = FIN_CP_SUPERSONIC_MACH - FIN_CP_SUBSONIC_MACH
    rv = 0.25 - f2 + df2 * hv
    c5 = (hv * df2 - 4.0 * rv) / hv**5
    c4 = (df2 - 5.0 * c5 * hv**4) / (4.0 * hv**3)
    return dict(sub_coef=sub_coef, x2=x2, sup_coef=sup_coef, transonic=(a0, a1, a3, a4),
                cp_poly=(f2, df2, c4, c5))


def _fin_cp_supersonic(ar_beta):
    b = np.maximum(ar_beta, _FIN_CP_MIN_AR_BETA)
    return (b - 0.67) / (2.0 * b - 1.0)


def fin_cn_alpha_single(geometry: BarrowmanGeometry, mach):
    """Normal-force slope of ONE fin panel, without interference, as a function of Mach.

    Parameters
    ----------
    geometry : BarrowmanGeometry
        With fins.
    mach : array_like, shape (N,)
        Mach number; negative values are taken as 0. [-]

    Returns
    -------
    ndarray, shape (N,)
        ``(CN_alpha)_1`` referenced to A_ref, angle of attack between the flow and the panel.
        [1/rad]

    Notes
    -----
    Subsonic, M <= 0.9 (Barrowman 1967 after Diederich; Niskanen 2009 eq. 3.48)::

        2 pi s^2 / A_ref / (1 + sqrt(1 + (beta s^2 / (A_fin cos Gamma_c))^2)),
        beta = sqrt(1 - M^2)

    Supersonic, M >= 1.5: the linear term of Busemann's strip theory for a flat plate,
    ``(A_fin / A_ref) 2 / sqrt(M^2 - 1)`` (Niskanen 2009 sec. 3.2.2; the alpha and alpha^2
    terms vanish at small alpha). This is the documented formula, but note that it is half of
    linear (Ackeret) theory's flat-plate load 4 / beta, which counts the pressure on both
    faces; OpenRocket's supersonic fin slope, and so ours, may be low by up to that factor.
    Between them the quartic OpenRocket fits (FinSetCalc.java):
    value and slope of both ends, zero curvature at M 0.9. OpenRocket evaluates the subsonic
    end's Mach slope at the current Mach instead of at 0.9 and tabulates 2/beta every 0.1 in
    Mach; we use the exact values, so the curve is a true polynomial, continuous with a
    continuous slope at 0.9 and 1.5.
    """
    mach = np.maximum(np.asarray(mach, dtype=float), 0.0)
    if geometry.fin_count == 0:
        return np.zeros_like(mach)
    c = geometry._fin_constants
    m1, m2 = FIN_CNA_SUBSONIC_MACH, FIN_CNA_SUPERSONIC_MACH
    sub = c["sub_coef"] / (
        1.0 + np.sqrt(1.0 + (1.0 - np.minimum(mach, m1) ** 2) * c["x2"])
    )
    sup = c["sup_coef"] * 2.0 / np.sqrt(np.maximum(mach, m2) ** 2 - 1.0)
    a0, a1, a3, a4 = c["transonic"]
    u = np.clip(mach, m1, m2) - m1
    trans = a0 + u * (a1 + u * u * (a3 + u * a4))
    return np.where(mach <= m1, sub, np.where(mach >= m2, sup, trans))


def fin_cp_chord_fraction(geometry: BarrowmanGeometry, mach):
    """Fin centre of pressure along the mean aerodynamic chord, as a fraction of it.

    Parameters
    ----------
    geometry : BarrowmanGeometry
        With fins.
    mach : array_like, shape (N,)
        Mach number. [-]

    Returns
    -------
    ndarray, shape (N,)
        X_f / c_mac from the MAC leading edge: 0.25 for M <= 0.5, Fleeman's
        ``(AR beta - 0.67) / (2 AR beta - 1)`` (beta = sqrt(M^2 - 1)) for M >= 2, and between
        them OpenRocket's quintic. [-]

    Notes
    -----
    Niskanen (2009) sec. 3.2.2, eq. 3.34 and the constraints below it: p(0.5) = 0.25,
    p'(0.5) = 0, p(2) = f(2), p'(2) = f'(2), p''(2) = p'''(2) = 0; Fleeman, *Tactical Missile
    Design* (2001) p. 33. Fleeman's fit is singular at AR beta = 0.5 and puts the CP ahead of
    the quarter chord for AR beta < 0.84; we evaluate it at ``max(AR beta, 0.84)`` (so the
    fraction stays in [0.25, 0.5)). This only matters for panels of aspect ratio below 0.49
    at Mach 2 (lower at higher Mach); OpenRocket has no such guard.
    """
    mach = np.maximum(np.asarray(mach, dtype=float), 0.0)
    if geometry.fin_count == 0:
        return np.full_like(mach, 0.25)
    f2, df2, c4, c5 = geometry._fin_constants["cp_poly"]
    v = FIN_CP_SUPERSONIC_MACH - np.clip(mach, FIN_CP_SUBSONIC_MACH, FIN_CP_SUPERSONIC_MACH)
    between = f2 - df2 * v + v**4 * (c4 + c5 * v)
    beta = np.sqrt(np.maximum(mach, FIN_CP_SUPERSONIC_MACH) ** 2 - 1.0)
    above = _fin_cp_supersonic(geometry.fin_aspect_ratio * beta)
    return np.where(mach <= FIN_CP_SUBSONIC_MACH, 0.25,
                    np.where(mach >= FIN_CP_SUPERSONIC_MACH, above, between))


def fin_normal_force(geometry: BarrowmanGeometry, mach):
    """Normal-force slope and centre of pressure of the fin set, interference included.

    Parameters
    ----------
    geometry : BarrowmanGeometry
    mach : array_like, shape (N,)
        Mach number. [-]

    Returns
    -------
    cn_alpha : ndarray, shape (N,)
        ``K_T(B) * fin_count_factor(N) * (CN_alpha)_1(M)`` referenced to A_ref; 0 without
        fins. [1/rad]
    cp_m : ndarray, shape (N,)
        From the nose tip: root leading edge + MAC leading edge + fraction(M) * c_mac. [m]

    Notes
    -----
    Barrowman (1967); Niskanen (2009) sec. 3.2.2. At M <= 0.5 the CP is Barrowman's
    ``x_t/3 (c_r + 2 c_t)/(c_r + c_t) + 1/6 (c_r^2 + c_t^2 + c_r c_t)/(c_r + c_t)`` aft of the
    root leading edge (TIR-33). See :func:`fin_cn_alpha_single`,
    :func:`fin_count_factor`, :func:`fin_interference_factor`, :func:`fin_cp_chord_fraction`.
    """
    mach = np.asarray(mach, dtype=float)
    g = geometry
    if g.fin_count == 0:
        return np.zeros_like(mach), np.full_like(mach, g.length_m)
    cn = fin_interference_factor(g) * fin_count_factor(g.fin_count) * fin_cn_alpha_single(g, mach)
    mac_lead = g.fin_leading_edge_m + g.fin_mac_leading_edge_m
    cp = mac_lead + fin_cp_chord_fraction(g, mach) * g.fin_mac_m
    return cn, cp


def barrowman(geometry: BarrowmanGeometry, mach):
    """Whole-rocket normal-force slope and centre of pressure by the Barrowman method.

    Parameters
    ----------
    geometry : BarrowmanGeometry
    mach : array_like, shape (N,)
        Mach number. [-]

    Returns
    -------
    cn_alpha : ndarray, shape (N,)
        Sum of the nose, tail and fin slopes, referenced to A_ref = pi d^2 / 4. [1/rad]
    cp_m : ndarray, shape (N,)
        ``sum(CN_i x_i) / sum(CN_i)``, from the nose tip. [m]

    Notes
    -----
    Barrowman & Barrowman (1966, TIR-33); Niskanen (2009) eq. 3.29. Small angle of attack;
    the cylindrical body carries no normal force at alpha -> 0. Valid to about Mach 5; the
    body terms are held at their subsonic values throughout (as OpenRocket).
    """
    cn, moment, _ = barrowman_moments(geometry, mach)
    return cn, moment / cn


def barrowman_moments(geometry: BarrowmanGeometry, mach):
    """The sums over the components i (nose, tail, fins) that the attitude model needs.

    Parameters
    ----------
    geometry : BarrowmanGeometry
    mach : array_like, shape (N,)
        Mach number. [-]

    Returns
    -------
    s0 : ndarray, shape (N,)
        ``sum CN_alpha,i``, the rocket's normal-force slope. [1/rad]
    s1 : ndarray, shape (N,)
        ``sum CN_alpha,i x_i`` (x from the nose tip): the CP is s1 / s0. [m/rad]
    s2 : ndarray, shape (N,)
        ``sum CN_alpha,i x_i^2``, from which the pitch damping about any x_cg follows as
        ``s2 - 2 x_cg s1 + x_cg^2 s0`` (Barrowman 1967). [m^2/rad]
    """
    mach = np.asarray(mach, dtype=float)
    cn_nose, x_nose = nose_normal_force(geometry)
    cn_tail, x_tail = tail_normal_force(geometry)
    cn_fins, x_fins = fin_normal_force(geometry, mach)
    s0 = cn_nose + cn_tail + cn_fins
    s1 = cn_nose * x_nose + cn_tail * x_tail + cn_fins * x_fins
    s2 = cn_nose * x_nose**2 + cn_tail * x_tail**2 + cn_fins * x_fins**2
    return s0, s1, s2


def uniform_lookup(step, columns, x):
    """Linear interpolation of several columns tabulated at ``k * step``, k = 0..K-1.

    No search: the cell is ``x / step``. End values outside the grid; a NaN ``x`` gives NaN
    (fmax sends it to cell 0 and the NaN survives in the fraction).

    Parameters
    ----------
    step : float
        Grid spacing, in the unit of x.
    columns : sequence of ndarray, each shape (K,), K >= 2
    x : array_like, shape (N,)

    Returns
    -------
    list of ndarray, each shape (N,)
    """
    last = columns[0].size - 1
    t = clip(np.asarray(x, dtype=float) * (1.0 / step), 0.0, float(last))
    i = np.minimum(np.fmax(t, 0.0).astype(np.intp), last - 1)
    frac = t - i
    out = []
    for v in columns:
        v0 = v.take(i)
        out.append(v0 + frac * (v.take(i + 1) - v0))
    return out


@dataclass(frozen=True, eq=False)
class StabilityTable:
    """CN_alpha(M) and CP(M) of one rocket on a uniform Mach grid, for the integrator.

    Build it once per rocket (:meth:`build`); :meth:`lookup` is a linear interpolation with
    no search, cheap enough for every Runge-Kutta stage of thousands of rockets.

    Parameters
    ----------
    mach_step : float
        Grid spacing; the grid is ``k * mach_step``, k = 0..K-1. [-]
    cn_alpha : ndarray, shape (K,)
        Normal-force slope at the grid points, referenced to A_ref. [1/rad]
    cp_m : ndarray, shape (K,)
        Centre of pressure from the nose tip at the grid points. [m]

    Raises
    ------
    ConfigError
        If the arrays are not 1-D of equal length >= 2, not finite, or the step is not
        positive.
    """

    mach_step: float
    cn_alpha: np.ndarray
    cp_m: np.ndarray

    def __post_init__(self) -> None:
        cn = np.array(self.cn_alpha, dtype=float)
        cp = np.array(self.cp_m, dtype=float)
        if not (math.isfinite(self.mach_step) and self.mach_step > 0.0):
            raise ConfigError(f"StabilityTable: `mach_step` must be positive, got "
                              f"{self.mach_step!r}")
        if cn.ndim != 1 or cp.shape != cn.shape or cn.size < 2:
            raise ConfigError(f"StabilityTable: needs two 1-D arrays of the same length >= 2, "
                              f"got shapes {cn.shape} and {cp.shape}")
        if not (np.all(np.isfinite(cn)) and np.all(np.isfinite(cp))):
            raise ConfigError("StabilityTable: values must be finite")
        cn.flags.writeable = False
        cp.flags.writeable = False
        object.__setattr__(self, "cn_alpha", cn)
        object.__setattr__(self, "cp_m", cp)

    @classmethod
    def build(cls, geometry: BarrowmanGeometry, mach_max: float = 5.0,
              mach_step: float = 0.01) -> StabilityTable:
        """Tabulate :func:`barrowman` on ``0, mach_step, ..., mach_max``.

        Parameters
        ----------
        geometry : BarrowmanGeometry
        mach_max : float
            Last grid point (rounded to a whole number of steps); beyond it the lookup holds
            the end values. [-]
        mach_step : float
            Grid spacing. 0.01 resolves the transonic curves to about 1e-4 relative. [-]
        """
        count = int(round(mach_max / mach_step)) + 1
        cn, cp = barrowman(geometry, np.arange(count) * mach_step)
        return cls(mach_step, cn, cp)

    @property
    def mach(self) -> np.ndarray:
        """The grid, ``k * mach_step``. [-]"""
        return np.arange(self.cn_alpha.size) * self.mach_step

    def lookup(self, mach) -> tuple[np.ndarray, np.ndarray]:
        """CN_alpha and CP by linear interpolation; end values outside the grid.

        Parameters
        ----------
        mach : array_like, shape (N,)
            Mach number; NaN gives NaN. [-]

        Returns
        -------
        cn_alpha : ndarray, shape (N,)
            [1/rad]
        cp_m : ndarray, shape (N,)
            From the nose tip. [m]
        """
        cn, cp = uniform_lookup(self.mach_step, (self.cn_alpha, self.cp_m), mach)
        return cn, cp
