"""End-to-end throughput of ``dispersion run``: where the wall time goes, 1 vs 2 workers, memory.

(a) N rockets (default 10,000) with ``--jobs 1``: the wall time of ``runner.run`` with the report
    off and on, and its split into the pieces a worker runs per chunk, timed one by one exactly
    as ``runner.run_chunks`` calls them: sampling (``runner.draw_chunk``, turbulence included),
    flight (``flight.fly``), Parquet (``runner.chunk_table`` + ``pq.write_table`` + rename); then
    the summary (``stats.write_summary``) and the report (``report.write_report``: HTML, figures,
    KML, GeoJSON). Sampling + Parquet is given as a share of the run's wall time (target < 15 %).
(b) The same N with ``--jobs 1`` and ``--jobs 2`` in the same invocation, and their ratio. The
    jobs-2 figure includes starting the loky workers, as a real run does. The ideal ratio is not
    2 when the chunks do not split evenly (5 chunks on 2 workers: at best 5/3 = 1.67).
(c) ``--big``: 100,000 rockets on ``--jobs 2`` for chunk sizes 1000 and 4000, and 10,000 rockets
    at chunk size 1000, each configuration in a fresh child process. Peak memory comes from
    ``resource.getrusage``: ``RUSAGE_SELF.ru_maxrss`` for the parent (the run's process) and
    ``RUSAGE_CHILDREN.ru_maxrss`` for the largest worker (the loky executor is shut down first,
    so its workers are reaped and counted). Memory should follow the chunk size, not N.

The load average is printed with each figure: the machine has 2 cores and may be busy.

Usage::

    .venv/bin/python benchmarks/run_throughput.py                # (a) and (b), thesis at Aksaray
    .venv/bin/python benchmarks/run_throughput.py --calisto      # also Calisto at Spaceport
    .venv/bin/python benchmarks/run_throughput.py --big          # and (c)
    .venv/bin/python benchmarks/run_throughput.py -n 2000        # a quicker look
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from dispersion import flight, rundir, runner, stats
from dispersion import report as report_mod

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "thesis at Aksaray": (ROOT / "configs" / "thesis-rocket.toml", ROOT / "sites" / "aksaray.toml"),
    "Calisto at Spaceport America": (ROOT / "configs" / "calisto.toml",
                                     ROOT / "sites" / "spaceport-america.toml"),
}
SEED = 20261212


def load():
    return "load %.2f" % os.getloadavg()[0]


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def whole_run(rocket, site, n, chunk, jobs, out, run_id, report):
    """`dispersion run` as the CLI does it: the run, then (``report``) the report."""
    t0 = time.perf_counter()
    run_dir = runner.run(rocket, site, n=n, seed=SEED, jobs=jobs, chunk_size=chunk, out_dir=out,
                         run_id=run_id, progress=False)
    if report:
        report_mod.write_report(run_dir)
    return run_dir, time.perf_counter() - t0


def pieces(rocket, site, n, chunk, out):
    """The per-chunk work of runner.run_chunks, timed piece by piece; then summary and report."""
    t = {"load inputs": 0.0, "sampling": 0.0, "flight": 0.0, "parquet": 0.0}
    inputs, t["load inputs"] = timed(runner.load_inputs, rocket, site)
    run_dir = Path(out) / "pieces"
    samples = run_dir / "samples"
    samples.mkdir(parents=True)
    # the summary and the report read the manifest (configs, scenarios, nominal flight)
    manifest, t["manifest"] = timed(runner.new_manifest, inputs, "pieces", SEED, "random", n,
                                    chunk)
    for c in manifest["chunks"]:
        c["status"] = "done"
    manifest["complete"] = True
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    steps = 0
    for k in range(-(-n // chunk)):
        rows = min(chunk, n - k * chunk)
        (params, turb), dt = timed(runner.draw_chunk, inputs, SEED, k, rows, "random")
        t["sampling"] += dt
        result, dt = timed(flight.fly, inputs.vehicle, inputs.env, params, turb, n=rows)
        t["flight"] += dt
        steps += result.steps
        t0 = time.perf_counter()
        table = runner.chunk_table(inputs, "pieces", k * chunk, params, result)
        final = samples / rundir.PART.format(k)
        tmp = samples / f".{final.name}.tmp"
        pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, final)
        t["parquet"] += time.perf_counter() - t0
    summary, t["summary"] = timed(stats.write_summary, run_dir)
    _, t["report"] = timed(report_mod.write_report, run_dir, summary)
    return t, steps


def part_a_b(name, rocket, site, n, chunk, do_jobs2):
    print(f"\n== {name}: N = {n:,}, chunk size {chunk}, seed {SEED}")
    with tempfile.TemporaryDirectory(prefix="run-throughput-") as out:
        # one rocket first, so no timed figure pays for first imports (scipy.stats.qmc, pyarrow
        # writers, matplotlib)
        whole_run(rocket, site, 1, 1, 1, out, "warm-up", report=True)
        print(f"  ({load()}) whole run, --jobs 1, report off ...", flush=True)
        _, wall1 = whole_run(rocket, site, n, chunk, 1, out, "jobs1", report=False)
        print(f"  ({load()}) whole run, --jobs 1, report on ...", flush=True)
        _, wall1r = whole_run(rocket, site, n, chunk, 1, out, "jobs1-report", report=True)
        print(f"  ({load()}) the pieces one by one ...", flush=True)
        t, steps = pieces(rocket, site, n, chunk, out)
        wall2 = None
        if do_jobs2:
            print(f"  ({load()}) whole run, --jobs 2, report off ...", flush=True)
            _, wall2 = whole_run(rocket, site, n, chunk, 2, out, "jobs2", report=False)
        print(f"  ({load()}) done")

    print(f"\n  (a) --jobs 1, {n:,} rockets")
    print(f"    runner.run, report off : {wall1:8.2f} s  ({n / wall1:,.0f} rockets/s)")
    print(f"    runner.run, report on  : {wall1r:8.2f} s  (report adds {wall1r - wall1:.2f} s)")
    flown = sum(t[k] for k in ("sampling", "flight", "parquet"))
    print(f"    split (timed piece by piece, {-(-n // chunk)} chunks, "
          f"{steps / t['flight'] / 1e6:.2f} M rocket-steps/s in flight):")
    labels = {"load inputs": "load inputs (configs, motor, drag; nominal flight if turbulent)",
              "manifest": "manifest (its nominal flight)", "sampling": "sampling",
              "flight": "flight", "parquet": "Parquet (table + write + rename)",
              "summary": "summary.json", "report": "report (HTML, figures, KML, GeoJSON)"}
    for key in ("load inputs", "manifest", "sampling", "flight", "parquet", "summary", "report"):
        print(f"      {t[key]:8.3f} s  {100 * t[key] / wall1:5.1f} %  {labels[key]}")
    rest = wall1 - flown - sum(t[k] for k in ("load inputs", "manifest", "summary"))
    print(f"      {rest:8.3f} s  {100 * rest / wall1:5.1f} %  the rest of runner.run (report off; "
          f"manifest rewrites, timing noise)")
    print("      (percentages are of runner.run with the report off; the report's share is of "
          "that too)")
    share = 100 * (t["sampling"] + t["parquet"]) / wall1
    verdict = "under" if share < 15 else "OVER"
    print(f"    sampling + Parquet = {t['sampling'] + t['parquet']:.3f} s = {share:.1f} % of the "
          f"wall time ({verdict} the 15 % target)")
    if wall2 is not None:
        chunks = -(-n // chunk)
        ideal = chunks / -(-chunks // 2)
        print(f"\n  (b) --jobs 1 vs --jobs 2, {n:,} rockets, report off")
        print(f"    --jobs 1 : {wall1:8.2f} s")
        print(f"    --jobs 2 : {wall2:8.2f} s  (loky worker start-up included)")
        print(f"    speed-up jobs1/jobs2 = {wall1 / wall2:.2f}  (ideal for {chunks} chunks on 2 "
              f"workers: {ideal:.2f}; {os.cpu_count()} CPUs)")


def child(n, chunk, jobs, rocket, site, out):
    """One configuration of (c), in its own process; prints a JSON line."""
    base_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    _, wall = whole_run(rocket, site, n, chunk, jobs, out, f"big-{n}-{chunk}", report=False)
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)  # reap the workers so RUSAGE_CHILDREN sees them
    print(json.dumps({
        "wall_s": wall,
        "parent_import_mb": base_self / 1024,
        "parent_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "worker_peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }))


def part_c(rocket, site):
    print("\n  (c) memory, --jobs 2, report off; peak RSS from resource.getrusage (RUSAGE_SELF "
          "for the parent, RUSAGE_CHILDREN = largest reaped worker)")
    print(f"    {'N':>8} {'chunk':>6} {'wall [s]':>9} {'rockets/s':>10} {'parent MB':>10} "
          f"{'(imports)':>10} {'worker MB':>10}")
    for n, chunk in ((100_000, 1000), (100_000, 4000), (10_000, 1000)):
        with tempfile.TemporaryDirectory(prefix="run-throughput-big-") as out:
            done = subprocess.run([sys.executable, __file__, "--child", str(n), str(chunk), "2",
                                   str(rocket), str(site), out], capture_output=True, text=True)
        if done.returncode != 0:
            print(f"    {n:>8} {chunk:>6} failed: {done.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"    {n:>8,} {chunk:>6} {r['wall_s']:9.1f} {n / r['wall_s']:10,.0f} "
              f"{r['parent_peak_mb']:10.0f} {r['parent_import_mb']:10.0f} "
              f"{r['worker_peak_mb']:10.0f}   ({load()})", flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-n", type=int, default=10_000, help="rockets for (a) and (b) (default 10000)")
    p.add_argument("--chunk-size", type=int, default=runner.DEFAULT_CHUNK)
    p.add_argument("--calisto", action="store_true", help="also Calisto at Spaceport America")
    p.add_argument("--no-jobs2", action="store_true", help="skip (b)")
    p.add_argument("--big", action="store_true", help="also (c): 100,000 rockets, memory")
    p.add_argument("--big-only", action="store_true", help="only (c)")
    p.add_argument("--child", nargs=6, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        n, chunk, jobs, rocket, site, out = args.child
        child(int(n), int(chunk), int(jobs), rocket, site, out)
        return
    print(f"dispersion run throughput, {os.cpu_count()} CPUs, python {sys.version.split()[0]}")
    cases = list(CASES.items())[: 2 if args.calisto else 1]
    if not args.big_only:
        for name, (rocket, site) in cases:
            part_a_b(name, rocket, site, args.n, args.chunk_size, not args.no_jobs2)
    if args.big or args.big_only:
        part_c(*CASES["thesis at Aksaray"])


if __name__ == "__main__":
    main()
