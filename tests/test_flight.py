"""The flight engine against closed forms, an independent tight-tolerance ODE solution, its own
halved step, and itself (batching, failures, turbulence).

Test rockets and sites are small TOML files written into ``tmp_path`` that name the shipped motor
and drag files (or a synthetic motor written next to them); environments for analytic cases use
constant gravity and no Coriolis through the ``Environment`` test switches.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from dispersion import aero, atmosphere, config, flight, geo, gravity, runner
from dispersion import wind as wind_mod
from dispersion.flight import SCENARIOS, Environment, Vehicle, fly
from dispersion.flight import engine as flight_engine

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "dispersion" / "data"
CESARONI = DATA / "motors" / "Cesaroni_M1670.eng"
AEROTECH = DATA / "motors" / "AeroTech_M1845NT.eng"
CALISTO_OFF = DATA / "drag" / "calisto_powerOffDragCurve.csv"
CALISTO_ON = DATA / "drag" / "calisto_powerOnDragCurve.csv"
G0 = 9.80665


# ---------------------------------------------------------------------------------------------
# builders


def write_zero_drag(tmp_path):
    path = tmp_path / "zero_drag.csv"
    path.write_text("0,0\n5,0\n")
    return path


def write_rocket(tmp_path, *, dry_mass_kg=16.241, diameter_m=0.127, motor=CESARONI,
                 propellant_mass_kg=None, power_off=CALISTO_OFF, power_on=None, drogue=None,
                 main=None, name="rocket"):
    """A table-drag rocket file; ``drogue`` / ``main`` are dicts of [recovery.*] keys."""
    lines = ["[rocket]", f'name = "{name}"', f"dry_mass_kg = {dry_mass_kg!r}",
             f"diameter_m = {diameter_m!r}", "length_m = 2.3", "",
             "[rocket.drag]", 'model = "table"', f'power_off = "{Path(power_off).as_posix()}"']
    if power_on is not None:
        lines.append(f'power_on = "{Path(power_on).as_posix()}"')
    lines += ["", "[motor]", f'file = "{Path(motor).as_posix()}"']
    if propellant_mass_kg is not None:
        lines.append(f"propellant_mass_kg = {propellant_mass_kg!r}")
    for role, chute in (("drogue", drogue), ("main", main)):
        if chute:
            lines += ["", f"[recovery.{role}]"]
            for key, value in chute.items():
                lines.append(f"{key} = {value!r}" if not isinstance(value, str)
                             else f'{key} = "{value}"')
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return Vehicle.from_config(config.load_rocket(path))


def write_site(tmp_path, *, elevation_m=1400.0, latitude_deg=32.99, longitude_deg=-106.97,
               rail_length_m=5.2, rail_elevation_deg=90.0, rail_azimuth_deg=0.0,
               wind_speed_mps=0.0, wind_from_deg=0.0, name="site", gravity_override_mps2=None,
               coriolis=False):
    """A site with ISA air and a constant wind, as an Environment with the test switches."""
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'[site]\nname = "{name}"\nlatitude_deg = {latitude_deg!r}\n'
        f"longitude_deg = {longitude_deg!r}\nelevation_m = {elevation_m!r}\n\n"
        f"[launch]\nrail_length_m = {rail_length_m!r}\nelevation_deg = {rail_elevation_deg!r}\n"
        f"azimuth_deg = {rail_azimuth_deg!r}\n\n"
        f'[atmosphere]\nmodel = "isa"\n\n'
        f'[wind]\nmodel = "constant"\nspeed_mps = {wind_speed_mps!r}\n'
        f"from_deg = {wind_from_deg!r}\n")
    env = Environment.from_config(config.load_site(path))
    return dataclasses.replace(env, gravity_override_mps2=gravity_override_mps2,
                               coriolis=coriolis)


def example(rocket, site):
    return (Vehicle.from_config(config.load_rocket(ROOT / "configs" / rocket)),
            Environment.from_config(config.load_site(ROOT / "sites" / site)))


def relerr(actual, expected):
    return abs(actual - expected) / abs(expected)


def columns_equal(a, b, rows_a=slice(None), rows_b=slice(None)):
    """Exact equality (NaN == NaN) of every output column of two results on given rows."""
    for name in flight.OUTPUT_COLUMNS:
        np.testing.assert_array_equal(a.columns[name][rows_a], b.columns[name][rows_b],
                                      err_msg=name)


# ---------------------------------------------------------------------------------------------
# 1. vacuum ballistic arc


def test_vacuum_coast_is_the_closed_form_parabola(tmp_path):
    """Zero drag, constant g, no wind, no Coriolis: from burnout on the flight is a parabola.

    RK4 is exact for a constant acceleration and the event functions (vu, altitude) are
    polynomials of degree <= 2 in t, which the cubic Hermite interpolant reproduces exactly, so
    only rounding remains; 1e-6 relative is the SPEC-level bound asked, the observed error is
    about 1e-12.
    """
    zero = write_zero_drag(tmp_path)
    vehicle = write_rocket(tmp_path, power_off=zero)  # no parachutes: ballistic only
    env = write_site(tmp_path, rail_elevation_deg=85.0, gravity_override_mps2=G0)
    res = fly(vehicle, env, record=True)
    c = {k: v[0] for k, v in res.columns.items()}
    assert res.status_names().tolist() == ["ok"]
    assert vehicle.scenarios == ("ballistic",)

    # The ascent shares its id with the rocket's first scenario (ballistic: row 2 N + 0), so
    # this trajectory is the whole vacuum flight, one parabola after burnout. The burnout
    # instant is a time event, so it ends a step and is a recorded sample.
    ascent = res.trajectories[SCENARIOS.index("ballistic")]
    tb, ta = c["burnout_time_s"], c["apogee_time_s"]
    j = int(np.flatnonzero(ascent["time_s"] == tb)[0])
    zb, nb, speed_b = ascent["altitude_m"][j], ascent["north_m"][j], ascent["speed_mps"][j]
    assert zb == c["burnout_altitude_m"]

    # Burnout velocity from the apogee time (vu = g (ta - tb)) and the recorded speed; every
    # coast sample must then lie on the parabola through the burnout state.
    coast = ascent["time_s"] >= tb
    t_c, z_c, n_c, s_c = (ascent[k][coast] for k in ("time_s", "altitude_m", "north_m",
                                                      "speed_mps"))
    vu_b = G0 * (ta - tb)
    v_h = math.sqrt(speed_b**2 - vu_b**2)
    z_apo = zb + vu_b**2 / (2 * G0)
    assert relerr(c["apogee_altitude_m"], z_apo) < 1e-6
    # (atol: the last sample is the landing, at zero height, where a relative bound is void)
    np.testing.assert_allclose(z_c, zb + vu_b * (t_c - tb) - 0.5 * G0 * (t_c - tb) ** 2,
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(s_c, np.hypot(v_h, vu_b - G0 * (t_c - tb)), rtol=1e-6)
    np.testing.assert_allclose(n_c, nb + v_h * (t_c - tb), rtol=1e-6)
    assert relerr(c["apogee_north_m"], nb + v_h * (ta - tb)) < 1e-6
    assert c["apogee_east_m"] == 0.0  # azimuth 0, no wind: the flight stays in the N-U plane

    # ballistic fall from apogee
    t_fall = math.sqrt(2 * c["apogee_altitude_m"] / G0)
    assert relerr(c["landing_ballistic_time_s"], ta + t_fall) < 1e-6
    assert relerr(c["landing_ballistic_north_m"], c["apogee_north_m"] + v_h * t_fall) < 1e-6
    assert relerr(c["landing_ballistic_speed_mps"],
                  math.hypot(v_h, G0 * t_fall)) < 1e-6


# ---------------------------------------------------------------------------------------------
# 2. an independent solution by solve_ivp


class PointMassReference:
    """The engine's point-mass equations written out independently and solved by ``solve_ivp``.

    State (east, north, up [m], their rates [m/s]) in the pad's ENU frame. On the rail only the
    force along it acts, never pushing the rocket back from rest; off it, thrust points along
    the air-relative velocity (zero angle of attack) and drag is -0.5 rho |v_air| v_air CdA
    with the power-on drag while the motor burns, the power-off one after, and a parachute's
    CdS alone once one opens (ramped linearly over its inflation time from the area before it).
    Gravity is WGS84 normal gravity at the pad's elevation plus the height; Coriolis is
    -2 Omega x v written here as a cross product. Air and wind come from the site's models
    (``Atmosphere.state``, ``WindProfile.east_north``) directly, not from the engine's 1 m
    table; drag from the vehicle's model, with the Reynolds number per metre computed here.
    The integration restarts at every thrust-curve knot, at burnout and at every parachute
    event, so no kink falls inside a solver step, and events are located by the solver.
    """

    def __init__(self, vehicle, env, rtol=1e-10):
        self.v, self.env, self.rtol = vehicle, env, rtol
        self.motor = vehicle.motor
        self.lat = math.radians(env.latitude_deg)
        self.area = vehicle.reference_area_m2
        self.t_burn = self.motor.burn_time_s
        el, az = math.radians(env.rail_elevation_deg), math.radians(env.rail_azimuth_deg)
        self.rail = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az),
                              math.sin(el)])
        self.omega = (gravity.EARTH_ROTATION_RAD_S * np.array([0.0, math.cos(self.lat),
                                                               math.sin(self.lat)])
                      if env.coriolis else np.zeros(3))
        self.g_const = env.gravity_override_mps2
        #: (time [s], mass [kg]) of the mass the rocket drops on the ascent (a separated body,
        #: tests/test_bodies.py); the integration restarts there
        self.drop = None
        self._dropped = False  # whether the segment being integrated starts after the drop

    def dry_mass(self, t):
        return self.v.dry_mass_kg - (self.drop[1] if self._dropped else 0.0)

    def air(self, z):
        temperature, _, rho = self.env.atmosphere.state(self.env.elevation_m + z)
        return (float(rho), float(atmosphere.speed_of_sound(temperature)),
                float(atmosphere.dynamic_viscosity(temperature)))

    def g(self, z):
        if self.g_const is not None:
            return self.g_const
        return float(gravity.normal_gravity(self.lat, self.env.elevation_m + z))

    def rhs(self, on_rail=False, cds=None):
        """Right-hand side; ``cds`` None = the body's drag, else a parachute's CdS [m^2]: a
        number or a function of t."""
        def f(t, y):
            p, v = y[:3], y[3:]
            rho, sound, mu = self.air(p[2])
            we, wn = (float(x) for x in self.env.wind.east_north(max(p[2], 0.0)))
            vair = v - np.array([we, wn, 0.0])
            speed = float(np.linalg.norm(vair))
            powered = t < self.t_burn
            mass = self.dry_mass(t) + (float(self.motor.propellant_mass(t)) if powered else 0.0)
            thrust = float(self.motor.thrust(t)) if powered else 0.0
            area = cds(t) if callable(cds) else cds
            if area is None or area <= 0.0:
                cd = float(self.v.drag.cd(np.array([speed / sound]),
                                          np.array([rho * speed / mu]),
                                          np.array([powered]))[0])
                area = cd * self.area
            along = self.rail if on_rail or speed == 0.0 else vair / speed
            a = (thrust / mass) * along - (0.5 * rho * speed * area / mass) * vair
            a = a - np.array([0.0, 0.0, self.g(p[2])]) - 2.0 * np.cross(self.omega, v)
            if on_rail:
                a_along = float(a @ self.rail)
                if float(v @ self.rail) <= 0.0 and a_along < 0.0:
                    a_along = 0.0
                a = a_along * self.rail
            return np.concatenate([v, a])
        return f

    def solve(self, f, t0, y0, t1, event=None):
        """Integrate to t1 or to the first event (a function crossing zero downward)."""
        events = None
        if event is not None:
            event.terminal, event.direction = True, -1
            events = [event]
        sol = solve_ivp(f, (t0, t1), y0, method="DOP853", rtol=self.rtol, atol=1e-9,
                        events=events)
        assert sol.status >= 0, sol.message
        if event is not None and sol.t_events[0].size:
            return float(sol.t_events[0][0]), sol.y_events[0][0], True
        return float(sol.t[-1]), sol.y[:, -1], False

    def liftoff(self):
        g0, sin_el = self.g(0.0), self.rail[2]

        def excess(t):
            return float(self.motor.thrust(t)
                         - (self.v.dry_mass_kg + self.motor.propellant_mass(t)) * g0 * sin_el)

        knots = self.motor.time_s
        k = next(i for i, t in enumerate(knots) if excess(t) > 0)
        return knots[0] if k == 0 else brentq(excess, knots[k - 1], knots[k], xtol=1e-14)

    def apogee(self, until=None):
        """(t, y, rail_exit_t, rail_exit_speed) at apogee, or at the time ``until`` before it."""
        t, y = self.liftoff(), np.zeros(6)
        on_rail, exit_t, exit_v = True, math.nan, math.nan
        length = self.env.rail_length_m

        def off_rail(t, y):
            return length - float(y[:3] @ self.rail)

        def vu(t, y):
            return y[5]

        ends = [float(k) for k in self.motor.time_s if k > t]
        for extra in (self.drop[0] if self.drop is not None else None, until):
            if extra is not None and extra > t:
                ends = sorted(ends + [extra])
        ends += [t + 600.0]
        for end in ends:
            if until is not None and t >= until:
                return t, y, exit_t, exit_v
            self._dropped = self.drop is not None and t >= self.drop[0]
            while True:
                t, y, fired = self.solve(self.rhs(on_rail), t, y, end,
                                         off_rail if on_rail else vu)
                if not fired:
                    break
                if not on_rail:
                    return t, y, exit_t, exit_v
                on_rail, exit_t, exit_v = False, t, float(np.linalg.norm(y[3:]))
        raise AssertionError("no apogee")

    def land(self, t, y, chutes):
        """From (t, y) to the ground. ``chutes``: (cds, delay, deploy_altitude or None,
        inflation time) in order. Returns (t, y, main opening time or nan)."""
        def ground(t, y):
            return y[2]

        def at(h):
            return lambda t, y: y[2] - h

        area, t_open = None, math.nan
        for cds, delay, altitude, inflation in chutes:
            if altitude is not None:  # fly on under the current area down to the trigger
                t, y, _ = self.solve(self.rhs(cds=area), t, y, t + 3600.0, at(altitude))
            t_open = t + delay
            t, y, landed = self.solve(self.rhs(cds=area), t, y, t_open, ground)
            if landed:
                return t, y, math.nan
            if inflation > 0:
                a0, a1, t0 = area or 0.0, cds, t_open
                ramp = lambda s, a0=a0, a1=a1, t0=t0, dt=inflation: a0 + (a1 - a0) * min(
                    max((s - t0) / dt, 0.0), 1.0)
                t, y, landed = self.solve(self.rhs(cds=ramp), t, y, t_open + inflation, ground)
                if landed:
                    return t, y, t_open
            area = cds
        t, y, landed = self.solve(self.rhs(cds=area), t, y, t + 3600.0, ground)
        assert landed
        return t, y, t_open


def _reference_outputs(ref, vehicle):
    """The reference's counterparts of the engine's output columns (one rocket)."""
    t_apo, y_apo, t_exit, v_exit = ref.apogee()
    out = {"apogee_altitude_m": y_apo[2], "apogee_time_s": t_apo, "apogee_east_m": y_apo[0],
           "apogee_north_m": y_apo[1], "rail_exit_time_s": t_exit, "rail_exit_speed_mps": v_exit}
    chutes = {c.role: (c.cds_m2, c.delay_s, None if c.deploy == "apogee" else c.deploy_altitude_m,
                       c.inflation_time_s) for c in vehicle.chutes}
    for scenario in vehicle.scenarios:
        flown = [chutes[c.role] for c in vehicle.scenario_chutes(scenario)]
        t, y, t_open = ref.land(t_apo, y_apo, flown)
        out.update({f"landing_{scenario}_time_s": t, f"landing_{scenario}_east_m": y[0],
                    f"landing_{scenario}_north_m": y[1],
                    f"landing_{scenario}_speed_mps": float(np.linalg.norm(y[3:]))})
        if scenario == "main":
            out["main_deploy_time_s"] = t_open
    return out


def _assert_matches(c, ref, rtol, metres):
    """Times, speeds and the apogee to ``rtol`` relative; positions to ``metres``."""
    for name, expected in ref.items():
        if name.endswith(("_east_m", "_north_m")):
            assert abs(c[name] - expected) < metres, (name, c[name], expected)
        else:
            assert relerr(c[name], expected) < rtol, (name, c[name], expected)


def test_vertical_flight_matches_solve_ivp(tmp_path):
    """Calisto's table drag on a vertical rail in still air, with a long drogue delay (6 s after
    apogee) and a long main inflation (4 s), against the independent ``solve_ivp`` solution:
    apogee, rail exit, every landing time and speed and the main's opening to 5e-5 relative
    (observed at most 2.8e-5, the main opening after the 6 s delay; 1e-6 on the apogee).

    The tolerance is sharp for what it guards: the engine flown without the drogue's delay, or
    with an instantly open main, misses the reference by more than 20 times it."""
    drogue = {"cds_m2": 1.0, "deploy": "apogee", "delay_s": 6.0}
    main = {"cds_m2": 10.0, "deploy_altitude_m": 800.0, "delay_s": 1.5, "inflation_time_s": 4.0}
    vehicle = write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956,
                           drogue=drogue, main=main)
    env = write_site(tmp_path, rail_elevation_deg=90.0)
    res = fly(vehicle, env)
    assert res.status_names().tolist() == ["ok"]
    c = {k: v[0] for k, v in res.columns.items()}
    ref = _reference_outputs(PointMassReference(vehicle, env), vehicle)
    _assert_matches(c, ref, rtol=5e-5, metres=1e-6)

    no_delay = fly(vehicle, env, {"drogue_delay_s": 0.0}).columns
    for name in ("landing_drogue_time_s", "main_deploy_time_s"):
        assert relerr(no_delay[name][0], ref[name]) > 20 * 5e-5, name
    instant = write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956,
                           drogue=drogue, main=main | {"inflation_time_s": 0.0}, name="instant")
    assert relerr(fly(instant, env).columns["landing_main_time_s"][0],
                  ref["landing_main_time_s"]) > 20 * 5e-5


def test_fleeman_drag_flight_matches_solve_ivp(tmp_path):
    """The thesis rocket (Fleeman drag, which needs the Reynolds number in flight) on a vertical
    rail in still air against the independent solution, whose Reynolds number per metre
    rho |v| / mu is computed from the atmosphere here: 1e-5 relative (observed 4e-6). The
    point-mass (aligned) model, which the reference is; with the attitude model the ballistic
    descent turns over at apogee instead of falling tail first."""
    vehicle = dataclasses.replace(
        Vehicle.from_config(config.load_rocket(ROOT / "configs" / "thesis-rocket.toml")),
        attitude="aligned")
    assert isinstance(vehicle.drag, aero.FleemanDrag)
    env = write_site(tmp_path, rail_elevation_deg=90.0, elevation_m=919.0, latitude_deg=38.4)
    c = {k: v[0] for k, v in fly(vehicle, env).columns.items()}
    _assert_matches(c, _reference_outputs(PointMassReference(vehicle, env), vehicle),
                    rtol=1e-5, metres=1e-6)


# ---------------------------------------------------------------------------------------------
# 3. terminal descent speed


def test_landing_speed_under_main_is_the_terminal_speed(tmp_path):
    """Under the main the landing speed is sqrt(2 m g / (rho CdS)) at the ground, to 0.1 %.

    Why not exact: the rocket descends into denser air, so the terminal speed falls at about
    v^2 / (2 H) per second (H ~ 9 km, the density scale height) and the real speed lags it; the
    lag and the deceleration it needs come to ~1e-4 relative at v ~ 5 m/s (observed 6e-5), plus
    the 10 m air table (~1e-7). A sea-level pad makes the density the standard's 1.225.
    """
    vehicle = write_rocket(tmp_path, propellant_mass_kg=2.956,
                           drogue={"cds_m2": 1.0, "deploy": "apogee", "delay_s": 1.5},
                           main={"cds_m2": 10.0, "deploy_altitude_m": 800.0, "delay_s": 1.5})
    env = write_site(tmp_path, elevation_m=0.0, latitude_deg=45.0, rail_elevation_deg=90.0)
    res = fly(vehicle, env)
    _, _, rho = env.atmosphere.state(0.0)
    assert float(rho) == pytest.approx(1.225, rel=1e-4)
    g = float(gravity.normal_gravity(math.radians(45.0), 0.0))
    v_terminal = math.sqrt(2 * vehicle.dry_mass_kg * g / (float(rho) * 10.0))
    assert relerr(res.columns["landing_main_speed_mps"][0], v_terminal) < 1e-3
    # the drogue alone also ends at its terminal speed; 0.5 %: at 16 m/s the lag is ten times
    # larger (it goes as v^3), observed 6e-4
    v_drogue = math.sqrt(2 * vehicle.dry_mass_kg * g / (float(rho) * 1.0))
    assert relerr(res.columns["landing_drogue_speed_mps"][0], v_drogue) < 5e-3


def test_descent_under_a_canopy_is_at_the_canopys_terminal_speed_at_every_height(tmp_path):
    """Under a canopy the drag is the canopy's alone (SPEC 2): at heights from 2,500 m to 20 m
    the descent speed is the canopy's terminal speed sqrt(2 m g / (rho CdS)) with local g and
    rho, corrected for the lag behind it: descending into denser air, the terminal speed falls
    at v^2 / (2 H) per second (H the local density scale height) and the speed trails it by
    v_t^2 / (4 g H) relative (from m dv/dt = m g (1 - v^2 / v_t^2) with v = v_t (1 + eps)),
    here 3.5e-3. To 1e-4 relative (observed 3.4e-5, the next order). A small drogue (CdS
    0.3 m^2) makes the body's own drag area 1.7 % of the canopy's, so adding it would slow the
    descent by about 0.85 %, eighty times the tolerance."""
    cds = 0.3
    vehicle = write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956,
                           drogue={"cds_m2": cds, "deploy": "apogee", "delay_s": 0.0})
    env = write_site(tmp_path, rail_elevation_deg=90.0, latitude_deg=45.0)
    track = fly(vehicle, env, record=True).trajectories[0]  # main: under the drogue alone
    under = track["phase"] == "drogue"
    z, speed = track["altitude_m"][under], track["speed_mps"][under]
    body_cda = float(vehicle.drag.cd(np.array([0.1]), None, np.array([False]))[0]
                     ) * vehicle.reference_area_m2
    assert body_cda / cds / 2 > 50 * 1e-4

    def rho(h):
        return float(env.atmosphere.state(env.elevation_m + h)[2])

    for height in (2500.0, 2000.0, 1500.0, 1000.0, 500.0, 100.0, 20.0):
        i = int(np.argmin(abs(z - height)))
        h = z[i]
        g = float(gravity.normal_gravity(math.radians(45.0), env.elevation_m + h))
        scale_height = rho(h) / ((rho(h - 1.0) - rho(h + 1.0)) / 2.0)
        v_t = math.sqrt(2 * vehicle.dry_mass_kg * g / (rho(h) * cds))
        assert relerr(speed[i], v_t * (1 + v_t**2 / (4 * g * scale_height))) < 1e-4, height


# ---------------------------------------------------------------------------------------------
# 4. constant-thrust rail exit


def test_constant_thrust_rail_exit_speed(tmp_path):
    """Flat 1000 N for 10 s, 1 g of propellant on 20 kg, no drag, constant g, rail at 80 deg:
    the rail exit speed is sqrt(2 a L), a = T / m - g sin(80 deg). The mass falls by 3e-5 kg
    (1.5e-6 relative) while on the rail and RK4 is exact for the rest, so 1e-5 relative
    (SPEC asks 0.1 %)."""
    motor = tmp_path / "flat.eng"
    motor.write_text("; constant thrust test motor\nFLAT 75 500 0 0.001 2.0 TEST\n"
                     "0.0 1000.0\n10.0 1000.0\n10.01 0.0\n")
    vehicle = write_rocket(tmp_path, dry_mass_kg=20.0, motor=motor,
                           power_off=write_zero_drag(tmp_path))
    length, elevation = 6.0, 80.0
    env = write_site(tmp_path, rail_length_m=length, rail_elevation_deg=elevation,
                     gravity_override_mps2=G0, wind_speed_mps=3.0, wind_from_deg=90.0)
    res = fly(vehicle, env)
    a = 1000.0 / 20.001 - G0 * math.sin(math.radians(elevation))
    assert relerr(res.columns["rail_exit_speed_mps"][0], math.sqrt(2 * a * length)) < 1e-5
    assert relerr(res.columns["rail_exit_time_s"][0], math.sqrt(2 * length / a)) < 1e-5


# ---------------------------------------------------------------------------------------------
# 5. step convergence (SPEC 2)


@pytest.mark.parametrize("rocket, site", [("thesis-rocket.toml", "aksaray.toml"),
                                          ("calisto.toml", "spaceport-america.toml")])
def test_halving_every_step_moves_apogee_and_landings_little(rocket, site):
    """SPEC 2: halving the step changes the nominal apogee by < 0.1 % and every landing point
    by < 1 m (observed: 2.1e-6 and 0.16 m for the thesis rocket, 2.3e-6 and 0.18 m for
    Calisto)."""
    vehicle, env = example(rocket, site)
    coarse = fly(vehicle, env)
    fine = fly(vehicle, env, schedule=flight.DEFAULT_SCHEDULE.scaled(0.5))
    assert fine.steps > 1.8 * coarse.steps
    assert relerr(coarse.columns["apogee_altitude_m"][0],
                  fine.columns["apogee_altitude_m"][0]) < 1e-3
    for s in vehicle.scenarios:
        d = math.hypot(coarse.columns[f"landing_{s}_east_m"][0]
                       - fine.columns[f"landing_{s}_east_m"][0],
                       coarse.columns[f"landing_{s}_north_m"][0]
                       - fine.columns[f"landing_{s}_north_m"][0])
        assert d < 1.0, (s, d)


@pytest.mark.parametrize("rocket, site", [("thesis-rocket.toml", "aksaray.toml"),
                                          ("calisto.toml", "spaceport-america.toml")])
@pytest.mark.parametrize("turbulent", [False, True])
def test_the_fast_engine_lands_where_the_fine_step_reference_does(rocket, site, turbulent):
    """Issue 10: the default engine (settled canopy descents integrated in height, see
    flight/terminal.py) against the time-stepping engine at a quarter of every step, to the
    ground: landings within 1 m under parachutes and 5 m ballistic, apogee within 0.05 %, on
    three perturbed rockets, with the sites' turbulence (1 m/s, 400 m for Calisto's, which has
    none) and without; landing times within 0.02 s (0.05 s ballistic). Observed over 16
    rockets: at most 0.28 m (Calisto's drogue in turbulence, mostly the ascent's own step
    error, as the time-stepping engine at its default step misses by 0.19 m), 0.27 m
    ballistic, 3e-5 on the apogee; landing times within 0.010 s, 0.022 s ballistic (Calisto's
    fall in still air), and landing speeds within 0.06 m/s (the default time-stepping engine:
    0.19 m/s)."""
    vehicle, env = example(rocket, site)
    turbulence = None
    if turbulent:
        if env.turbulence_std_mps <= 0:
            env = dataclasses.replace(env, turbulence_std_mps=1.0, turbulence_length_m=400.0)
        env = dataclasses.replace(env, turbulence_top_m=6000.0)
        k = env.turbulence_grid().size
        turbulence = wind_mod.draw_turbulence(np.random.default_rng(3), 3, env.turbulence_grid(),
                                              env.turbulence_std_mps, env.turbulence_length_m)
        assert turbulence[0].shape == (3, k)
    params = {k: v[:3] for k, v in _perturbed(7).items() if k not in ("dry_mass_kg",)}
    # the reference steps in time to the ground, and at a quarter of 1 / w everywhere (no
    # relaxed cap for a settled attitude)
    reference = dataclasses.replace(flight.DEFAULT_SCHEDULE, terminal=False,
                                    settled_pitch=flight.DEFAULT_SCHEDULE.pitch).scaled(0.25)
    fast = fly(vehicle, env, params, turbulence=turbulence)
    fine = fly(vehicle, env, params, turbulence=turbulence, schedule=reference)
    assert fast.cells > 0 and fine.cells == 0
    assert fine.steps > 4 * fast.steps
    assert np.all(fast.status == flight.OK)
    c, r = fast.columns, fine.columns
    assert np.all(np.abs(c["apogee_altitude_m"] / r["apogee_altitude_m"] - 1) < 5e-4)
    for s in vehicle.scenarios:
        miss = np.hypot(c[f"landing_{s}_east_m"] - r[f"landing_{s}_east_m"],
                        c[f"landing_{s}_north_m"] - r[f"landing_{s}_north_m"])
        assert np.all(miss < (5.0 if s == "ballistic" else 1.0)), (s, miss)
        assert np.all(np.abs(c[f"landing_{s}_time_s"] - r[f"landing_{s}_time_s"])
                      < (0.05 if s == "ballistic" else 0.02)), s
        assert np.all(np.abs(c[f"landing_{s}_speed_mps"] - r[f"landing_{s}_speed_mps"])
                      < 0.25), s
    miss = np.hypot(c["main_deploy_east_m"] - r["main_deploy_east_m"],
                    c["main_deploy_north_m"] - r["main_deploy_north_m"])
    assert np.all(miss < 1.0)
    if vehicle.attitude == "dynamic":
        assert np.all(np.abs(c["min_stability_cal"] - r["min_stability_cal"]) < 0.01)
        # the largest angle where q >= 10 % of its largest: mostly where q first reaches
        # that, early in the burn (interpolated in q there, see Flight._max_angle_of_attack)
        aoa = np.abs(c["max_angle_of_attack_deg"] - r["max_angle_of_attack_deg"])
        assert np.all(aoa < 0.2), aoa


def test_the_largest_angle_of_attack_is_converged_in_the_step():
    """``max_angle_of_attack_deg`` counts where q is at least 10 % of its largest; for most of
    Calisto's own draws (its file's spreads, thrust misalignment included) the largest is where
    q first reaches that, early in the burn, the angle still falling from the rail exit's. At
    the 0.1 s powered step, the first sample past that threshold came out up to 0.68 deg (a
    third) low against a quarter of the step; interpolated in q at the threshold it is within
    0.2 deg (observed 0.08 deg over 100 rockets, 0.16 deg for the thesis rocket's)."""
    inputs = runner.load_inputs(ROOT / "configs" / "calisto.toml",
                                ROOT / "sites" / "spaceport-america.toml")
    params, turbulence = runner.draw_chunk(inputs, 20261220, 0, 12, "random")
    reference = dataclasses.replace(flight.DEFAULT_SCHEDULE, terminal=False,
                                    settled_pitch=flight.DEFAULT_SCHEDULE.pitch).scaled(0.25)
    c, r = (fly(inputs.vehicle, inputs.env, params, turbulence=turbulence, n=12,
                schedule=s).columns["max_angle_of_attack_deg"]
            for s in (flight.DEFAULT_SCHEDULE, reference))
    assert np.all(r > 0.5)
    assert np.all(np.abs(c - r) < 0.2), (c, r)


def test_the_relaxed_pitch_step_is_inside_rk4s_stability_region():
    """Where the attitude has settled the step may reach ``settled_pitch`` / w: RK4's
    amplification |R(z)| stays below 1 on the whole left half-disk of that radius (0.75 at 2,
    and stability is lost only past about 2.6), so what is left of an oscillation decays."""
    z = flight.DEFAULT_SCHEDULE.settled_pitch * np.exp(1j * np.linspace(np.pi / 2, 1.5 * np.pi,
                                                                         2001))
    r = np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24)
    assert flight.DEFAULT_SCHEDULE.settled_pitch == 2.0 and r.max() < 0.76


