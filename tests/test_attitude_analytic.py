"""The attitude model (:class:`dispersion.flight.forces.AttitudeForces`) against closed forms,
one term at a time (issue 19, item 6): the aerodynamic pitch damping, the jet damping and the
normal force, which a planted-bug audit found guarded by nothing but the golden runs.

Each test builds its own small rocket: a nose and a fin set, each a normal-force slope at its own
station (so the pitch damping's sum over components differs from the one-component
CN_alpha (x_cp - x_cg)^2), a constant-thrust motor (constant mass flow), zero drag, and an
environment with no gravity and no Coriolis. The two damping tests integrate the model with
the engine's own stepper (:func:`dispersion.flight.stepper.rk_step`, classical RK4) at a step
that is a fixed fraction of the motion's period or time scale; their tolerances are RK4's
truncation error at that step, checked for the fourth-order convergence as well (halving the
step cuts the error about 16x). The normal-force test is one evaluation, exact to rounding.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from dispersion import aero, atmosphere
from dispersion import wind as wind_mod
from dispersion.flight.forces import AttitudeForces
from dispersion.flight.state import BOOST, COAST, Rows
from dispersion.flight.stepper import RK4, rk_step
from dispersion.flight.vehicle import Environment, MassModel, StabilityModel, Vehicle
from dispersion.motor import Motor

# The test rocket, positions from the nose tip [m]. Normal-force slopes [1/rad] of its two
# components, each constant in Mach.
NOSE_CN, NOSE_X = 2.0, 0.40
FIN_CN, FIN_X = 8.0, 2.30
DIAMETER = 0.127  # [m]
AREA = math.pi * DIAMETER**2 / 4.0  # reference area [m^2]
DRY_MASS, DRY_CG, DRY_INERTIA = 14.4, 1.30, 6.3  # [kg], [m], pitch inertia about it [kg m^2]
NOZZLE = 2.60  # [m]
PROPELLANT, BURN, THRUST = 2.9, 4.0, 1500.0  # [kg], [s], [N]: mdot = 2.9 / 4 = 0.725 kg/s
GRAIN_LENGTH, GRAIN_DIAMETER = 0.5, 0.075  # [m]
GRAIN_K2 = GRAIN_DIAMETER**2 / 16.0 + GRAIN_LENGTH**2 / 12.0  # a solid cylinder's [m^2]
HEIGHT = 1000.0  # AGL, a node of the environment's 1 m table [m]


def rocket(propellant_cg_m=NOZZLE - GRAIN_LENGTH / 2.0):
    """The two-component rocket, its grain centred ``propellant_cg_m`` from the nose tip."""
    motor = Motor(name="constant", diameter_m=None, length_m=None,
                  propellant_mass_kg=PROPELLANT, total_mass_kg=None,
                  time_s=np.array([0.0, BURN]), thrust_n=np.array([THRUST, THRUST]),
                  source="<constant thrust>")
    two = np.ones(2)  # the same values at every Mach number
    stability = StabilityModel(
        1e6, (NOSE_CN + FIN_CN) * two, (NOSE_CN * NOSE_X + FIN_CN * FIN_X) * two,
        (NOSE_CN * NOSE_X**2 + FIN_CN * FIN_X**2) * two, "given")
    mass_model = MassModel(DRY_CG, DRY_INERTIA, propellant_cg_m, GRAIN_K2, NOZZLE)
    no_drag = aero.TableDrag(aero.DragTable(np.array([0.0, 5.0]), np.zeros(2)))
    return Vehicle("two-component", motor, no_drag, AREA, DRY_MASS, (), ("ballistic",),
                   "dynamic", stability, mass_model, DIAMETER)


def environment(ground_pressure_pa=None):
    """Still air of the 1976 standard at sea level, no gravity, no Coriolis.

    ``ground_pressure_pa`` shifts the standard to that pressure at the ground (at 288.15 K):
    1e-300 Pa gives a density of 1e-305 kg/m^3, vacuum to rounding (the atmosphere refuses a
    zero pressure), every aerodynamic force and moment some 1e-300 of the others."""
    if ground_pressure_pa is None:
        atmos = atmosphere.Atmosphere.standard(0.0)
    else:
        atmos = atmosphere.Atmosphere.standard(0.0, 288.15, ground_pressure_pa)
    return Environment("test", 0.0, 0.0, 0.0, 1.0, 90.0, 0.0, atmos, wind_mod.constant(0.0, 0.0),
                       grid_top_m=2000.0, gravity_override_mps2=0.0, coriolis=False)


def rows_of(phase, t, thrust_scale=1.0, burn_time_scale=1.0):
    """The engine's per-row arrays for free-flying rows (no wind turn, nominal drag)."""
    t = np.asarray(t, float)
    m = t.size
    ts, bs = (np.broadcast_to(np.asarray(x, float), (m,)).copy()
              for x in (thrust_scale, burn_time_scale))
    return Rows({"t": t.copy(), "phase": np.full(m, phase), "t_burn": BURN * bs,
                 "thrust_scale": ts, "burn_time_scale": bs, "dry_mass_kg": np.full(m, DRY_MASS),
                 "cd_scale": np.ones(m), "wind_speed_scale": np.ones(m),
                 "wind_cos": np.ones(m), "wind_sin": np.zeros(m)}, np.zeros((12, m)))


