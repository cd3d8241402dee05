"""Normal-force slope and centre of pressure: the Barrowman method.

For the pitch/yaw attitude model: the normal force ``q A_ref CN_alpha(M) sin(alpha)`` acts at
the centre of pressure. Components (nose, boat tail or flare, fins) are computed separately
and summed by moments about the nose tip. Positions are measured from the nose tip, positive
aft. Sources: Barrowman & Barrowman, "The theoretical prediction of the center of pressure",
NARAM-8 R&D report (1966, Estes TIR-33); Barrowman, "The practical calculation of the
aerodynamic characteristics of slender finned vehicles" (M.Sc. thesis, Catholic University
of America, 1967); Niskanen, "Development of an open source model rocket simulation
software" (M.Sc. thesis, Helsinki University of Technology, 2009) = the OpenRocket technical
documentation, ch. 3 and appendix A, with its transonic choices as OpenRocket implements them
(``FinSetCalc.java``).

The per-component functions sum in :func:`barrowman` and :func:`barrowman_moments`;
:class:`StabilityTable` tabulates :func:`barrowman` on a uniform Mach grid, read back
by :func:`dispersion.aero.tables.uniform_lookup`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dispersion.aero.tables import uniform_lookup
from dispersion.errors import ConfigError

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