def test_a_settled_attitude_relaxes_the_step_only_where_it_has_settled():
    """The relaxed cap saves steps on Calisto (coast and ballistic fall) and leaves the
    apogee within 5e-5 and the ballistic landing within 0.5 m of the flight without it."""
    vehicle, env = example("calisto.toml", "spaceport-america.toml")
    params = {k: v[:4] for k, v in _perturbed(7).items() if k not in ("dry_mass_kg",)}
    strict = dataclasses.replace(flight.DEFAULT_SCHEDULE, settled_pitch=1.0)
    fast, slow = fly(vehicle, env, params), fly(vehicle, env, params, schedule=strict)
    assert fast.steps < 0.9 * slow.steps
    c, r = fast.columns, slow.columns
    assert np.all(np.abs(c["apogee_altitude_m"] / r["apogee_altitude_m"] - 1) < 5e-5)
    miss = np.hypot(c["landing_ballistic_east_m"] - r["landing_ballistic_east_m"],
                    c["landing_ballistic_north_m"] - r["landing_ballistic_north_m"])
    assert np.all(miss < 0.5)


# ---------------------------------------------------------------------------------------------
# 6. wind drift


def test_constant_west_wind_carries_the_main_landing_east(tmp_path):
    """A 5 m/s wind from 270 deg carries the main descent east by about 5 m/s times the time from
    apogee to landing, to 15 %: the rocket reaches apogee moving west (it weathercocked into
    the wind on the way up) and takes some seconds under the drogue to pick up the wind's
    speed, so the drift falls short of the full wind run by about 9 % here (1213 m of 1336 m).
    """
    vehicle = write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956,
                           drogue={"cds_m2": 1.0, "deploy": "apogee", "delay_s": 1.5},
                           main={"cds_m2": 10.0, "deploy_altitude_m": 800.0, "delay_s": 1.5})
    calm = fly(vehicle, write_site(tmp_path, rail_elevation_deg=85.0, name="calm")).columns
    windy = fly(vehicle, write_site(tmp_path, rail_elevation_deg=85.0, wind_speed_mps=5.0,
                                    wind_from_deg=270.0, name="windy")).columns

    def drift(c, q):
        return c[f"landing_main_{q}_m"][0] - c[f"apogee_{q}_m"][0]

    descent = windy["landing_main_time_s"][0] - windy["apogee_time_s"][0]
    east = drift(windy, "east") - drift(calm, "east")
    assert 0.85 * 5.0 * descent < east < 5.0 * descent
    # weathercocking into the wind moves the apogee upwind (west) on the way up
    assert windy["apogee_east_m"][0] < calm["apogee_east_m"][0] - 100.0
    assert windy["landing_main_east_m"][0] > calm["landing_main_east_m"][0] + 100.0
    # a wind along east changes the descent's north drift little (observed 1 %; the north
    # landings differ by 34 m, mostly from the ascent's changed path)
    assert abs(drift(windy, "north") - drift(calm, "north")) < 0.05 * east


