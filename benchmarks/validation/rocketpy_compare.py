"""Fly RocketPy's reference rocket Calisto in RocketPy (6-DoF and 3-DoF) and in dispersion.

SPEC section 4 asks that the nominal apogee agree with RocketPy 6-DoF on the same rocket, motor
and drag table in still air within 2 %. The attitude issue asks for more: a validation matrix of
still air and wind cases, with targets against RocketPy 6-DoF. This script flies that matrix and
prints its tables (Markdown, ready to paste); it asserts nothing and is not run by the tests.

The matrix (all with rail heading 0, i.e. the rail leans north):

* still air, rail inclination 85 deg and 90 deg;
* constant winds of 2, 5 and 10 m/s FROM 0 (headwind, blowing against the lean), 90 (crosswind
  from the right), 180 (tailwind) and 270 deg (crosswind from the left), at 85 deg;
* a power-law wind, 5 m/s at 10 m above the pad, exponent 0.14, from 270 deg, at 85 deg.

Columns: RocketPy 6-DoF (the reference), dispersion with its default attitude model, dispersion
with ``attitude="aligned"`` (zero angle of attack), and RocketPy's 3-DoF ``PointMassRocket`` with
``weathercock_coeff`` = 100 1/s (:data:`WEATHERCOCK_COEFF`). Per case and tool: apogee altitude
AGL, apogee position (east, north), rail exit speed and the landing point of each scenario
(main, drogue, ballistic). Misses against RocketPy 6-DoF, with a PASS/FAIL column per target
(:data:`TARGETS`): apogee within 1 % in still air and 2 % in wind; rail exit speed within 1 %;
landing points within 10 % (main, drogue) and 25 % (ballistic) of the *wind effect*, the distance
the wind moves RocketPy 6-DoF's landing point away from its still-air landing point at the same
inclination (still-air cases have no wind effect; their landing misses are given in metres).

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
  dispersion's rocket is ``configs/calisto.toml``.
* recovery: drogue CdS 1.0 m2 at apogee + 1.5 s, main CdS 10.0 m2 at 800 m AGL + 1.5 s (as in
  ``configs/calisto.toml``); scenario ``drogue`` is a RocketPy rocket with the drogue only and
  ``ballistic`` one with no parachute.
* site: Spaceport America (32.990254, -106.974998, 1400 m), standard atmosphere, rail 5.2 m,
  heading 0. RocketPy's default gravity (Somigliana, with height) and Earth rotation (Coriolis)
  are on, as are dispersion's (WGS84 normal gravity with height, Coriolis).
* wind: RocketPy ``custom_atmosphere`` (ISA pressure and temperature) with ``wind_u`` (towards
  east) and ``wind_v`` (towards north), meteorological convention: a wind FROM 270 deg has
  ``wind_u = +speed``. The power law is built once with ``dispersion.wind.power_law`` (heights
  above the pad) and handed to RocketPy as lists of (height above sea level = 1400 m + height
  above the pad, value) pairs on the same nodes, so both interpolate the same table.

Rail: both are given 5.2 m. RocketPy 6-DoF leaves the rail when the upper rail button passes the
rail's end with the nozzle starting at the rail's foot, i.e. after the centre of mass has
travelled ``Flight.effective_1rl`` = 5.2 - |nozzle - upper button| = 3.863 m. RocketPy's 3-DoF
point mass has no buttons and travels the full 5.2 m. The new dispersion engine (the one with
the ``attitude`` field) takes the buttons into account like RocketPy 6-DoF; the old one travels
the full rail length, so for it the detail tables add "aligned @rl_eff", the aligned model with
the rail shortened to RocketPy's effective_1rl.

RocketPy flights are cached (:func:`rpy_run`): the still-air runs that the wind cases, the
detail tables and the explanations share are flown once.

Usage (RocketPy lives in its own venv, not the project's)::

    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install rocketpy==1.13.0
    /tmp/rpy/bin/pip install -e /work/main
    /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py --json results.json  # everything
    /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py --matrix   # the matrix only
    /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py --quick    # still air 85 deg only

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
import subprocess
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
    from rocketpy import PointMassMotor, PointMassRocket, SolidMotor
    from rocketpy import Rocket as RpyRocket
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

# RocketPy 3-DoF column: the body axis (and thrust) turns toward the relative wind at
# k sin(misalignment) rad/s; 100 1/s is nearly instant, i.e. nearly dispersion's aligned model.
WEATHERCOCK_COEFF = 100.0

# Targets against RocketPy 6-DoF (the attitude issue). Landing: miss distance as a percentage of
# the wind effect (RocketPy 6-DoF's landing in the case minus its still-air landing).
TARGETS = dict(apogee_still_pct=1.0, apogee_wind_pct=2.0, rail_exit_speed_pct=1.0,
               landing_pct_of_wind_effect={"main": 10.0, "drogue": 10.0, "ballistic": 25.0})

# (key in the report, column heading); the first is the reference
TOOLS = (("rocketpy_6dof", "RPy 6-DoF"), ("dispersion_default", "disp default"),
         ("dispersion_aligned", "disp aligned"), ("rocketpy_3dof", "RPy 3-DoF"))
COMPARED = tuple(k for k, _ in TOOLS[1:])
HEADING = dict(TOOLS)


def _has_field(cls, name):
    try:
        return name in {f.name for f in dataclasses.fields(cls)}
    except TypeError:  # not a dataclass
        return hasattr(cls, name)


# The new engine: Vehicle has ``attitude`` ("dynamic" | "aligned") and the rail buttons count.
ATTITUDE_FIELD = _has_field(Vehicle, "attitude")


# ---------------------------------------------------------------------------------------------
# Cases


@dataclasses.dataclass(frozen=True)
class Wind:
    """A wind both programs can be given: none, constant, or a power law in one direction."""

    kind: str = "none"  # "none" | "constant" | "power_law"
    speed_mps: float = 0.0
    from_deg: float = 0.0
    reference_height_m: float = 10.0  # power law only
    exponent: float = 0.0  # power law only

    def profile(self) -> wind_mod.WindProfile:
        """dispersion's profile (heights above the pad)."""
        if self.kind == "power_law":
            return wind_mod.power_law(self.speed_mps, self.reference_height_m, self.exponent,
                                      self.from_deg)
        return wind_mod.constant(self.speed_mps if self.kind == "constant" else 0.0,
                                 self.from_deg)

    def rocketpy_uv(self, elevation_m):
        """``wind_u, wind_v`` for RocketPy's custom_atmosphere: floats for a constant wind, for
        a profile lists of (height above sea level, value) on dispersion's own nodes."""
        p = self.profile()
        if self.kind == "power_law":
            z = p.altitude_agl_m + elevation_m
            return ([[float(a), float(b)] for a, b in zip(z, p.east_mps)],
                    [[float(a), float(b)] for a, b in zip(z, p.north_mps)])
        return float(p.east_mps[0]), float(p.north_mps[0])

    def as_dict(self):
        d = dataclasses.asdict(self)
        if self.kind != "power_law":
            del d["reference_height_m"], d["exponent"]
        return d

    def relative(self):
        """The wind's direction relative to the rail heading, in words."""
        rel = (self.from_deg - HEADING_DEG) % 360.0
        return {0.0: "head", 90.0: "cross R", 180.0: "tail", 270.0: "cross L"}.get(
            rel, f"{rel:g} deg rel.")

    def label(self):
        if self.kind == "none":
            return "still air"
        if self.kind == "constant":
            return f"{self.speed_mps:g} m/s from {self.from_deg:g} ({self.relative()})"
        return (f"power law {self.speed_mps:g} m/s @{self.reference_height_m:g} m, "
                f"a={self.exponent:g}, from {self.from_deg:g} ({self.relative()})")