def integrate(forces, rows, y, h, steps, frozen_translation=False):
    """``steps`` RK4 steps of size ``h`` [s, (M,)] of every row: the states, (steps + 1, 12, M).

    As the engine does, the step's start time is the rows' ``t`` (the forces decide there
    whether the motor burns). ``frozen_translation`` holds position and velocity: the attitude
    alone moves, at constant air speed and density."""
    def deriv(t, state):
        dy = forces(t, state, rows)
        if frozen_translation:
            dy[:6] = 0.0
        return dy

    t = rows.a["t"].copy()
    out = [y]
    for _ in range(steps):
        rows.a["t"] = t.copy()
        y = rk_step(deriv, t, y, h, RK4)
        t = t + h
        out.append(y)
    return np.array(out)


# ---------------------------------------------------------------------------------------------
# 1. aerodynamic pitch damping: a free pitch oscillation at constant dynamic pressure


def pitch_run(speeds, alpha0, half_period_steps, half_periods):
    """A free pitch oscillation of rows flying straight up at ``speeds`` [m/s], started at
    angle of attack ``alpha0`` [rad] (axis tilted east) with no body rate, translation frozen.

    Returns (t [s], alpha [rad], each (steps + 1, M); the closed form's sigma [1/s], omega_0 and
    omega_d [rad/s], each (M,)). Each row's step is its closed form's half period over
    ``half_period_steps``, so samples fall on the extrema."""
    v = np.asarray(speeds, float)
    rho = environment().atmosphere.state(np.array([HEIGHT]))[2][0]  # the table's node [kg/m^3]
    # Barrowman's normal forces, each at its component's station: the restoring moment per
    # radian q A sum CN_i (x_i - x_cg) = q A CN_alpha (x_cp - x_cg) and the damping moment per
    # rad/s 0.5 rho v A sum CN_i (x_i - x_cg)^2 (Mandell, Caporaso & Bengen 1973, ch. 5, "C2A")
    q = 0.5 * rho * v * v
    restoring = q * AREA * (NOSE_CN * (NOSE_X - DRY_CG) + FIN_CN * (FIN_X - DRY_CG))  # [N m]
    damping = 0.5 * rho * v * AREA * (NOSE_CN * (NOSE_X - DRY_CG) ** 2
                                      + FIN_CN * (FIN_X - DRY_CG) ** 2)  # [N m s]
    omega0 = np.sqrt(restoring / DRY_INERTIA)
    sigma = damping / (2.0 * DRY_INERTIA)
    omega_d = np.sqrt(omega0**2 - sigma**2)
    h = math.pi / omega_d / half_period_steps
    steps = half_periods * half_period_steps
    m = v.size
    y = np.zeros((12, m))
    y[2], y[5] = HEIGHT, v
    y[6], y[8] = math.sin(alpha0), math.cos(alpha0)
    forces = AttitudeForces(rocket(), environment())
    states = integrate(forces, rows_of(COAST, np.full(m, 10.0)), y, h, steps,
                       frozen_translation=True)
    t = np.arange(steps + 1)[:, None] * h
    alpha = np.arctan2(states[:, 6], states[:, 8])  # in the east-up plane, from the velocity
    return t, alpha, sigma, omega0, omega_d


