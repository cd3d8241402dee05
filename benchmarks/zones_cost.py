"""What landing zones cost: time against a whole run, and the parent's memory (issue 21, item 4).

(a) A run of the default rocket (``dispersion run -n 100000 --seed 1 --jobs 2 --no-report``,
    or ``--run-dir`` to reuse one): the run's wall time, ``summarize`` on it, and
    ``landing_zones`` alone (its own four passes over the parts), and zones as a share of
    the run's wall time (target: at most 10 %).
(b) The peak memory of ``landing_zones`` alone on a synthetic run of ``--rows`` (1,000,000)
    rows: Parquet parts with the real part's schema, its rows tiled with new sample_ids and
    jittered landings, and the real run's manifest. Measured in a child process that runs
    ``landing_zones`` under tracemalloc (numpy's buffers; pyarrow's pool is outside it), its peak split into
    binning + fits and scoring + outlines, and with the resident set before and its
    high-water mark (getrusage) after; at two sizes (``--rows`` / 5 and ``--rows``), for the
    growth per landing. What it should hold: the density grids
    and one float32 score per landing per scenario (plus the calibration half's copy), not the
    landings' columns.

Usage::

    .venv/bin/python benchmarks/zones_cost.py                       # ~2-3 min here
    .venv/bin/python benchmarks/zones_cost.py --n 20000 --rows 200000
    .venv/bin/python benchmarks/zones_cost.py --run-dir results/RUN  # reuse a run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TIMES = r"""
import json, sys, time
from dispersion import boundary as range_boundary, rundir
from dispersion.stats import summary, zones
from dispersion.stats.clouds import boundary_enu
run = sys.argv[1]
t = time.perf_counter()
summary.summarize(run)
t_summary = time.perf_counter() - t
site = (rundir.load_manifest(run).get("site") or {}).get("config") or {}
bnd = boundary_enu(site)
bpoly = range_boundary.polygon(bnd) if bnd is not None else None
t = time.perf_counter()
out = zones.landing_zones(run, site, bpoly)
t_zones = time.perf_counter() - t
def count(v):
    m = v["zones_method"]
    return m["n_build"] + m["n_calibrate"] if m else 0
print(json.dumps({"summary_s": t_summary, "zones_s": t_zones,
                  "landings": {s: count(v) for s, v in out.items()},
                  "zones": {s: [z["p"] for z in v["zones"]] for s, v in out.items()}}))
"""

MEMORY = r"""
import json, resource, sys, time, tracemalloc
from dispersion import boundary as range_boundary, rundir
from dispersion.stats import zones
from dispersion.stats.clouds import boundary_enu
run = sys.argv[1]
site = (rundir.load_manifest(run).get("site") or {}).get("config") or {}
bnd = boundary_enu(site)
bpoly = range_boundary.polygon(bnd) if bnd is not None else None
import os
rss0 = int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
max0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
fit_peaks = []
real_fit = zones.DensityGrid.fit
def fit(self, *a, **k):  # the peak of binning and each fit, then the peak restarts
    r = real_fit(self, *a, **k)
    fit_peaks.append(tracemalloc.get_traced_memory()[1])
    tracemalloc.reset_peak()
    return r
zones.DensityGrid.fit = fit
tracemalloc.start()
t = time.perf_counter()
out = zones.landing_zones(run, site, bpoly)
dt = time.perf_counter() - t
landings = {s: (v["zones_method"]["n_build"] + v["zones_method"]["n_calibrate"]
                if v["zones_method"] else 0) for s, v in out.items()}
cur, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"peak_traced_mb": max([peak] + fit_peaks) / 2**20,
                  "fit_peak_mb": max(fit_peaks) / 2**20, "score_peak_mb": peak / 2**20, "kept_traced_mb": cur / 2**20,
                  "rss_before_mb": rss0, "maxrss_before_mb": max0, "maxrss_after_mb": rss1, "zones_s": dt,
                  "landings": landings,
                  "zones": {s: len(v["zones"]) for s, v in out.items()}}))
