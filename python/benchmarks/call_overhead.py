"""Call overhead of `cdpr_guard.wec` from Python on a 2x4 problem, beside pycapacity and scipy.

Problem (thesis example 2): planar point mass at (0.5, 0.3) m in a 2 m square, tensions in
[20, 70] N, direction at 135 degrees. Every method answers the same question (lambda_max and
lambda_min along d) and the answers are cross-checked before timing.

Timing: `repeats` samples of `number` back-to-back calls each (time.perf_counter_ns); the
per-call time of each sample; we report the median sample (and the min). Build the wheel in
release mode first (`pip install ./python`, not a debug `maturin develop`).

    python python/benchmarks/call_overhead.py [--markdown]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

import cdpr_guard as cg


def problem() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p = np.array([0.5, 0.3])
    anchors = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    s = np.ascontiguousarray(((anchors - p) / np.linalg.norm(anchors - p, axis=1, keepdims=True)).T)
    d = np.array([np.cos(0.75 * np.pi), np.sin(0.75 * np.pi)])
    return s, np.full(4, 20.0), np.full(4, 70.0), d


def per_call_ns(f: Callable[[], object], number: int, repeats: int) -> tuple[float, float]:
    f()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(number):
            f()
        samples.append((time.perf_counter_ns() - t0) / number)
    return statistics.median(samples), min(samples)


def lambda_from_hrep(h: np.ndarray, off: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    hd = h @ d
    pos, neg = hd > 1e-12, hd < -1e-12
    return float(np.min(off[pos] / hd[pos])), float(np.max(off[neg] / hd[neg]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--markdown", action="store_true", help="print a markdown table")
    ap.add_argument("--repeats", type=int, default=31)
    args = ap.parse_args()
    s, lo, hi, d = problem()
    ref = cg.wec(s, lo, hi, d)
    rows: list[tuple[str, float, float, int]] = []

    def add(name: str, f: Callable[[], object], number: int) -> None:
        med, best = per_call_ns(f, number, args.repeats)
        rows.append((name, med, best, number))

    add("cdpr_guard.wec (hyperplane, tensions at both extremes)", lambda: cg.wec(s, lo, hi, d), 5000)
    add("cdpr_guard.wec, bounds as Python floats", lambda: cg.wec(s, 20.0, 70.0, d), 5000)
    add("cdpr_guard.capacity_margin", lambda: cg.capacity_margin(s, lo, hi), 5000)
    zono = cg.wrench_zonotope(s, lo, hi)
    assert np.allclose(lambda_from_hrep(zono.normals, zono.offsets, d), (ref.lambda_max, ref.lambda_min))
    add("cdpr_guard.wrench_zonotope + numpy lambda", lambda: lambda_from_hrep(*(lambda z: (z.normals, z.offsets))(cg.wrench_zonotope(s, lo, hi)), d), 3000)
    lp = cg.wec(s, lo, hi, d, method="lp")
    assert abs(lp.lambda_max - ref.lambda_max) < 1e-6
    add("cdpr_guard.wec (method='lp', Clarabel, GIL released)", lambda: cg.wec(s, lo, hi, d, method="lp"), 200)
    try:
        from pycapacity.algorithms import hyper_plane_shift_method

        h, off = hyper_plane_shift_method(s, lo, hi)
        got = lambda_from_hrep(np.asarray(h), np.asarray(off).reshape(-1), d)
        assert np.allclose(got, (ref.lambda_max, ref.lambda_min)), got
        add("pycapacity hyper_plane_shift_method + numpy lambda", lambda: lambda_from_hrep(*(lambda hd: (np.asarray(hd[0]), np.asarray(hd[1]).reshape(-1)))(hyper_plane_shift_method(s, lo, hi)), d), 300)
    except ImportError:
        print("pycapacity not installed: pip install pycapacity")
    from scipy.optimize import linprog

    a_eq = np.hstack([s, -d[:, None]])
    bounds = [(20.0, 70.0)] * 4 + [(None, None)]
    c = np.zeros(5)
    c[-1] = -1.0
    assert abs(linprog(c, A_eq=a_eq, b_eq=np.zeros(2), bounds=bounds, method="highs").x[-1] - ref.lambda_max) < 1e-6
    add("scipy.optimize.linprog (HiGHS), lambda_max only", lambda: linprog(c, A_eq=a_eq, b_eq=np.zeros(2), bounds=bounds, method="highs"), 30)

    base = rows[0][1]
    print(f"# Python {platform.python_version()}, numpy {np.__version__}, cdpr_guard {cg.__version__}; "
          f"2x4 WEC, lambda_max = {ref.lambda_max:.6f} N; {args.repeats} samples per row")
    if args.markdown:
        print("| call | median per call | min | ratio to cdpr_guard.wec |")
        print("|---|---|---|---|")
        for name, med, best, _ in rows:
            print(f"| {name} | {med / 1000:.2f} us | {best / 1000:.2f} us | {med / base:.1f}x |")
    else:
        for name, med, best, number in rows:
            print(f"{name:60s} median {med / 1000:9.2f} us  min {best / 1000:9.2f} us  ({number} calls/sample)  x{med / base:.1f}")


if __name__ == "__main__":
    main()
