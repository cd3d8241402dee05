"""The profile dispersion.weather reads from an ERA5 file, against RocketPy's on the same file,
place and time (issue 12, item 4).

Run with RocketPy's own venv (RocketPy 1.13, netCDF4, dispersion installed editable):

    /tmp/rpy/bin/python benchmarks/validation/weather_compare.py [--data DIR] [--json PATH]

For each of the three ERA5 files of shared/data/weather, at a launch site and a time step of
the file, both tools give wind speed, from-direction, temperature and pressure against height;
the script compares them every 10 m from the pad to 10 km (or to the file's top level, when
lower) and at the file's own levels, and prints Markdown tables (the README's). It asserts
nothing; targets are 0.1 m/s, 1 deg (where the speed is over 1 m/s), 0.2 K, 20 Pa.

dispersion's side is what the engine flies: the wind components of the profile interpolated
linearly in height (:meth:`dispersion.wind.WindProfile.east_north`), speed and direction from
them, and the air of :meth:`dispersion.atmosphere.Atmosphere.from_sounding` on the profile's
levels (temperature linear, log-pressure linear in height). RocketPy's is its Environment's
``wind_speed``, ``wind_direction``, ``temperature`` and ``pressure`` Functions after
``set_atmospheric_model(type="Reanalysis", file=..., dictionary="ECMWF")``.

The explanation rows isolate two interpolation choices of RocketPy's between levels:
its ``wind_speed`` and ``wind_direction`` are interpolated linearly from the levels' speeds
and directions (dispersion interpolates the components; RocketPy's own ``wind_velocity_x/y``
Functions do the same as dispersion, and the speed from them is shown), and its ``pressure`` is
linear in height between levels (dispersion's log-linear is the hydrostatic law of an isothermal
layer; the same levels interpolated linearly are shown). A last table shows RocketPy's choice of
the nearest time step where dispersion interpolates in time.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "weather"

#: (label, file, latitude, longitude, elevation [m], UTC time step of the file)
CASES = [
    ("Bella Lui 2020 (NetCDF3)", "bella_lui_weather_data_ERA5.nc", 47.213476, 9.003336, 407.0,
     dt.datetime(2020, 2, 22, 13)),
    ("EuRoC 2023 (NetCDF3)", "euroc_2023_all_windows.nc", 39.3897, -8.288964, 160.0,
     dt.datetime(2023, 10, 13, 12)),
    ("EuRoC 2025 (NetCDF4)", "hedy_euroc_2025_weather_data.nc", 39.3897, -8.288964, 160.0,
     dt.datetime(2025, 10, 12, 17)),
]
TOP_M = 10000.0
STEP_M = 10.0
TARGETS = {"speed_mps": 0.1, "from_deg": 1.0, "temperature_k": 0.2, "pressure_pa": 20.0}


def rocketpy_env(path, lat, lon, elevation, when):
    from rocketpy import Environment

    env = Environment(date=(when.year, when.month, when.day, when.hour), latitude=lat,
                      longitude=lon, elevation=elevation)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.set_atmospheric_model(type="Reanalysis", file=str(path), dictionary="ECMWF")
    return env


def ours(path, lat, lon, elevation, when):
    from dispersion import atmosphere, weather

    p = weather.read_profile(path, lat, lon, elevation, when.strftime("%Y-%m-%dT%H:%MZ"))
    return p, p.wind_profile(), atmosphere.Atmosphere.from_sounding(p, elevation)


def sample(path, lat, lon, elevation, when, heights_agl):
    """Both tools' speed, direction, T, p (and the explanation columns) at heights AGL."""
    from dispersion import wind

    p, wp, air = ours(path, lat, lon, elevation, when)
    z = elevation + heights_agl
    e, n = wp.east_north(heights_agl)
    speed, frm = wind.speed_from(e, n)
    t, pr, _ = air.state(z)
    env = rocketpy_env(path, lat, lon, elevation, when)
    r = {k: np.array([float(getattr(env, k)(x)) for x in z])
         for k in ("wind_speed", "wind_direction", "temperature", "pressure", "wind_velocity_x",
                   "wind_velocity_y")}
    # explanations: RocketPy's speed from its own components; dispersion's levels, p linear
    r_speed_uv = np.hypot(r["wind_velocity_x"], r["wind_velocity_y"])
    p_linear = np.interp(z, p.height_msl_m, p.pressure_pa)
    return {"ours": {"speed": speed, "from": frm, "t": t, "p": pr, "e": e, "n": n},
            "rpy": {"speed": r["wind_speed"], "from": r["wind_direction"], "t": r["temperature"],
                    "p": r["pressure"], "e": r["wind_velocity_x"], "n": r["wind_velocity_y"],
                    "speed_uv": r_speed_uv},
            "p_linear": p_linear, "p_hydrostatic": hydrostatic(p, z), "profile": p}