STILL = Wind()


@dataclasses.dataclass(frozen=True)
class Case:
    key: str
    inclination_deg: float
    wind: Wind = STILL

    @property
    def still(self):
        return self.wind.kind == "none"

    def label(self):
        if self.still:
            return f"still air, {self.inclination_deg:g} deg"
        return self.wind.label()


def matrix_cases():
    cases = [Case("still_85", 85.0), Case("still_90", 90.0)]
    for speed in (2.0, 5.0, 10.0):
        for from_deg in (0.0, 90.0, 180.0, 270.0):
            cases.append(Case(f"const_{speed:g}_from_{from_deg:g}", 85.0,
                              Wind("constant", speed, from_deg)))
    cases.append(Case("powerlaw_5_at_10m_a0.14_from_270", 85.0,
                      Wind("power_law", 5.0, 270.0, reference_height_m=10.0, exponent=0.14)))
    return cases


# the three cases of the original comparison, printed in detail
DETAIL_KEYS = ("still_85", "still_90", "const_5_from_270")


# ---------------------------------------------------------------------------------------------
# RocketPy side


def rpy_environment(wind_u=0.0, wind_v=0.0):
    """RocketPy's site; ``wind_u``/``wind_v`` floats [m/s] or lists of (height ASL, value)."""
    env = RpyEnvironment(latitude=SITE["latitude"], longitude=SITE["longitude"],
                         elevation=SITE["elevation"])
    still = (isinstance(wind_u, (int, float)) and isinstance(wind_v, (int, float))
             and wind_u == 0.0 and wind_v == 0.0)
    if still:
        env.set_atmospheric_model(type="standard_atmosphere")
    else:
        # pressure/temperature None: RocketPy keeps its ISA profiles
        env.set_atmospheric_model(type="custom_atmosphere", wind_u=wind_u, wind_v=wind_v)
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


#: Fly RocketPy 6-DoF with the sign fix of its open issue #1186 / pull request #1196:
#: ``Flight.u_dot_generalized`` (the default equations) reads ``Rocket.com_to_cdm_function`` and
#: ``Rocket.nozzle_to_cdm`` as vectors from the centre of dry mass, but both run towards it, so
#: during the burn the lift's lever arm is (x_cp - x_cdm) + (x_cg - x_cdm) instead of
#: x_cp - x_cg (up to 1.7x the restoring moment for Calisto at rail exit; measured with
#: RocketPy's own alpha1/alpha2 against q A CN_alpha (x_cp - x_cg) sin(alpha)). Nothing else in
#: RocketPy 1.13 reads the two attributes, so negating them on the rocket is that fix.
CM_SIGN_FIX = False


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
    if CM_SIGN_FIX:
        rocket.com_to_cdm_function = rocket.com_to_cdm_function * -1
        rocket.nozzle_to_cdm = -rocket.nozzle_to_cdm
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


