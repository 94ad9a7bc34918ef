#!/usr/bin/env python3
"""ngdctl against what people use instead: CVXPY + Clarabel for Theorem 1, SciPy's
solve_discrete_are and python-control's dlqr for LQR. Prints one table of medians and
ratios (see bench/README.md).

    cargo bench --bench ngd --bench lqr      # the Rust side (criterion)
    python3 bench/compare.py                  # the peers, then the table

The Rust side is read from criterion's target/criterion/**/new/estimates.json (and the
accuracy files target/bench-accuracy/*.json the benches write); `--run-rust` runs
`cargo bench` first, in this same invocation. Peak memory of the n = 32 design is measured
here with /usr/bin/time -v on the release binary (built by `cargo build --release`).

`--ipm` (issue 19) prints only the solver table instead: `ngdctl design --solver ipm` against
`--solver clarabel` (the CLI, both formulations) and CVXPY + Clarabel, interleaved per
repetition on the bundled plant and bench/problems' n = 4 ... 32, with the solver that
produced each certified design (read from summary.json).

`--make-plants` regenerates the committed problems (bench/problems/ngd_random_n*.toml and
bench/problems/lqr_random.json) from the seed; the output is deterministic.
"""

import argparse
import glob
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

# The CVXPY formulation of Theorem 1 and the PBH test used for the fixtures.
from make_fixtures import QUBE_A, QUBE_B, QUBE_W, pbh_min_sigma, theorem1_problem  # noqa: E402

import clarabel  # noqa: E402
import control  # noqa: E402
import cvxpy as cp  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg as sla  # noqa: E402

SEED = 20250107
NGD_SIZES = (4, 8, 16, 24, 32)
LQR_SIZES = (4, 16, 64, 128)
ALPHA = 0.01
LAMBDA = 0.99
SWEEP = (0.005, 0.05, 1000)
PLANT_DIR = os.path.join(HERE, "problems")
LQR_JSON = os.path.join(HERE, "problems", "lqr_random.json")
TARGET = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
CRITERION = os.path.join(TARGET, "criterion")
ACCURACY = os.path.join(TARGET, "bench-accuracy")
BINARY = os.path.join(TARGET, "release", "ngdctl")

# ngdctl's retry sequence of Clarabel settings (src/ngd/mod.rs, retry_sequence, without its
# balanced-data steps, which rescale the plant inside ngdctl): the CVXPY peer walks it, since
# Clarabel's defaults stop with NumericalError at the first iteration on the random plants
# with n >= 16 (through CVXPY as in ngdctl).
RETRY = (
    dict(direct_solve_method="faer", static_regularization_constant=1e-8, max_iter=200),
    dict(direct_solve_method="faer", static_regularization_constant=1e-6, max_iter=400),
    dict(direct_solve_method="faer", static_regularization_constant=1e-4, max_iter=400),
    dict(direct_solve_method="qdldl", static_regularization_constant=1e-6, max_iter=400),
)

# ngdctl's certificate tolerances (src/ngd/certificate.rs, Tolerances::default).
TOL_EQ, TOL_LMI, TOL_RHO = 1e-9, 1e-9, 1e-9


# ---------------------------------------------------------------------------------------
# problems
# ---------------------------------------------------------------------------------------
def random_plant(rng, n, m):
    """A = randn(n,n)/sqrt(n)*1.2, B = randn(n,m), redrawn until PBH-controllable (as the
    DARE fixtures in tools/make_fixtures.py)."""
    while True:
        A = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
        B = rng.standard_normal((n, m))
        if pbh_min_sigma(A, B) > 1e-8:
            return A, B


def toml_matrix(x):
    return "[\n" + "".join("  [" + ", ".join(repr(float(v)) for v in row) + "],\n" for row in x) + "]"