# ---------------------------------------------------------------------------------------------
# 7-9. per-rocket failures and batching


def _perturbed(n):
    """Seven rockets that differ in everything the engine reads per rocket."""
    return {"thrust_scale": np.linspace(0.95, 1.05, n),
            "burn_time_scale": np.linspace(1.03, 0.97, n),
            "cd_scale": np.linspace(1.1, 0.9, n),
            "dry_mass_kg": np.linspace(24.0, 25.0, n),
            "rail_elevation_deg": np.linspace(83.0, 89.0, n),
            "rail_azimuth_deg": np.linspace(-5.0, 5.0, n),
            "wind_speed_scale": np.linspace(0.5, 1.5, n),
            "wind_from_offset_deg": np.linspace(-20.0, 20.0, n),
            "drogue_cds_m2": np.linspace(0.6, 0.8, n),
            "drogue_delay_s": np.linspace(0.5, 2.0, n),
            "main_cds_m2": np.linspace(6.0, 7.0, n),
            "main_deploy_altitude_m": np.linspace(430.0, 470.0, n)}


def _take(params, idx):
    return {k: np.asarray(v)[idx] for k, v in params.items()}


def test_a_batch_flies_exactly_as_each_rocket_alone():
    """Vectorisation and active-set compaction change nothing: every output of a batch of 7
    equals, bit for bit (assert_array_equal), that of the same rocket flown alone. Exact
    equality holds because every operation is elementwise per row and a row's step size
    depends on its own state only."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    params = _perturbed(7)
    batch = fly(vehicle, env, params)
    assert batch.status_names().tolist() == ["ok"] * 7
    # rockets land at different times, so compaction happens in the batch and never alone
    assert np.unique(batch.columns["landing_main_time_s"]).size == 7
    for i in range(7):
        alone = fly(vehicle, env, _take(params, [i]))
        columns_equal(batch, alone, [i], [0])
    # and in another order and grouping
    order = [6, 2, 4, 0]
    sub = fly(vehicle, env, _take(params, order))
    columns_equal(batch, sub, order, slice(None))
    # and cut into batches of at most 3, as fly() does above MAX_BATCH
    cut = fly(vehicle, env, params, max_batch=3)
    columns_equal(batch, cut, slice(None), slice(None))
    assert cut.steps == batch.steps


def test_nonfinite_rocket_is_flagged_and_leaves_the_others_alone():
    """A rocket whose wind turns NaN in flight ends `nonfinite`; the others' outputs are
    bit-identical to flying them without it (exact equality holds, as in the batching test).
    A NaN input is caught before flight as `invalid_input`, with the same guarantee."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    params = _take(_perturbed(7), [0, 3, 6])
    k = env.turbulence_grid().size
    te, tn = np.zeros((3, k)), np.zeros((3, k))
    te[1, 20:] = np.nan  # NaN wind from 20 grid steps up: rocket 1 flies, then breaks
    res = fly(vehicle, env, params, turbulence=(te, tn))
    assert res.status_names().tolist() == ["ok", "nonfinite", "ok"]
    assert np.isnan(res.columns["landing_main_time_s"][1])
    others = fly(vehicle, env, _take(params, [0, 2]), turbulence=(te[[0, 2]], tn[[0, 2]]))
    columns_equal(res, others, [0, 2], slice(None))

    bad = dict(params, dry_mass_kg=np.array([24.4, np.nan, 24.4]))
    res = fly(vehicle, env, bad)
    assert res.status_names().tolist() == ["ok", "invalid_input", "ok"]
    assert all(np.isnan(res.columns[c][1]) for c in ("apogee_altitude_m",
                                                      "landing_ballistic_time_s"))
    others = fly(vehicle, env, _take(bad, [0, 2]))
    columns_equal(res, others, [0, 2], slice(None))


