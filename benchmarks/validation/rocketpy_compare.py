"""Fly RocketPy's reference rocket Calisto in RocketPy (6-DoF) and in dispersion (3-DoF).

SPEC section 4 asks that the nominal apogee agree with RocketPy 6-DoF on the same rocket, motor
and drag table in still air within 2 %. This script measures that and more, and prints tables;
it asserts nothing and is not run by the tests.

Both programs get the same inputs:

* motor: ``dispersion/data/motors/Cesaroni_M1670.eng``; RocketPy's ``SolidMotor`` with the
  grain geometry of its Calisto example (5 grains, 1815 kg/m3, 33/15 mm radii, 120 mm: 2.956 kg
  of propellant), dispersion with ``propellant_mass_kg = 2.956``. Both burn propellant in
  proportion to the impulse delivered (RocketPy: constant exhaust velocity).
* rocket: 14.426 kg without motor + 1.815 kg motor case (dispersion's dry mass 16.241 kg),
  radius 0.0635 m, power-off / power-on drag tables
  ``dispersion/data/drag/calisto_power{Off,On}DragCurve.csv`` (Mach only).
  RocketPy's geometry (nose, fins, tail, rail buttons, inertias) is that of its "first
  simulation" example, except: fin cant angle 0 (the example has 0.5 deg, which spins the
  rocket; dispersion has no roll) and no NACA 0012 airfoil file (RocketPy's default flat-plate
  lift slope; the airfoil only changes the fins' normal-force slope, i.e. stability dynamics).
* recovery: drogue CdS 1.0 m2 at apogee + 1.5 s, main CdS 10.0 m2 at 800 m AGL + 1.5 s (as in
  ``configs/calisto.toml``); scenario ``drogue`` is a RocketPy rocket with the drogue only and
  ``ballistic`` one with no parachute.
* site: Spaceport America (32.990254, -106.974998, 1400 m), standard atmosphere, rail 5.2 m,
  heading 0, inclination 85 deg and 90 deg; still air, and 5 m/s from 270 deg (blowing east).
  RocketPy's default gravity (Somigliana, with height) and Earth rotation (Coriolis) are on, as
  are dispersion's (WGS84 normal gravity with height, Coriolis).

Rail length: both are given 5.2 m, but RocketPy leaves the rail when the upper rail button
passes the rail's end with the nozzle starting at the rail's foot, i.e. after the centre of mass
has travelled ``Flight.effective_1rl`` = 5.2 - |nozzle - upper button| = 3.863 m, whereas
dispersion's rocket travels the full rail length. The tables therefore also show dispersion with
rail length = RocketPy's effective_1rl ("disp @rl_eff").

Usage (RocketPy lives in its own venv, not the project's)::

    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install rocketpy==1.13.0
    /tmp/rpy/bin/pip install -e /work/main
    /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py            # all cases, timing, diagnostics
    /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py --quick    # still air 85 deg only, no timing

Without RocketPy importable it prints why and exits 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))  # run from a checkout even if dispersion is not installed

try:
    import rocketpy
    from rocketpy import Environment as RpyEnvironment
    from rocketpy import Flight as RpyFlight
    from rocketpy import PointMassMotor, PointMassRocket
    from rocketpy import Rocket as RpyRocket
    from rocketpy import SolidMotor
except ImportError as exc:  # pragma: no cover - depends on the interpreter
    rocketpy = None
    _IMPORT_ERROR = exc

from dispersion import atmosphere, config, gravity
from dispersion import wind as wind_mod
from dispersion.flight import Environment, Vehicle, fly

MOTOR_FILE = ROOT / "dispersion" / "data" / "motors" / "Cesaroni_M1670.eng"
DRAG_OFF = ROOT / "dispersion" / "data" / "drag" / "calisto_powerOffDragCurve.csv"
DRAG_ON = ROOT / "dispersion" / "data" / "drag" / "calisto_powerOnDragCurve.csv"
ROCKET_TOML = ROOT / "configs" / "calisto.toml"

SITE = dict(latitude=32.990254, longitude=-106.974998, elevation=1400.0)
RAIL_LENGTH_M = 5.2
HEADING_DEG = 0.0
SCENARIOS = ("main", "drogue", "ballistic")


# ---------------------------------------------------------------------------------------------
# RocketPy side


def rpy_environment(wind_u=0.0, wind_v=0.0):
    env = RpyEnvironment(latitude=SITE["latitude"], longitude=SITE["longitude"],
                         elevation=SITE["elevation"])
    if wind_u or wind_v:
        # pressure/temperature None: RocketPy keeps its ISA profiles
        env.set_atmospheric_model(type="custom_atmosphere", wind_u=wind_u, wind_v=wind_v)
    else:
        env.set_atmospheric_model(type="standard_atmosphere")
    return env


def rpy_motor():
    return SolidMotor(
        thrust_source=str(MOTOR_FILE),
        dry_mass=1.815,
        dry_inertia=(0.125, 0.125, 0.002),
        nozzle_radius=33 / 1000,
        grain_number=5,
        grain_density=1815,
        grain_outer_radius=33 / 1000,
        grain_initial_inner_radius=15 / 1000,
        grain_initial_height=120 / 1000,
        grain_separation=5 / 1000,
        grains_center_of_mass_position=0.397,
        center_of_dry_mass_position=0.317,
        nozzle_position=0,
        burn_time=3.9,
        throat_radius=11 / 1000,
        coordinate_system_orientation="nozzle_to_combustion_chamber",
    )


def _chute_kwargs(canopy_m):
    # RocketPy adds the air in the canopy to the mass under a parachute: about
    # rho 2/3 pi r^2 h (porosity 0.0432 makes the coefficient ~1), 6-7 kg for the example's
    # r = h = 1.5 m on both canopies. dispersion has no added mass.
    return dict(sampling_rate=105, lag=1.5, radius=canopy_m, height=canopy_m, porosity=0.0432)


def rpy_calisto(scenario="main", cant_deg=0.0, canopy_m=1.5):
    """RocketPy's Calisto; ``scenario`` picks the parachutes (main: drogue + main)."""
    rocket = RpyRocket(
        radius=127 / 2000,
        mass=14.426,
        inertia=(6.321, 6.321, 0.034),
        power_off_drag=str(DRAG_OFF),
        power_on_drag=str(DRAG_ON),
        center_of_mass_without_motor=0,
        coordinate_system_orientation="tail_to_nose",
    )
    rocket.add_motor(rpy_motor(), position=-1.255)
    rocket.set_rail_buttons(upper_button_position=0.0818, lower_button_position=-0.6182,
                            angular_position=45)
    rocket.add_nose(length=0.55829, kind="von karman", position=1.278)
    rocket.add_trapezoidal_fins(n=4, root_chord=0.120, tip_chord=0.060, span=0.110,
                                position=-1.04956, cant_angle=cant_deg)
    rocket.add_tail(top_radius=0.0635, bottom_radius=0.0435, length=0.060, position=-1.194656)
    return _add_chutes(rocket, scenario, canopy_m)