def make_plants():
    os.makedirs(PLANT_DIR, exist_ok=True)
    for n in NGD_SIZES:
        m = max(1, n // 4)
        A, B = random_plant(np.random.default_rng(SEED + n), n, m)
        text = (
            f"# Random stabilizable plant for the benchmarks (bench/compare.py --make-plants, seed {SEED + n}):\n"
            f"# A = randn({n},{n})/sqrt({n})*1.2, B = randn({n},{m}), redrawn until PBH-controllable; W = 1e-4 I.\n"
            f'name = "random_n{n}"\nsample_time = 0.01\nW = 1e-4\n'
            f"A = {toml_matrix(A)}\nB = {toml_matrix(B)}\n"
        )
        with open(os.path.join(PLANT_DIR, f"ngd_random_n{n}.toml"), "w") as fh:
            fh.write(text)
    cases = []
    for n in LQR_SIZES:
        m = max(1, n // 8)
        A, B = random_plant(np.random.default_rng(SEED + 1000 + n), n, m)
        cases.append({"name": f"random_n{n}", "n": n, "m": m, "q": 1.0, "r": 1.0,
                      "A": A.tolist(), "B": B.tolist()})
    doc = {
        "generator": f"bench/compare.py --make-plants (seed {SEED + 1000} + n); "
                     "A = randn(n,n)/sqrt(n)*1.2, B = randn(n,m), m = max(1, n/8), redrawn until "
                     "PBH-controllable; Q = q I, R = r I",
        "cases": cases,
    }
    with open(LQR_JSON, "w") as fh:
        json.dump(doc, fh)
        fh.write("\n")
    print(f"wrote {PLANT_DIR}/ngd_random_n*.toml and {LQR_JSON}")


def load_ngd_plants():
    plants = [("qube_servo2", QUBE_A, QUBE_B, QUBE_W)]
    for n in NGD_SIZES:
        with open(os.path.join(PLANT_DIR, f"ngd_random_n{n}.toml"), "rb") as fh:
            t = tomllib.load(fh)
        w = t["W"]
        W = w * np.eye(n) if isinstance(w, float) else np.array(w)
        plants.append((t["name"], np.array(t["A"]), np.array(t["B"]), W))
    return plants


def load_lqr_cases():
    with open(LQR_JSON) as fh:
        doc = json.load(fh)
    out = [("qube_servo2", QUBE_A, QUBE_B, np.eye(4), np.eye(1))]
    for c in doc["cases"]:
        out.append((c["name"], np.array(c["A"]), np.array(c["B"]), c["q"] * np.eye(c["n"]), c["r"] * np.eye(c["m"])))
    return out


# ---------------------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------------------
def median_time(fn, reps, min_batch_s=0.02):
    """Median wall time of one call over `reps` samples; fast calls are batched so each
    sample lasts at least min_batch_s."""
    t0 = time.perf_counter()
    fn()
    one = time.perf_counter() - t0
    batch = max(1, int(min_batch_s / max(one, 1e-9)))
    samples = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - t0) / batch)
    return statistics.median(samples), samples


# ---------------------------------------------------------------------------------------
# NGD through CVXPY + Clarabel
# ---------------------------------------------------------------------------------------
def certificate_np(A, B, W, alpha, lam, Y, F, S, M):
    """The solver-independent checks of ngdctl's certificate, on a raw point."""
    fro = np.linalg.norm
    K = np.linalg.solve(Y, F.T).T
    resid = A @ Y + B @ F - Y + 2 * alpha * S
    eq = fro(resid) / max(fro(A) * fro(Y) + fro(B) * fro(F) + fro(Y) + 2 * alpha * fro(S), 1e-300)
    Z = Y - 2 * alpha * S
    blocks = (np.block([[lam * Y, Z], [Z, Y]]), np.block([[S - W, Z], [Z, M]]), np.block([[M, Y], [Y, S]]))
    lmi = []
    for blk in blocks:
        ev = np.linalg.eigvalsh(0.5 * (blk + blk.T))
        lmi.append(float(ev[0] / max(np.max(np.abs(ev)), 1e-300)))
    rho = float(np.max(np.abs(np.linalg.eigvals(A + B @ K))))
    ymin = float(np.linalg.eigvalsh(0.5 * (Y + Y.T))[0])
    passed = eq <= TOL_EQ and min(lmi) >= -TOL_LMI and ymin > 0 and rho <= np.sqrt(lam) + TOL_RHO
    return {"equality_residual": float(eq), "lmi_min_eig_relative": lmi, "spectral_radius": rho,
            "passed": bool(passed), "K": K}