def test_no_liftoff_and_max_time():
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    params = {"thrust_scale": [1.0, 0.01, 1.0], "dry_mass_kg": [24.4, 24.4, 24.0]}
    res = fly(vehicle, env, params)
    assert res.status_names().tolist() == ["ok", "no_liftoff", "ok"]
    assert np.isnan(res.columns["rail_exit_time_s"][1])
    assert np.isnan(res.columns["apogee_altitude_m"][1])
    others = fly(vehicle, env, _take(params, [0, 2]))
    columns_equal(res, others, [0, 2], slice(None))

    # a huge dry mass never leaves the pad either
    assert fly(vehicle, env, {"dry_mass_kg": 1e4}).status_names().tolist() == ["no_liftoff"]

    # 100 s: apogee (~27 s) and the ballistic fall (~56 s) fit, the parachute descents do not
    short = dataclasses.replace(flight.DEFAULT_SCHEDULE, max_time_s=100.0)
    res = fly(vehicle, env, schedule=short)
    assert res.status_names().tolist() == ["ok"]  # the ascent is fine; two descents are not
    assert [res.status_names(s)[0] for s in SCENARIOS] == ["max_time", "max_time", "ok"]
    assert np.isfinite(res.columns["apogee_altitude_m"][0])
    assert np.isfinite(res.columns["landing_ballistic_time_s"][0])
    assert np.isnan(res.columns["landing_main_time_s"][0])
    assert np.isnan(res.columns["landing_drogue_time_s"][0])
    tiny = dataclasses.replace(flight.DEFAULT_SCHEDULE, max_time_s=1.0)
    res = fly(vehicle, env, schedule=tiny, n=2)
    assert res.status_names().tolist() == ["max_time"] * 2
    assert np.all(np.isnan(res.columns["apogee_time_s"]))


