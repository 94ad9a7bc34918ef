#!/usr/bin/env python3
"""A design through the Python module against the same design through the Rust library in
process (criterion) and through CVXPY + Clarabel, on the bundled plant at alpha = 0.01,
lambda = 0.99 (bench/README.md's problem).

    cargo bench --bench ngd -- 'ngd/(full|reduced)/qube_servo2$'   # the Rust side, first
    python crates/ngdctl-py/bench/design_overhead.py                 # same machine, right after

Needs the ngdctl module and bench/compare.py's requirements (cvxpy, clarabel, control).
Then the same with solver="ipm" (ngd-ipm first) against CVXPY, which has no criterion twin.
The Python call is timed with timeit (each sample a batch of calls >= 0.2 s; median of the
samples) and includes everything a user pays: the arrays' conversion, the plant validation
(shapes, W > 0, stabilizability), the design and the result's conversion to NumPy.
"""

import argparse
import os
import statistics
import sys
import timeit

import numpy as np

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "bench"))

import compare  # noqa: E402  (bench/compare.py: the CVXPY model and criterion's reader)

import ngdctl  # noqa: E402

ALPHA, LAMBDA = compare.ALPHA, compare.LAMBDA


def python_median(reps, formulation, solver="clarabel"):
    plant = ngdctl.load_plant()
    A, B, W = plant.A, plant.B, plant.W
    timer = timeit.Timer(lambda: ngdctl.design(A, B, W, ALPHA, LAMBDA, formulation=formulation, solver=solver))
    number, _ = timer.autorange()
    samples = [t / number for t in timer.repeat(repeat=reps, number=number)]
    return statistics.median(samples), samples


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=15, help="timeit samples (default 15)")
    ap.add_argument("--cvxpy-reps", type=int, default=15, help="CVXPY designs (default 15)")
    args = ap.parse_args()

    plant = ngdctl.load_plant()
    assert np.array_equal(plant.A, compare.QUBE_A) and np.array_equal(plant.W, compare.QUBE_W)
    forms = ["full", "reduced"]
    rust = {f: compare.criterion_median(["ngd", f, "qube_servo2"])[0] for f in forms}
    if None in rust.values():
        sys.exit("no criterion estimate: run `cargo bench --bench ngd -- 'ngd/(full|reduced)/qube_servo2$'` first")
    py = {f: python_median(args.reps, f)[0] for f in forms}
    cvx = [compare.cvxpy_design(compare.QUBE_A, compare.QUBE_B, compare.QUBE_W, ALPHA, LAMBDA)
           for _ in range(args.cvxpy_reps)]
    assert all(r["cert"] and r["cert"]["passed"] for r in cvx)
    cvx_med = statistics.median(r["total"] for r in cvx)
    py2 = {f: python_median(args.reps, f)[0] for f in forms}  # again after CVXPY: drift shows
    print(f"CVXPY + Clarabel (build + solve, median of {len(cvx)}): {cvx_med * 1e3:.3f} ms")
    print("formulation | Rust in process (criterion) | Python (timeit) | Python again | Python/Rust | CVXPY/Python")
    for f in forms:
        print(f"{f} | {rust[f] * 1e3:.3f} ms | {py[f] * 1e3:.3f} ms | {py2[f] * 1e3:.3f} ms | "
              f"{py[f] / rust[f]:.3f} / {py2[f] / rust[f]:.3f} | {cvx_med / py[f]:.1f} / {cvx_med / py2[f]:.1f}")
    # ngd-ipm first (solver="ipm"): no criterion twin, so only against CVXPY; timed around
    # the CVXPY runs like the rows above.
    ipm = [python_median(args.reps, f, "ipm")[0] for f in forms]
    cvx2 = [compare.cvxpy_design(compare.QUBE_A, compare.QUBE_B, compare.QUBE_W, ALPHA, LAMBDA)
            for _ in range(args.cvxpy_reps)]
    cvx2_med = statistics.median(r["total"] for r in cvx2)
    ipm2 = [python_median(args.reps, f, "ipm")[0] for f in forms]
    print(f"solver='ipm' (CVXPY + Clarabel again: {cvx2_med * 1e3:.3f} ms)")
    print("formulation | Python, ipm first (before / after CVXPY) | CVXPY/Python")
    for f, a, b in zip(forms, ipm, ipm2):
        print(f"{f} | {a * 1e3:.3f} / {b * 1e3:.3f} ms | {cvx2_med / a:.1f} / {cvx2_med / b:.1f}")
    print("load average:", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"ngdctl {ngdctl.__version__}, numpy {np.__version__}, cvxpy {compare.cp.__version__}, "
          f"clarabel {compare.clarabel.__version__}, Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