def cvxpy_design(A, B, W, alpha, lam, prob=None, vars_=None):
    """Build (unless given) and solve Theorem 1, walking ngdctl's retry sequence until a
    point passes the certificate checks. Returns a dict of timings and the result."""
    t0 = time.perf_counter()
    if prob is None:
        prob, Y, S, M, F = theorem1_problem(A, B, W, alpha, lam)
    else:
        Y, S, M, F = vars_
    clarabel_time, iters, attempts, cert = 0.0, 0, 0, None
    for cfg in RETRY:
        attempts += 1
        try:
            prob.solve(solver=cp.CLARABEL, **cfg)
        except cp.error.SolverError:
            stats = prob.solver_stats
            if stats is not None and stats.solve_time is not None:
                clarabel_time += stats.solve_time
            continue
        clarabel_time += prob.solver_stats.solve_time or 0.0
        iters += prob.solver_stats.num_iters or 0
        if prob.status in ("optimal", "optimal_inaccurate") and Y.value is not None:
            cert = certificate_np(A, B, W, float(alpha.value) if isinstance(alpha, cp.Parameter) else alpha,
                                  lam, Y.value, F.value, S.value, M.value)
            if cert["passed"]:
                break
        if prob.status in ("infeasible", "infeasible_inaccurate"):
            break
    total = time.perf_counter() - t0
    return {"total": total, "clarabel": clarabel_time, "iterations": iters, "attempts": attempts,
            "status": prob.status, "cert": cert}


def cli_design_time(plant_path, formulation):
    """Wall time of `ngdctl design` on a plant file (the whole command: plant check, design,
    simulation, files), for the interleaved rows."""
    with tempfile.TemporaryDirectory() as d:
        args = [BINARY, "design", plant_path, "--alpha", str(ALPHA), "--lambda", str(LAMBDA),
                "--formulation", formulation, "--out", os.path.join(d, "o"), "-q"]
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        return time.perf_counter() - t0


def run_ngd_peer(plants, reps_for, interleave_from):
    """CVXPY's runs; for n >= interleave_from each repetition also runs `ngdctl design` (both
    formulations, order rotated) right after it, so that load changes hit both sides."""
    rows = {}
    for name, A, B, W in plants:
        n = A.shape[0]
        reps = reps_for(n)
        cli = {"full": [], "reduced": []}
        plant_path = os.path.join(PLANT_DIR, f"ngd_{name}.toml")
        interleave = n >= interleave_from and os.path.exists(BINARY) and os.path.exists(plant_path)
        runs = []
        for rep in range(reps):
            runs.append(cvxpy_design(A, B, W, ALPHA, LAMBDA))
            if interleave:
                for form in (("full", "reduced") if rep % 2 == 0 else ("reduced", "full")):
                    cli[form].append(cli_design_time(plant_path, form))
        rows[name] = {
            "n": n,
            "total": statistics.median(r["total"] for r in runs),
            "clarabel": statistics.median(r["clarabel"] for r in runs),
            "reps": reps,
            "attempts": runs[-1]["attempts"],
            "iterations": runs[-1]["iterations"],
            "cert": runs[-1]["cert"],
            "cli": {f: statistics.median(t) for f, t in cli.items() if t},
        }
        c = runs[-1]["cert"]
        print(f"  cvxpy {name:<12} n={n:<3} median {rows[name]['total']*1e3:10.2f} ms over {reps} "
              f"(clarabel {rows[name]['clarabel']*1e3:.2f} ms, attempts {runs[-1]['attempts']}, iterations {runs[-1]['iterations']}, "
              f"passes certificate: {c['passed'] if c else None})", flush=True)
    return rows