def damped_oscillation(t, sigma, omega_d):
    """alpha(t) / alpha(0) of I alpha'' + D alpha' + R alpha = 0 from rest: exp(-sigma t)
    (cos omega_d t + sigma / omega_d sin omega_d t), sigma = D / 2I, omega_d^2 = R/I - sigma^2."""
    return np.exp(-sigma * t) * (np.cos(omega_d * t) + sigma / omega_d * np.sin(omega_d * t))


def test_a_free_pitch_oscillation_decays_at_the_closed_form_rate():
    """At constant air speed v and density rho, a small angle of attack obeys
    I alpha'' = -R alpha - D alpha' with R = q A CN_alpha (x_cp - x_cg) [N m] and
    D = 0.5 rho v A sum CN_alpha,i (x_i - x_cg)^2 [N m s] (AttitudeForces' docstring; Barrowman
    1967, Mandell et al. 1973 ch. 5): it oscillates at omega_0 = sqrt(R / I) and decays at
    sigma = D / 2I, so from one extremum to the next, half a damped period pi / omega_d later,
    |alpha| falls by the log decrement sigma pi / omega_d. The closed form holds v fixed, so
    the test holds position and velocity (a free rocket's path would turn with the normal
    force, which adds its own damping, the "plunge").

    Two rows at 60 and 120 m/s at 1 km (omega_0 5.0 and 10.0 rad/s, sigma 0.32 and 0.65 1/s:
    the restoring moment goes as v^2, the damping as v), four half periods. The angle, 1e-5
    rad, keeps sin(alpha) = alpha to 2e-11 relative. RK4's error in a mode exp(lambda t) after a
    time t is t |lambda| (h |lambda|)^4 / 120 (its local error (h lambda)^5 / 5!; here
    |lambda| = omega_0): the tolerance of alpha / alpha_0, met within a factor 2.3 at 20 steps
    per half period (h omega_0 = 0.16, 6e-5), the error falling 16x at 40; the log decrements'
    error is within that bound over one half period. A damping doubled is 0.25 off in
    alpha / alpha_0 and doubles the decrement (0.20 to 0.41).
    """
    alpha0, half_periods = 1e-5, 4
    errors = []
    for n in (20, 40):
        t, alpha, sigma, omega0, omega_d = pitch_run([60.0, 120.0], alpha0, n, half_periods)
        h = t[1]
        rk4 = omega0 * (h * omega0) ** 4 / 120.0  # RK4's error per unit time [1/s]
        error = np.max(np.abs(alpha / alpha0 - damped_oscillation(t, sigma, omega_d)), axis=0)
        assert np.all(error < t[-1] * rk4), (n, error / (t[-1] * rk4))
        errors.append(error)
        peaks = np.abs(alpha[::n])  # at the closed form's extrema
        decrement = np.log(peaks[:-1] / peaks[1:])  # (half_periods, M)
        np.testing.assert_allclose(decrement, np.broadcast_to(sigma * math.pi / omega_d,
                                                              decrement.shape),
                                   rtol=0, atol=np.min(math.pi / omega_d * rk4))
    ratio = errors[0] / errors[1]
    assert np.all((12.0 < ratio) & (ratio < 20.0)), ratio


# ---------------------------------------------------------------------------------------------
# 2. jet damping: a burn in vacuum


def inertia_cg(propellant_kg, propellant_cg_m):
    """(x_cg [m], pitch inertia about it [kg m^2]) of the dry rocket and its grain (a
    cylinder of inertia m k_p^2 about its own centre), by the parallel-axis theorem."""
    x_cg = (DRY_MASS * DRY_CG + propellant_kg * propellant_cg_m) / (DRY_MASS + propellant_kg)
    inertia = (DRY_INERTIA + DRY_MASS * (DRY_CG - x_cg) ** 2
               + propellant_kg * (GRAIN_K2 + (propellant_cg_m - x_cg) ** 2))
    return x_cg, inertia


def jet_rate(s, burn_s, propellant_cg_m):
    """lambda = C / I [1/s] at time ``s`` [s] of a constant-flow burn of ``burn_s`` [s]."""
    mdot = PROPELLANT / burn_s
    x_cg, inertia = inertia_cg(PROPELLANT * (1.0 - s / burn_s), propellant_cg_m)
    c = mdot * ((NOZZLE - x_cg) ** 2 - GRAIN_K2 - (propellant_cg_m - x_cg) ** 2)  # [N m s]
    return c / inertia