# ---------------------------------------------------------------------------------------------
# 10. WGS84 landing points


def test_landing_lat_lon_are_the_enu_points_on_wgs84():
    vehicle, env = example("calisto.toml", "spaceport-america.toml")
    res = fly(vehicle, env, _take(_perturbed(3), slice(None)) | {"dry_mass_kg": 16.241})
    for s in SCENARIOS:
        e, n = res.columns[f"landing_{s}_east_m"], res.columns[f"landing_{s}_north_m"]
        lat, lon, _ = geo.enu_to_geodetic(e, n, 0.0, env.latitude_deg, env.longitude_deg,
                                          env.elevation_m)
        np.testing.assert_allclose(res.columns[f"landing_{s}_lat_deg"], lat, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.columns[f"landing_{s}_lon_deg"], lon, rtol=0, atol=1e-12)
        # and back, on the tangent plane (up = 0)
        h = geo.enu_to_geodetic(e, n, 0.0, env.latitude_deg, env.longitude_deg,
                                env.elevation_m)[2]
        e2, n2, u2 = geo.geodetic_to_enu(lat, lon, h, env.latitude_deg, env.longitude_deg,
                                         env.elevation_m)
        np.testing.assert_allclose(e2, e, atol=1e-6)
        np.testing.assert_allclose(n2, n, atol=1e-6)
    # 50 km out, the round trip is still within 0.1 m
    for east, north in ((50000.0, 0.0), (0.0, -50000.0), (35355.0, 35355.0)):
        lat, lon, h = geo.enu_to_geodetic(east, north, 0.0, env.latitude_deg,
                                          env.longitude_deg, env.elevation_m)
        e2, n2, u2 = geo.geodetic_to_enu(lat, lon, h, env.latitude_deg, env.longitude_deg,
                                         env.elevation_m)
        assert math.hypot(e2 - east, n2 - north) < 0.1 and abs(u2) < 0.1