def rpy_point_mass(scenario="main", weathercock_coeff=WEATHERCOCK_COEFF, canopy_m=1.5):
    """RocketPy's own 3-DoF model of Calisto: a PointMassRocket whose body axis (and thrust)
    turns toward the relative wind at ``weathercock_coeff * sin(misalignment)`` rad/s. Large
    coefficients approach dispersion's zero-angle-of-attack model. No rail buttons, so RocketPy's
    rail exit is after the full rail length."""
    rocket = PointMassRocket(radius=127 / 2000, mass=14.426, center_of_mass_without_motor=0,
                             power_off_drag=str(DRAG_OFF), power_on_drag=str(DRAG_ON),
                             weathercock_coeff=weathercock_coeff)
    rocket.add_motor(PointMassMotor(thrust_source=str(MOTOR_FILE), dry_mass=1.815,
                                    propellant_initial_mass=2.956, burn_time=3.9), position=0)
    return _add_chutes(rocket, scenario, canopy_m)


def _ascent_max(func, t_end):
    src = np.asarray(func.source)
    return float(np.max(src[src[:, 0] <= t_end, 1]))


def rpy_fly(env, inclination_deg, scenario="main", point_mass=False,
            weathercock_coeff=WEATHERCOCK_COEFF, canopy_m=1.5):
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


_RPY_ENVS: dict = {}
_RPY_RUNS: dict = {}


def rpy_env_for(wind: Wind):
    if wind not in _RPY_ENVS:
        _RPY_ENVS[wind] = rpy_environment(*wind.rocketpy_uv(SITE["elevation"]))
    return _RPY_ENVS[wind]


def rpy_run(wind: Wind, inclination_deg, scenario="main", point_mass=False,
            weathercock_coeff=WEATHERCOCK_COEFF, canopy_m=1.5):
    """:func:`rpy_fly`, cached: each distinct RocketPy flight is flown once per process.
    Returns the metrics, with the flight's wall time as ``wall_s``."""
    key = (wind, float(inclination_deg), scenario, bool(point_mass),
           float(weathercock_coeff) if point_mass else None, float(canopy_m))
    if key not in _RPY_RUNS:
        m, wall, _ = rpy_fly(rpy_env_for(wind), inclination_deg, scenario, point_mass,
                             weathercock_coeff, canopy_m)
        m["wall_s"] = wall
        _RPY_RUNS[key] = m
    return _RPY_RUNS[key]


# ---------------------------------------------------------------------------------------------
# dispersion side


def disp_vehicle(attitude=None):
    """Calisto from ``configs/calisto.toml``. ``attitude=None``: the engine's default model;
    "aligned" (or "dynamic"): that model, where the Vehicle has an ``attitude`` field. Today's
    engine has no such field and only the aligned model, which "aligned" then returns."""
    vehicle = Vehicle.from_config(config.load_rocket(ROCKET_TOML))
    if attitude is None:
        return vehicle
    if ATTITUDE_FIELD:
        return dataclasses.replace(vehicle, attitude=attitude)
    if attitude == "aligned":
        return vehicle
    raise ValueError(f"attitude={attitude!r}: this dispersion's Vehicle has no `attitude` "
                     "field (its only model is aligned, zero angle of attack)")


def rail_button_of(vehicle):
    """How much less than the rail the engine lets the rocket travel before it is free (the
    upper button's distance from the nozzle) [m]; 0 for the old engine or a file without it."""
    return float(getattr(vehicle, "rail_button_m", 0.0) or 0.0)


def attitude_of(vehicle):
    """The vehicle's attitude model, as the engine will read it."""
    if not ATTITUDE_FIELD:
        return "aligned"  # the old engine's only model
    return str(getattr(vehicle, "attitude", None))


def disp_environment(inclination_deg, wind=STILL, rail_length=RAIL_LENGTH_M):
    """dispersion's site; ``wind`` a :class:`Wind` or a ``WindProfile``."""
    profile = wind.profile() if isinstance(wind, Wind) else wind
    return Environment(
        name="Spaceport America (validation)", latitude_deg=SITE["latitude"],
        longitude_deg=SITE["longitude"], elevation_m=SITE["elevation"],
        rail_length_m=rail_length, rail_elevation_deg=inclination_deg,
        rail_azimuth_deg=HEADING_DEG, atmosphere=atmosphere.Atmosphere.standard(SITE["elevation"]),
        wind=profile)


def disp_fly(vehicle, env):
    """One nominal dispersion flight; metrics per scenario (landing_<scenario>_...)."""
    r = fly(vehicle, env, n=1)
    c = {k: float(v[0]) for k, v in r.columns.items()}
    status = int(np.asarray(r.status)[0])
    if status != 0:
        print(f"WARNING: dispersion flight status {status} ({vehicle.name}, {env.wind.source})")
    c["status"] = status
    return c


_DISP_RUNS: dict = {}


def disp_run(attitude, case: Case, rail_length=RAIL_LENGTH_M):
    """One nominal dispersion flight of a case, cached; ``attitude`` as :func:`disp_vehicle`."""
    key = (attitude, case.inclination_deg, case.wind, float(rail_length))
    if key not in _DISP_RUNS:
        t0 = time.perf_counter()
        c = disp_fly(disp_vehicle(attitude),
                     disp_environment(case.inclination_deg, case.wind, rail_length))
        c["wall_s"] = time.perf_counter() - t0
        _DISP_RUNS[key] = c
    return _DISP_RUNS[key]


# ---------------------------------------------------------------------------------------------
# One record per case and tool