def hydrostatic(p, z):
    """Pressure between levels as the hydrostatic equation gives it for a layer whose
    temperature is linear in height, through both levels' pressures: dp/p = -g dz / (R T), so
    ln p is linear in the integral of dz / T, which is dz/dT ln(T/T_k) (dz when isothermal).
    The reference for the pressure interpolation (the constant g / R cancels between levels)."""
    zk, tk, lk = p.height_msl_m, p.temperature_k, np.log(p.pressure_pa)
    k = np.clip(np.searchsorted(zk, z) - 1, 0, zk.size - 2)
    dz, dt_ = zk[k + 1] - zk[k], tk[k + 1] - tk[k]
    t = tk[k] + (z - zk[k]) / dz * dt_
    iso = np.abs(dt_) < 1e-9
    safe = np.where(iso, 1.0, dt_)
    part = np.where(iso, z - zk[k], dz / safe * np.log(t / tk[k]))
    whole = np.where(iso, dz, dz / safe * np.log(tk[k + 1] / tk[k]))
    return np.exp(lk[k] + part / whole * (lk[k + 1] - lk[k]))


def angle_diff(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0)


def max_diffs(s, mask=None):
    o, r = s["ours"], s["rpy"]
    m = np.ones_like(o["speed"], bool) if mask is None else mask
    windy = m & (o["speed"] > 1.0) & (r["speed"] > 1.0)
    return {"speed_mps": float(np.max(np.abs(o["speed"] - r["speed"])[m])),
            "from_deg": float(np.max(angle_diff(o["from"], r["from"])[windy])) if windy.any() else 0.0,
            "temperature_k": float(np.max(np.abs(o["t"] - r["t"])[m])),
            "pressure_pa": float(np.max(np.abs(o["p"] - r["p"])[m])),
            "components_mps": float(np.max(np.hypot(o["e"] - r["e"], o["n"] - r["n"])[m])),
            "speed_vs_rpy_uv_mps": float(np.max(np.abs(o["speed"] - r["speed_uv"])[m])),
            "pressure_linear_vs_rpy_pa": float(np.max(np.abs(s["p_linear"] - r["p"])[m])),
            "pressure_vs_hydrostatic_pa": float(np.max(np.abs(o["p"] - s["p_hydrostatic"])[m])),
            "rpy_pressure_vs_hydrostatic_pa":
                float(np.max(np.abs(r["p"] - s["p_hydrostatic"])[m]))}


def compare(data_dir):
    rows = []
    for label, name, lat, lon, elev, when in CASES:
        path = Path(data_dir) / name
        p, _, _ = ours(path, lat, lon, elev, when)
        top = min(TOP_M, float(p.height_agl_m[-1]))
        grid = np.arange(0.0, top + 1e-9, STEP_M)
        dense = sample(path, lat, lon, elev, when, grid)
        levels_agl = p.height_agl_m[(p.height_agl_m >= 0.0) & (p.height_agl_m <= top)]
        at_levels = sample(path, lat, lon, elev, when, levels_agl)
        below = grid < p.height_agl_m[0]  # the pad under the lowest level (EuRoC 2023: 7 m)
        dt_below = np.abs(dense["ours"]["t"] - dense["rpy"]["t"])[below]
        dp_below = np.abs(dense["ours"]["p"] - dense["rpy"]["p"])[below]
        rows.append({"case": label, "file": name, "latitude_deg": lat, "longitude_deg": lon,
                     "elevation_m": elev, "time": when.strftime("%Y-%m-%dT%H:%MZ"),
                     "top_agl_m": top, "levels_compared": int(levels_agl.size),
                     "grid": max_diffs(dense), "levels": max_diffs(at_levels),
                     "above_lowest_level": max_diffs(dense, ~below),
                     "lowest_level_agl_m": float(p.height_agl_m[0]),
                     "below_lowest_level": {
                         "temperature_k": float(dt_below.max()) if below.any() else None,
                         "pressure_pa": float(dp_below.max()) if below.any() else None},
                     "grid_points": [dict(g) for g in p.grid_points]})
    return rows


