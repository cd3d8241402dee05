"""What weather members cost: a run drawing from 44 members against the same run on one profile.

Issue 12's target: a run of 10,000 rockets drawing from the 44 hourly steps of
``euroc_2023_all_windows.nc`` costs at most 10 % more than the same run on one of them.

Both runs are Calisto at Ponte de Sor (EuRoC's pad), seed, sampler and chunks alike; the one
profile is the members' nominal (the file's first step, ``--wind-time``). Each run is a fresh
child process (no figure inherits another's imports, member tables or workers), the two
alternate A B A B ... so that a change in the host's load hits both, and each child prints:

* the wall time of ``runner.run`` (inputs, nominal flight, chunks, statistics; report off);
* the CPU time of the workers (getrusage of the reaped children, once loky's executor is shut
  down) and the chunks' summed wall time, which is what members could make dearer: the
  lookups by member index and the member tables' cache footprint;
* the parent's and workers' peak resident sets [MB].

The ratio members / one profile is printed per pair and as the median over pairs, for the wall
time and for the workers' CPU time. Two workers share two cores: on a busy host the wall ratio
swings; the CPU ratio is the steadier figure.

Usage::

    .venv/bin/python benchmarks/members.py                  # 10,000 rockets, 3 pairs, --jobs 2
    .venv/bin/python benchmarks/members.py -n 2000 --pairs 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROCKET = ROOT / "configs" / "calisto.toml"
WEATHER = ROOT / "tests" / "data" / "weather" / "euroc_2023_all_windows.nc"
SITE = """[site]
name = "Ponte de Sor (EuRoC)"
latitude_deg = 39.3897
longitude_deg = -8.288964
elevation_m = 160.0

[launch]
rail_length_m = 12.0
elevation_deg = 84
azimuth_deg = 133

[wind]
model = "constant"
speed_mps = 0.0
from_deg = 0.0
"""
SEED = 20261215

CHILD = r"""
import json, os, sys, time, resource
from pathlib import Path
from dispersion import runner
args = json.loads(sys.argv[1])
t0 = time.perf_counter()
run_dir = runner.run(args["rocket"], args["site"], n=args["n"], seed=args["seed"],
                     jobs=args["jobs"], out_dir=args["out"], run_id=args["run_id"],
                     wind_file=args["wind"], wind_time=args.get("wind_time"),
                     wind_members=args.get("wind_members"), progress=False)
wall = time.perf_counter() - t0
from joblib.externals.loky import get_reusable_executor
get_reusable_executor().shutdown(wait=True)  # the workers exit and are reaped: their CPU counts
children = resource.getrusage(resource.RUSAGE_CHILDREN)
me = resource.getrusage(resource.RUSAGE_SELF)
manifest = json.loads((run_dir / "manifest.json").read_text())
print(json.dumps({"wall_s": wall, "children_cpu_s": children.ru_utime + children.ru_stime,
                  "self_cpu_s": me.ru_utime + me.ru_stime,
                  "parent_peak_mb": me.ru_maxrss / 1024,
                  "children_peak_mb": children.ru_maxrss / 1024,
                  "chunk_wall_s": sum(c.get("seconds", 0.0) for c in manifest["chunks"]),
                  "rocket_steps": sum(c.get("rocket_steps", 0) for c in manifest["chunks"]),
                  "members": (manifest.get("wind_members") or {}).get("count", 1)}))
"""


def one(kind, n, jobs, out, k):
    site = Path(out) / "site.toml"
    site.write_text(SITE)
    args = {"rocket": str(ROCKET), "site": str(site), "n": n, "seed": SEED, "jobs": jobs,
            "out": str(out), "run_id": f"{kind}-{k}", "wind": str(WEATHER)}
    if kind == "members":
        args["wind_members"] = []
    else:
        args["wind_time"] = "2023-10-12T08:00Z"  # the members' nominal: the file's first step
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], capture_output=True,
                          text=True, env=env, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=10000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--pairs", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"{args.n:,} Calisto rockets at Ponte de Sor, --jobs {args.jobs}, {args.pairs} pairs; "
          f"load average {os.getloadavg()[0]:.2f} at the start")
    wall, cpu = [], []
    with tempfile.TemporaryDirectory() as out:
        for k in range(args.pairs):
            a = one("one", args.n, args.jobs, out, k)
            b = one("members", args.n, args.jobs, out, k)
            wall.append(b["wall_s"] / a["wall_s"])
            cpu.append(b["children_cpu_s"] / a["children_cpu_s"])
            for name, r in (("one profile", a), (f"{b['members']} members", b)):
                print(f"  pair {k + 1} {name:>11}: run {r['wall_s']:6.2f} s wall, workers "
                      f"{r['children_cpu_s']:6.2f} s CPU, {r['rocket_steps']:,} rocket-steps, "
                      f"peak parent {r['parent_peak_mb']:.0f} MB, largest worker "
                      f"{r['children_peak_mb']:.0f} MB")
            chunks = b["chunk_wall_s"] / a["chunk_wall_s"]
            print(f"  pair {k + 1} ratio members / one: wall {wall[-1]:.3f}, workers' CPU "
                  f"{cpu[-1]:.3f}, chunks {chunks:.3f}")
    print(f"median ratio over {args.pairs} pairs: wall {statistics.median(wall):.3f}, workers' "
          f"CPU {statistics.median(cpu):.3f} (target: at most 1.10); load average "
          f"{os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
