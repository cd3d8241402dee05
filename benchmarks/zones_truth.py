"""Landing zones against known densities, over many seeds: the figures the README quotes.

Reuses the densities, the exact coverage (Green's theorem) and the true highest-density areas
of ``tests/test_zones.py``, with more repetitions than the test suite flies. Prints, per density
and level p: how many repetitions hold less than p (the method promises at most 1 in 20 with
95 % confidence) and the zone's area over the true region's (min / median / max); and on the
Gaussian the 99 % zone over the 99 % ellipse of the same points.

    .venv/bin/python benchmarks/zones_truth.py [--reps 40]
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_zones as tz  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=40)
    args = ap.parse_args()
    tz.REPS = args.reps
    t0 = time.perf_counter()
    print(f"{args.reps} repetitions of {tz.N} landings per density")
    for name, truth in tz.TRUTHS.items():
        reps = tz._reps(name)
        for p in tz.P:
            cover = np.array([tz._coverage(truth, r["zones"][p]) for r in reps])
            area = np.array([r["zones"][p]["area_m2"] for r in reps]) / truth.hdr_area(p)
            polys = [r["zones"][p]["polygon_count"] for r in reps]
            print(f"{name:9s} p={p:.2f}: below p {int(np.sum(cover < p)):2d}/{len(reps)}, "
                  f"coverage min {cover.min():.4f}, area / true "
                  f"{area.min():.2f} / {np.median(area):.2f} / {area.max():.2f}, "
                  f"polygons {min(polys)}-{max(polys)}")
    g = tz._reps("gaussian")
    ratio = [r["zones"][0.99]["area_m2"] / tz._ellipse_area(r["east"], r["north"], 0.99)
             for r in g]
    print(f"gaussian 99 % zone / 99 % ellipse: {min(ratio):.2f} / {np.median(ratio):.2f} / "
          f"{max(ratio):.2f}")
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