def _add_chutes(rocket, scenario, canopy_m):
    """Calisto's parachutes for a scenario: main (800 m) and drogue (apogee), drogue only, or
    none (ballistic)."""
    chute = _chute_kwargs(canopy_m)
    if scenario == "main":
        rocket.add_parachute(name="main", cd_s=10.0, trigger=800, **chute)
    if scenario in ("main", "drogue"):
        rocket.add_parachute(name="drogue", cd_s=1.0, trigger="apogee", **chute)
    return rocket


def rpy_point_mass(scenario="main", weathercock_coeff=100.0, canopy_m=1.5):
    """RocketPy's own 3-DoF model of Calisto: a PointMassRocket whose body axis (and thrust)
    turns toward the relative wind at ``weathercock_coeff * sin(misalignment)`` rad/s. Large
    coefficients approach dispersion's zero-angle-of-attack model. No rail buttons, so RocketPy's
    rail exit is after the full rail length, as in dispersion."""
    rocket = PointMassRocket(radius=127 / 2000, mass=14.426, center_of_mass_without_motor=0,
                             power_off_drag=str(DRAG_OFF), power_on_drag=str(DRAG_ON),
                             weathercock_coeff=weathercock_coeff)
    rocket.add_motor(PointMassMotor(thrust_source=str(MOTOR_FILE), dry_mass=1.815,
                                    propellant_initial_mass=2.956, burn_time=3.9), position=0)
    return _add_chutes(rocket, scenario, canopy_m)


