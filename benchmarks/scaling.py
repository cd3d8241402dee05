"""How a whole run scales with N: wall time, rockets per second and peak memory, --jobs 2.

For each N (default 1e3, 1e4, 1e5, 1e6) one ``runner.run`` of Calisto at Spaceport America
(the attitude model, all three scenarios, chunked at the default chunk size, report off) runs in
a fresh child process, so no figure inherits another's imports, caches or workers. Each N prints:

* wall time of ``runner.run`` and rockets per second (cost should be linear in N: rockets per
  second flat once there are enough chunks to keep both workers busy);
* the parent's peak resident set (``VmHWM`` of /proc/self/status);
* the workers' peak resident sets, **summed** over every worker process the run started: a
  thread in the child polls /proc every 0.1 s for its descendants and keeps each one's last
  ``VmHWM`` (the kernel's own high-water mark, so the poll interval loses nothing but a worker
  that lives under 0.1 s); loky's small resource-tracker process is one of them; memory should
  follow the chunk size, not N;
* the load average, since the host is shared.

Usage::

    .venv/bin/python benchmarks/scaling.py                 # N = 1e3 .. 1e6 (about 20 min here)
    .venv/bin/python benchmarks/scaling.py --max-n 100000  # up to 1e5
    .venv/bin/python benchmarks/scaling.py --rocket configs/thesis-rocket.toml \\
        --site sites/aksaray.toml
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROCKET = ROOT / "configs" / "calisto.toml"
SITE = ROOT / "sites" / "spaceport-america.toml"
SEED = 20261214


def _status_kb(pid, field="VmHWM"):
    """A memory field of /proc/PID/status [kB], or None when the process is gone."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def _descendants(pid):
    out, todo = [], _children(pid)
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(_children(p))
    return out


class WorkerPeaks(threading.Thread):
    """Polls this process's descendants and keeps each one's latest VmHWM [kB]."""

    def __init__(self, interval_s=0.1):
        super().__init__(daemon=True)
        self.interval_s = interval_s
        self.peaks: dict[int, int] = {}
        self._halt = threading.Event()

    def run(self):
        me = os.getpid()
        while not self._halt.is_set():
            for pid in _descendants(me):
                kb = _status_kb(pid)
                if kb is not None:
                    self.peaks[pid] = max(kb, self.peaks.get(pid, 0))
            self._halt.wait(self.interval_s)

    def stop(self):
        self._halt.set()
        self.join()


def child(n, jobs, rocket, site, out):
    """One N, in its own process; prints one JSON line."""
    from joblib.externals.loky import get_reusable_executor

    from dispersion import runner

    runner.run(rocket, site, n=10, seed=SEED, jobs=1, out_dir=out, run_id="warm-up",
               progress=False)  # first imports and first flight, not timed
    parent_before = _status_kb(os.getpid())
    peaks = WorkerPeaks()
    peaks.start()
    t0 = time.perf_counter()
    run_dir = runner.run(rocket, site, n=n, seed=SEED, jobs=jobs, out_dir=out, run_id=f"n{n}",
                         progress=False)
    wall = time.perf_counter() - t0
    get_reusable_executor().shutdown(wait=True)
    peaks.stop()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    print(json.dumps({
        "n": n, "wall_s": wall, "chunks": len(manifest["chunks"]),
        "chunk_size": manifest["chunk_size"],
        "parent_before_mb": parent_before / 1024,
        "parent_peak_mb": _status_kb(os.getpid()) / 1024,
        "workers": len(peaks.peaks),
        "workers_sum_mb": sum(peaks.peaks.values()) / 1024,
        "worker_max_mb": max(peaks.peaks.values(), default=0) / 1024,
        "load": os.getloadavg()[0],
    }))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--max-n", type=int, default=1_000_000)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--rocket", default=str(ROCKET))
    p.add_argument("--site", default=str(SITE))
    p.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        n, jobs, rocket, site, out = args.child
        child(int(n), int(jobs), rocket, site, out)
        return 0
    import numpy as np

    from dispersion import __version__

    ns = [n for n in (1_000, 10_000, 100_000, 1_000_000) if n <= args.max_n]
    print(f"scaling {datetime.date.today().isoformat()}: dispersion {__version__}, "
          f"{Path(args.rocket).name} at {Path(args.site).name}, --jobs {args.jobs}, report off")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'N':>10} {'chunks':>6} {'wall [s]':>9} {'rockets/s':>10} {'us/rocket':>10} "
          f"{'parent MB':>10} {'procs':>7} {'sum MB':>8} {'max MB':>7} {'load':>5}")
    rows = []
    for n in ns:
        with tempfile.TemporaryDirectory(prefix="scaling-") as out:
            done = subprocess.run([sys.executable, __file__, "--child", str(n), str(args.jobs),
                                   args.rocket, args.site, out], capture_output=True, text=True)
        if done.returncode != 0:
            print(f"{n:>10,} failed: {done.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(f"{n:>10,} {r['chunks']:>6} {r['wall_s']:9.1f} {n / r['wall_s']:10,.0f} "
              f"{1e6 * r['wall_s'] / n:10.0f} {r['parent_peak_mb']:10.0f} {r['workers']:>7} "
              f"{r['workers_sum_mb']:8.0f} {r['worker_max_mb']:7.0f} {r['load']:5.2f}",
              flush=True)
    if len(rows) >= 2:
        a, b = rows[-2], rows[-1]
        print(f"\ncost per rocket from N = {a['n']:,} to {b['n']:,}: "
              f"{1e6 * a['wall_s'] / a['n']:.0f} -> {1e6 * b['wall_s'] / b['n']:.0f} us "
              f"(linear in N when flat); summed worker peak {a['workers_sum_mb']:.0f} -> "
              f"{b['workers_sum_mb']:.0f} MB (flat in N when memory follows the chunk size)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
