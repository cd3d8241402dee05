"""Weather members against RocketPy 6-DoF: each member's nominal flight, flown by both tools in
that hour's reanalysis (issue 12, item 3).

dispersion's weather members (``--wind FILE.nc --wind-members``) give every rocket one whole
profile, a time step of an ERA5 file. This script checks the members one by one against an
independent program: for eight of the 44 hourly steps of
``tests/data/weather/euroc_2023_all_windows.nc`` it flies the nominal Calisto

* in dispersion, as a members run flies it: ``runner.load_inputs(..., wind_members=[])`` and one
  :func:`dispersion.flight.fly` call with ``member = the step's index`` (the engine's member
  tables); and, as a cross-check of the member lookup, once more from a single-profile
  environment at that instant (``wind_time = the step``, no members);
* in RocketPy 1.13 6-DoF, with the Calisto of ``rocketpy_compare.py`` (:func:`rpy_calisto`:
  the same motor, drag tables, geometry and parachutes, one RocketPy rocket per scenario) in
  ``Environment(date=step, ...)`` with ``set_atmospheric_model(type="Reanalysis", file=...,
  dictionary="ECMWF")``, on the same rail (12 m, elevation 84 deg, heading 133 deg).

RocketPy is flown twice per scenario: as shipped, and with the centre-of-mass sign fix of its
open issue #1186 (``rocketpy_compare.CM_SIGN_FIX``; the README's validation matrix shows the
fixed 6-DoF is the reference dispersion's attitude model should meet). The primary tables are
against the fixed one.

Site: Ponte de Sor (EuRoC), 39.3897, -8.288964, 160 m, as in ``tests/test_members.py``.

Members flown (:func:`choose`): the file has four windows (12 to 15 October 2023, 08:00Z to
18:00Z); from each, the calmest and the windiest hour by the mean wind speed from the pad to
3 km AGL, as dispersion reads the profile (which equals RocketPy's at the file's levels; see
``weather_compare.py``). The rule looks at the weather only, not at either tool's flight.
``--members LABEL ...`` flies others.

Both tools are given the same instant, a time step of the file, so RocketPy's choice of the
nearest step and dispersion's interpolation in time coincide; the script checks that both fly
the same wind (largest difference of the wind vector every 10 m from the pad to 3.5 km).

Printed: Markdown tables of apogee and the landing point of each scenario (east, north from the
pad), the distance between the two tools' landing points and that distance as a fraction of the
pad-to-landing distance (RocketPy's); the spread of each tool's landing points across the chosen
members (rms distance from their mean) and how well the two agree on it. It asserts nothing.

Usage (RocketPy's venv, see README "How to run it"; netCDF4 in it)::

    /tmp/rpy/bin/python benchmarks/validation/members_vs_rocketpy.py \\
        --json benchmarks/validation/members_vs_rocketpy.json

About 30 s: 64 RocketPy flights (0.3-0.6 s each) and 10 dispersion calls.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))  # rocketpy_compare, next to this file

import rocketpy_compare as rc  # noqa: E402

from dispersion import flight, runner  # noqa: E402

WEATHER_FILE = ROOT / "tests" / "data" / "weather" / "euroc_2023_all_windows.nc"
ROCKET_TOML = ROOT / "configs" / "calisto.toml"
SITE = dict(latitude=39.3897, longitude=-8.288964, elevation=160.0)
RAIL_LENGTH_M, ELEVATION_DEG, AZIMUTH_DEG = 12.0, 84.0, 133.0
SITE_TOML = f"""[site]
name = "Ponte de Sor"
latitude_deg = {SITE['latitude']}
longitude_deg = {SITE['longitude']}
elevation_m = {SITE['elevation']}

[launch]
rail_length_m = {RAIL_LENGTH_M}
elevation_deg = {ELEVATION_DEG:g}
azimuth_deg = {AZIMUTH_DEG:g}