ASCENT_KEYS = ("rail_exit_speed_mps", "rail_exit_time_s", "max_speed_mps", "max_mach",
               "apogee_altitude_m", "apogee_time_s", "apogee_east_m", "apogee_north_m")


def rpy_record(case: Case, point_mass=False):
    """RocketPy's metrics for a case: the ascent of the main-scenario rocket, the landing of
    each scenario's rocket."""
    runs = {s: rpy_run(case.wind, case.inclination_deg, s, point_mass=point_mass)
            for s in SCENARIOS}
    rec = {k: runs["main"][k] for k in ASCENT_KEYS}
    rec["landing"] = {s: dict(east_m=r["landing_east_m"], north_m=r["landing_north_m"],
                              time_s=r["landing_time_s"], speed_mps=r["landing_speed_mps"])
                      for s, r in runs.items()}
    rec["apogee_altitude_by_scenario_m"] = {s: r["apogee_altitude_m"] for s, r in runs.items()}
    rec["wall_s"] = {s: r["wall_s"] for s, r in runs.items()}
    if point_mass:
        rec["weathercock_coeff_per_s"] = WEATHERCOCK_COEFF
    else:
        rec["effective_1rl_m"] = runs["main"]["effective_1rl_m"]
    return rec


def disp_record(c, attitude_model):
    rec = {k: c[k] for k in ASCENT_KEYS}
    rec["landing"] = {s: dict(east_m=c[f"landing_{s}_east_m"], north_m=c[f"landing_{s}_north_m"],
                              time_s=c[f"landing_{s}_time_s"],
                              speed_mps=c[f"landing_{s}_speed_mps"]) for s in SCENARIOS}
    rec["attitude"] = attitude_model
    rec["status"] = c["status"]
    rec["wall_s"] = c["wall_s"]
    return rec


def case_tools(case: Case):
    """Every tool's record for a case."""
    return {
        "rocketpy_6dof": rpy_record(case),
        "dispersion_default": disp_record(disp_run(None, case), attitude_of(disp_vehicle())),
        "dispersion_aligned": disp_record(disp_run("aligned", case),
                                          attitude_of(disp_vehicle("aligned"))),
        "rocketpy_3dof": rpy_record(case, point_mass=True),
    }


def _pct(x, ref):
    return 100.0 * (x - ref) / ref


def _verdict(value, limit):
    if value is None or not math.isfinite(value):
        return "n/a"
    return "PASS" if abs(value) <= limit else "FAIL"


def _landing(rec, s):
    p = rec["landing"][s]
    return p["east_m"], p["north_m"]


def evaluate(case: Case, tools, still_ref):
    """Misses against RocketPy 6-DoF. ``still_ref``: RocketPy 6-DoF's record in still air at the
    same inclination (the zero of the wind effect)."""
    ref = tools["rocketpy_6dof"]
    wind_effect = {}
    for s in SCENARIOS:
        d = math.dist(_landing(ref, s), _landing(still_ref, s))
        wind_effect[s] = None if case.still or d < 1e-9 else d
    apogee_limit = TARGETS["apogee_still_pct"] if case.still else TARGETS["apogee_wind_pct"]
    misses = {}
    for key in COMPARED:
        t = tools[key]
        ap = _pct(t["apogee_altitude_m"], ref["apogee_altitude_m"])
        rail = _pct(t["rail_exit_speed_mps"], ref["rail_exit_speed_mps"])
        landing = {}
        for s in SCENARIOS:
            miss = math.dist(_landing(t, s), _landing(ref, s))
            we = wind_effect[s]
            pct = None if we is None else 100.0 * miss / we
            limit = TARGETS["landing_pct_of_wind_effect"][s]
            landing[s] = dict(miss_m=miss, pct_of_wind_effect=pct, limit_pct=limit,
                              verdict=_verdict(pct, limit))
        misses[key] = dict(
            apogee_pct=ap, apogee_limit_pct=apogee_limit, apogee_verdict=_verdict(ap, apogee_limit),
            rail_exit_speed_pct=rail, rail_exit_speed_limit_pct=TARGETS["rail_exit_speed_pct"],
            rail_exit_speed_verdict=_verdict(rail, TARGETS["rail_exit_speed_pct"]),
            apogee_position_miss_m=math.dist((t["apogee_east_m"], t["apogee_north_m"]),
                                             (ref["apogee_east_m"], ref["apogee_north_m"])),
            landing=landing)
    return dict(wind_effect_m=wind_effect, misses=misses)


def run_matrix(cases):
    """Fly every case with every tool; returns the matrix entries for the report."""
    still = {c.inclination_deg: c for c in cases if c.still}
    entries = []
    for case in cases:
        t0 = time.perf_counter()
        ref_case = still.get(case.inclination_deg, Case("still", case.inclination_deg))
        tools = case_tools(case)
        ev = evaluate(case, tools, rpy_record(ref_case))
        entries.append(dict(key=case.key, label=case.label(), inclination_deg=case.inclination_deg,
                            heading_deg=HEADING_DEG, wind=case.wind.as_dict(),
                            still_air_reference=ref_case.key, tools=tools, **ev))
        print(f"  {case.label():<48} {time.perf_counter() - t0:5.1f} s", flush=True)
    return entries


# ---------------------------------------------------------------------------------------------
# Printing