def _ascent_max(func, t_end):
    src = np.asarray(func.source)
    return float(np.max(src[src[:, 0] <= t_end, 1]))


def rpy_fly(env, inclination_deg, scenario="main", point_mass=False, weathercock_coeff=100.0,
            canopy_m=1.5):
    """One RocketPy flight to the ground; returns (metrics, wall seconds, Flight).

    ``point_mass``: RocketPy's 3-DoF mode (:func:`rpy_point_mass`) instead of the 6-DoF Calisto.
    """
    if point_mass:
        rocket, mode = rpy_point_mass(scenario, weathercock_coeff, canopy_m), "3 DOF"
    else:
        rocket, mode = rpy_calisto(scenario, canopy_m=canopy_m), "6 DOF"
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "point-mass model detected"
        f = RpyFlight(rocket=rocket, environment=env, rail_length=RAIL_LENGTH_M,
                      inclination=inclination_deg, heading=HEADING_DEG, max_time=1200,
                      simulation_mode=mode)
    wall = time.perf_counter() - t0
    elev = env.elevation
    m = {
        "rail_exit_time_s": float(f.out_of_rail_time),
        "rail_exit_speed_mps": float(f.out_of_rail_velocity),
        "apogee_altitude_m": float(f.apogee) - elev,
        "apogee_time_s": float(f.apogee_time),
        "apogee_east_m": float(f.apogee_x),
        "apogee_north_m": float(f.apogee_y),
        "max_speed_mps": _ascent_max(f.speed, f.apogee_time),
        "max_mach": _ascent_max(f.mach_number, f.apogee_time),
        "landing_time_s": float(f.t_final),
        "landing_east_m": float(f.x_impact),
        "landing_north_m": float(f.y_impact),
        # RocketPy's impact_velocity is the vertical component only; this is the full
        # ground-relative speed, as dispersion's landing_*_speed_mps
        "landing_speed_mps": float(np.linalg.norm(np.asarray(f.impact_state[3:6], float))),
        "effective_1rl_m": float(f.effective_1rl),
    }
    return m, wall, f


# ---------------------------------------------------------------------------------------------
# dispersion side


def disp_vehicle():
    return Vehicle.from_config(config.load_rocket(ROCKET_TOML))


def disp_environment(inclination_deg, wind_speed=0.0, wind_from=0.0, rail_length=RAIL_LENGTH_M):
    return Environment(
        name="Spaceport America (validation)", latitude_deg=SITE["latitude"],
        longitude_deg=SITE["longitude"], elevation_m=SITE["elevation"],
        rail_length_m=rail_length, rail_elevation_deg=inclination_deg,
        rail_azimuth_deg=HEADING_DEG, atmosphere=atmosphere.Atmosphere.standard(SITE["elevation"]),
        wind=wind_mod.constant(wind_speed, wind_from))


def disp_fly(vehicle, env):
    """One nominal dispersion flight; metrics per scenario (landing_<scenario>_...)."""
    r = fly(vehicle, env, n=1)
    c = {k: float(v[0]) for k, v in r.columns.items()}
    return c


# ---------------------------------------------------------------------------------------------
# Comparison


ROWS = (  # (label, rocketpy key, dispersion key, kind) kind: rel = relative %, abs = difference
    ("rail exit speed [m/s]", "rail_exit_speed_mps", "rail_exit_speed_mps", "rel"),
    ("rail exit time [s]", "rail_exit_time_s", "rail_exit_time_s", "abs"),
    ("max speed (ascent) [m/s]", "max_speed_mps", "max_speed_mps", "rel"),
    ("max Mach (ascent)", "max_mach", "max_mach", "rel"),
    ("apogee AGL [m]", "apogee_altitude_m", "apogee_altitude_m", "rel"),
    ("apogee time [s]", "apogee_time_s", "apogee_time_s", "rel"),
    ("apogee east [m]", "apogee_east_m", "apogee_east_m", "abs"),
    ("apogee north [m]", "apogee_north_m", "apogee_north_m", "abs"),
)