# ---------------------------------------------------------------------------------------------
# 11. the embedded default against the independent solution


def test_thesis_rocket_at_aksaray_matches_solve_ivp():
    """The embedded default exactly as flown (Fleeman drag, an 85 deg rail, the site's
    power-law wind from 300 deg, Earth rotation) against the independent solution of the same
    inputs. Apogee and every time to 2e-5 relative (observed 7e-6), every position to 0.5 m
    (observed 0.27 m, from the engine's 1 m wind table in the last metres above the ground,
    where the power law is steepest); landing speeds to 2 % (observed 1.1 % under the main:
    the horizontal part lags the wind of those last metres). The apogee is about 3,000 m, the
    thesis's design goal, but the dry mass was chosen for that, so only this comparison tests
    the flight. Flown with the point-mass (aligned) model, which the reference is."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    vehicle = dataclasses.replace(vehicle, attitude="aligned")
    res = fly(vehicle, env)
    assert res.status_names().tolist() == ["ok"]
    c = {k: v[0] for k, v in res.columns.items()}
    ref = _reference_outputs(PointMassReference(vehicle, env), vehicle)
    speeds = {k: ref.pop(k) for k in list(ref) if k.startswith("landing_") and "speed" in k}
    _assert_matches(c, ref, rtol=2e-5, metres=0.5)
    for name, expected in speeds.items():
        assert relerr(c[name], expected) < 0.02, name


# ---------------------------------------------------------------------------------------------
# 12. turbulence


def test_turbulence_moves_landings_and_zero_turbulence_changes_nothing():
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    n, k = 3, env.turbulence_grid().size
    rng = np.random.default_rng(7)
    te, tn = (rng.normal(0.0, 1.0, (n, k)) for _ in range(2))
    base = fly(vehicle, env, n=n)
    zero = fly(vehicle, env, n=n, turbulence=(np.zeros((n, k)), np.zeros((n, k))))
    columns_equal(base, zero)
    turb = fly(vehicle, env, n=n, turbulence=(te, tn))
    assert turb.status_names().tolist() == ["ok"] * n
    for s in SCENARIOS:
        moved = np.hypot(turb.columns[f"landing_{s}_east_m"] - base.columns[f"landing_{s}_east_m"],
                         turb.columns[f"landing_{s}_north_m"]
                         - base.columns[f"landing_{s}_north_m"])
        assert np.all(moved > 1.0), (s, moved)
    # each rocket has its own profile: three rockets, three landings
    assert np.unique(turb.columns["landing_main_east_m"]).size == n
    with pytest.raises(ValueError, match="turbulence"):
        fly(vehicle, env, n=n, turbulence=(te[:, :-1], tn[:, :-1]))


def test_a_main_opening_at_apogee_is_recorded_at_apogee():
    """Deploy altitude above apogee and no delay: the main opens at the apogee instant, and the
    deployment columns say so (not one step later)."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    res = fly(vehicle, env, {"main_deploy_altitude_m": 9000.0, "drogue_delay_s": 0.0})
    c = res.columns
    assert c["main_deploy_time_s"][0] == c["apogee_time_s"][0]
    assert c["main_deploy_east_m"][0] == c["apogee_east_m"][0]
    assert c["main_deploy_north_m"][0] == c["apogee_north_m"][0]