def md_table(headers, rows, right=None):
    """A Markdown table, padded so that it also reads in a terminal. ``right``: the indices of
    right-aligned columns (default: all but the first)."""
    right = set(range(1, len(headers))) if right is None else set(right)
    cells = [list(map(str, headers))] + [[str(x) for x in r] for r in rows]
    width = [max(len(r[i]) for r in cells) for i in range(len(headers))]

    def line(r):
        return "| " + " | ".join(c.rjust(w) if i in right else c.ljust(w)
                                 for i, (c, w) in enumerate(zip(r, width))) + " |"

    sep = "| " + " | ".join(("-" * (w - 1) + ":") if i in right else "-" * w
                            for i, w in enumerate(width)) + " |"
    print("\n".join([line(cells[0]), sep] + [line(r) for r in cells[1:]]))


def _en(e, n):
    return f"{e:.1f}, {n:.1f}"


def _pct_cell(value, verdict):
    return f"{value:+.2f} % {verdict}"


def _comparison_table(entries, title, reference, tool, second):
    """One matrix table: per case RocketPy 6-DoF's ``reference(tools)`` cell, then for each
    compared tool its ``tool(tools, key, misses)`` pair of cells; ``second`` heads the miss."""
    print(title)
    rows = []
    for e in entries:
        t, m = e["tools"], e["misses"]
        row = [e["label"], reference(t)]
        for k in COMPARED:
            row += tool(t, k, m[k])
        rows.append(row)
    md_table(["case", "RPy 6-DoF"] + [x for k in COMPARED for x in (HEADING[k], second)], rows)


def print_matrix(entries):
    cols = [HEADING[k] for k in COMPARED]
    _comparison_table(
        entries, "\n#### Apogee AGL [m], miss against RocketPy 6-DoF (target: 1 % in still air, "
                 "2 % in wind)\n",
        lambda t: f"{t['rocketpy_6dof']['apogee_altitude_m']:.1f}",
        lambda t, k, m: [f"{t[k]['apogee_altitude_m']:.1f}",
                         _pct_cell(m["apogee_pct"], m["apogee_verdict"])], "miss")
    _comparison_table(
        entries, "\n#### Apogee position (east, north) [m] and its distance from RocketPy "
                 "6-DoF's [m]\n",
        lambda t: _en(t["rocketpy_6dof"]["apogee_east_m"], t["rocketpy_6dof"]["apogee_north_m"]),
        lambda t, k, m: [_en(t[k]["apogee_east_m"], t[k]["apogee_north_m"]),
                         f"{m['apogee_position_miss_m']:.1f}"], "dist")
    _comparison_table(
        entries, "\n#### Rail exit speed [m/s], miss against RocketPy 6-DoF (target 1 %)\n",
        lambda t: f"{t['rocketpy_6dof']['rail_exit_speed_mps']:.2f}",
        lambda t, k, m: [f"{t[k]['rail_exit_speed_mps']:.2f}",
                         _pct_cell(m["rail_exit_speed_pct"], m["rail_exit_speed_verdict"])],
        "miss")

    for s in SCENARIOS:
        lim = TARGETS["landing_pct_of_wind_effect"][s]
        print(f"\n#### Landing, {s} scenario (east, north) [m]; miss = distance to RocketPy "
              f"6-DoF's landing, and as % of the wind effect (target {lim:g} %)\n")
        rows = []
        for e in entries:
            t, m = e["tools"], e["misses"]
            we = e["wind_effect_m"][s]
            row = [e["label"], "-" if we is None else f"{we:.1f}",
                   _en(*_landing(t["rocketpy_6dof"], s))]
            for k in COMPARED:
                lm = m[k]["landing"][s]
                miss = f"{lm['miss_m']:.1f} m"
                if lm["pct_of_wind_effect"] is not None:
                    miss += f", {lm['pct_of_wind_effect']:.1f} % {lm['verdict']}"
                row += [_en(*_landing(t[k], s)), miss]
            rows.append(row)
        md_table(["case", "wind effect [m]", "RPy 6-DoF"]
                 + [x for c in cols for x in (c, "miss")], rows)

    summary = summarise(entries)
    print("\n#### Targets met (PASS / cases with the target)\n")
    md_table(["target"] + cols,
             [[row["target"]] + [f"{row[k]['pass']} / {row[k]['of']}" if row[k]["of"] else "-"
                                 for k in COMPARED]
              for row in summary])
    return summary


def summarise(entries):
    targets = [("apogee, still air (1 %)", lambda e, m: m["apogee_verdict"]
                if e["wind"]["kind"] == "none" else None),
               ("apogee, wind (2 %)", lambda e, m: m["apogee_verdict"]
                if e["wind"]["kind"] != "none" else None),
               ("rail exit speed (1 %)", lambda e, m: m["rail_exit_speed_verdict"])]
    for s in SCENARIOS:
        lim = TARGETS["landing_pct_of_wind_effect"][s]
        targets.append((f"landing {s} ({lim:g} % of wind effect)",
                        lambda e, m, s=s: m["landing"][s]["verdict"]))
    out = []
    for name, pick in targets:
        row = dict(target=name)
        for k in COMPARED:
            verdicts = [pick(e, e["misses"][k]) for e in entries]
            verdicts = [v for v in verdicts if v in ("PASS", "FAIL")]
            row[k] = {"pass": verdicts.count("PASS"), "of": len(verdicts)}
        out.append(row)
    return out


# ---------------------------------------------------------------------------------------------
# Detail tables of single cases (the original comparison)