def _fmt(x, digits=2):
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def run_case(title, inclination_deg, wind_speed=0.0, wind_from=0.0, results=None):
    """Fly one case in both programs and print its tables; returns a dict for the JSON dump.

    Columns: RocketPy 6-DoF (the reference), RocketPy's 3-DoF point mass with fast
    weathercocking (the same model class as dispersion), dispersion, and dispersion with the
    rail shortened to RocketPy's effective rail length.
    """
    we, wn = wind_mod.components_from(wind_speed, wind_from)
    we, wn = float(np.asarray(we)), float(np.asarray(wn))
    env_r = rpy_environment(wind_u=we, wind_v=wn)
    r6, r3, walls = {}, {}, {}
    for s in SCENARIOS:
        r6[s], walls[s], _ = rpy_fly(env_r, inclination_deg, s)
        r3[s], _, _ = rpy_fly(env_r, inclination_deg, s, point_mass=True)
    rl_eff = r6["main"]["effective_1rl_m"]
    vehicle = disp_vehicle()
    disp = disp_fly(vehicle, disp_environment(inclination_deg, wind_speed, wind_from))
    disp_eff = disp_fly(vehicle, disp_environment(inclination_deg, wind_speed, wind_from,
                                                  rail_length=rl_eff))

    print(f"\n=== {title}: inclination {inclination_deg:g} deg, wind "
          f"{wind_speed:g} m/s from {wind_from:g} deg (u={we:+.2f}, v={wn:+.2f}) ===")
    print(f"RocketPy 6-DoF effective rail length (CoM travel to rail exit) = {rl_eff:.3f} m; "
          f"3-DoF point mass and dispersion: {RAIL_LENGTH_M} m")
    print("d6 = dispersion - RocketPy 6-DoF, d3 = dispersion - RocketPy 3-DoF (relative % or "
          "absolute)")
    head = (f"{'quantity':<26}{'RPy 6DoF':>10}{'RPy 3DoF':>10}{'disp':>10}{'d6':>9}{'d3':>9}"
            f"{'disp@rl_eff':>12}{'d6':>9}")
    print(head)
    print("-" * len(head))
    table = []
    for label, rk, dk, kind in ROWS:
        a6, a3, b, b2 = r6["main"][rk], r3["main"][rk], disp[dk], disp_eff[dk]

        def diff(x, ref):
            if kind == "rel":
                return f"{100 * (x - ref) / ref:+.2f}%"
            return f"{x - ref:+.2f}"

        digits = 3 if "mach" in rk or "time" in rk else 2
        print(f"{label:<26}{_fmt(a6, digits):>10}{_fmt(a3, digits):>10}{_fmt(b, digits):>10}"
              f"{diff(b, a6):>9}{diff(b, a3):>9}{_fmt(b2, digits):>12}{diff(b2, a6):>9}")
        table.append(dict(quantity=label, rocketpy_6dof=a6, rocketpy_3dof=a3, dispersion=b,
                          dispersion_rl_eff=b2))

    print("\nlanding points, east,north from the pad [m]; miss = distance to RocketPy 6-DoF's;"
          " descent = landing minus apogee point")
    head = (f"{'scenario':<10}{'RPy 6DoF':>16}{'RPy 3DoF':>16}{'dispersion':>16}"
            f"{'miss 3D':>8}{'miss d':>8}{'descent 6D':>16}{'descent d':>16}"
            f"{'t_land 6D/d':>14}{'v_land 6D/d':>13}")
    print(head)
    print("-" * len(head))
    landings = []
    for s in SCENARIOS:
        a, c = r6[s], r3[s]
        de, dn = disp[f"landing_{s}_east_m"], disp[f"landing_{s}_north_m"]
        ae, an = a["landing_east_m"], a["landing_north_m"]
        miss_d = math.hypot(de - ae, dn - an)
        miss_3 = math.hypot(c["landing_east_m"] - ae, c["landing_north_m"] - an)
        desc6 = (ae - a["apogee_east_m"], an - a["apogee_north_m"])
        descd = (de - disp["apogee_east_m"], dn - disp["apogee_north_m"])
        dt, dv = disp[f"landing_{s}_time_s"], disp[f"landing_{s}_speed_mps"]
        print(f"{s:<10}{ae:>8.1f},{an:>7.1f}{c['landing_east_m']:>8.1f},{c['landing_north_m']:>7.1f}"
              f"{de:>8.1f},{dn:>7.1f}{miss_3:>8.1f}{miss_d:>8.1f}"
              f"{desc6[0]:>8.1f},{desc6[1]:>7.1f}{descd[0]:>8.1f},{descd[1]:>7.1f}"
              f"{a['landing_time_s']:>7.1f}/{dt:<6.1f}{a['landing_speed_mps']:>6.1f}/{dv:<6.1f}")
        landings.append(dict(scenario=s, rocketpy_6dof=(ae, an),
                             rocketpy_3dof=(c["landing_east_m"], c["landing_north_m"]),
                             dispersion=(de, dn), miss_m=miss_d, miss_3dof_m=miss_3,
                             descent_6dof=desc6, descent_dispersion=descd,
                             rocketpy_time=a["landing_time_s"], disp_time=dt,
                             rocketpy_speed=a["landing_speed_mps"], disp_speed=dv))
    spread = [r6[s]["apogee_altitude_m"] for s in SCENARIOS]
    print("\nRocketPy 6-DoF apogee AGL in its three runs (main/drogue/ballistic rockets): "
          + ", ".join(f"{x:.2f}" for x in spread) + " m")
    print("RocketPy 6-DoF wall time per flight [s]: "
          + ", ".join(f"{s} {walls[s]:.2f}" for s in SCENARIOS))
    out = dict(title=title, inclination_deg=inclination_deg, wind_speed_mps=wind_speed,
               wind_from_deg=wind_from, effective_1rl_m=rl_eff, table=table, landings=landings,
               rocketpy_wall_s=walls)
    if results is not None:
        results.append(out)
    return out


