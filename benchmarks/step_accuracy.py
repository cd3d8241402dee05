"""Step schedule against its quarter-step reference: steps, wall time and the error it costs.

For each case (a rocket file, a site, optionally a wind file) this draws N rockets from the
file's own uncertainties and turbulence (``runner.draw_chunk``, chunk 0 of ``--seed``), flies
them with the schedule under test and with the reference (the default schedule at a quarter of
every step, stepping in time to the ground, the attitude step never relaxed:
``tests/test_flight.py``'s reference), and prints per rocket: steps, height cells and wall
time of the schedule under test, the largest and the 99th-percentile landing miss per
scenario (and per separated body) [m], the largest relative apogee error, the largest
landing-time error [s] and, with the attitude model, the largest error of the maximum angle of
attack [deg]. The issue 22 target is landings within 1 m and the apogee within 1e-4.

Usage::

    .venv/bin/python benchmarks/step_accuracy.py                    # the default schedule
    .venv/bin/python benchmarks/step_accuracy.py --boost 0.1 --coast 0.4 --freefall 0.4
    .venv/bin/python benchmarks/step_accuracy.py -n 100 --case calisto
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from dispersion import flight, runner

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"

CASES = {
    "thesis": ("configs/thesis-rocket.toml", "sites/aksaray.toml", None),
    "calisto": ("configs/calisto.toml", "sites/spaceport-america.toml", None),
    "payload": ("configs/calisto-payload.toml", "sites/spaceport-america.toml", None),
    "ponte-de-sor": ("configs/calisto.toml", "sites/ponte-de-sor.toml", None),
}


def reference_schedule(base=flight.DEFAULT_SCHEDULE):
    return dataclasses.replace(base, terminal=False, settled_pitch=base.pitch).scaled(0.25)


def compare(inputs, schedule, n, seed):
    params, turbulence = runner.draw_chunk(inputs, seed, 0, n, "random")
    kw = dict(turbulence=turbulence, n=n)
    t0 = time.perf_counter()
    test = flight.fly(inputs.vehicle, inputs.env, params, schedule=schedule, **kw)
    wall = time.perf_counter() - t0
    ref = flight.fly(inputs.vehicle, inputs.env, params, schedule=reference_schedule(), **kw)
    c, r = test.columns, ref.columns
    ok = (test.status == flight.OK) & (ref.status == flight.OK)
    row = {"steps": test.steps / n, "cells": test.cells / n, "ms": 1e3 * wall / n,
           "ok": int(ok.sum()),
           "apogee": float(np.max(np.abs(c["apogee_altitude_m"][ok]
                                        / r["apogee_altitude_m"][ok] - 1)))}
    if inputs.vehicle.attitude == "dynamic":  # sampled, not located: see Flight._maxima
        err = c["max_angle_of_attack_deg"][ok] - r["max_angle_of_attack_deg"][ok]
        row["aoa"] = (float(np.max(np.abs(err))),
                      float(np.max(np.abs(err) / r["max_angle_of_attack_deg"][ok])),
                      float(np.max(r["max_angle_of_attack_deg"][ok])))
    names = flight.SCENARIOS + tuple(b.name for b in inputs.vehicle.bodies)
    for s in names:
        if s in flight.SCENARIOS and s not in inputs.vehicle.scenarios:
            continue
        both = ok & (test.landing_status[s] == flight.OK) & (ref.landing_status[s] == flight.OK)
        miss = np.hypot(c[f"landing_{s}_east_m"][both] - r[f"landing_{s}_east_m"][both],
                        c[f"landing_{s}_north_m"][both] - r[f"landing_{s}_north_m"][both])
        dt = np.abs(c[f"landing_{s}_time_s"][both] - r[f"landing_{s}_time_s"][both])
        row[s] = (float(miss.max()), float(np.percentile(miss, 99)), float(dt.max()))
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=20261220)
    ap.add_argument("--case", action="append", choices=sorted(CASES))
    for name in ("rail", "boost", "coast", "freefall", "chute"):
        ap.add_argument(f"--{name}", type=float, help=f"{name}_s [s]")
    ap.add_argument("--cell", type=float, help="cell_m, the height quadrature's cell [m]")
    ap.add_argument("--pitch", type=float)
    ap.add_argument("--settled-pitch", type=float)
    args = ap.parse_args(argv)
    change = {f"{k}_s": getattr(args, k) for k in ("rail", "boost", "coast", "freefall", "chute")
              if getattr(args, k) is not None}
    if args.cell is not None:
        change["cell_m"] = args.cell
    if args.pitch is not None:
        change["pitch"] = args.pitch
    if args.settled_pitch is not None:
        change["settled_pitch"] = args.settled_pitch
    schedule = dataclasses.replace(flight.DEFAULT_SCHEDULE, **change)
    print(f"schedule: {change or 'the default'}; reference: the default at a quarter step, in "
          f"time to the ground; N = {args.n} per case, seed {args.seed}")
    for case in args.case or list(CASES):
        rocket, site, wind = CASES[case]
        inputs = runner.load_inputs(ROOT / rocket, ROOT / site, wind)
        row = compare(inputs, schedule, args.n, args.seed)
        print(f"{case:13s} steps {row['steps']:6.1f}  cells {row['cells']:5.1f}  "
              f"{row['ms']:.2f} ms/rocket  ok {row['ok']}  apogee max {row['apogee']:.1e}")
        if "aoa" in row:
            print(f"    max angle of attack: error max {row['aoa'][0]:.2f} deg, "
                  f"{100 * row['aoa'][1]:.0f} % of the reference (largest {row['aoa'][2]:.2f} deg)")
        for s, v in row.items():
            if s != "aoa" and isinstance(v, tuple):
                print(f"    {s:10s} landing miss max {v[0]:6.2f} m  p99 {v[1]:6.2f} m  "
                      f"time max {v[2]:.3f} s")


if __name__ == "__main__":
    main()