def cli_solver_design(plant_path, formulation, solver):
    """`ngdctl design --solver SOLVER` on a plant file (None: the bundled plant): wall time
    of the whole command, and from its summary.json the solver of the attempt that produced
    the certified design, the number of attempts and that attempt's iterations."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "o")
        args = [BINARY, "design", *([plant_path] if plant_path else []), "--alpha", str(ALPHA),
                "--lambda", str(LAMBDA), "--formulation", formulation, "--solver", solver, "--out", out, "-q"]
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        with open(os.path.join(out, "summary.json")) as fh:
            attempts = json.load(fh)["solver"]["attempts"]
    last = attempts[-1]
    return wall, {"produced_by": last["settings"]["solver"], "attempts": len(attempts), "iterations": last["iterations"]}


def run_ipm_table(plants, reps_for):
    """Per repetition: CVXPY + Clarabel (full Theorem 1), then `ngdctl design` with ngd-ipm
    and with Clarabel in both formulations, the order rotated each repetition, so that load
    changes hit every column. Medians per (plant, formulation)."""
    rows = []
    for name, A, B, W in plants:
        n = A.shape[0]
        plant_path = None if name == "qube_servo2" else os.path.join(PLANT_DIR, f"ngd_{name}.toml")
        reps = reps_for(n)
        runs = [(f, s) for f in ("full", "reduced") for s in ("ipm", "clarabel")]
        t = {k: [] for k in runs}
        info = {}
        cvx = []
        for rep in range(reps):
            cvx.append(cvxpy_design(A, B, W, ALPHA, LAMBDA))
            k = rep % len(runs)
            for key in runs[k:] + runs[:k]:
                wall, info[key] = cli_solver_design(plant_path, *key)
                t[key].append(wall)
        c = cvx[-1]["cert"]
        for form in ("full", "reduced"):
            ipm, cla = statistics.median(t[(form, "ipm")]), statistics.median(t[(form, "clarabel")])
            row = {"problem": name, "n": n, "formulation": form, "reps": reps, "ipm": ipm, "clarabel": cla,
                   "cvxpy": statistics.median(r["total"] for r in cvx), "cvxpy_passed": bool(c and c["passed"]),
                   "ipm_info": info[(form, "ipm")], "clarabel_info": info[(form, "clarabel")],
                   "runs": {"ipm": t[(form, "ipm")], "clarabel": t[(form, "clarabel")], "cvxpy": [r["total"] for r in cvx]}}
            rows.append(row)
            print(f"  {name:<12} n={n:<3} {form:<7} ipm {fmt_t(ipm):>10}  clarabel {fmt_t(cla):>10}  "
                  f"cvxpy {fmt_t(row['cvxpy']):>10}  over {reps} (ipm: {info[(form, 'ipm')]}, clarabel: {info[(form, 'clarabel')]})",
                  flush=True)
    return rows


def print_ipm_table(rows):
    hdr = ("| problem | formulation | `--solver ipm` | `--solver clarabel` | CVXPY + Clarabel | Clarabel / ipm "
           "| CVXPY / ipm | ipm design by | iterations ipm / Clarabel |")
    print(hdr)
    print("|---|---|---:|---:|---:|---:|---:|---|---|")
    for r in rows:
        by = r["ipm_info"]["produced_by"]
        by = "ngd-ipm alone" if by == "ipm" and r["ipm_info"]["attempts"] == 1 else f"{by} (attempt {r['ipm_info']['attempts']})"
        cvx = fmt_t(r["cvxpy"]) + ("" if r["cvxpy_passed"] else " (no certified point)")
        print(f"| {r['problem']} (n={r['n']}) | {r['formulation']} | {fmt_t(r['ipm'])} | {fmt_t(r['clarabel'])} | {cvx} "
              f"| {r['clarabel'] / r['ipm']:.1f}x | {r['cvxpy'] / r['ipm']:.1f}x | {by} "
              f"| {r['ipm_info']['iterations']} / {r['clarabel_info']['iterations']} |")
    print("\nwall time of the whole `ngdctl design` command (plant check, solve, polish, certificate, simulation, "
          "files; -q), median over the repetitions; CVXPY + Clarabel: Theorem 1 (full) built and solved with "
          "ngdctl's retry sequence, in this process. alpha = 0.01, lambda = 0.99.")


def run_sweep_peer(reps):
    """1000-point α sweep through CVXPY with α a Parameter (DPP: canonicalised once),
    one process, sequential: what a CVXPY user would write."""
    alphas = np.linspace(*SWEEP[:2], SWEEP[2])
    times, certified = [], 0
    for _ in range(reps):
        alpha = cp.Parameter(nonneg=True, value=alphas[0])
        prob, Y, S, M, F = theorem1_problem(QUBE_A, QUBE_B, QUBE_W, alpha, LAMBDA)
        t0 = time.perf_counter()
        certified = 0
        for a in alphas:
            alpha.value = a
            r = cvxpy_design(QUBE_A, QUBE_B, QUBE_W, alpha, LAMBDA, prob, (Y, S, M, F))
            certified += bool(r["cert"] and r["cert"]["passed"])
        times.append(time.perf_counter() - t0)
        print(f"  cvxpy sweep: {times[-1]:.2f} s, {certified}/{len(alphas)} pass the certificate", flush=True)
    return {"total": statistics.median(times), "reps": reps, "certified": certified, "points": len(alphas)}


def certify_gain_cli(plant_path, K):
    """`ngdctl certify --gain` on the peer's K (u = K x): is it NGD-representable?"""
    if not os.path.exists(BINARY):
        return None
    with tempfile.TemporaryDirectory() as d:
        g = os.path.join(d, "K.csv")
        np.savetxt(g, np.atleast_2d(K), delimiter=",", fmt="%.17g")
        args = [BINARY, "certify", "--gain", g, "--alpha", str(ALPHA), "--lambda", str(LAMBDA), "--out", os.path.join(d, "o"), "-q"]
        if plant_path:
            args.insert(2, plant_path)
        return subprocess.run(args, capture_output=True).returncode == 0