def explanations():
    """Two checks behind the differences the case tables show.

    1. Weathercocking rate. dispersion turns thrust onto the air-relative velocity at once (zero
       angle of attack). RocketPy's 3-DoF point mass turns its body axis toward the relative wind
       at ``k sin(misalignment)`` rad/s; large k is dispersion's model, and the k that reproduces
       the 6-DoF flight says how fast the real (6-DoF) Calisto weathercocks.
    2. Parachute added mass. RocketPy adds ~rho 2/3 pi r^2 h to the mass under a canopy; with a
       negligible canopy size RocketPy's 3-DoF descent should match dispersion's.
    """
    print("\n=== explanations ===")
    print("1. weathercocking rate, 5 m/s from 270 deg, 85 deg rail (main scenario):")
    env_w = rpy_environment(wind_u=5.0)
    ref, _, _ = rpy_fly(env_w, 85.0, "main")
    disp = disp_fly(disp_vehicle(), disp_environment(85.0, 5.0, 270.0))
    print(f"{'model':<34}{'apogee AGL':>11}{'apogee E':>10}{'landing E,N':>18}")
    print(f"{'RocketPy 6-DoF':<34}{ref['apogee_altitude_m']:>11.1f}{ref['apogee_east_m']:>10.1f}"
          f"{ref['landing_east_m']:>10.1f},{ref['landing_north_m']:>7.1f}")
    scan = []
    for k in (1.0, 2.5, 5.0, 20.0, 100.0):
        m, _, _ = rpy_fly(env_w, 85.0, "main", point_mass=True, weathercock_coeff=k)
        scan.append(dict(k=k, apogee=m["apogee_altitude_m"], apogee_east=m["apogee_east_m"],
                         landing=(m["landing_east_m"], m["landing_north_m"])))
        print(f"{f'RocketPy 3-DoF, k = {k:g} 1/s':<34}{m['apogee_altitude_m']:>11.1f}"
              f"{m['apogee_east_m']:>10.1f}{m['landing_east_m']:>10.1f},{m['landing_north_m']:>7.1f}")
    print(f"{'dispersion (k = infinity)':<34}{disp['apogee_altitude_m']:>11.1f}"
          f"{disp['apogee_east_m']:>10.1f}{disp['landing_main_east_m']:>10.1f},"
          f"{disp['landing_main_north_m']:>7.1f}")
    print("\n2. parachute added mass, still air, 85 deg rail, drogue scenario: drift from apogee to"
          " landing [m north]")
    env_s = rpy_environment()
    disp_s = disp_fly(disp_vehicle(), disp_environment(85.0))
    rows = []
    for canopy in (1.5, 0.05):
        for pm in (False, True):
            m, _, _ = rpy_fly(env_s, 85.0, "drogue", point_mass=pm, canopy_m=canopy)
            d = m["landing_north_m"] - m["apogee_north_m"]
            rows.append(dict(point_mass=pm, canopy_m=canopy, descent_north=d))
            print(f"  RocketPy {'3' if pm else '6'}-DoF, canopy r = h = {canopy:g} m: {d:7.2f}")
    d = disp_s["landing_drogue_north_m"] - disp_s["apogee_north_m"]
    print(f"  dispersion (no added mass):          {d:7.2f}")
    return dict(weathercock_scan=scan, added_mass=rows, dispersion_descent_north=d)