def test_every_recorded_trajectory_ends_on_the_ground():
    """Rows leave the working arrays when they finish; their last state is still recorded."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    res = fly(vehicle, env, {"dry_mass_kg": [24.0, 24.4, 24.8]}, record=True)
    assert sorted(res.trajectories) == list(range(9))
    for row, tr in res.trajectories.items():
        assert tr["phase"][-1] == "landed", row
        assert abs(tr["altitude_m"][-1]) < 0.05, row
    assert res.trajectories[0]["phase"][0] == "rail"  # ascent and main descent: one flight


def test_the_wind_table_follows_a_power_law_near_the_ground():
    """The engine's table must not flatten the steep power law where the rocket leaves the rail
    (a 10 m grid gave 4.0 m/s at 5 m where the law gives 7.3 m/s)."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    engine = flight.Flight(vehicle, env, n=1)
    h = np.array([2.5, 4.0, 5.5, 6.5, 9.0, 14.0, 30.0])
    we, wn = engine.forces.lookup(h)[2:4]
    te, tn = env.wind.east_north(h)
    np.testing.assert_allclose(np.hypot(we, wn), np.hypot(te, tn), rtol=0.01)


# ---------------------------------------------------------------------------------------------
# 13. Coriolis against its first-order closed form


def _coriolis_first_order(latitude_deg, elevation_deg, azimuth_deg, rail_length_m, exit_speed,
                          g=G0):
    """First-order (in Earth's rate omega) Coriolis shift of a vacuum flight's apogee and landing.

    The rocket leaves a straight rail of length L at (elevation, azimuth) with speed v along it
    and flies in vacuum under constant g. To zeroth order v(t) = v0 - g t e_up, so the Coriolis
    acceleration -2 Omega x v(t) = A + B t with A = -2 Omega x v0, B = 2 g Omega x e_up, and the
    displacement it adds is A t^2 / 2 + B t^3 / 6 (Omega = omega (0, cos phi, sin phi) in ENU).
    The vertical part of that displacement moves the instant of landing (and the vertical rate
    the instant of apogee), which moves the point along the zeroth-order horizontal velocity.
    For a vertical shot from the ground this is the textbook (4/3) omega cos(phi)
    sqrt(8 h^3 / g) westward (Landau & Lifshitz, *Mechanics*, sec. 39, problem 1). Returns the
    (east, north) shifts [m] of the landing and of the apogee.
    """
    el, az, phi = (math.radians(x) for x in (elevation_deg, azimuth_deg, latitude_deg))
    u = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])
    p0, v0 = rail_length_m * u, exit_speed * u
    omega = gravity.EARTH_ROTATION_RAD_S * np.array([0.0, math.cos(phi), math.sin(phi)])
    a, b = -2.0 * np.cross(omega, v0), 2.0 * g * np.cross(omega, [0.0, 0.0, 1.0])
    t_land = (v0[2] + math.sqrt(v0[2] ** 2 + 2 * g * p0[2])) / g
    d_land = a * t_land**2 / 2 + b * t_land**3 / 6
    landing = d_land[:2] + v0[:2] * (-d_land[2] / (v0[2] - g * t_land))
    t_apo = v0[2] / g
    d_apo = a * t_apo**2 / 2 + b * t_apo**3 / 6
    dvu_apo = a[2] * t_apo + b[2] * t_apo**2 / 2
    apogee = d_apo[:2] + v0[:2] * (dvu_apo / g)
    return landing, apogee


@pytest.mark.parametrize("latitude_deg, elevation_deg, azimuth_deg", [
    (38.4, 90.0, 0.0), (-33.0, 90.0, 0.0), (45.0, 60.0, 90.0), (45.0, 60.0, 0.0),
    (60.0, 75.0, 200.0)])
def test_coriolis_shift_of_a_vacuum_flight_is_the_first_order_closed_form(
        tmp_path, latitude_deg, elevation_deg, azimuth_deg):
    """A 0.05 s kick burns out on a 10 m rail; from there the flight is a vacuum arc. The
    engine's Coriolis shift (Earth rotation on minus off) of apogee and ballistic landing
    matches the first-order closed form to 1 % of the shift (observed: 1e-5 for a vertical
    shot, where the shift is ~13 m west in both hemispheres; up to 0.35 % on inclined rails,
    the second-order terms in omega T ~ 3e-3). A flipped sign or a dropped sin/cos term is
    off by 100 % or more."""
    motor = tmp_path / "kick.eng"
    motor.write_text("; a kick\nKICK 75 500 0 0.001 2.0 TEST\n"
                     "0.0 100000.0\n0.05 100000.0\n0.051 0.0\n")
    vehicle = write_rocket(tmp_path, dry_mass_kg=20.0, motor=motor,
                           power_off=write_zero_drag(tmp_path))
    spun, still = (
        fly(vehicle, write_site(tmp_path, latitude_deg=latitude_deg, rail_length_m=10.0,
                                rail_elevation_deg=elevation_deg, rail_azimuth_deg=azimuth_deg,
                                gravity_override_mps2=G0, coriolis=on, name=f"c{on}")).columns
        for on in (True, False))
    assert spun["burnout_time_s"][0] < spun["rail_exit_time_s"][0]  # the arc starts at exit
    landing, apogee = _coriolis_first_order(latitude_deg, elevation_deg, azimuth_deg, 10.0,
                                            spun["rail_exit_speed_mps"][0])
    for where, expected in (("landing_ballistic", landing), ("apogee", apogee)):
        shift = np.array([spun[f"{where}_{q}_m"][0] - still[f"{where}_{q}_m"][0]
                          for q in ("east", "north")])
        assert np.linalg.norm(shift - expected) < 0.01 * np.linalg.norm(expected), (
            where, shift, expected)
    if elevation_deg == 90.0:  # the textbook case: west in either hemisphere
        h = spun["apogee_altitude_m"][0]
        west = 4 / 3 * gravity.EARTH_ROTATION_RAD_S * math.cos(math.radians(latitude_deg)) * (
            math.sqrt(8 * h**3 / G0))
        shift_east = spun["landing_ballistic_east_m"][0] - still["landing_ballistic_east_m"][0]
        # (1 %: the closed form launches from the ground, this rocket from 10 m up the rail)
        assert relerr(-shift_east, west) < 0.01


# ---------------------------------------------------------------------------------------------
# 14. directions: wind, rail azimuth, mirror symmetry


def _chuted_rocket(tmp_path):
    return write_rocket(tmp_path, power_on=CALISTO_ON, propellant_mass_kg=2.956,
                        drogue={"cds_m2": 1.0, "deploy": "apogee", "delay_s": 1.5},
                        main={"cds_m2": 10.0, "deploy_altitude_m": 800.0, "delay_s": 1.5})


def _bearing_deg(east, north):
    return math.degrees(math.atan2(east, north)) % 360.0