ROWS = (  # (label, key, kind) kind: rel = relative %, abs = difference
    ("rail exit speed [m/s]", "rail_exit_speed_mps", "rel"),
    ("rail exit time [s]", "rail_exit_time_s", "abs"),
    ("max speed (ascent) [m/s]", "max_speed_mps", "rel"),
    ("max Mach (ascent)", "max_mach", "rel"),
    ("apogee AGL [m]", "apogee_altitude_m", "rel"),
    ("apogee time [s]", "apogee_time_s", "rel"),
    ("apogee east [m]", "apogee_east_m", "abs"),
    ("apogee north [m]", "apogee_north_m", "abs"),
)


def _fmt(x, digits=2):
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def print_detail(entry):
    """All quantities of one matrix case, per tool, with differences. Returns the extra flight
    (aligned at RocketPy's effective rail length, old engine only) for the report."""
    t = entry["tools"]
    r6, r3 = t["rocketpy_6dof"], t["rocketpy_3dof"]
    dd, da = t["dispersion_default"], t["dispersion_aligned"]
    case = Case(entry["key"], entry["inclination_deg"], Wind(**entry["wind"]))
    rl_eff = r6["effective_1rl_m"]
    eff = None
    buttons = rail_button_of(disp_vehicle("aligned"))
    if buttons == 0.0:  # dispersion travels the whole rail: add a run on RocketPy's effective one
        eff = disp_record(disp_run("aligned", case, rail_length=rl_eff), "aligned")
    we, wn = case.wind.rocketpy_uv(SITE["elevation"]) if case.wind.kind == "constant" else (0, 0)
    print(f"\n=== detail: {entry['label']}: inclination {entry['inclination_deg']:g} deg"
          + (f", wind u={we:+.2f}, v={wn:+.2f} m/s" if case.wind.kind == "constant" else "")
          + " ===")
    print(f"RocketPy 6-DoF effective rail length (CoM travel to rail exit) = {rl_eff:.3f} m; "
          f"RocketPy 3-DoF: {RAIL_LENGTH_M} m; dispersion given {RAIL_LENGTH_M} m, travels "
          + (f"{RAIL_LENGTH_M - buttons:.3f} m (upper button {buttons:.3f} m from the nozzle)"
             if buttons else "all of it (no rail buttons)"))
    print("d6 = minus RocketPy 6-DoF, d3 = minus RocketPy 3-DoF (relative % or absolute)")
    head = (f"{'quantity':<26}{'RPy 6DoF':>10}{'RPy 3DoF':>10}{'default':>10}{'d6':>9}"
            f"{'aligned':>10}{'d6':>9}{'d3':>9}")
    if eff is not None:
        head += f"{'al@rl_eff':>11}{'d6':>9}"
    print(head)
    print("-" * len(head))
    for label, k, kind in ROWS:
        def diff(x, ref, kind=kind):
            return f"{_pct(x, ref):+.2f}%" if kind == "rel" else f"{x - ref:+.2f}"

        digits = 3 if "mach" in k or "time" in k else 2
        line = (f"{label:<26}{_fmt(r6[k], digits):>10}{_fmt(r3[k], digits):>10}"
                f"{_fmt(dd[k], digits):>10}{diff(dd[k], r6[k]):>9}"
                f"{_fmt(da[k], digits):>10}{diff(da[k], r6[k]):>9}{diff(da[k], r3[k]):>9}")
        if eff is not None:
            line += f"{_fmt(eff[k], digits):>11}{diff(eff[k], r6[k]):>9}"
        print(line)

    print("\nlanding points, east,north from the pad [m]; miss = distance to RocketPy 6-DoF's;"
          " descent = landing minus apogee point")
    head = (f"{'scenario':<10}{'RPy 6DoF':>16}{'RPy 3DoF':>16}{'default':>16}{'aligned':>16}"
            f"{'miss 3D':>8}{'miss df':>8}{'miss al':>8}{'descent 6D':>16}{'descent al':>16}"
            f"{'t_land 6D/al':>14}{'v_land 6D/al':>13}")
    print(head)
    print("-" * len(head))
    for s in SCENARIOS:
        a6, a3, adf, aal = (_landing(x, s) for x in (r6, r3, dd, da))
        desc6 = (a6[0] - r6["apogee_east_m"], a6[1] - r6["apogee_north_m"])
        descal = (aal[0] - da["apogee_east_m"], aal[1] - da["apogee_north_m"])
        l6, lal = r6["landing"][s], da["landing"][s]
        print(f"{s:<10}" + "".join(f"{p[0]:>8.1f},{p[1]:>7.1f}" for p in (a6, a3, adf, aal))
              + "".join(f"{math.dist(p, a6):>8.1f}" for p in (a3, adf, aal))
              + f"{desc6[0]:>8.1f},{desc6[1]:>7.1f}{descal[0]:>8.1f},{descal[1]:>7.1f}"
              f"{l6['time_s']:>7.1f}/{lal['time_s']:<6.1f}"
              f"{l6['speed_mps']:>6.1f}/{lal['speed_mps']:<6.1f}")
    spread = r6["apogee_altitude_by_scenario_m"]
    print("\nRocketPy 6-DoF apogee AGL in its three runs (main/drogue/ballistic rockets): "
          + ", ".join(f"{spread[s]:.2f}" for s in SCENARIOS) + " m")
    print("RocketPy 6-DoF wall time per flight [s]: "
          + ", ".join(f"{s} {r6['wall_s'][s]:.2f}" for s in SCENARIOS))
    return None if eff is None else dict(key=entry["key"], rail_length_m=rl_eff,
                                         dispersion_aligned_rl_eff=eff)


