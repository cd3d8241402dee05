"""Wall time per rocket: dispersion's vectorised batch against RocketPy, same run, one core.

SPEC 4 and the speed issue ask for the ratio of one RocketPy 6-DoF Calisto flight to
dispersion's cost per rocket, with N = 10,000 perturbed rockets flown to landing in all three
scenarios (main, drogue, ballistic) with the attitude model, measured side by side in one
process pinned to one CPU. This script prints that ratio, and beside it:

* RocketPy's 3-DoF ``PointMassRocket`` flight (its fast mode; no attitude dynamics);
* RocketPy flying all three scenarios (three flights: drogue + main, drogue only, none), the
  like-for-like figure, since one dispersion rocket gives all three landings;
* dispersion's aligned model (zero angle of attack) on the same rockets.

RocketPy's time is the ``Flight(...)`` call alone (rocket, motor and environment built before;
the median of ``--rpy-repeats`` flights). dispersion's is one ``flight.fly`` call on N rockets
(the best of ``--repeats``), sampling and writing excluded; and, the figure issue 22 asks
for, a whole ``dispersion run`` process of N rockets from the Calisto file on one worker
(start-up, imports, inputs, nominal flight, sampling, Parquet, statistics; no report), best of
``--repeats``, pinned to the same core. ``benchmarks/run_throughput.py`` splits a run's time. The rockets and the RocketPy models are those of
``benchmarks/validation/rocketpy_compare.py`` (Calisto at Spaceport America, 85 deg rail,
still air), so the physics compared there is the physics timed here.

Usage (RocketPy lives in its own venv, never in the project's; see benchmarks/README.md)::

    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install rocketpy==1.13.0
    /tmp/rpy/bin/pip install -e .
    /tmp/rpy/bin/python benchmarks/vs_rocketpy.py            # N = 10,000
    /tmp/rpy/bin/python benchmarks/vs_rocketpy.py -n 2000    # quicker

Without RocketPy importable it says so and exits 0.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: no BLAS threads either

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent / "validation"))
import rocketpy_compare as rc  # noqa: E402

from dispersion.flight import fly  # noqa: E402

INCLINATION_DEG = 85.0
ROOT = Path(__file__).resolve().parents[1]


def pin_one_core() -> str:
    """Pin this process to one CPU (Linux); returns which, for the printout."""
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):
        return "not pinned (no sched_setaffinity here)"


def perturbed(vehicle, n, seed=20261214):
    """The perturbations of the example configs (1-sigma): thrust 3 %, burn time 2 %, drag 5 %,
    dry mass 0.3 kg, rail elevation 1 deg (at most 90), rail azimuth 3 deg."""
    rng = np.random.default_rng(seed)
    return {"thrust_scale": rng.normal(1.0, 0.03, n), "burn_time_scale": rng.normal(1.0, 0.02, n),
            "cd_scale": rng.normal(1.0, 0.05, n),
            "dry_mass_kg": rng.normal(vehicle.dry_mass_kg, 0.3, n),
            "rail_elevation_deg": np.minimum(rng.normal(INCLINATION_DEG, 1.0, n), 90.0),
            "rail_azimuth_deg": rng.normal(0.0, 3.0, n)}


def time_rocketpy(repeats):
    """Median wall seconds of RocketPy flights: 6-DoF and 3-DoF, per scenario."""
    env = rc.rpy_environment()
    out = {}
    for label, point_mass in (("6-DoF", False), ("3-DoF", True)):
        for scenario in rc.SCENARIOS:
            walls = [rc.rpy_fly(env, INCLINATION_DEG, scenario, point_mass=point_mass)[1]
                     for _ in range(repeats)]
            out[(label, scenario)] = float(np.median(walls))
    return out


def time_dispersion(n, repeats):
    """Best wall seconds per rocket of one ``fly`` call on n rockets; and the steps taken."""
    env = rc.disp_environment(INCLINATION_DEG)
    out = {}
    for label, attitude in (("attitude", "dynamic"), ("aligned", "aligned")):
        vehicle = dataclasses.replace(rc.disp_vehicle(), attitude=attitude)
        params = perturbed(vehicle, n)
        fly(vehicle, env, {k: v[:10] for k, v in params.items()})  # warm-up
        walls, steps = [], 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = fly(vehicle, env, params)
            walls.append(time.perf_counter() - t0)
            steps = int(res.steps)
            ok = int(np.sum(np.asarray(res.status) == 0))
        out[label] = dict(s_per_rocket=min(walls) / n, steps=steps, ok=ok)
    return out


def time_whole_run(n, repeats):
    """Best wall seconds of a whole ``dispersion run`` process of n Calisto rockets on one
    worker (the file's own uncertainties, its site's wind; no report): interpreter start-up,
    imports, inputs, the nominal flight, sampling, flying, Parquet and the statistics, as a
    user's run pays them. The child inherits this process's CPU pinning."""
    # bytecode cached, as in an installed package (some hosts set PYTHONDONTWRITEBYTECODE);
    # the first, small run writes it
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, rockets in enumerate([10] + [n] * repeats):
            cmd = [sys.executable, "-m", "dispersion", "run", str(ROOT / "configs/calisto.toml"),
                   str(ROOT / "sites/spaceport-america.toml"), "-n", str(rockets), "--jobs", "1",
                   "--no-report", "--seed", "1", "--out", str(Path(tmp) / str(k))]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           env=env)
            walls.append(time.perf_counter() - t0)
    return min(walls[1:])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=10_000, help="dispersion rockets (default 10,000)")
    ap.add_argument("--repeats", type=int, default=3, help="dispersion batches (best of)")
    ap.add_argument("--rpy-repeats", type=int, default=5, help="RocketPy flights (median of)")
    args = ap.parse_args(argv)
    if rc.rocketpy is None:
        print(f"rocketpy is not importable ({rc._IMPORT_ERROR}): nothing to compare. Install it "
              "in its own venv (see benchmarks/README.md) and run this script with that python.")
        return 0
    pinned = pin_one_core()
    mach = rc.machine()
    info = rc.dispersion_info()
    print(f"vs_rocketpy {datetime.date.today().isoformat()}: RocketPy {rc.rocketpy_version()} "
          f"against dispersion {info['version']} (HEAD {(info['git_head'] or '?')[:10]})")
    print(f"machine: {mach['cpu']}, {mach['cpu_count']} CPUs, {mach['python']}, numpy "
          f"{mach['numpy']}; one process, {pinned}")
    print(f"Calisto at Spaceport America, still air, rail {INCLINATION_DEG:g} deg; dispersion: "
          f"N = {args.n:,} perturbed rockets, all three scenarios per rocket\n")
    t0 = time.perf_counter()
    rpy = time_rocketpy(args.rpy_repeats)
    disp = time_dispersion(args.n, args.repeats)
    print(f"{'RocketPy flight':<34}{'main':>9}{'drogue':>9}{'ballistic':>11}{'all 3':>9}  [s]")
    for label in ("6-DoF", "3-DoF"):
        per = [rpy[(label, s)] for s in rc.SCENARIOS]
        print(f"{label + ' (median of ' + str(args.rpy_repeats) + ')':<34}"
              + "".join(f"{x:>{w}.3f}" for x, w in zip(per, (9, 9, 11))) + f"{sum(per):>9.3f}")
    print()
    ref6 = rpy[("6-DoF", "main")]
    ref6_all = sum(rpy[("6-DoF", s)] for s in rc.SCENARIOS)
    ref3 = rpy[("3-DoF", "main")]
    print(f"{'dispersion per rocket':<34}{'ms':>8}{'steps/s':>10}{'x 6-DoF':>10}"
          f"{'x 6-DoF all 3':>15}{'x 3-DoF':>10}")
    for label, d in disp.items():
        ms = 1000.0 * d["s_per_rocket"]
        rate = d["steps"] / (d["s_per_rocket"] * args.n)
        print(f"{label + ' (best of ' + str(args.repeats) + ')':<34}{ms:>8.3f}{rate:>10.2e}"
              f"{ref6 / d['s_per_rocket']:>10,.0f}{ref6_all / d['s_per_rocket']:>15,.0f}"
              f"{ref3 / d['s_per_rocket']:>10,.0f}")
    a = disp["attitude"]
    print(f"\nRATIO (the target's figure): one RocketPy 6-DoF Calisto flight (drogue + main) "
          f"{ref6:.3f} s / dispersion per rocket with attitude, all scenarios, "
          f"{1000 * a['s_per_rocket']:.3f} ms = {ref6 / a['s_per_rocket']:,.0f}x "
          f"(target >= 1000x, aim 2000x)")
    whole = time_whole_run(args.n, args.repeats)
    print(f"WHOLE PROCESS (issue 22's figure): `dispersion run configs/calisto.toml "
          f"sites/spaceport-america.toml -n {args.n:,} --jobs 1 --no-report` (best of "
          f"{args.repeats}) {whole:.2f} s, {1000 * whole / args.n:.3f} ms per rocket = "
          f"{ref6 * args.n / whole:,.0f}x one RocketPy 6-DoF flight (target 2000x)")
    print(f"rockets ok: {a['ok']:,} of {args.n:,}; peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB; "
          f"whole script {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