def time_choice(data_dir):
    """RocketPy takes the nearest time step; dispersion interpolates. At 12:20Z in the EuRoC
    2023 file: RocketPy equals the 12:00Z step, dispersion is 1/3 of the way to 13:00Z."""
    from dispersion import weather

    label, name, lat, lon, elev, _ = CASES[1]
    path = Path(data_dir) / name
    when = dt.datetime(2023, 10, 13, 12, 20)
    grid = np.arange(0.0, TOP_M + 1e-9, 100.0)
    z = elev + grid
    env = rocketpy_env(path, lat, lon, elev, when)
    rpy_speed = np.array([float(env.wind_velocity_x(x)) for x in z]), \
        np.array([float(env.wind_velocity_y(x)) for x in z])
    out = {}
    for tag, t in (("12:00Z step", "2023-10-13T12:00Z"), ("13:00Z step", "2023-10-13T13:00Z"),
                   ("12:20Z interpolated", "2023-10-13T12:20Z")):
        p = weather.read_profile(path, lat, lon, elev, t)
        e, n = p.wind_profile().east_north(grid)
        out[tag] = float(np.max(np.hypot(e - rpy_speed[0], n - rpy_speed[1])))
    return out


def table(rows, key):
    head = ("| file, site, time | compared | speed [m/s] | direction [deg] | temperature [K] | "
            "pressure [Pa] |\n|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        d = r[key]
        cells = []
        for k in ("speed_mps", "from_deg", "temperature_k", "pressure_pa"):
            ok = "ok" if d[k] <= TARGETS[k] else "over"
            cells.append(f"{d[k]:.3g} ({ok})")
        where = (f"every {STEP_M:g} m, 0-{r['top_agl_m']:.0f} m" if key == "grid"
                 else f"{r['levels_compared']} levels, 0-{r['top_agl_m']:.0f} m")
        lines.append(f"| {r['case']}, {r['latitude_deg']:g} {r['longitude_deg']:g}, "
                     f"{r['elevation_m']:g} m, {r['time']} | {where} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def explain(rows):
    lines = ["| file | wind vector (u, v) [m/s] | speed vs RocketPy's speed from its own u, v "
             "[m/s] | RocketPy's p vs the same levels linear in height [Pa] | hydrostatic p: "
             "dispersion off by [Pa] | hydrostatic p: RocketPy off by [Pa] | T, p below "
             "the lowest level [K, Pa] | p above it [Pa] |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        d = r["grid"]
        lines.append(f"| {r['case']} | {d['components_mps']:.2g} | "
                     f"{d['speed_vs_rpy_uv_mps']:.2g} | {d['pressure_linear_vs_rpy_pa']:.2g} | "
                     f"{d['pressure_vs_hydrostatic_pa']:.2g} | "
                     f"{d['rpy_pressure_vs_hydrostatic_pa']:.3g} | {_below(r)} | "
                     f"{r['above_lowest_level']['pressure_pa']:.3g} |")
    return "\n".join(lines)


def _below(r):
    b = r["below_lowest_level"]
    if b["temperature_k"] is None:
        return f"none (lowest level {r['lowest_level_agl_m']:.0f} m)"
    return (f"{b['temperature_k']:.3f}, {b['pressure_pa']:.0f} (0-{r['lowest_level_agl_m']:.0f} "
            f"m)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder of the three ERA5 files")
    ap.add_argument("--json", help="write the numbers to this file")
    args = ap.parse_args(argv)
    try:
        import netCDF4  # noqa: F401
        import rocketpy  # noqa: F401
    except ImportError as exc:
        print(f"weather_compare: needs RocketPy 1.13 and netCDF4 ({exc}); see the README's "
              f"'How to run it'", file=sys.stderr)
        return 0
    from importlib.metadata import version

    rows = compare(args.data)
    times = time_choice(args.data)
    print(f"RocketPy {version('rocketpy')}, netCDF4 {version('netCDF4')}, dispersion "
          f"{version('dispersion')}\n")
    print("Largest differences, dispersion - RocketPy, from the pad up (direction where both "
          "speeds exceed 1 m/s):\n")
    print(table(rows, "grid"))
    print("\nAt the file's own pressure levels only (no interpolation in height):\n")
    print(table(rows, "levels"))
    print("\nWhere the between-level differences come from (every 10 m, largest):\n")
    print(explain(rows))
    print("\nTime: RocketPy flies the nearest step, dispersion interpolates. EuRoC 2023 at "
          "2023-10-13T12:20Z, largest wind-vector difference to RocketPy's profile, 0-10 km:\n")
    print("| dispersion at | largest difference [m/s] |\n|---|---|")
    for k, v in times.items():
        print(f"| {k} | {v:.3g} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"cases": rows, "time_choice": times,
                                               "targets": TARGETS}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