# ---------------------------------------------------------------------------------------
# LQR peers
# ---------------------------------------------------------------------------------------
def dare_residual(A, B, Q, R, P):
    """ngdctl's relative residual ‖F(P) − P‖_F / ‖P‖_F (src/riccati.rs)."""
    S = R + B.T @ P @ B
    BPA = B.T @ P @ A
    F = Q + A.T @ P @ A - BPA.T @ np.linalg.solve(S, BPA)
    return float(np.linalg.norm(F - P) / np.linalg.norm(P))


def scipy_lqr(A, B, Q, R):
    P = sla.solve_discrete_are(A, B, Q, R)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return P, K


def control_lqr(A, B, Q, R):
    K, S, E = control.dlqr(A, B, Q, R)
    return np.asarray(S), -np.asarray(K)


DAREX_JSON = os.path.join(ROOT, "tests", "fixtures", "darex.json")


def load_darex_cases():
    """The real DAREX cases of SciPy's own test suite (tests/fixtures/darex.json)."""
    with open(DAREX_JSON) as fh:
        doc = json.load(fh)
    return [(c["name"], np.array(c["A"]), np.array(c["B"]), np.array(c["Q"]), np.array(c["R"]))
            for c in doc["cases"] if "scipy_test_tolerance" in c]


def run_lqr_peers(cases, reps):
    """Each peer timed with OpenBLAS at its default thread count and limited to one thread
    (threadpoolctl), interleaved; the faster median is the one reported (on a loaded 2-core
    machine OpenBLAS's second thread often costs more than it gives)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    rows = {}
    for name, A, B, Q, R in cases:
        row = {"n": A.shape[0]}
        for label, fn in (("scipy", scipy_lqr), ("control", control_lqr)):
            try:
                fn(A, B, Q, R)
            except Exception as e:  # python-control refuses some DAREX cases (e.g. singular R)
                row[label] = {"median": None, "blas_threads": "-", "residual": float("nan"), "error": str(e)[:60]}
                continue
            best = None
            for threads in ((None, 1) if threadpool_limits else (None,)):
                if threads is None:
                    med, _ = median_time(lambda: fn(A, B, Q, R), reps)
                else:
                    with threadpool_limits(limits=threads, user_api="blas"):
                        med, _ = median_time(lambda: fn(A, B, Q, R), reps)
                if best is None or med < best[0]:
                    best = (med, "default" if threads is None else f"{threads}")
            P, _ = fn(A, B, Q, R)
            row[label] = {"median": best[0], "blas_threads": best[1], "residual": dare_residual(A, B, Q, R, P)}
        rows[name] = row
        ms = lambda x: f"{x*1e3:9.3f} ms" if x else "   failed"
        print(f"  lqr {name:<12} n={row['n']:<4} scipy {ms(row['scipy']['median'])} (BLAS threads {row['scipy']['blas_threads']}, res {row['scipy']['residual']:.1e}), "
              f"control.dlqr {ms(row['control']['median'])} (BLAS threads {row['control']['blas_threads']}, res {row['control']['residual']:.1e})", flush=True)
    return rows


# ---------------------------------------------------------------------------------------
# ngdctl's side
# ---------------------------------------------------------------------------------------
def criterion_median(path_parts):
    f = os.path.join(CRITERION, *path_parts, "new", "estimates.json")
    if not os.path.exists(f):
        return None, None
    with open(f) as fh:
        est = json.load(fh)
    return est["median"]["point_estimate"] * 1e-9, os.path.getmtime(f)


def accuracy(name):
    f = os.path.join(ACCURACY, name + ".json")
    if not os.path.exists(f):
        return None
    with open(f) as fh:
        return json.load(fh)


def peak_rss(args):
    """Maximum resident set size (bytes) of a command, by GNU time -v."""
    if not os.path.exists("/usr/bin/time"):
        return None
    p = subprocess.run(["/usr/bin/time", "-v", *args], capture_output=True, text=True)
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    if p.returncode != 0 or not m:
        print(f"  peak memory: {' '.join(args)} failed (exit {p.returncode}): {p.stderr.strip().splitlines()[-1:]}")
        return None
    return int(m.group(1)) * 1024


def hyperfine_sweep(formulation, runs):
    """`ngdctl sweep` as a command (the CLI end to end, files included), via hyperfine."""
    if not shutil.which("hyperfine") or not os.path.exists(BINARY):
        return None
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "h.json")
        cmd = f"{BINARY} sweep --alpha {SWEEP[0]}:{SWEEP[1]}:{SWEEP[2]} --formulation {formulation} --out {d}/o -q"
        subprocess.run(["hyperfine", "-N", "--runs", str(runs), "--export-json", out, cmd], capture_output=True)
        if not os.path.exists(out):
            return None
        with open(out) as fh:
            return json.load(fh)["results"][0]["median"]


# ---------------------------------------------------------------------------------------
def fmt_t(s):
    if s is None:
        return "-"
    if s >= 1:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s*1e3:.2f} ms"
    return f"{s*1e6:.1f} µs"


def machine_info():
    lines = [f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
             f"cvxpy {cp.__version__}, clarabel {clarabel.__version__}, control {control.__version__}"]
    try:
        from threadpoolctl import threadpool_info
        for lib in threadpool_info():
            lines.append(f"{lib.get('internal_api')} {lib.get('version')} ({lib.get('architecture')}, "
                         f"{lib.get('num_threads')} threads): {os.path.basename(lib.get('filepath', ''))}")
    except ImportError:
        lines.append("(threadpoolctl not installed: BLAS kernel not reported)")
    env = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS") if k in os.environ}
    lines.append(f"BLAS environment: {env or 'none set'}")
    try:
        import slycot  # noqa: F401
        lines.append("python-control dlqr backend: slycot")
    except ImportError:
        lines.append("python-control dlqr backend: scipy (slycot not installed)")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--make-plants", action="store_true", help="regenerate the committed problems and exit")
    ap.add_argument("--run-rust", action="store_true", help="run `cargo bench --bench ngd --bench lqr` first")
    ap.add_argument("--quick", action="store_true",
                    help="fewer repetitions, skip the sweep and (unless --max-n is given) n = 32")
    ap.add_argument("--max-n", type=int, help="largest random NGD plant (default 32)")
    ap.add_argument("--ipm", action="store_true",
                    help="only the solver table: `ngdctl design --solver ipm` vs `--solver clarabel` vs CVXPY, interleaved")
    ap.add_argument("--no-sweep", action="store_true")
    ap.add_argument("--no-memory", action="store_true")
    ap.add_argument("--interleave-from", type=int, default=16,
                    help="for n >= this, also time `ngdctl design` interleaved with the peer (default 16)")
    ap.add_argument("--json", help="also write the table as JSON here")
    ap.add_argument("--lqr-only", action="store_true",
                    help="only the LQR rows (random plants and DAREX; run `cargo bench --bench lqr` first)")
    args = ap.parse_args()
    if args.make_plants:
        make_plants()
        return 0
    if args.max_n is None:
        args.max_n = 24 if args.quick else 32
    if args.quick:
        args.no_sweep = True
    if args.run_rust:
        subprocess.run(["cargo", "bench", "--bench", "ngd", "--bench", "lqr"], cwd=ROOT, check=True)
    if not os.path.exists(BINARY):
        print(f"note: {BINARY} missing (cargo build --release): no certify/memory/CLI-sweep columns")

    print("machine:", *machine_info(), sep="\n  ")
    plants = [p for p in load_ngd_plants() if p[1].shape[0] <= args.max_n]
    scale = 0.4 if args.quick else 1.0

    def reps_for(n):
        r = 21 if n <= 4 else 11 if n <= 8 else 5 if n <= 16 else 3
        return max(1, int(round(r * scale)))

    if args.ipm:
        if not os.path.exists(BINARY):
            print(f"{BINARY} missing: cargo build --release", file=sys.stderr)
            return 1
        print("ngdctl design --solver ipm / --solver clarabel / CVXPY + Clarabel, interleaved:", flush=True)
        rows = run_ipm_table(plants, reps_for)
        print()
        print_ipm_table(rows)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"machine": machine_info(), "ipm_table": rows}, fh, indent=1)
        return 0
    if args.lqr_only:
        plants, args.no_sweep, args.no_memory = [], True, True
    print("NGD through CVXPY + Clarabel (build + solve, ngdctl's retry sequence):", flush=True)
    cvx = run_ngd_peer(plants, reps_for, args.interleave_from)
    print("LQR peers:", flush=True)
    lqr = run_lqr_peers(load_lqr_cases(), 7 if args.quick else 15)
    print("LQR peers on DAREX (SciPy's test suite):", flush=True)
    darex = run_lqr_peers(load_darex_cases(), 7 if args.quick else 15)
    sweep = None if args.no_sweep else run_sweep_peer(1)

    table, stamps = [], []

    def add(problem, ours, ours_label, peer, peer_label, acc_ours, acc_peer):
        ratio = peer / ours if ours and peer else None
        table.append({"problem": problem, "ngdctl": ours, "ngdctl_side": ours_label, "peer": peer,
                      "peer_side": peer_label, "ratio": ratio, "accuracy_ngdctl": acc_ours, "accuracy_peer": acc_peer})

    for name, A, B, W in plants:
        n = A.shape[0]
        plant_path = None if name == "qube_servo2" else os.path.join(PLANT_DIR, f"ngd_{name}.toml")
        c = cvx[name]
        cert = c["cert"]
        k_ok = certify_gain_cli(plant_path, cert["K"]) if cert else None
        peer_acc = (f"eq {cert['equality_residual']:.0e}, LMI min {min(cert['lmi_min_eig_relative']):.0e}, "
                    f"cert {'pass' if cert['passed'] else 'FAIL'}, K {'certifies' if k_ok else 'does not certify' if k_ok is False else '?'}") if cert else "no point"
        for form in ("full", "reduced", "full_norefine"):
            ours, stamp = criterion_median(["ngd", form, name])
            if stamp:
                stamps.append(stamp)
            a = accuracy(f"ngd_{form}_{name}")
            # benches/ngd.rs writes the certificate's measure, λ_min(D^-½·block·D^-½) (issue 14)
            our_acc = (f"eq {a['equality_residual']:.0e}, LMI min (scaled) {min(a['lmi_min_eig_scaled']):.0e}, "
                       f"cert {'pass' if a['certified'] else 'FAIL'}") if a else "-"
            add(f"NGD {name} (n={n}) {form}", ours, "ngd::design", c["total"], "CVXPY+Clarabel build+solve", our_acc, peer_acc)
        for form, t in c["cli"].items():
            add(f"NGD {name} (n={n}) {form}: `ngdctl design` CLI, interleaved", t, "ngdctl design", c["total"],
                "CVXPY+Clarabel build+solve", "", "")
        add(f"  (Clarabel's own solve time inside CVXPY, n={n})", None, "", c["clarabel"], "clarabel solve_time", "", "")
    if sweep:
        for form in ("full", "reduced"):
            ours, stamp = criterion_median(["sweep", form])
            a = accuracy(f"sweep_{form}")
            our_acc = f"{a['certified']}/{a['points']} certified" if a else "-"
            add(f"sweep 1000 α, {form} (run_grid, 2 threads)", ours, "run_grid", sweep["total"], "CVXPY DPP loop, 1 process",
                our_acc, f"{sweep['certified']}/{sweep['points']} pass")
            cli = hyperfine_sweep(form, 3)
            if cli:
                add(f"sweep 1000 α, {form}: `ngdctl sweep` CLI (hyperfine)", cli, "ngdctl sweep", sweep["total"], "CVXPY DPP loop", "", "")
    for name, row in lqr.items():
        ours, stamp = criterion_median(["lqr", "doubling", name])
        if stamp:
            stamps.append(stamp)
        a = accuracy(f"lqr_{name}")
        our_acc = f"res {a['residual']:.1e}" if a else "-"
        for peer in ("control", "scipy"):
            label = "python-control dlqr" if peer == "control" else "scipy solve_discrete_are + K"
            add(f"LQR {name} (n={row['n']}) vs {peer} (BLAS threads {row[peer]['blas_threads']})", ours, "riccati::dare", row[peer]["median"], label,
                our_acc, f"res {row[peer]['residual']:.1e}")
    for name, row in darex.items():
        ours, stamp = criterion_median(["lqr", "darex", name])
        if stamp:
            stamps.append(stamp)
        a = accuracy(f"darex_{name}")
        our_acc = f"res {a['residual']:.1e} ({a['method']})" if a else "-"
        for peer in ("control", "scipy"):
            label = "python-control dlqr" if peer == "control" else "scipy solve_discrete_are + K"
            peer_acc = f"res {row[peer]['residual']:.1e}" if row[peer]["median"] else f"fails: {row[peer]['error']}"
            add(f"DAREX {name} (n={row['n']}) vs {peer}", ours, "riccati::dare", row[peer]["median"], label,
                our_acc, peer_acc)

    mem = {}
    if not args.no_memory and os.path.exists(BINARY) and args.max_n >= 32:
        with tempfile.TemporaryDirectory() as d:
            for form in ("full", "reduced"):
                mem[form] = peak_rss([BINARY, "design", os.path.join(PLANT_DIR, "ngd_random_n32.toml"), "--alpha", str(ALPHA),
                                      "--formulation", form, "--out", os.path.join(d, form), "-q"])

    if stamps:
        age = time.time() - max(stamps)
        print(f"\nngdctl side: criterion medians (target/criterion), newest written {age/60:.0f} min ago")
    print()
    hdr = f"| {'problem':<52} | {'ngdctl median':>13} | {'peer median':>12} | {'ratio':>7} | accuracy ngdctl | accuracy peer |"
    print(hdr)
    print("|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|")
    for r in table:
        ratio = f"{r['ratio']:.1f}x" if r["ratio"] else "-"
        print(f"| {r['problem']:<52} | {fmt_t(r['ngdctl']):>13} | {fmt_t(r['peer']):>12} | {ratio:>7} | {r['accuracy_ngdctl']} | {r['accuracy_peer']} |")
    print("\nratio = peer median / ngdctl median (> 1: ngdctl faster). Peer for NGD: CVXPY problem built and solved "
          "(canonicalisation included) with ngdctl's retry sequence of Clarabel settings; ngdctl: ngd::design "
          "(build, solve, polish, certificate).")
    for form, b in mem.items():
        print(f"peak memory, `ngdctl design bench/problems/ngd_random_n32.toml --formulation {form}`: "
              + (f"{b/2**20:.0f} MiB" if b else "not measured"))
    if args.json:
        for r in table:
            r.pop("K", None)
        with open(args.json, "w") as fh:
            json.dump({"machine": machine_info(), "table": table, "peak_memory_bytes": mem}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