# ---------------------------------------------------------------------------------------------
# Timing


def timing(n=1000, repeats=3, rpy_repeats=5):
    """RocketPy seconds per full flight (drogue + main, to the ground; 6-DoF and 3-DoF) against
    dispersion ms per rocket for N perturbed rockets (ascent + all three descents, and main
    only). RocketPy's time is the ``Flight(...)`` call alone (rocket and motor built before)."""
    env_r = rpy_environment()
    rpy = {}
    for label, pm in (("6-DoF", False), ("3-DoF point mass", True)):
        walls = [rpy_fly(env_r, 85.0, "main", point_mass=pm)[1] for _ in range(rpy_repeats)]
        rpy[label] = dict(median_s=float(np.median(walls)), walls_s=walls)

    vehicle = disp_vehicle()
    env = disp_environment(85.0)
    rng = np.random.default_rng(20260101)
    params = {"thrust_scale": rng.normal(1.0, 0.03, n), "burn_time_scale": rng.normal(1.0, 0.02, n),
              "cd_scale": rng.normal(1.0, 0.05, n),
              "dry_mass_kg": rng.normal(vehicle.dry_mass_kg, 0.3, n),
              "rail_elevation_deg": np.minimum(rng.normal(85.0, 1.0, n), 90.0),
              "rail_azimuth_deg": rng.normal(0.0, 3.0, n)}
    fly(vehicle, env, {k: v[:10] for k, v in params.items()})  # warm-up
    disp = {}
    for label, veh in (("all 3 scenarios", vehicle),
                       ("main only", dataclasses.replace(vehicle, scenarios=("main",)))):
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fly(veh, env, params)
            walls.append(time.perf_counter() - t0)
        disp[label] = 1000.0 * min(walls) / n
    print(f"\n=== timing (this machine: {platform.machine()}, {os.cpu_count()} CPUs, "
          f"{platform.python_implementation()} {platform.python_version()}, one process) ===")
    for label, r in rpy.items():
        print(f"RocketPy {rocketpy_version()} {label}: one Calisto flight to the ground "
              f"(drogue + main), median of {rpy_repeats}: {r['median_s']:.3f} s")
    ref = rpy["6-DoF"]["median_s"]
    for label, ms in disp.items():
        print(f"dispersion, N={n} perturbed rockets, {label}, best of {repeats}: "
              f"{ms:.3f} ms per rocket -> {1000 * ref / ms:,.0f}x faster than RocketPy 6-DoF, "
              f"{1000 * rpy['3-DoF point mass']['median_s'] / ms:,.0f}x its 3-DoF")
    return dict(rocketpy=rpy, n=n, dispersion_ms_per_rocket=disp)


# ---------------------------------------------------------------------------------------------
# Model-by-model diagnostics