"""


def child(code, run_dir):
    res = subprocess.run([sys.executable, "-c", code, str(run_dir)], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def make_run(n, out):
    """Run the default rocket: returns (run_dir, wall time of the command [s])."""
    cmd = [str(Path(sys.executable).parent / "dispersion"), "run", "-n", str(n), "--seed", "1",
           "--jobs", "2", "--no-report", "--out", str(out), "--run-id", f"zones-cost-{n}"]
    t = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    return Path(out) / f"zones-cost-{n}", time.perf_counter() - t


def synthetic_run(real, rows, out):
    """A run of ``rows`` rows tiled from ``real``'s first part: new sample_ids, landings
    jittered by a fifth of each coordinate's spread (a smoothed bootstrap: a cloud of the same
    shape, not copies of the same points), the real part's schema and the real manifest."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    first = sorted((Path(real) / "samples").glob("part-*.parquet"))[0]
    table = pq.read_table(first)
    schema = table.schema
    rng = np.random.default_rng(1)
    run = Path(out) / f"synthetic-{rows}"
    (run / "samples").mkdir(parents=True)
    chunk = table.num_rows
    chunks = []
    for k, start in enumerate(range(0, rows, chunk)):
        part = table.slice(0, min(chunk, rows - start))
        cols = {name: part.column(name) for name in schema.names}
        cols["sample_id"] = pa.array(np.arange(start, start + part.num_rows, dtype=np.int64))
        for name in schema.names:
            if name.startswith("landing_") and name.endswith(("_east_m", "_north_m")):
                v = cols[name].to_numpy(zero_copy_only=False)
                cols[name] = pa.array(v + 0.2 * np.nanstd(v) * rng.standard_normal(v.size))
        name = f"part-{k:05d}.parquet"
        pq.write_table(pa.table([cols[c] for c in schema.names], schema=schema),
                       run / "samples" / name)
        chunks.append({"index": k, "status": "done", "file": name, "rows": part.num_rows})
    manifest = json.loads((Path(real) / "manifest.json").read_text())
    manifest.update(run_id=run.name, samples=rows, chunks=chunks)
    (run / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100_000, help="rockets of the real run")
    ap.add_argument("--run-dir", type=Path, help="reuse this run instead of flying one")
    ap.add_argument("--rows", type=int, default=1_000_000, help="rows of the synthetic run")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.run_dir:
            run, command_s = args.run_dir, None
        else:
            print(f"flying {args.n:,} rockets (--jobs 2) ...", flush=True)
            run, command_s = make_run(args.n, tmp)
        manifest = json.loads((Path(run) / "manifest.json").read_text())
        wall = manifest.get("wall_time_s")
        t = child(TIMES, run)
        print(f"(a) run {manifest.get('run_id')}: {manifest.get('samples'):,} rockets")
        if command_s is not None:
            print(f"    the run command's wall time       {command_s:8.1f} s")
        print(f"    the run's wall time (manifest)     {wall:8.1f} s")
        print(f"    summarize(run_dir)                 {t['summary_s']:8.2f} s")
        print(f"    landing_zones alone                {t['zones_s']:8.2f} s"
              f"   ({len(t['landings'])} scenarios, landings {t['landings']})")
        print(f"    zones / run wall time              {100 * t['zones_s'] / wall:8.2f} %"
              "   (target <= 10 %)")
        print(f"    summarize / run wall time          {100 * t['summary_s'] / wall:8.2f} %")
        print(f"    zones made: {t['zones']}")
        print("(b) landing_zones alone on synthetic runs tiled from the real run's first part")
        peaks = []
        for rows in (args.rows // 5, args.rows):
            m = child(MEMORY, synthetic_run(run, rows, tmp))
            total = sum(m["landings"].values())
            peaks.append((total, m["score_peak_mb"]))
            print(f"    {rows:,} rows, {total:,} landings scored in {len(m['landings'])} scenarios,"
                  f" {m['zones']} zones, {m['zones_s']:.1f} s (under tracemalloc)")
            print(f"      peak traced (numpy) memory       {m['peak_traced_mb']:8.1f} MB"
                  f"   (one float32 per landing: {total * 4 / 2**20:.1f} MB; the 11 columns"
                  f" it reads, held: >= {rows * 11 * 8 / 2**20:.0f} MB)")
            print(f"      of which binning and fits        {m['fit_peak_mb']:8.1f} MB   (grids, FFTs)")
            print(f"      of which scoring and outlines    {m['score_peak_mb']:8.1f} MB   (the scores)")
            print(f"      traced memory left (the result)  {m['kept_traced_mb']:8.1f} MB")
            print(f"      RSS before; high-water before    {m['rss_before_mb']:8.1f} MB; "
                  f"{m['maxrss_before_mb']:.1f} MB (the imports)")
            print(f"      RSS high-water after             {m['maxrss_after_mb']:8.1f} MB: "
                  f"+{m['maxrss_after_mb'] - m['rss_before_mb']:.1f} MB over the start")
        (n1, p1), (n2, p2) = peaks
        print(f"    scoring's peak grows {(p2 - p1) * 2**20 / (n2 - n1):.1f} bytes per landing "
              f"(4 = one float32 score per landing)")

if __name__ == "__main__":
    main()