def jet_closed_form(t, burn_s, propellant_cg_m):
    """w(t) / w0 = exp(-int_0^t lambda ds) at times ``t`` [s] of the burn."""
    if propellant_cg_m == DRY_CG:  # x_cg fixed: the power law
        l2 = (NOZZLE - DRY_CG) ** 2
        i0 = inertia_cg(PROPELLANT, DRY_CG)[1]
        it = inertia_cg(PROPELLANT * (1.0 - t / burn_s), DRY_CG)[1]
        return (it / i0) ** ((l2 - GRAIN_K2) / GRAIN_K2)
    return np.array([math.exp(-quad(jet_rate, 0.0, s, args=(burn_s, propellant_cg_m),
                                    epsabs=1e-15, epsrel=1e-13)[0]) for s in t])


def jet_run(propellant_cg_m, scales, steps):
    """Rows burning in vacuum from a body rate of 0.5 rad/s (about north, the axis up) to
    burnout, in ``steps`` equal steps; ``scales``: (thrust_scale, burn_time_scale) per row.
    Returns (t [s], |w| [rad/s], each (steps + 1, M); the burn times [s], (M,))."""
    ts, bs = (np.array(x, float) for x in zip(*scales))
    burn = BURN * bs
    m = ts.size
    y = np.zeros((12, m))
    y[2], y[5], y[8], y[10] = HEIGHT, 50.0, 1.0, 0.5
    forces = AttitudeForces(rocket(propellant_cg_m), environment(ground_pressure_pa=1e-300))
    states = integrate(forces, rows_of(BOOST, np.zeros(m), ts, bs), y, burn / steps, steps)
    t = np.arange(steps + 1)[:, None] * (burn / steps)
    return t, np.sqrt(np.sum(states[:, 9:12] ** 2, axis=1)), burn


@pytest.mark.parametrize("propellant_cg_m", [DRY_CG, NOZZLE - GRAIN_LENGTH / 2.0],
                         ids=["grain at the dry CG", "grain aft"])
def test_jet_damping_in_a_vacuum_burn_is_the_closed_form(propellant_cg_m):
    """With no air the only moment is the jet damping: I(t) dw/dt = -C(t) w, C = mdot
    ((x_nozzle - x_cg)^2 - k_p^2 - (x_p - x_cg)^2) [N m s] (AttitudeForces' docstring: the
    exhaust's angular momentum flux, Mandell et al. 1973's "C2R", less the inertia the burnt
    propellant takes away), so w(t) = w0 exp(-int_0^t lambda ds), lambda = C / I [1/s].

    The constant thrust burns the propellant at mdot = m_p / t_burn, and x_cg(t), I(t) follow
    from the parallel-axis theorem at m_p(t) = m_p (1 - t / t_burn). With the grain centred on
    the dry CG, x_cg and l = x_nozzle - x_cg are constant and dI/dt = -mdot k_p^2, so
    dw / w = (l^2 - k_p^2) / k_p^2 dI / I: w = w0 (I(t) / I(0))^((l^2 - k_p^2) / k_p^2)
    (0.47 w0 at burnout). With the grain aft (0.82 w0 at burnout) the exponent is the
    quadrature of lambda (scipy.integrate.quad, 1e-13). Rows: nominal, and thrust scaled by
    1.25 and burn time by 0.75 (mdot = m_p / (0.75 t_burn), whatever the thrust).

    Tolerance, relative: RK4 on w' = -lambda(t) w errs by t lambda (h lambda)^4 / 120 for a
    constant lambda (its local error (h lambda)^5 / 5!), and integrates the exponent's time
    variation as Simpson's rule on h / 2 does, (b - a) h^4 max|lambda''''| / 2880 (Burden &
    Faires, *Numerical Analysis*, 4.4), lambda'''' by finite differences of the closed form;
    twice their sum, for the cross terms of lambda's change in time (the constant-lambda term
    alone is 5 % short of the error with the grain at the dry CG). 8 steps meet it (0.53 and
    0.16 of it) and 16 cut the error 16x. Dropping the jet damping leaves w = w0 (115 % and
    22 % above the closed form); keeping the exhaust's flux but not the propellant's inertia
    (C = mdot l^2) is 1 % and 30 % off.
    """
    scales = [(1.0, 1.0), (1.25, 0.75)]  # burn times 4 and 3 s: every step a binary fraction
    errors = []
    for steps in (8, 16):
        t, w, burn = jet_run(propellant_cg_m, scales, steps)
        h = burn / steps
        tolerance, error = np.empty(burn.size), np.empty(burn.size)
        for j, tb in enumerate(burn):
            s = np.linspace(0.0, tb, 201)
            lam = jet_rate(s, tb, propellant_cg_m)
            d4 = np.max(np.abs(np.diff(lam, 4))) / (s[1] - s[0]) ** 4  # [1/s^5]
            tolerance[j] = 2.0 * tb * (lam.max() * (h[j] * lam.max()) ** 4 / 120.0
                                       + h[j] ** 4 * d4 / 2880.0)
            expected = 0.5 * jet_closed_form(t[:, j], tb, propellant_cg_m)
            error[j] = np.max(np.abs(w[:, j] / expected - 1.0))
        assert np.all(error < tolerance), (steps, error / tolerance)
        errors.append(error)
    ratio = errors[0] / errors[1]
    assert np.all((12.0 < ratio) & (ratio < 20.0)), ratio