def diagnostics():
    """The inputs as each program sees them: motor, mass, atmosphere, gravity, drag."""
    print("\n=== diagnostics: the same inputs seen by both programs ===")
    rm = rpy_motor()
    rocket = rpy_calisto("ballistic")
    vehicle = disp_vehicle()
    dm = vehicle.motor
    print(f"total impulse [N s]: RocketPy {rm.total_impulse:.2f}  dispersion "
          f"{dm.total_impulse_ns:.2f}")
    print(f"burn out [s]:        RocketPy {rm.burn_out_time:.3f}  dispersion {dm.burn_time_s:.3f}")
    print(f"propellant [kg]:     RocketPy {rm.propellant_initial_mass:.4f}  dispersion "
          f"{dm.propellant_mass_kg:.4f}")
    print(f"dry mass [kg]:       RocketPy {rocket.dry_mass:.4f}  dispersion {vehicle.dry_mass_kg:.4f}")
    print(f"ref. area [m2]:      RocketPy {rocket.area:.6f}  dispersion "
          f"{vehicle.reference_area_m2:.6f}")
    print(f"{'t [s]':>6}{'F RocketPy':>12}{'F disp':>10}{'m_p RocketPy':>14}{'m_p disp':>10}")
    for t in (0.05, 0.1, 0.5, 1.0, 2.0, 3.0, 3.35, 3.8):
        print(f"{t:>6.2f}{rm.thrust(t):>12.2f}{float(dm.thrust(t)):>10.2f}"
              f"{rm.propellant_mass(t):>14.4f}{float(dm.propellant_mass(t)):>10.4f}")
    env_r = rpy_environment()
    env_d = disp_environment(85.0)
    lat = math.radians(SITE["latitude"])
    print(f"\n{'z ASL [m]':>10}{'rho RocketPy':>14}{'rho disp':>10}{'rel':>9}"
          f"{'a RocketPy':>12}{'a disp':>9}{'g RocketPy':>12}{'g disp':>9}")
    for z in (1400.0, 2000.0, 3000.0, 4000.0, 4800.0):
        t_k, _, rho = env_d.atmosphere.state(np.array([z]))
        a_d = float(atmosphere.speed_of_sound(t_k)[0])
        g_d = float(gravity.normal_gravity(lat, z))
        rho_r = float(env_r.density(z))
        print(f"{z:>10.0f}{rho_r:>14.5f}{float(rho[0]):>10.5f}"
              f"{100 * (float(rho[0]) - rho_r) / rho_r:>+8.3f}%"
              f"{float(env_r.speed_of_sound(z)):>12.2f}{a_d:>9.2f}"
              f"{float(env_r.gravity(z)):>12.5f}{g_d:>9.5f}")
    print(f"\n{'Mach':>6}{'Cd_off RocketPy':>17}{'Cd_off disp':>13}{'Cd_on RocketPy':>16}"
          f"{'Cd_on disp':>12}")
    for mach in (0.1, 0.3, 0.5, 0.7, 0.8, 0.9):
        try:
            off_r = float(rocket.power_off_drag(mach))
            on_r = float(rocket.power_on_drag(mach))
        except Exception:  # noqa: BLE001 - 7-D drag functions in newer RocketPy
            off_r = float(rocket.power_off_drag_7d(0, 0, mach, 1e6, 0, 0, 0))
            on_r = float(rocket.power_on_drag_7d(0, 0, mach, 1e6, 0, 0, 0))
        mm = np.array([mach])
        print(f"{mach:>6.2f}{off_r:>17.4f}{float(vehicle.drag.cd(mm, None, False)[0]):>13.4f}"
              f"{on_r:>16.4f}{float(vehicle.drag.cd(mm, None, True)[0]):>12.4f}")


def rocketpy_version():
    try:
        from importlib.metadata import version
        return version("rocketpy")
    except Exception:  # noqa: BLE001
        return "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="still air at 85 deg only; no timing, no diagnostics")
    ap.add_argument("-n", type=int, default=1000, help="rockets for the dispersion timing")
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = ap.parse_args(argv)
    if rocketpy is None:
        print(f"rocketpy is not importable ({_IMPORT_ERROR}); skipping the RocketPy comparison.\n"
              "Install it in a separate venv: python3 -m venv /tmp/rpy && "
              "/tmp/rpy/bin/pip install rocketpy==1.13.0 && /tmp/rpy/bin/pip install -e .\n"
              "then run: /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py")
        return 0
    print(f"RocketPy {rocketpy_version()} vs dispersion, {datetime.date.today().isoformat()}, "
          f"numpy {np.__version__}")
    results = []
    run_case("still air", 85.0, results=results)
    report = dict(rocketpy=rocketpy_version(), date=datetime.date.today().isoformat(),
                  cases=results)
    if not args.quick:
        run_case("still air", 90.0, results=results)
        run_case("constant wind", 85.0, wind_speed=5.0, wind_from=270.0, results=results)
        diagnostics()
        report["explanations"] = explanations()
        report["timing"] = timing(args.n)
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