def explanations():
    """Two checks behind the differences the case tables show.

    1. Weathercocking rate. dispersion's aligned model turns thrust onto the air-relative
       velocity at once (zero angle of attack). RocketPy's 3-DoF point mass turns its body axis
       toward the relative wind at ``k sin(misalignment)`` rad/s; large k is the aligned model,
       and the k that reproduces the 6-DoF flight says how fast the real (6-DoF) Calisto
       weathercocks.
    2. Parachute added mass. RocketPy adds ~rho 2/3 pi r^2 h to the mass under a canopy; with a
       negligible canopy size RocketPy's 3-DoF descent should match dispersion's.
    """
    print("\n=== explanations ===")
    print("1. weathercocking rate, 5 m/s from 270 deg, 85 deg rail (main scenario):")
    w5 = Wind("constant", 5.0, 270.0)
    case = Case("const_5_from_270", 85.0, w5)
    ref = rpy_run(w5, 85.0, "main")
    print(f"{'model':<34}{'apogee AGL':>11}{'apogee E':>10}{'landing E,N':>18}")
    print(f"{'RocketPy 6-DoF':<34}{ref['apogee_altitude_m']:>11.1f}{ref['apogee_east_m']:>10.1f}"
          f"{ref['landing_east_m']:>10.1f},{ref['landing_north_m']:>7.1f}")
    scan = []
    for k in (1.0, 2.5, 5.0, 20.0, 100.0):
        m = rpy_run(w5, 85.0, "main", point_mass=True, weathercock_coeff=k)
        scan.append(dict(k=k, apogee=m["apogee_altitude_m"], apogee_east=m["apogee_east_m"],
                         landing=(m["landing_east_m"], m["landing_north_m"])))
        print(f"{f'RocketPy 3-DoF, k = {k:g} 1/s':<34}{m['apogee_altitude_m']:>11.1f}"
              f"{m['apogee_east_m']:>10.1f}{m['landing_east_m']:>10.1f},{m['landing_north_m']:>7.1f}")
    disp = {}
    for label, att in (("dispersion aligned (k = infinity)", "aligned"),
                       ("dispersion default", None)):
        if att is None and not ATTITUDE_FIELD:
            continue  # the same model
        d = disp_run(att, case)
        disp[att or "default"] = dict(apogee=d["apogee_altitude_m"], apogee_east=d["apogee_east_m"],
                                      landing=(d["landing_main_east_m"], d["landing_main_north_m"]))
        print(f"{label:<34}{d['apogee_altitude_m']:>11.1f}{d['apogee_east_m']:>10.1f}"
              f"{d['landing_main_east_m']:>10.1f},{d['landing_main_north_m']:>7.1f}")
    print("\n2. parachute added mass, still air, 85 deg rail, drogue scenario: drift from apogee to"
          " landing [m north]")
    rows = []
    for canopy in (1.5, 0.05):
        for pm in (False, True):
            m = rpy_run(STILL, 85.0, "drogue", point_mass=pm, canopy_m=canopy)
            d = m["landing_north_m"] - m["apogee_north_m"]
            rows.append(dict(point_mass=pm, canopy_m=canopy, descent_north=d))
            print(f"  RocketPy {'3' if pm else '6'}-DoF, canopy r = h = {canopy:g} m: {d:7.2f}")
    descent = {}
    for att in ("aligned", None):
        if att is None and not ATTITUDE_FIELD:
            continue
        ds = disp_run(att, Case("still_85", 85.0))
        descent[att or "default"] = d = ds["landing_drogue_north_m"] - ds["apogee_north_m"]
        print(f"  dispersion {att or 'default'} (no added mass):{'':<7}{d:7.2f}")
    return dict(weathercock_scan=scan, dispersion_weathercock=disp, added_mass=rows,
                dispersion_descent_north=descent)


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
    runs = [(f"default ({attitude_of(vehicle)}), all 3 scenarios", vehicle),
            ("default, main only", dataclasses.replace(vehicle, scenarios=("main",)))]
    if ATTITUDE_FIELD:
        runs.append(("aligned, all 3 scenarios", disp_vehicle("aligned")))
    for label, veh in runs:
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


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(platform=platform.platform(), machine=platform.machine(), cpu=cpu,
                cpu_count=os.cpu_count(),
                python=f"{platform.python_implementation()} {platform.python_version()}",
                numpy=np.__version__)


def dispersion_info():
    try:
        from importlib.metadata import version
        ver = version("dispersion")
    except Exception:  # noqa: BLE001
        ver = "unknown"
    try:  # read-only
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    vehicle = disp_vehicle()
    return dict(version=ver, git_head=commit, attitude_field=ATTITUDE_FIELD,
                default_attitude=attitude_of(vehicle),
                rail_button_field=_has_field(Vehicle, "rail_button_m"),
                rail_button_m=rail_button_of(vehicle))