# ---------------------------------------------------------------------------------------------
# 3. the normal force at large angles of attack


def test_the_normal_force_is_q_a_cn_alpha_sin_alpha_normal_to_the_axis():
    """At angle of attack alpha between the body axis b and the air-relative velocity v, the
    normal force is q A CN_alpha sin(alpha) [N] (the bounded form of SPEC 2, AttitudeForces'
    docstring), perpendicular to b in the plane of b and v, against the cross flow (the part
    of v normal to b); each component's share acts at its station, so the moment about the CG
    is sum (x_cg - x_i) b x F_i [N m].

    Three rows at 30, 45 and 60 deg, pitched about three different axes from a velocity of
    150 m/s in no special direction, motor out, no drag, no gravity, no body rate: the
    acceleration is the normal force over the dry mass and the angular acceleration its
    moment over the dry inertia, to rounding (rtol 1e-12). The angle itself (alpha
    instead of sin alpha) would be 4.7 % too large at 30 deg and 21 % at 60 deg.
    """
    alpha = np.radians([30.0, 45.0, 60.0])
    speed = 150.0
    v_hat = np.array([0.3, -0.5, 0.81])
    v_hat /= np.linalg.norm(v_hat)
    # axes of the pitching, normal to v: three directions in the plane normal to it
    e1 = np.cross(v_hat, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(v_hat, e1)
    axes = [np.cos(p) * e1 + np.sin(p) * e2 for p in (0.3, 2.0, 4.1)]
    # b: v_hat turned by alpha about the axis (Rodrigues; the axis is normal to v_hat)
    b = np.array([np.cos(a) * v_hat + np.sin(a) * np.cross(k, v_hat)
                  for a, k in zip(alpha, axes)]).T  # (3, M)
    m = alpha.size
    y = np.zeros((12, m))
    y[2] = HEIGHT
    y[3:6] = speed * v_hat[:, None]
    y[6:9] = b
    forces = AttitudeForces(rocket(), environment())
    dy, extras = forces(np.full(m, 10.0), y, rows_of(COAST, np.full(m, 10.0)), extras=True)

    rho = environment().atmosphere.state(np.array([HEIGHT]))[2][0]
    q = 0.5 * rho * speed**2
    cross_flow = v_hat[:, None] - np.sum(v_hat[:, None] * b, axis=0) * b  # |.| = sin(alpha)
    n_hat = cross_flow / np.linalg.norm(cross_flow, axis=0)
    force = {x: -q * AREA * cn * np.sin(alpha) * n_hat
             for x, cn in ((NOSE_X, NOSE_CN), (FIN_X, FIN_CN))}  # (3, M) each [N]
    total = sum(force.values())
    moment = sum(np.cross((DRY_CG - x) * b, f, axis=0) for x, f in force.items())  # [N m]

    np.testing.assert_allclose(extras["alpha"], np.degrees(alpha), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(dy[3:6], axis=0) * DRY_MASS,
                               q * AREA * (NOSE_CN + FIN_CN) * np.sin(alpha), rtol=1e-12)
    np.testing.assert_allclose(dy[3:6] * DRY_MASS, total, rtol=1e-12, atol=1e-12 * q * AREA)
    np.testing.assert_allclose(dy[9:12] * DRY_INERTIA, moment, rtol=1e-12,
                               atol=1e-12 * q * AREA)