[wind]
model = "constant"
speed_mps = 0.0
from_deg = 0.0
"""
SCENARIOS = rc.SCENARIOS  # main, drogue, ballistic
MEAN_WIND_TOP_M = 3000.0  # the choice of members: mean speed from the pad to here (about apogee)
CHECK_TOP_M = 3500.0  # the wind check between the tools: pad to here, every 10 m
#: canopy radius = height [m] that makes RocketPy's added air mass negligible (README, "Still-air
#: landing points: parachute added mass"); dispersion has no added mass
SMALL_CANOPY_M = 0.05
ALONG = np.array([np.sin(np.radians(AZIMUTH_DEG)), np.cos(np.radians(AZIMUTH_DEG))])  # E, N
REFERENCES = (("rocketpy_fixed", "RPy 6-DoF, #1186 fix", True),
              ("rocketpy_shipped", "RPy 6-DoF as shipped", False))


# ---------------------------------------------------------------------------------------------
# dispersion side


def load(site_path):
    """dispersion's inputs with every time step of the file as a member."""
    return runner.load_inputs(ROCKET_TOML, site_path, WEATHER_FILE, None, [], None)


def mean_wind(member, top_m=MEAN_WIND_TOP_M):
    """Mean wind speed of a member from the pad to ``top_m`` AGL, every 10 m [m/s]."""
    east, north = member.wind.east_north(np.arange(0.0, top_m + 1e-9, 10.0))
    return float(np.mean(np.hypot(east, north)))


def choose(members):
    """Indices of the calmest and the windiest member of each window (the file's days)."""
    by_day: dict = {}
    for j, m in enumerate(members):
        by_day.setdefault(m.label[:10], []).append(j)
    chosen = []
    for day in sorted(by_day):
        js = sorted(by_day[day], key=lambda j: mean_wind(members[j]))
        chosen += [js[0], js[-1]] if len(js) > 1 else js
    return sorted(chosen)


def metrics(columns, i=0):
    """One rocket's numbers from dispersion's output columns."""
    c = {k: float(np.asarray(v)[i]) for k, v in columns.items()}
    return {"apogee_altitude_m": c["apogee_altitude_m"], "apogee_east_m": c["apogee_east_m"],
            "apogee_north_m": c["apogee_north_m"],
            "rail_exit_speed_mps": c["rail_exit_speed_mps"],
            "landing": {s: {"east_m": c[f"landing_{s}_east_m"],
                            "north_m": c[f"landing_{s}_north_m"],
                            "time_s": c[f"landing_{s}_time_s"]} for s in SCENARIOS}}


def disp_members(inputs, indices):
    """The nominal rocket once per chosen member, in one members call."""
    idx = np.asarray(indices)
    res = flight.fly(inputs.vehicle, inputs.env, n=idx.size, member=idx)
    status = np.asarray(res.status)
    return [dict(metrics(res.columns, i), status=int(status[i])) for i in range(idx.size)]


def disp_single(site_path, label):
    """The nominal rocket from a single-profile environment at the member's instant."""
    inputs = runner.load_inputs(ROCKET_TOML, site_path, WEATHER_FILE, label)
    res = flight.fly(inputs.vehicle, inputs.env, n=1)
    return dict(metrics(res.columns), status=int(np.asarray(res.status)[0]))


def disp_all(inputs):
    """Every member's nominal landing points, per scenario, shape (members, 2) [m] (the whole
    file, for context)."""
    n = len(inputs.env.members)
    res = flight.fly(inputs.vehicle, inputs.env, n=n, member=np.arange(n))
    return {s: np.column_stack([res.columns[f"landing_{s}_east_m"],
                                res.columns[f"landing_{s}_north_m"]]) for s in SCENARIOS}


# ---------------------------------------------------------------------------------------------
# RocketPy side


