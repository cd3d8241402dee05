"""Zero-lift drag: the Fleeman component build-up and the drag models the integrator calls.

Two drag models serve the integrator through one call, ``model.cd(mach, reynolds_per_m,
powered)`` (the :class:`DragModel` protocol):

- :class:`FleemanDrag`, the semi-empirical build-up of Fleeman, *Tactical Missile Design*
  (2nd ed., AIAA 2006, ch. 2) used by the seed thesis (section 2.3, appendix A.10): body skin
  friction, base drag (powered or coasting), body wave drag, fin skin friction and fin wave drag,
  in SI, with the friction written in Reynolds number and the wave terms blended smoothly through
  the transonic region;
- :class:`TableDrag`, a user's ``mach,cd`` table (power-off, optional power-on), e.g. exported
  from OpenRocket or RASAero II, read by :func:`dispersion.aero.tables.load_drag_table` into a
  :class:`dispersion.aero.tables.DragTable`.

Every coefficient is referenced to ``S_ref = pi d^2 / 4``. Inputs are SI and radians; arrays
broadcast and are never mutated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np

from dispersion.aero.tables import DragTable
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