def _angle_between_deg(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("from_deg", [0.0, 45.0, 90.0, 180.0, 270.0])
def test_a_constant_wind_carries_the_descent_downwind(tmp_path, from_deg):
    """A 6 m/s wind from `from_deg` carries the descent (landing minus apogee) towards
    from + 180 within a degree, under drogue and main (vertical rail, Earth rotation on;
    observed within 0.03 deg). A sign error in either wind component points some of these
    five directions wrong by 90 deg or more."""
    vehicle = _chuted_rocket(tmp_path)
    env = write_site(tmp_path, rail_elevation_deg=90.0, wind_speed_mps=6.0,
                     wind_from_deg=from_deg, coriolis=True)
    c = fly(vehicle, env).columns
    for scenario in ("main", "drogue"):
        drift = [c[f"landing_{scenario}_{q}_m"][0] - c[f"apogee_{q}_m"][0]
                 for q in ("east", "north")]
        assert math.hypot(*drift) > 500.0
        assert _angle_between_deg(_bearing_deg(*drift), from_deg + 180.0) < 1.0, (
            scenario, drift)


@pytest.mark.parametrize("azimuth_deg", [0.0, 90.0, 200.0])
def test_the_rail_azimuth_puts_the_apogee_on_its_bearing(tmp_path, azimuth_deg):
    """Still air, 80 deg rail: the apogee lies on the rail's bearing within 0.5 deg (Earth
    rotation on: its shift of a few metres on ~1.2 km is up to 0.34 deg); leaving the azimuth in
    degrees, or swapping sin and cos, misses all but one of these by tens of degrees."""
    vehicle = _chuted_rocket(tmp_path)
    env = write_site(tmp_path, rail_elevation_deg=80.0, rail_azimuth_deg=azimuth_deg,
                     coriolis=True)
    c = fly(vehicle, env).columns
    east, north = c["apogee_east_m"][0], c["apogee_north_m"][0]
    assert math.hypot(east, north) > 300.0
    assert _angle_between_deg(_bearing_deg(east, north), azimuth_deg) < 0.5


@pytest.mark.parametrize("rocket, site", [("thesis-rocket.toml", "aksaray.toml"),
                                          ("calisto.toml", "spaceport-america.toml")])
def test_mirrored_wind_and_rail_give_mirrored_landings(rocket, site):
    """The example rockets in their sites' power-law wind, with the wind direction and the rail
    azimuth mirrored in the north axis (theta -> 360 - theta), land mirrored: east -> -east,
    north unchanged, to 1 mm (Earth rotation off, since it breaks the symmetry)."""
    vehicle, env = example(rocket, site)
    cfg = config.load_site(ROOT / "sites" / site).wind
    results = []
    for sign in (1.0, -1.0):
        w = wind_mod.power_law(cfg.speed_mps, cfg.reference_height_m, cfg.exponent,
                               (sign * 40.0) % 360.0)
        mirrored = dataclasses.replace(env, wind=w, coriolis=False,
                                       rail_azimuth_deg=sign * 25.0)
        results.append(fly(vehicle, mirrored).columns)
    right, left = results
    for where in ["apogee"] + [f"landing_{s}" for s in vehicle.scenarios]:
        assert abs(right[f"{where}_east_m"][0]) > 10.0, where
        assert right[f"{where}_east_m"][0] == pytest.approx(-left[f"{where}_east_m"][0],
                                                            abs=1e-3), where
        assert right[f"{where}_north_m"][0] == pytest.approx(left[f"{where}_north_m"][0],
                                                             abs=1e-3), where


# ---------------------------------------------------------------------------------------------
# 15. the attitude model


def test_attitude_model_weathercocks_at_the_rate_its_stability_gives():
    """Calisto with its stability inputs: in still air it flies as the zero-angle-of-attack
    model does (apogee within 0.3 %, observed 0.15 %); in a 5 m/s crosswind it turns into
    the wind, but far less than the aligned model's instant turn (observed apogee 359 m
    upwind against 1,166 m; RocketPy 6-DoF 441 m). The largest angle of attack counts only
    where q is at least 10 % of its largest (issue 19): the wind's angle at rail exit,
    atan(5 / 26.2) = 10.8 deg, comes at q ~ 1 % of max q and is left out; what is left is
    the weathercocking's few degrees (observed 1.5)."""
    vehicle, env = example("calisto.toml", "spaceport-america.toml")
    assert vehicle.attitude == "dynamic"
    aligned = dataclasses.replace(vehicle, attitude="aligned")
    calm = dataclasses.replace(env, wind=wind_mod.constant(0.0, 0.0))
    still, still_aligned = (fly(v, calm).columns for v in (vehicle, aligned))
    assert relerr(still["apogee_altitude_m"][0], still_aligned["apogee_altitude_m"][0]) < 3e-3
    assert 2.0 < still["rail_exit_stability_cal"][0] < 2.5  # RocketPy's static margin 2.19 at t=0
    windy = dataclasses.replace(env, wind=wind_mod.constant(5.0, 270.0))
    dyn, alg = (fly(v, windy).columns for v in (vehicle, aligned))
    assert -600.0 < dyn["apogee_east_m"][0] < -250.0
    assert alg["apogee_east_m"][0] < -1000.0
    at_exit = math.degrees(math.atan2(5.0, dyn["rail_exit_speed_mps"][0]))
    assert 0.5 < dyn["max_angle_of_attack_deg"][0] < 0.3 * at_exit
    assert np.isnan(alg["max_angle_of_attack_deg"][0])


def test_max_angle_of_attack_counts_only_steps_at_a_tenth_of_max_q(monkeypatch):
    """max_angle_of_attack_deg against every step's (q, alpha) kept without pruning: the
    largest alpha among the steps with q >= 0.1 max q of the same rocket, for rockets in
    different winds (the pruned, streamed reduction loses nothing)."""
    vehicle, env = example("calisto.toml", "spaceport-america.toml")
    env = dataclasses.replace(env, wind=wind_mod.constant(6.0, 270.0))
    seen = []
    original = flight_engine.Flight._aoa_candidates

    def keep_all(self, rocket, q, alpha):
        seen.append((rocket.copy(), q.copy(), alpha.copy()))
        original(self, rocket, q, alpha)

    monkeypatch.setattr(flight_engine.Flight, "_aoa_candidates", keep_all)
    params = {"wind_speed_scale": np.array([0.2, 1.0, 2.0]),
              "wind_from_offset_deg": np.array([0.0, 90.0, 200.0])}
    out = fly(vehicle, env, params).columns
    r, q, alpha = (np.concatenate([x[i] for x in seen]) for i in range(3))
    for k in range(3):
        m = r == k
        top = q[m].max()
        assert top == pytest.approx(out["max_q_pa"][k], rel=1e-12)
        expected = alpha[m][q[m] >= 0.1 * top].max()
        assert out["max_angle_of_attack_deg"][k] == pytest.approx(expected, rel=1e-6)
        assert out["max_angle_of_attack_deg"][k] < alpha[m].max()  # the threshold acts


def test_a_failed_ballistic_descent_leaves_the_parachute_landings():
    """SPEC 2: each scenario of each rocket has its own status. The ballistic descents of two
    rockets are broken on purpose (their rates turn NaN below 500 m): their
    landing_ballistic_status is nonfinite and their ballistic landing NaN, while the ascent's
    status stays ok and the main and drogue landings are bit for bit those of an unbroken
    flight. A scenario the rocket does not have is not_flown, and a rocket that never lifts
    off has no_liftoff in every scenario."""
    vehicle, env = example("thesis-rocket.toml", "aksaray.toml")
    params = {"dry_mass_kg": np.array([24.0, 24.8])}
    good = fly(vehicle, env, params)
    engine = flight.Flight(vehicle, env, params)
    ballistic = SCENARIOS.index("ballistic")

    class Broken(type(engine.forces)):
        def __call__(self, t, y, rows, descent=False, extras=False):
            result = super().__call__(t, y, rows, descent, extras)
            dy = result[0] if extras else result
            if descent:
                dy[:, (rows.a["scenario"] == ballistic) & (y[2] < 500.0)] = np.nan
            return result

    engine.forces.__class__ = Broken
    res = engine.run()
    assert res.status_names().tolist() == ["ok", "ok"]
    assert res.status_names("ballistic").tolist() == ["nonfinite"] * 2
    assert np.all(np.isnan(res.columns["landing_ballistic_east_m"]))
    for s in ("main", "drogue"):
        assert res.status_names(s).tolist() == ["ok", "ok"]
        for q in ("time_s", "east_m", "north_m", "speed_mps"):
            np.testing.assert_array_equal(res.columns[f"landing_{s}_{q}"],
                                          good.columns[f"landing_{s}_{q}"])

    one_chute = dataclasses.replace(vehicle, chutes=vehicle.chutes[1:],
                                    scenarios=("main", "ballistic"))
    res = fly(one_chute, env, {"thrust_scale": np.array([1.0, 0.01])})
    assert res.status_names().tolist() == ["ok", "no_liftoff"]
    assert res.status_names("drogue").tolist() == ["not_flown"] * 2
    assert res.status_names("main").tolist() == ["ok", "no_liftoff"]