def print_notes(info, entries):
    print(f"RocketPy 3-DoF column: PointMassRocket, weathercock_coeff = {WEATHERCOCK_COEFF:g} 1/s "
          "(nearly instant weathercocking, no rail buttons, no Coriolis)")
    print(f"dispersion default column: attitude = {info['default_attitude']}"
          + ("" if ATTITUDE_FIELD else " (the Vehicle has no attitude field)"))
    same = all(e["tools"]["dispersion_default"][k] == e["tools"]["dispersion_aligned"][k]
               for e in entries for k in ("apogee_altitude_m", "apogee_east_m", "apogee_north_m"))
    if not ATTITUDE_FIELD:
        print("NOTE: this dispersion's Vehicle has no `attitude` field, so its only model is the "
              "aligned one (zero angle of attack): the default column equals the aligned column.")
    elif same:
        print("NOTE: the default and aligned columns are identical: the default vehicle flies "
              "the aligned model (configs/calisto.toml has no stability inputs, [rocket.mass]).")
    if info["rail_button_m"] == 0.0:
        print(f"NOTE: dispersion's rocket travels the full {RAIL_LENGTH_M} m rail ("
              + ("no rail buttons in configs/calisto.toml" if info["rail_button_field"]
                 else "this engine has no rail buttons")
              + "); RocketPy 6-DoF's centre of mass travels its effective_1rl, 3.863 m, so "
              "dispersion's rail exit speed is ~16 % high. The detail tables add al@rl_eff, "
              "the aligned model on a 3.863 m rail.")
    print("RocketPy 3-DoF has no rail buttons either: its rail exit speed fails the same way.")
    print("Wind cases: rail inclination 85 deg, heading 0 (rail leaning north); 'from' is the "
          "meteorological direction; head = from 0, tail = from 180, cross R = from 90 (east), "
          "cross L = from 270 (west, wind_u = +speed).")
    print("Wind effect: distance from RocketPy 6-DoF's still-air landing (same inclination) to "
          "its landing in the case, per scenario.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="still air at 85 deg only; no timing, no diagnostics")
    ap.add_argument("--matrix", action="store_true",
                    help="the validation matrix only: no detail tables, diagnostics, "
                         "explanations or timing")
    ap.add_argument("-n", type=int, default=1000, help="rockets for the dispersion timing")
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    ap.add_argument("--cm-sign-fix", action="store_true",
                    help="fly RocketPy 6-DoF with the sign fix of its issue #1186 (see "
                         "CM_SIGN_FIX)")
    args = ap.parse_args(argv)
    global CM_SIGN_FIX
    CM_SIGN_FIX = args.cm_sign_fix
    if rocketpy is None:
        print(f"rocketpy is not importable ({_IMPORT_ERROR}); skipping the RocketPy comparison.\n"
              "Install it in a separate venv: python3 -m venv /tmp/rpy && "
              "/tmp/rpy/bin/pip install rocketpy==1.13.0 && /tmp/rpy/bin/pip install -e .\n"
              "then run: /tmp/rpy/bin/python benchmarks/validation/rocketpy_compare.py")
        return 0
    t_start = time.perf_counter()
    today = datetime.date.today().isoformat()
    mach, info = machine(), dispersion_info()
    print(f"RocketPy {rocketpy_version()} vs dispersion {info['version']} "
          f"(HEAD {(info['git_head'] or '?')[:10]}), {today}, numpy {np.__version__}")
    print(f"machine: {mach['platform']}, {mach['cpu']}, {mach['cpu_count']} CPUs, "
          f"{mach['python']}")
    print("RocketPy 6-DoF " + ("WITH the centre-of-mass sign fix of RocketPy issue #1186"
                               if CM_SIGN_FIX else "as shipped (see --cm-sign-fix)"))
    cases = matrix_cases()
    if args.quick:
        cases = [c for c in cases if c.key == "still_85"]
    print(f"\nflying {len(cases)} cases (RocketPy 6-DoF and 3-DoF x {len(SCENARIOS)} scenarios, "
          "dispersion default and aligned):")
    entries = run_matrix(cases)
    print()
    print_notes(info, entries)
    summary = print_matrix(entries)
    report = dict(
        schema="dispersion/rocketpy-validation-matrix/1", date=today,
        generated_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        rocketpy=rocketpy_version(), dispersion=info, machine=mach,
        settings=dict(site=SITE, rail_length_m=RAIL_LENGTH_M, heading_deg=HEADING_DEG,
                      scenarios=SCENARIOS, weathercock_coeff_per_s=WEATHERCOCK_COEFF,
                      targets=TARGETS, tools=dict(TOOLS), reference="rocketpy_6dof",
                      rocketpy_cm_sign_fix=CM_SIGN_FIX),
        matrix=entries, summary=summary)
    if not args.matrix:
        by_key = {e["key"]: e for e in entries}
        extra = [print_detail(by_key[k]) for k in DETAIL_KEYS if k in by_key]
        report["detail_rl_eff"] = [x for x in extra if x is not None]
        if not args.quick:
            diagnostics()
            report["explanations"] = explanations()
            report["timing"] = timing(args.n)
    report["rocketpy_flights"] = len(_RPY_RUNS)
    report["rocketpy_flight_seconds"] = sum(m["wall_s"] for m in _RPY_RUNS.values())
    report["dispersion_flights"] = len(_DISP_RUNS)
    report["dispersion_flight_seconds"] = sum(c["wall_s"] for c in _DISP_RUNS.values())
    report["run_seconds"] = time.perf_counter() - t_start
    print(f"\n{len(_RPY_RUNS)} RocketPy flights ({report['rocketpy_flight_seconds']:.1f} s), "
          f"{len(_DISP_RUNS)} dispersion flights ({report['dispersion_flight_seconds']:.1f} s); "
          f"whole run {report['run_seconds']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
