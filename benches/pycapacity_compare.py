#!/usr/bin/env python3
"""Time pycapacity's hyper_plane_shift_method on the matrices of the `wec` criterion bench.

The Rust bench (`cargo bench --bench wec`) writes the seeded structure matrices and tension
limits it benchmarks to `<target>/wec_bench_matrices.json`. This script times
`pycapacity.algorithms.hyper_plane_shift_method(S, tau_min, tau_max)` (the H-representation
only, the same work as `WrenchZonotope::compute`) on the same matrices, reads criterion's
median for `wec_<size>/hyperplane/hrep` and prints the speed-up table.

Usage (after the Rust bench, same session):
    pip install pycapacity numpy
    python3 benches/pycapacity_compare.py [--target DIR] [--repeat 5]
"""

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
from pycapacity.algorithms import hyper_plane_shift_method


def criterion_median_ns(target, label, func="hyperplane/hrep"):
    path = os.path.join(target, "criterion", f"wec_{label}", func, "new", "estimates.json")
    try:
        with open(path) as f:
            return json.load(f)["median"]["point_estimate"]
    except OSError:
        return None


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    default_target = os.environ.get("CARGO_TARGET_DIR", os.path.join(here, "..", "target"))
    ap = argparse.ArgumentParser()
    ap.add_argument("--target", default=default_target)
    ap.add_argument("--repeat", type=int, default=5, help="timing repeats (median is reported)")
    args = ap.parse_args()
    with open(os.path.join(args.target, "wec_bench_matrices.json")) as f:
        sizes = json.load(f)
    print("| (n, m) | robot | pycapacity hyper_plane_shift_method (median) | wec-zonotope compute (median) | speed-up |")
    print("|---|---|---|---|---|")
    for sz in sizes:
        mats = [np.array(s, dtype=float) for s in sz["structure_matrices_row_major"]]
        lo = np.array(sz["tau_min"], dtype=float)
        hi = np.array(sz["tau_max"], dtype=float)
        for s in mats[:2]:  # warm-up
            hyper_plane_shift_method(s, lo, hi)
        per_call = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            loops = 0
            while time.perf_counter() - t0 < 0.5:
                for s in mats:
                    hyper_plane_shift_method(s, lo, hi)
                loops += len(mats)
            per_call.append((time.perf_counter() - t0) / loops)
        py_ns = statistics.median(per_call) * 1e9
        rs_ns = criterion_median_ns(args.target, sz["label"])
        ratio = f"{py_ns / rs_ns:,.0f}x" if rs_ns else "n/a (run the Rust bench first)"
        rs = f"{rs_ns / 1000:.3f} us" if rs_ns else "n/a"
        print(f"| ({sz['n']}, {sz['m']}) | {sz['source']} | {py_ns / 1000:,.1f} us | {rs} | {ratio} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