def rpy_environment(label):
    """RocketPy's Environment at a time step of the file ('2023-10-12T08:00:00Z')."""
    when = dt.datetime.strptime(label, "%Y-%m-%dT%H:%M:%SZ")
    env = rc.RpyEnvironment(date=(when.year, when.month, when.day, when.hour),
                            latitude=SITE["latitude"], longitude=SITE["longitude"],
                            elevation=SITE["elevation"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.set_atmospheric_model(type="Reanalysis", file=str(WEATHER_FILE), dictionary="ECMWF")
    return env


def rpy_fly(env, scenario, cm_sign_fix, canopy_m=1.5):
    """One RocketPy 6-DoF flight of Calisto (rocketpy_compare's) on this script's rail;
    ``canopy_m`` the parachutes' radius and height, which set RocketPy's added air mass."""
    rc.CM_SIGN_FIX = cm_sign_fix  # rocketpy_compare.rpy_calisto reads its module flag
    try:
        rocket = rc.rpy_calisto(scenario, canopy_m=canopy_m)
    finally:
        rc.CM_SIGN_FIX = False
    t0 = time.perf_counter()
    f = rc.RpyFlight(rocket=rocket, environment=env, rail_length=RAIL_LENGTH_M,
                     inclination=ELEVATION_DEG, heading=AZIMUTH_DEG, max_time=1200)
    wall = time.perf_counter() - t0
    return {"apogee_altitude_m": float(f.apogee) - env.elevation,
            "apogee_east_m": float(f.apogee_x), "apogee_north_m": float(f.apogee_y),
            "rail_exit_speed_mps": float(f.out_of_rail_velocity),
            "landing": {"east_m": float(f.x_impact), "north_m": float(f.y_impact),
                        "time_s": float(f.t_final)},
            "wall_s": wall}


def rpy_record(env, cm_sign_fix):
    """The ascent of the main-scenario rocket and the landing of each scenario's rocket."""
    runs = {s: rpy_fly(env, s, cm_sign_fix) for s in SCENARIOS}
    rec = {k: runs["main"][k] for k in ("apogee_altitude_m", "apogee_east_m", "apogee_north_m",
                                         "rail_exit_speed_mps")}
    rec["landing"] = {s: r["landing"] for s, r in runs.items()}
    rec["apogee_spread_between_scenarios_m"] = float(np.ptp(
        [r["apogee_altitude_m"] for r in runs.values()]))
    rec["wall_s"] = sum(r["wall_s"] for r in runs.values())
    return rec


def added_mass_check(env, d, fixed):
    """dispersion ``d`` against RocketPy with the #1186 fix, with the example's canopies
    (``fixed``, r = h = 1.5 m) and with SMALL_CANOPY_M ones (flown here), per parachute
    scenario: the distance apart [m] and its component along the launch heading (+ = dispersion
    lands further downrange) [m]."""
    out = {}
    for s in ("main", "drogue"):
        small = rpy_fly(env, s, True, canopy_m=SMALL_CANOPY_M)
        x = {"small_canopy_landing": small["landing"], "wall_s": small["wall_s"]}
        for tag, rec in (("", fixed), ("small_canopy_", {"landing": {s: small["landing"]}})):
            diff = point(d, s) - point(rec, s)
            x[f"{tag}apart_m"] = float(np.hypot(*diff))
            x[f"{tag}apart_along_heading_m"] = float(diff @ ALONG)
        out[s] = x
    return out


def wind_check(env, member):
    """Largest difference of the wind vector [m/s] and of the density [%] between RocketPy's
    Environment and dispersion's member, every 10 m from the pad to CHECK_TOP_M."""
    h = np.arange(0.0, CHECK_TOP_M + 1e-9, 10.0)
    z = SITE["elevation"] + h
    east, north = member.wind.east_north(h)
    re = np.array([float(env.wind_velocity_x(x)) for x in z])
    rn = np.array([float(env.wind_velocity_y(x)) for x in z])
    _, _, rho = member.atmosphere.state(z)
    rrho = np.array([float(env.density(x)) for x in z])
    return {"wind_mps": float(np.max(np.hypot(east - re, north - rn))),
            "density_pct": float(np.max(np.abs(rho / rrho - 1.0)) * 100.0)}


# ---------------------------------------------------------------------------------------------
# Comparison


def point(rec, s):
    return np.array([rec["landing"][s]["east_m"], rec["landing"][s]["north_m"]])


def miss(d, r):
    """dispersion ``d`` against reference ``r``: apogee and each scenario's landing."""
    out = {"apogee_m": d["apogee_altitude_m"] - r["apogee_altitude_m"],
           "apogee_pct": 100.0 * (d["apogee_altitude_m"] / r["apogee_altitude_m"] - 1.0),
           "apogee_point_m": float(np.hypot(d["apogee_east_m"] - r["apogee_east_m"],
                                            d["apogee_north_m"] - r["apogee_north_m"]))}
    for s in SCENARIOS:
        dist = float(np.linalg.norm(point(d, s) - point(r, s)))
        rng = float(np.linalg.norm(point(r, s)))
        out[s] = {"distance_m": dist, "reference_range_m": rng,
                  "fraction_of_range": dist / rng if rng > 0 else None}
    return out


def spread(points):
    """Mean landing point and rms distance of the points (shape (M, 2)) from it [m]."""
    mean = points.mean(axis=0)
    return mean, float(np.sqrt(np.mean(np.sum((points - mean) ** 2, axis=1))))


def principal_std(points):
    """Standard deviations of the points (shape (M, 2)) along their principal axes, largest
    first (an ellipse's semi-axes at one sigma) [m]."""
    return np.sqrt(np.linalg.eigvalsh(np.cov(points.T, bias=True)))[::-1].tolist()


def spread_summary(entries, ref):
    """Per scenario: each tool's landing spread across the members, their ratio, the mean
    offset disp - reference and the rms of the per-member differences about it."""
    out = {}
    for s in SCENARIOS:
        d = np.array([point(e["dispersion"], s) for e in entries])
        r = np.array([point(e[ref], s) for e in entries])
        dm, ds = spread(d)
        rm, rs = spread(r)
        diff = d - r
        bias = diff.mean(axis=0)
        resid = float(np.sqrt(np.mean(np.sum((diff - bias) ** 2, axis=1))))
        out[s] = {"dispersion_mean_m": dm.tolist(), "dispersion_rms_m": ds,
                  "reference_mean_m": rm.tolist(), "reference_rms_m": rs,
                  "rms_ratio": ds / rs, "mean_offset_m": bias.tolist(),
                  "mean_offset_distance_m": float(np.hypot(*bias)),
                  "residual_rms_m": resid,
                  "dispersion_principal_std_m": principal_std(d),
                  "reference_principal_std_m": principal_std(r)}
    return out


# ---------------------------------------------------------------------------------------------
# Tables


def _xy(rec, s):
    return f"{rec['landing'][s]['east_m']:.0f}, {rec['landing'][s]['north_m']:.0f}"


def table_main(entries, ref):
    lines = ["| member (UTC) | mean wind 0-3 km [m/s] | apogee RPy / disp [m] | apogee diff | "
             "apogee point apart [m] | main landing E, N: RPy [m] | disp [m] | apart [m] | "
             "of range |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for e in entries:
        r, d, m = e[ref], e["dispersion"], e["miss"][ref]
        lines.append(
            f"| {e['label'][:16]} | {e['mean_wind_mps']:.1f} | {r['apogee_altitude_m']:.0f} / "
            f"{d['apogee_altitude_m']:.0f} | {m['apogee_pct']:+.2f} % | "
            f"{m['apogee_point_m']:.0f} | "
            f"{_xy(r, 'main')} | {_xy(d, 'main')} | {m['main']['distance_m']:.0f} | "
            f"{100 * m['main']['fraction_of_range']:.1f} % |")
    return "\n".join(lines)


def table_other(entries, ref):
    lines = ["| member (UTC) | drogue E, N: RPy [m] | disp [m] | apart [m] | of range | "
             "ballistic E, N: RPy [m] | disp [m] | apart [m] | of range |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for e in entries:
        r, d, m = e[ref], e["dispersion"], e["miss"][ref]
        cells = []
        for s in ("drogue", "ballistic"):
            cells += [_xy(r, s), _xy(d, s), f"{m[s]['distance_m']:.0f}",
                      f"{100 * m[s]['fraction_of_range']:.1f} %"]
        lines.append(f"| {e['label'][:16]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_compact(entries, ref):
    lines = ["| member (UTC) | apogee diff | main apart [m] (of range) | drogue | ballistic |",
             "| --- | ---: | ---: | ---: | ---: |"]
    for e in entries:
        m = e["miss"][ref]
        cells = [f"{m[s]['distance_m']:.0f} ({100 * m[s]['fraction_of_range']:.1f} %)"
                 for s in SCENARIOS]
        lines.append(f"| {e['label'][:16]} | {m['apogee_pct']:+.2f} % | " + " | ".join(cells)
                     + " |")
    return "\n".join(lines)


def table_spread(summaries, all_members):
    lines = ["| scenario | reference | mean landing E, N: RPy [m] | disp [m] | rms from mean: "
             "RPy [m] | disp [m] | disp / RPy | mean offset disp - RPy [m] | rms of the rest "
             "[m] | disp, all 44 members: rms [m] |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for s in SCENARIOS:
        for ref, heading, _ in REFERENCES:
            x = summaries[ref][s]
            rm, dm = x["reference_mean_m"], x["dispersion_mean_m"]
            lines.append(
                f"| {s} | {heading} | {rm[0]:.0f}, {rm[1]:.0f} | {dm[0]:.0f}, {dm[1]:.0f} | "
                f"{x['reference_rms_m']:.0f} | {x['dispersion_rms_m']:.0f} | "
                f"{x['rms_ratio']:.3f} | {x['mean_offset_m'][0]:+.0f}, {x['mean_offset_m'][1]:+.0f}"
                f" ({x['mean_offset_distance_m']:.0f}) | {x['residual_rms_m']:.0f} | "
                f"{all_members[s]:.0f} |")
    return "\n".join(lines)


def table_added_mass(entries):
    lines = ["| member (UTC) | main apart [m]: canopy 1.5 m | along heading | canopy "
             f"{SMALL_CANOPY_M:g} m | along heading | drogue apart [m]: canopy 1.5 m | "
             f"along heading | canopy {SMALL_CANOPY_M:g} m | along heading |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for e in entries:
        cells = []
        for s in ("main", "drogue"):
            x = e["added_mass"][s]
            cells += [f"{x['apart_m']:.0f}", f"{x['apart_along_heading_m']:+.0f}",
                      f"{x['small_canopy_apart_m']:.0f}",
                      f"{x['small_canopy_apart_along_heading_m']:+.0f}"]
        lines.append(f"| {e['label'][:16]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_checks(entries):
    lines = ["| member (UTC) | window | mean wind 0-3 km [m/s] | wind at the pad [m/s] | "
             "wind, RPy vs disp, 0-3.5 km [m/s] | density [%] | member vs single-profile "
             "flight: apogee [m] | landings [m] |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for e in entries:
        c = e["checks"]
        lines.append(f"| {e['label'][:16]} | {e['label'][:10]} | {e['mean_wind_mps']:.2f} | "
                     f"{e['pad_wind_mps']:.2f} | {c['wind_mps']:.2g} | {c['density_pct']:.2g} | "
                     f"{c['member_vs_single_apogee_m']:.2g} | "
                     f"{c['member_vs_single_landing_m']:.2g} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", nargs="+", metavar="LABEL",
                    help="time steps to fly (e.g. 2023-10-13T14:00:00Z); default: the calmest "
                         "and the windiest of each window")
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = ap.parse_args(argv)
    if rc.rocketpy is None:
        print(f"rocketpy is not importable ({rc._IMPORT_ERROR}); see the README's 'How to run "
              f"it' (RocketPy 1.13 and netCDF4 in their own venv)")
        return 0
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        site_path = Path(tmp) / "ponte_de_sor.toml"
        site_path.write_text(SITE_TOML)
        inputs = load(site_path)
        members = inputs.env.members
        labels = [m.label for m in members]
        if args.members:
            unknown = [x for x in args.members if x not in labels]
            if unknown:
                print(f"--members: {unknown[0]!r} is not a time step of {WEATHER_FILE.name} "
                      f"({labels[0]} ... {labels[-1]})", file=sys.stderr)
                return 2
            chosen = [labels.index(x) for x in args.members]
        else:
            chosen = choose(members)
        t0 = time.perf_counter()
        disp = disp_members(inputs, chosen)
        disp_wall = time.perf_counter() - t0
        single = [disp_single(site_path, labels[j]) for j in chosen]
        everything = disp_all(inputs)
    all_rms = {s: spread(p)[1] for s, p in everything.items()}

    entries = []
    rpy_wall = 0.0
    for k, j in enumerate(chosen):
        m = members[j]
        env = rpy_environment(m.label)
        d, one = disp[k], single[k]
        e = {"label": m.label, "member_index": j, "mean_wind_mps": mean_wind(m),
             "pad_wind_mps": float(np.hypot(*m.wind.east_north(np.array([0.0])))[0]),
             "dispersion": d}
        for ref, _, fix in REFERENCES:
            e[ref] = rpy_record(env, fix)
            rpy_wall += e[ref]["wall_s"]
        e["miss"] = {ref: miss(d, e[ref]) for ref, _, _ in REFERENCES}
        e["added_mass"] = added_mass_check(env, d, e["rocketpy_fixed"])
        rpy_wall += sum(x["wall_s"] for x in e["added_mass"].values())
        e["checks"] = dict(wind_check(env, m),
                           member_vs_single_apogee_m=abs(d["apogee_altitude_m"]
                                                         - one["apogee_altitude_m"]),
                           member_vs_single_landing_m=max(float(np.linalg.norm(
                               point(d, s) - point(one, s))) for s in SCENARIOS),
                           dispersion_status=d["status"], single_status=one["status"])
        entries.append(e)
        print(f"flew {m.label}", file=sys.stderr)
    summaries = {ref: spread_summary(entries, ref) for ref, _, _ in REFERENCES}
    bad = [e["label"] for e in entries if e["dispersion"]["status"] != 0]

    from importlib.metadata import version
    info = rc.dispersion_info()
    print(f"RocketPy {version('rocketpy')} 6-DoF vs dispersion {info['version']} (HEAD "
          f"{(info['git_head'] or '?')[:10]}, attitude {info['default_attitude']}), "
          f"{dt.date.today().isoformat()}")
    print(f"Calisto (configs/calisto.toml; RocketPy: rocketpy_compare.rpy_calisto), Ponte de Sor "
          f"{SITE['latitude']}, {SITE['longitude']}, {SITE['elevation']:g} m, rail "
          f"{RAIL_LENGTH_M:g} m at {ELEVATION_DEG:g} deg, heading {AZIMUTH_DEG:g} deg; "
          f"{WEATHER_FILE.name}, {len(chosen)} of its {len(members)} hourly steps")
    if bad:
        print(f"WARNING: dispersion status not OK for {bad}")
    print("\nThe members flown, and what both tools fly in them:\n")
    print(table_checks(entries))
    for ref, heading, _ in REFERENCES[:1]:
        print(f"\nApogee AGL and main-scenario landing point (east, north from the pad), against "
              f"{heading}; 'of range': the distance apart over RocketPy's pad-to-landing "
              f"distance:\n")
        print(table_main(entries, ref))
        print(f"\nDrogue-only and ballistic landings, against {heading}:\n")
        print(table_other(entries, ref))
    ref, heading, _ = REFERENCES[1]
    print(f"\nAgainst {heading} (its restoring moment is too large during the burn, "
          f"README 'Validation matrix with the attitude model'):\n")
    print(table_compact(entries, ref))
    print(f"\nSpread of the landing points across these {len(chosen)} members (rms distance "
          f"from their mean), and the two tools' offset (mean of disp - RPy) and what remains "
          f"of their differences after it (rms):\n")
    print(table_spread(summaries, all_rms))
    run_s = time.perf_counter() - t_start
    print(f"\nWhere the parachute landings' offset comes from: RocketPy (#1186 fix) adds the "
          f"air in the canopy to the mass under a parachute; with canopies of r = h = "
          f"{SMALL_CANOPY_M:g} m that added mass is negligible (dispersion has none). 'Along "
          f"heading': the component of disp - RPy along the launch heading ({AZIMUTH_DEG:g} "
          f"deg; + = dispersion further downrange):\n")
    print(table_added_mass(entries))
    print(f"\n{len(chosen) * (len(SCENARIOS) * len(REFERENCES) + 2)} RocketPy flights "
          f"({rpy_wall:.1f} s), dispersion members call {disp_wall:.1f} s; whole run "
          f"{run_s:.1f} s")
    if args.json:
        report = dict(
            schema="dispersion/members-vs-rocketpy/1", date=dt.date.today().isoformat(),
            rocketpy=version("rocketpy"), dispersion=info, machine=rc.machine(),
            settings=dict(weather_file=str(WEATHER_FILE.relative_to(ROOT)), site=SITE,
                          rail_length_m=RAIL_LENGTH_M, rail_elevation_deg=ELEVATION_DEG,
                          rail_azimuth_deg=AZIMUTH_DEG, scenarios=SCENARIOS,
                          references={k: h for k, h, _ in REFERENCES},
                          choice="calmest and windiest hour of each window by mean wind "
                                 f"speed 0-{MEAN_WIND_TOP_M:g} m AGL"
                                 if not args.members else "given"),
            members=entries, spread=summaries, dispersion_all_members_rms_m=all_rms,
            rocketpy_flight_seconds=rpy_wall, run_seconds=run_s)
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
