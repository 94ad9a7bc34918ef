#!/usr/bin/env python3
"""Regenerate the independent-reference JSON fixtures used by ngdctl's Rust tests.

Usage (from the repository root):

    pip install -r tools/requirements.txt
    python3 tools/make_fixtures.py [--outdir tests/fixtures]

Writes tests/fixtures/{ngd_qube,dare,dlyap,c2d,darex,limits,objectives,dare_indefinite,margins,kalman,tracking,controller}.json
(`--only tracking` for tracking.json, `--only darex` for darex.json, `--only limits` for limits.json, `--only objectives` for
objectives.json, `--only random_plants` for random_plants.json, `--only dare_indefinite` for
dare_indefinite.json, `--only margins` for margins.json, `--only kalman` for kalman.json, `--only robust` for robust_design.json, `--only controller` for controller.json).  The output is
deterministic (seeded numpy RNG, no timings or timestamps stored): running
the script twice with the same package versions gives byte-identical files.

Conventions
-----------
* Matrices are arrays of rows (list of lists of floats); vectors are lists.
* Floats are written by json.dump, i.e. shortest round-trip repr (full
  double precision).
* Gains named "K" use ngdctl's sign convention u = K x.  The python-control
  gain is stored separately as "K_python" with its own convention u = -K x.
* Eigenvalue lists are stored as {"re": [...], "im": [...]}, sorted by
  descending modulus (ties: descending real part, then descending imaginary
  part).
"""

import argparse
import json
import os
import platform
import sys
import time
import warnings

import numpy as np
import scipy
import scipy.integrate
import scipy.linalg as sla
import scipy.optimize
import scipy.signal

import clarabel
import control
import cvxpy as cp

SEED = 20240607  # base seed; each fixture file derives its own stream from it
COMMAND = "python3 tools/make_fixtures.py"

# --------------------------------------------------------------------------
# Bundled plant: Quanser QUBE-Servo 2 (paper), Ts = 0.01 s,
# states (theta, delta, theta_dot, delta_dot), input = motor voltage.
# --------------------------------------------------------------------------
QUBE_A = np.array([
    [1.0, 0.0073, 0.0094, 0.0],
    [0.0, 1.012, -0.0006, 0.01],
    [0.0, 1.43, 0.89, 0.0026],
    [0.0, 2.55, -0.12, 1.00],
])
QUBE_B = np.array([[0.0024], [0.0024], [0.48], [0.47]])
QUBE_W = 1e-4 * np.eye(4)  # ngdctl's documented default; the paper gives none
QUBE_TS = 0.01


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------
def mat(x):
    """numpy 2-D array -> list of rows of Python floats."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x.reshape(-1, 1)
    assert x.ndim == 2
    assert np.all(np.isfinite(x)), "non-finite value in fixture matrix"
    return [[float(v) for v in row] for row in x]


def vec(x):
    x = np.asarray(x, dtype=float).ravel()
    assert np.all(np.isfinite(x)), "non-finite value in fixture vector"
    return [float(v) for v in x]


def sort_eigs(ev):
    """Sort complex eigenvalues by descending modulus, then desc re, desc im."""
    ev = np.asarray(ev, dtype=complex)
    # round the modulus slightly so that conjugate pairs tie deterministically
    keys = sorted(range(len(ev)),
                  key=lambda i: (-round(abs(ev[i]), 12), -ev[i].real, -ev[i].imag))
    return ev[keys]


def eig_json(ev):
    ev = sort_eigs(ev)
    return {"re": vec(ev.real), "im": vec(ev.imag)}


def spectral_radius(a):
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def sym(x):
    return 0.5 * (x + x.T)


def min_eig_sym(s):
    return float(np.min(np.linalg.eigvalsh(sym(s))))


def generator_info(description, seed=None):
    info = {
        "command": COMMAND,
        "script": "tools/make_fixtures.py",
        "description": description,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cvxpy": cp.__version__,
        "clarabel": clarabel.__version__,
        "control": control.__version__,
    }
    if seed is not None:
        info["seed"] = seed
    return info


def write_json(path, obj):
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1, allow_nan=False)
        fh.write("\n")


# --------------------------------------------------------------------------
# 1. NGD (Theorem 1) on the QUBE plant
# --------------------------------------------------------------------------
def theorem1_problem(A, B, W, alpha, lam, objective="feasibility"):
    """Theorem 1 as a CVXPY problem (not solved). Returns (problem, Y, Sigma, M, F).
    Shared with bench/compare.py, which times building and solving it."""
    n, m = B.shape
    Y = cp.Variable((n, n), symmetric=True)
    Sig = cp.Variable((n, n), symmetric=True)
    M = cp.Variable((n, n), symmetric=True)
    F = cp.Variable((m, n))
    Z = Y - 2 * alpha * Sig

    S1 = cp.bmat([[lam * Y, Z.T], [Z, Y]])
    S2 = cp.bmat([[Sig - W, Z], [Z.T, M]])
    S3 = cp.bmat([[M, Y], [Y, Sig]])
    cons = [
        A @ Y + B @ F == Z,
        (S1 + S1.T) / 2 >> 0,
        (S2 + S2.T) / 2 >> 0,
        (S3 + S3.T) / 2 >> 0,
    ]
    if objective == "feasibility":
        obj = cp.Minimize(0)
    elif objective == "min_trace_sigma":
        obj = cp.Minimize(cp.trace(Sig))
    else:
        raise ValueError(objective)
    return cp.Problem(obj, cons), Y, Sig, M, F


def solve_theorem1(A, B, W, alpha, lam, objective):
    prob, Y, Sig, M, F = theorem1_problem(A, B, W, alpha, lam, objective)
    prob.solve(solver=cp.CLARABEL)
    iters = None
    if prob.solver_stats is not None and prob.solver_stats.num_iters is not None:
        iters = int(prob.solver_stats.num_iters)
    return prob.status, iters, Y.value, F.value, Sig.value, M.value


def ngd_case(alpha, lam, objective):
    A, B, W = QUBE_A, QUBE_B, QUBE_W
    status, iters, Y, F, Sig, M = solve_theorem1(A, B, W, alpha, lam, objective)
    case = {
        "plant": "qube_servo2",
        "objective": objective,
        "alpha": alpha,
        "lambda": lam,
        "status": status,
        "solver": "CLARABEL",
        "solver_iterations": iters,
    }
    if Y is None:
        return case
    Y, Sig, M = sym(Y), sym(Sig), sym(M)
    P = sym(np.linalg.inv(Y))
    K = F @ P
    Acl = A + B @ K
    Z = Y - 2 * alpha * Sig
    sp_eigs = np.sort(np.real(np.linalg.eigvals(Sig @ P)))
    rho_sp = float(np.max(np.abs(np.linalg.eigvals(Sig @ P))))
    Sigma_inf = sym(sla.solve_discrete_lyapunov(Acl, W))
    lyap_res = np.linalg.norm(Acl @ Sigma_inf @ Acl.T + W - Sigma_inf) / np.linalg.norm(Sigma_inf)
    S1 = np.block([[lam * Y, Z.T], [Z, Y]])
    S2 = np.block([[Sig - W, Z], [Z.T, M]])
    S3 = np.block([[M, Y], [Y, Sig]])
    case.update({
        "Y": mat(Y),
        "F": mat(F),
        "Sigma": mat(Sig),
        "M": mat(M),
        "K": mat(K),
        "P": mat(P),
        "closed_loop_eigs": eig_json(np.linalg.eigvals(Acl)),
        "spectral_radius": spectral_radius(Acl),
        "sqrt_lambda": float(np.sqrt(lam)),
        "sigma_p_eigs": vec(sp_eigs),
        "alpha_rho_sigma_p": float(alpha * rho_sp),
        "Sigma_inf": mat(Sigma_inf),
        "Sigma_inf_rel_residual": float(lyap_res),
        "equality_residual": float(np.max(np.abs(A @ Y + B @ F - Z))),
        "lmi_min_eig": {
            "stability": min_eig_sym(S1),
            "covariance": min_eig_sym(S2),
            "m_block": min_eig_sym(S3),
        },
        "trace_sigma": float(np.trace(Sig)),
        "trace_sigma_inf": float(np.trace(Sigma_inf)),
    })
    return case


def make_ngd(outdir):
    lam = 0.99
    cases = [ngd_case(a, lam, "feasibility") for a in (0.01, 0.018, 0.025)]
    cases.append(ngd_case(0.018, lam, "min_trace_sigma"))
    gen = generator_info(
        "CVXPY+Clarabel solutions of Theorem 1 (natural-gradient-descent control LMIs) "
        "on the bundled QUBE-Servo 2 plant. Z = Y - 2 alpha Sigma; constraints "
        "A Y + B F = Z, [[lambda Y, Z^T],[Z, Y]] >= 0, [[Sigma - W, Z],[Z^T, M]] >= 0, "
        "[[M, Y],[Y, Sigma]] >= 0. K = F Y^-1 (u = K x), P = Y^-1. Solver tolerances: "
        "Clarabel defaults. Sigma_inf solves Sigma_inf = Acl Sigma_inf Acl^T + W.")
    obj = {
        "generator": gen,
        "plant": {"name": "qube_servo2", "Ts": QUBE_TS, "A": mat(QUBE_A),
                  "B": mat(QUBE_B), "W": mat(QUBE_W)},
        "cases": cases,
    }
    write_json(os.path.join(outdir, "ngd_qube.json"), obj)
    return cases


# --------------------------------------------------------------------------
# 2. DARE / discrete LQR
# --------------------------------------------------------------------------
def dare_residual(A, B, Q, R, P):
    BtPA = B.T @ P @ A
    res = A.T @ P @ A - P - BtPA.T @ np.linalg.solve(R + B.T @ P @ B, BtPA) + Q
    return float(np.linalg.norm(res) / np.linalg.norm(P))


def dare_sda(A, B, Q, R, tol=1e-15, maxit=100):
    """Structure-preserving doubling algorithm + Newton polish: an independent
    (non-QZ) DARE solver, used only as a cross-check (python-control falls back to scipy without slycot)."""
    n = A.shape[0]
    I = np.eye(n)
    Ak = A.copy()
    Gk = B @ np.linalg.solve(R, B.T)
    Hk = Q.copy()
    for _ in range(maxit):
        Winv = np.linalg.inv(I + Gk @ Hk)
        A1 = Ak @ Winv @ Ak
        G1 = Gk + Ak @ Winv @ Gk @ Ak.T
        H1 = Hk + Ak.T @ Hk @ Winv @ Ak
        done = np.linalg.norm(H1 - Hk) <= tol * np.linalg.norm(H1)
        Ak, Gk, Hk = A1, sym(G1), sym(H1)
        if done:
            break
    # SDA stagnates when I + G H is ill-conditioned (e.g. cheap control); polish
    # with a few Newton-Kleinman (Hewer) steps, keeping a step only if it lowers
    # the DARE residual.
    P = Hk
    res = dare_residual(A, B, Q, R, P)
    for _ in range(4):
        Kn = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        Acl = A - B @ Kn
        Pn = sym(sla.solve_discrete_lyapunov(Acl.T, Q + Kn.T @ R @ Kn))
        rn = dare_residual(A, B, Q, R, Pn)
        if not rn < res:
            break
        P, res = Pn, rn
    return P


def pbh_min_sigma(A, B):
    """min over eigenvalues mu of A of sigma_min([A - mu I, B]) / max(1, ||[A B]||)."""
    n = A.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([A, B]), 2))
    worst = np.inf
    for mu in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack([A - mu * np.eye(n), B]), compute_uv=False)
        worst = min(worst, s[-1] / scale)
    return float(worst)


def rel_diff(x, y):
    return float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))


def dare_case(name, A, B, Q, R, extra=None):
    P = sym(sla.solve_discrete_are(A, B, Q, R))
    K_py, S_py, E_py = control.dlqr(A, B, Q, R)
    K_py = np.asarray(K_py, dtype=float)
    S_py = np.asarray(S_py, dtype=float)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    Acl = A + B @ K
    P_sda = dare_sda(A, B, Q, R)
    k_rel = rel_diff(K_py, -K)
    p_rel = rel_diff(S_py, P)
    case = {
        "name": name,
        "n": int(A.shape[0]),
        "m": int(B.shape[1]),
        "A": mat(A),
        "B": mat(B),
        "Q": mat(Q),
        "R": mat(R),
        "P": mat(P),
        "K": mat(K),
        "K_python": mat(K_py),
        "closed_loop_eigs": eig_json(np.linalg.eigvals(Acl)),
        "closed_loop_spectral_radius": spectral_radius(Acl),
        "open_loop_spectral_radius": spectral_radius(A),
        "residual_scipy": dare_residual(A, B, Q, R, P),
        "residual_python_control": dare_residual(A, B, Q, R, S_py),
        "rel_diff_K_python_vs_scipy": k_rel,
        "rel_diff_P_python_vs_scipy": p_rel,
        "scipy_python_control_disagree": bool(k_rel > 1e-9 or p_rel > 1e-9),
        "rel_diff_P_sda_vs_scipy": rel_diff(P_sda, P),
        "residual_sda": dare_residual(A, B, Q, R, P_sda),
    }
    if extra:
        case.update(extra)
    return case


def make_dare(outdir, rng):
    cases = []
    n = 4
    for qs, rs, tag in ((0.001, 100.0, "q0.001_r100"), (1.0, 1.0, "q1_r1"),
                        (5000.0, 0.001, "q5000_r0.001")):
        cases.append(dare_case("qube_" + tag, QUBE_A, QUBE_B, qs * np.eye(n),
                               rs * np.eye(1), {"plant": "qube_servo2"}))
    for n in (2, 3, 5, 8, 12, 20, 30, 50):
        m = 1 if n <= 5 else (2 if n <= 12 else 3)
        draws = 0
        while True:
            draws += 1
            A = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
            B = rng.standard_normal((n, m))
            pbh = pbh_min_sigma(A, B)
            ctrb_rank = int(np.linalg.matrix_rank(control.ctrb(A, B)))
            # PBH is the reliable numerical test for large n (the Krylov matrix
            # becomes too ill-conditioned for a meaningful rank there).
            if pbh > 1e-8:
                break
        cases.append(dare_case(
            f"random_n{n}_m{m}", A, B, np.eye(n), np.eye(m),
            {"plant": "random", "draws": draws, "pbh_min_sigma": pbh,
             "ctrb_numerical_rank": ctrb_rank,
             "n_unstable_open_loop": int(np.sum(np.abs(np.linalg.eigvals(A)) >= 1.0))}))
    gen = generator_info(
        "Discrete LQR references. P = scipy.linalg.solve_discrete_are(A,B,Q,R); "
        "K = -(R + B^T P B)^-1 B^T P A (ngdctl sign, u = K x); K_python = control.dlqr "
        "gain (u = -K x). residual = ||A^T P A - P - A^T P B (R+B^T P B)^-1 B^T P A + Q||_F "
        "/ ||P||_F. python-control uses method=%s here (slycot %s), so it is not fully "
        "independent of scipy; the *_sda fields are an independent structure-preserving "
        "doubling (+ Newton-Kleinman polish) cross-check (not stored as a matrix). Random plants: A = randn(n,n)/sqrt(n)*1.2, "
        "B = randn(n,m), redrawn until PBH-controllable." % (
            "scipy" if not _have_slycot() else "slycot",
            "not installed" if not _have_slycot() else "installed"),
        SEED + 2)
    gen["control_dlqr_backend"] = "slycot" if _have_slycot() else "scipy"
    write_json(os.path.join(outdir, "dare.json"), {"generator": gen, "cases": cases})
    return cases


def _have_slycot():
    try:
        import slycot  # noqa: F401
        return True
    except ImportError:
        return False


# --------------------------------------------------------------------------
# 3. discrete Lyapunov X = A X A^T + Q
# --------------------------------------------------------------------------
def random_spd(rng, n):
    G = rng.standard_normal((n, n))
    return sym(G @ G.T / n + 0.1 * np.eye(n))


def dlyap_case(name, A, Q):
    X = sym(sla.solve_discrete_lyapunov(A, Q))
    res = np.linalg.norm(A @ X @ A.T - X + Q) / np.linalg.norm(X)
    return {
        "name": name,
        "n": int(A.shape[0]),
        "A": mat(A),
        "Q": mat(Q),
        "X": mat(X),
        "spectral_radius": spectral_radius(A),
        "rel_residual": float(res),
    }


def make_dlyap(outdir, rng):
    cases = []
    for n in (1, 2, 4, 8, 16):
        A = rng.standard_normal((n, n))
        A *= 0.9 / spectral_radius(A)
        cases.append(dlyap_case(f"random_n{n}_rho0.9", A, random_spd(rng, n)))
    n = 6
    A = rng.standard_normal((n, n))
    A *= 0.9999 / spectral_radius(A)
    cases.append(dlyap_case(f"random_n{n}_rho0.9999", A, random_spd(rng, n)))
    n = 6
    d = rng.uniform(-0.9, 0.9, n)
    d[0] = 0.95
    A = np.diag(d) + np.triu(10.0 * rng.standard_normal((n, n)), 1)
    cases.append(dlyap_case(f"nonnormal_upper_n{n}_rho0.95", A, random_spd(rng, n)))
    gen = generator_info(
        "Discrete Lyapunov references: X = scipy.linalg.solve_discrete_lyapunov(A, Q) "
        "solves X = A X A^T + Q; rel_residual = ||A X A^T - X + Q||_F / ||X||_F. "
        "X is symmetrised ((X + X^T)/2) before storing.", SEED + 3)
    write_json(os.path.join(outdir, "dlyap.json"), {"generator": gen, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# 4. ZOH discretisation + Van Loan noise covariance
# --------------------------------------------------------------------------
def van_loan(Ac, Wc, Ts):
    n = Ac.shape[0]
    H = np.block([[-Ac, Wc], [np.zeros((n, n)), Ac.T]]) * Ts
    Fm = sla.expm(H)
    F12 = Fm[:n, n:]
    F22 = Fm[n:, n:]
    return F22.T @ F12


def make_c2d(outdir, rng):
    cases = []
    systems = []
    for n, m in ((2, 1), (4, 1), (5, 2), (8, 3)):
        Ac = rng.standard_normal((n, n))
        Bc = rng.standard_normal((n, m))
        Wc = random_spd(rng, n)
        systems.append((Ac, Bc, Wc))
    for Ac, Bc, Wc in systems:
        n, m = Bc.shape
        for Ts in (0.01, 0.1):
            Ad, Bd, _, _, _ = scipy.signal.cont2discrete(
                (Ac, Bc, np.eye(n), np.zeros((n, m))), Ts, method="zoh")
            Wd_raw = van_loan(Ac, Wc, Ts)
            Wd = sym(Wd_raw)
            Wq, qerr = scipy.integrate.quad_vec(
                lambda s: (lambda E: E @ Wc @ E.T)(sla.expm(Ac * s)),
                0.0, Ts, epsabs=1e-15, epsrel=1e-13)
            Wq = sym(Wq)
            diff = float(np.max(np.abs(Wd - Wq)))
            cases.append({
                "name": f"n{n}_m{m}_Ts{Ts}",
                "n": n, "m": m, "Ts": Ts,
                "Ac": mat(Ac), "Bc": mat(Bc),
                "Ad": mat(Ad), "Bd": mat(Bd),
                "Wc": mat(Wc),
                "Wd_vanloan": mat(Wd),
                "Wd_quad": mat(Wq),
                "max_abs_diff": diff,
                "max_rel_diff": float(diff / np.max(np.abs(Wq))),
                "vanloan_asymmetry": float(np.max(np.abs(Wd_raw - Wd_raw.T))),
                "quad_error_estimate": float(qerr),
            })
    gen = generator_info(
        "ZOH discretisation references: Ad, Bd from scipy.signal.cont2discrete((Ac,Bc,I,0), "
        "Ts, method='zoh'). Wd = int_0^Ts e^{Ac s} Wc e^{Ac^T s} ds by Van Loan "
        "(F = expm([[-Ac, Wc],[0, Ac^T]] Ts), Wd = F22^T F12, symmetrised) and by "
        "scipy.integrate.quad_vec (epsabs=1e-15, epsrel=1e-13, symmetrised).", SEED + 4)
    write_json(os.path.join(outdir, "c2d.json"), {"generator": gen, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# 5. Random plants for numerical failure recovery (tests/recovery.rs)
# --------------------------------------------------------------------------
RANDOM_PLANTS_LAMBDA = 0.99
RANDOM_PLANTS_ALPHA = 0.018


def random_plant(family, n, m, seed):
    """One random stabilizable plant of a family; every family starts from
    A0 = randn(n, n)/sqrt(n)*1.2 (spectral radius around 1.2), B0 = randn(n, m),
    W0 = X X^T/n + 0.1 I (X = randn(n, n))."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
    B = rng.standard_normal((n, m))
    X = rng.standard_normal((n, n))
    W = X @ X.T / n + 0.1 * np.eye(n)
    extra = {}
    if family == "units":
        # The same plant in badly scaled state coordinates x = D x0 (units from 1 to
        # 10^spread), in a random order: A = D A0 D^-1, B = D B0, W = D W0 D.
        spread = float(rng.uniform(3.0, 6.0))
        d = 10.0 ** (np.linspace(0.0, spread, n)[rng.permutation(n)])
        A = (d[:, None] * A) / d[None, :]
        B = d[:, None] * B
        W = d[:, None] * W * d[None, :]
        extra["units_log10_spread"] = spread
    elif family == "scales":
        # Input and noise magnitudes far from 1: B = 10^b B0, W = 10^w W0.
        b, w = float(rng.uniform(-3, 3)), float(rng.uniform(-8, 8))
        B = B * 10.0 ** b
        W = W * 10.0 ** w
        extra.update({"b_log10_scale": b, "w_log10_scale": w})
    W = sym(W)
    return A, B, W, extra


def random_plant_cases():
    """(family, n, m) for the 50 plants: n = 2..20 in each main family."""
    out = []
    for n in range(2, 21):
        out.append(("random", n, max(1, (n + 2) // 4)))
    for n in [2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14, 16, 18, 20]:
        out.append(("units", n, max(1, n // 3)))
    for n in [6, 8, 9, 10, 11, 12, 13, 14, 15, 16]:
        out.append(("single_input", n, 1))
    for n in [2, 4, 6, 10, 15, 20, 3]:
        out.append(("scales", n, max(1, n // 2)))
    return out


def make_random_plants(outdir):
    cases = []
    for i, (family, n, m) in enumerate(random_plant_cases()):
        seed = SEED + 1000 + i
        A, B, W, extra = random_plant(family, n, m, seed)
        case = {"name": f"{family}_n{n}_m{m}_{i}", "family": family, "seed": seed,
                "n": n, "m": m, "A": mat(A), "B": mat(B), "W": mat(W)}
        case.update(extra)
        case["pbh_min_sigma_relative"] = float(pbh_min_sigma(A, B) / max(1.0, np.linalg.norm(np.hstack([A, B]), 2)))
        try:
            status, iters, Y, F, Sig, M = solve_theorem1(A, B, W, RANDOM_PLANTS_ALPHA, RANDOM_PLANTS_LAMBDA, "feasibility")
        except cp.error.SolverError as e:
            status, iters, Y, F = "solver_error", None, None, None
        case["cvxpy_status"] = status
        case["cvxpy_iterations"] = iters
        if Y is not None and np.all(np.linalg.eigvalsh(sym(Y)) > 0):
            K = F @ np.linalg.inv(sym(Y))
            case["cvxpy_spectral_radius"] = spectral_radius(A + B @ K)
        cases.append(case)
    gen = generator_info(
        "Random stabilizable plants for ngdctl's numerical failure recovery test, with the "
        "status of CVXPY + Clarabel (default settings) on Theorem 1 at alpha = "
        f"{RANDOM_PLANTS_ALPHA}, lambda = {RANDOM_PLANTS_LAMBDA} (feasibility). Families: "
        "random (A0, B0, W0 as in random_plant), units (the same in badly scaled state "
        "coordinates), single_input (m = 1), scales (B and W magnitudes far from 1). "
        "cvxpy_status 'solver_error' is CVXPY's SolverError (Clarabel stopped without a "
        "solution, e.g. NumericalError); cvxpy_spectral_radius is rho(A + B F Y^-1) of its point.",
        SEED + 1000)
    write_json(os.path.join(outdir, "random_plants.json"), {"generator": gen, "alpha": RANDOM_PLANTS_ALPHA,
                                                            "lambda": RANDOM_PLANTS_LAMBDA, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# 6. Limits (docs/theory.md (e)): the smallest lambda under input/state limits
# --------------------------------------------------------------------------
QUBE_X0 = np.array([0.0, 0.1, 0.0, 0.0])  # plants/qube_servo2.toml's x0
LIMITS_BRACKET = 1e-4  # absolute width of every lambda bracket [lo, hi]
LIMITS_LAMBDA_MAX = 0.9999  # the bisection's start hi: Theorem 1 wants lambda < 1


def limit_constraints(Y, F, x0s, u_max, x_max):
    """The invariant-ellipsoid LMIs of Boyd et al. (1994) section 7.2.3, linear in (Y, F):
    [[1, x0^T], [x0, Y]] >= 0 per x0; [[u_i^2, f_i], [f_i^T, Y]] >= 0 per finite u_i
    (f_i the i-th row of F); Y_jj <= x_j^2 per finite x_j. Infinite entries: no constraint."""
    cons = []
    for x0 in x0s:
        c = x0.reshape(-1, 1)
        S = cp.bmat([[np.ones((1, 1)), c.T], [c, Y]])
        cons.append((S + S.T) / 2 >> 0)
    for i, ub in enumerate(u_max):
        if np.isfinite(ub):
            f = cp.reshape(F[i, :], (1, F.shape[1]), order="C")
            S = cp.bmat([[np.full((1, 1), ub ** 2), f], [f.T, Y]])
            cons.append((S + S.T) / 2 >> 0)
    for j, xb in enumerate(x_max):
        if np.isfinite(xb):
            cons.append(Y[j, j] <= xb ** 2)
    return cons


LIMITS_VERIFY_TOL = 1e-7  # a point is feasible when every constraint_min_eigs entry is >= -this
# (objective, Clarabel settings) tried in turn while a step gives neither a verified point nor
# an infeasibility certificate: the feasibility problem first, then min trace(Y) (the same
# feasible set; its central path is better conditioned near the minimum), then other settings.
LIMITS_RETRIES = (("feasibility", {}), ("min_trace_y", {}),
                  ("feasibility", {"equilibrate_enable": False}),
                  ("feasibility", {"static_regularization_constant": 1e-7}))


def limited_feasibility(alpha, lam, x0s, u_max, x_max):
    """CVXPY + Clarabel solves of Theorem 1 plus the limit LMIs, with the LIMITS_RETRIES in
    turn until one returns a point that passes the independent check (constraint_min_eigs
    >= -LIMITS_VERIFY_TOL; status optimal or optimal_inaccurate), or Clarabel's
    infeasibility certificate (status infeasible). Returns (statuses, (problem, Y, F, Sigma, M) or
    None): one status per solve, 'solver_error' for a Clarabel NumericalError."""
    statuses = []
    for objective, settings in LIMITS_RETRIES:
        prob, Y, Sig, M, F = theorem1_problem(QUBE_A, QUBE_B, QUBE_W, alpha, lam)
        obj = cp.Minimize(cp.trace(Y)) if objective == "min_trace_y" else prob.objective
        prob = cp.Problem(obj, prob.constraints + limit_constraints(Y, F, x0s, u_max, x_max))
        try:
            prob.solve(solver=cp.CLARABEL, **settings)
        except cp.error.SolverError:
            statuses.append("solver_error")
            continue
        statuses.append(prob.status)
        if prob.status == "infeasible":
            return statuses, None
        if Y.value is not None and verified(prob, lam, sym(Y.value), F.value, x0s, u_max, x_max):
            return statuses, (prob, sym(Y.value), F.value, sym(Sig.value), sym(M.value))
    return statuses, None


def verified(prob, lam, Y, F, x0s, u_max, x_max):
    """The independent check of a point: every constraint_min_eigs entry >= -LIMITS_VERIFY_TOL,
    and its gain K = F Y^-1 does what the LMIs promise: rho(A + BK) <= sqrt(lam), and the
    noise-free peaks from x0 within the limits, each to a relative LIMITS_VERIFY_TOL."""
    if min(constraint_min_eigs(prob, Y)) < -LIMITS_VERIFY_TOL:
        return False
    K = F @ np.linalg.inv(Y)
    Acl = QUBE_A + QUBE_B @ K
    if spectral_radius(Acl) > np.sqrt(lam) * (1 + LIMITS_VERIFY_TOL):
        return False
    pu, px = noise_free_peaks(Acl, K, x0s)
    slack = 1 + LIMITS_VERIFY_TOL
    return bool(np.all(pu <= np.asarray(u_max) * slack) and np.all(px <= np.asarray(x_max) * slack))


def noise_free_peaks(Acl, K, x0s, decay=1e-12, max_steps=1_000_000):
    """max |u_i| and |x_j| of x+ = Acl x, u = K x from each x0 until ||x||_inf <= decay ||x0||_inf
    (the same rule as ngdctl's limits::peaks)."""
    pu, px = np.zeros(K.shape[0]), np.zeros(Acl.shape[0])
    for x0 in x0s:
        x, floor = x0.copy(), decay * np.max(np.abs(x0))
        for _ in range(max_steps):
            pu, px = np.maximum(pu, np.abs(K @ x)), np.maximum(px, np.abs(x))
            if np.max(np.abs(x)) <= floor:
                break
            x = Acl @ x
    return pu, px


def constraint_min_eigs(prob, Y):
    """Independent check of a solved problem: per PSD constraint the smallest eigenvalue of
    its matrix X at the solution in the units that give it a unit diagonal, D^-1/2 X D^-1/2
    with D = diag(X) (scaling by the largest eigenvalue instead hides e.g. Sigma - W < 0
    next to an M of 1e8); per other constraint minus its largest violation scaled by
    max(1, max |Y_ij|) (so every entry is >= 0 at a feasible point)."""
    scale = max(1.0, float(np.max(np.abs(Y))))
    out = []
    for c in prob.constraints:
        if isinstance(c, cp.constraints.PSD):
            X = sym(np.asarray(c.args[0].value))
            d = np.diag(X)
            d = 1.0 / np.sqrt(np.maximum(d, 1e-300 * max(np.max(d), 1e-300)))
            out.append(float(np.linalg.eigvalsh(d[:, None] * X * d[None, :])[0]))
        else:
            out.append(-float(np.max(c.violation())) / scale)
    return out


def limits_case(name, alpha, u_max, x_max):
    """min lambda by bisection: hi starts at LIMITS_LAMBDA_MAX (must be feasible), lo at 0
    (Theorem 1 needs lambda > 0); each step one feasibility solve at the midpoint. Status
    'optimal' = feasible (hi moves); anything else (infeasible, or a Clarabel NumericalError:
    status 'solver_error', which it also reports for some feasible steps near the minimum)
    = no point found (lo moves). Ends when hi - lo <= LIMITS_BRACKET. So hi is feasible (a
    point Clarabel calls optimal), lo is not certified: lambda_infeasible is."""
    x0s = [QUBE_X0]
    lo, hi = 0.0, LIMITS_LAMBDA_MAX
    status, best = limited_feasibility(alpha, hi, x0s, u_max, x_max)
    steps = [{"lambda": hi, "statuses": status, "feasible": best is not None}]
    while best is not None and hi - lo > LIMITS_BRACKET:
        mid = 0.5 * (lo + hi)
        status, sol = limited_feasibility(alpha, mid, x0s, u_max, x_max)
        steps.append({"lambda": mid, "statuses": status, "feasible": sol is not None})
        if sol is not None:
            hi, best = mid, sol
        else:
            lo = mid
    lam_inf = certified_infeasible_below(alpha, lo, x0s, u_max, x_max, steps) if best is not None else None
    case = {"name": name, "alpha": alpha, "x0": [vec(x) for x in x0s],
            "input_limits": [None if not np.isfinite(v) else float(v) for v in u_max],
            "state_limits": [None if not np.isfinite(v) else float(v) for v in x_max],
            "feasible_at_start": best is not None,
            "lambda_lo": lo, "lambda_hi": hi, "bracket": LIMITS_BRACKET,
            "lambda_infeasible": lam_inf,
            "lambdas_tried": len(steps), "steps": steps}
    if best is None:
        return case
    prob, Y, F, Sig, M = best
    case.update(limits_solution(Y, F, x0s))
    case.update({"Sigma": mat(Sig), "M": mat(M), "sigma_minus_w_min_eig": min_eig_sym(Sig - QUBE_W)})
    case["constraint_min_eigs"] = constraint_min_eigs(prob, Y)
    return case


def certified_infeasible_below(alpha, lo, x0s, u_max, x_max, steps, probes=12):
    """The largest lambda <= lo with Clarabel status 'infeasible' (its infeasibility
    certificate), among the bisection's steps and probes at lo - LIMITS_BRACKET * 2^k;
    None if none is found."""
    found = [s["lambda"] for s in steps if s["statuses"][-1] == "infeasible" and s["lambda"] <= lo]
    for k in range(probes):
        lam = lo - LIMITS_BRACKET * 2 ** k
        if lam <= 0 or (found and lam <= max(found)):
            break
        status, sol = limited_feasibility(alpha, lam, x0s, u_max, x_max)
        steps.append({"lambda": lam, "statuses": status, "feasible": sol is not None, "probe": True})
        if status[-1] == "infeasible":
            found.append(lam)
            break
    return max(found) if found else None


def limits_solution(Y, F, x0s):
    """The gain of a limited design and what it guarantees and does."""
    K = F @ np.linalg.inv(Y)
    Acl = QUBE_A + QUBE_B @ K
    pu, px = noise_free_peaks(Acl, K, x0s)
    return {
        "Y": mat(Y), "F": mat(F), "K": mat(K),
        "spectral_radius": spectral_radius(Acl),
        "x0_ellipsoid_value": float(max(x @ np.linalg.solve(Y, x) for x in x0s)),
        "input_bound": vec(np.sqrt(np.diag(F @ np.linalg.solve(Y, F.T)))),
        "state_bound": vec(np.sqrt(np.diag(Y))),
        "peak_inputs": vec(pu), "peak_states": vec(px),
    }


def limits_cases():
    """(name, alpha, input limits, state limits) of tests/fixtures/limits.json."""
    inf = np.inf
    free = [inf] * 4
    out = [(f"u{ub:g}_alpha0.018", 0.018, [ub], free) for ub in (2.0, 5.0, 10.0)]
    out += [(f"u10_alpha{a:g}", a, [10.0], free) for a in (0.005, 0.05, 1.0, 10.0, 100.0)]
    out += [(f"u10_theta{t:g}_alpha0.018", 0.018, [10.0], [t, inf, inf, inf]) for t in (1.0, 0.5)]
    return out


def make_limits(outdir):
    cases = [limits_case(*c) for c in limits_cases()]
    gen = generator_info(
        "The smallest lambda of Theorem 1 (full formulation: A Y + B F = Z, [[lambda Y, Z^T],[Z, Y]] >= 0, "
        "[[Sigma - W, Z],[Z^T, M]] >= 0, [[M, Y],[Y, Sigma]] >= 0, Z = Y - 2 alpha Sigma) plus the limit LMIs "
        "[[1, x0^T],[x0, Y]] >= 0, [[u_i^2, f_i],[f_i^T, Y]] >= 0, Y_jj <= x_j^2 (docs/theory.md (e)), on the "
        "bundled QUBE-Servo 2 plant (W = 1e-4 I) from x0 = [0, 0.1, 0, 0], by bisection on lambda: one "
        "CVXPY + Clarabel feasibility solve per step (Clarabel defaults; on no verified point and no infeasibility "
        f"certificate again with (objective, settings) {LIMITS_RETRIES[1:]}), feasible = a point (status optimal or optimal_inaccurate) "
        f"whose constraint_min_eigs (independent numpy check) are all >= -{LIMITS_VERIFY_TOL} and whose gain K = F Y^-1 "
        f"has rho(A + BK) <= sqrt(lambda) and noise-free peaks within the limits (to a relative {LIMITS_VERIFY_TOL}); start "
        f"[0, {LIMITS_LAMBDA_MAX}], stop when hi - lo <= {LIMITS_BRACKET}. "
        "lambda_hi is the smallest lambda found feasible, lambda_lo the largest step without a verified "
        "point (status infeasible or a Clarabel NumericalError 'solver_error', which Clarabel also reports at "
        "feasible lambda near the minimum: lo is not certified); lambda_infeasible the largest lambda <= lo with "
        "status 'infeasible' (Clarabel's certificate), from the steps and probes at lo - bracket * 2^k (null: "
        "none found); feasible_at_start false: no point at lambda = 0.9999 (then no bisection). "
        "Y, F, Sigma, M, K = F Y^-1 (u = K x) are the solution at lambda_hi; input_bound = sqrt(f_i Y^-1 f_i^T) (the "
        "certified bound on |u_i|), sigma_minus_w_min_eig = lambda_min(Sigma - W) (near 0: Sigma >= W binds, i.e. alpha "
        "matters); peak_* the noise-free response from x0 (until decayed by 1e-12). "
        "null limit = unlimited.")
    write_json(os.path.join(outdir, "limits.json"), {"generator": gen, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# 7. Design objectives (`cost`, `effort`): the exact programs of the objectives spec
# --------------------------------------------------------------------------
# The common constraints T(alpha, lambda): Z := A Y + B F with Z = Z^T (upper-triangle
# equalities), (L1) [[lam (1 - delta) Y, Z], [Z, Y]] >= 0, (LW) (Y - Z)/(2 alpha) - (1 + delta) W >= 0;
# the limits (X0), (U), (S) of docs/theory.md (e); cost adds X, (C) [[Y - (1 + delta) W, Z], [Z, Y]] >= 0,
# (X); effort adds gamma, (G). Every limit carries the margin too: (X0) x0' Y^-1 x0 <= 1 - delta,
# (U) f_i Y^-1 f_i' <= (1 - delta) u_i^2, (S) Y_jj <= (1 - delta) x_j^2.
# OBJ_DELTA is the relative margin of the objective programs and matches ngdctl's
# ngd::sdp::OBJECTIVE_MARGIN (src/ngd/sdp.rs, build_objective): lambda (1 - delta) in (L1), (1 + delta) W
# in (LW) and (C), so that the programs here are exactly the ones ngdctl solves. It enters every program
# of this section (cost; effort, its spec_program and both tie-break stages), no other fixture.
OBJ_DELTA = 1e-6
OBJ_TOLS = (1e-10, 1e-9, 1e-8)  # Clarabel tol_gap_abs = tol_gap_rel = tol_feas, tightest first
OBJ_MAX_ITER = 400
OBJ_KKT_METHOD = "qdldl"  # single-threaded (Clarabel picks multi-threaded faer for large problems otherwise)
OBJ_EFFORT_RHO = 10.0  # effort tie-break: tr(W^-1 Y) <= rho * tau0 (see objective_effort_case)
OBJ_SIM_STEPS = 2000  # noise-free simulation length for the effort peaks
OBJ_KKT_TOL = 1e-11  # polished point accepted when ||KKT residual|| <= this * (1 + ||c||)
OBJ_FEAS_TOL = 1e-9  # ... and every block's scaled minimum eigenvalue >= -this
OBJ_UNIQUE_SV = 1e-10  # unique_certified: Jacobian min singular value above this ...
OBJ_UNIQUE_DK = 1e-8  # ... and the cross-check's polished K within this (relative)
OBJ_TIMINGS = []  # (case, what, seconds) of every CVXPY solve: printed, never stored


def load_plant_toml(path):
    """A plant file of plants/*.toml (docs/plant-format.md): A, B, W (a number s = s I), x0 (one point or
    a list), input_limits / state_limits (inf = none). time = "continuous": ZOH at sample_time as in
    make_c2d (scipy cont2discrete for Ad, Bd; Van Loan for Wd)."""
    import tomllib
    with open(path, "rb") as fh:
        t = tomllib.load(fh)
    A = np.array(t["A"], dtype=float)
    B = np.array(t["B"], dtype=float)
    n, m = B.shape
    w = t["W"]
    W = float(w) * np.eye(n) if isinstance(w, (int, float)) else np.array(w, dtype=float)
    x0 = t.get("x0", [0.1] * n)
    x0s = [np.array(p, dtype=float) for p in x0] if isinstance(x0[0], list) else [np.array(x0, dtype=float)]
    plant = {"name": t["name"], "file": os.path.relpath(path, os.path.join(os.path.dirname(path), "..")),
             "time": t.get("time", "discrete"), "Ts": float(t["sample_time"]),
             "A": A, "B": B, "W": sym(W), "x0s": x0s,
             "u_max": np.array(t.get("input_limits", [np.inf] * m), dtype=float),
             "x_max": np.array(t.get("state_limits", [np.inf] * n), dtype=float)}
    if plant["time"] == "continuous":
        Ad, Bd, _, _, _ = scipy.signal.cont2discrete((A, B, np.eye(n), np.zeros((n, m))), plant["Ts"], method="zoh")
        plant.update({"Ac": A, "Bc": B, "Wc": plant["W"], "A": Ad, "B": Bd, "W": sym(van_loan(A, plant["W"], plant["Ts"]))})
    return plant


def _blk(rows, lib):
    if lib is np:
        return np.block([[np.atleast_2d(b) for b in r] for r in rows])
    return cp.bmat([[b if getattr(b, "ndim", 0) == 2 else cp.reshape(b, (1, 1), order="C") for b in r] for r in rows])


class ObjProgram:
    """One program of the objectives spec in some state/input coordinates, as affine matrix blocks in the
    variable vector x = (upper triangle of Y, F row-major, X upper triangle | gamma). kind: 'cost',
    'effort' or 'ellipsoid' (the effort tie-break's first stage: minimise tr(weight Y) over T, X0, U, S).
    State limits are rows h_j with h_j^T Y h_j <= xbar_j^2 (h_j = e_j in the plant's coordinates)."""

    def __init__(self, A, B, W, alpha, lam, kind, Q=None, R=None, N=None, x0s=(), u_max=None, s=None,
                 H=(), use_limits=None, weight=None, tau=None, vertices=()):
        self.A, self.B, self.W = A, B, W
        self.V = [(np.asarray(a, dtype=float), np.asarray(b, dtype=float)) for a, b in vertices]
        n, m = B.shape
        self.n, self.m, self.alpha, self.lam, self.kind = n, m, alpha, lam, kind
        self.Q, self.R, self.N = Q, R, N
        self.x0s = [np.asarray(x, dtype=float) for x in x0s]
        self.u_max = np.full(m, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
        self.s = np.where(np.isfinite(self.u_max), self.u_max, 1.0) if s is None else np.asarray(s, dtype=float)
        self.H = list(H)  # [(h, xbar)] finite limits only
        if use_limits is None:
            use_limits = bool(np.any(np.isfinite(self.u_max)) or self.H)
        self.use_limits = use_limits or kind in ("effort", "ellipsoid")
        self.weight, self.tau = weight, tau
        self.iu = np.triu_indices(n)
        self.iu1 = np.triu_indices(n, 1)
        self.ny = len(self.iu[0])
        self.next = {"cost": m * (m + 1) // 2, "effort": 1, "ellipsoid": 0}[kind]
        self.p = self.ny + m * n + self.next
        self._numeric()

    def transformed(self, T, D):
        """The same program in coordinates x' = T x, u' = D u (D diagonal > 0)."""
        Ti, Di, d = np.linalg.inv(T), np.linalg.inv(D), np.abs(np.diag(D))
        kw = {}
        if self.kind == "cost":
            kw = {"Q": sym(Ti.T @ self.Q @ Ti), "R": sym(Di.T @ self.R @ Di), "N": Ti.T @ self.N @ Di}
        return ObjProgram(T @ self.A @ Ti, T @ self.B @ Di, sym(T @ self.W @ T.T), self.alpha, self.lam, self.kind,
                          x0s=[T @ x for x in self.x0s], u_max=d * self.u_max, s=d * self.s,
                          H=[(Ti.T @ h, xb) for h, xb in self.H], use_limits=self.use_limits,
                          weight=None if self.weight is None else sym(Ti.T @ self.weight @ Ti), tau=self.tau,
                          vertices=[(T @ a @ Ti, T @ b @ Di) for a, b in self.V], **kw)

    def blocks(self, Y, F, e, lib):
        n, m = self.n, self.m
        Zr = self.A @ Y + self.B @ F
        Z = (Zr + Zr.T) / 2
        # OBJ_DELTA: ngdctl's margin (lambda (1 - delta) in L1, (1 + delta) W in LW and C)
        out = [("L1", _blk([[self.lam * (1 - OBJ_DELTA) * Y, Z], [Z, Y]], lib)),
               ("LW", (Y - Z) / (2 * self.alpha) - (1 + OBJ_DELTA) * self.W)]
        one = np.ones((1, 1))
        if self.kind == "cost":
            out.append(("C", _blk([[Y - (1 + OBJ_DELTA) * self.W, Z], [Z, Y]], lib)))
            out.append(("X", _blk([[e, F], [F.T, Y]], lib)))
        if self.use_limits:
            # OBJ_DELTA on the limits too: x0' Y^-1 x0 <= 1 - delta, f_i Y^-1 f_i' <= (1 - delta) u^2,
            # Y_jj <= (1 - delta) x^2 (ngd::sdp::build_objective).
            shrink = 1 - OBJ_DELTA
            for l, x0 in enumerate(self.x0s):
                c = x0.reshape(-1, 1)
                out.append((f"X0_{l}", _blk([[shrink * one, c.T], [c, Y]], lib)))
            for i in range(m):
                if np.isfinite(self.u_max[i]):
                    f = F[i:i + 1, :]
                    out.append((f"U_{i}", _blk([[shrink * self.u_max[i] ** 2 * one, f], [f.T, Y]], lib)))
            for j, (h, xb) in enumerate(self.H):
                out.append((f"S_{j}", shrink * xb ** 2 - h @ Y @ h))
        if self.kind == "effort":
            g = cp.reshape(e, (1, 1), order="C") if lib is cp else np.array([[e]])
            for i in range(m):
                f = F[i:i + 1, :] / self.s[i]
                out.append((f"G_{i}", _blk([[g, f], [f.T, Y]], lib)))
            out.append(("gamma_nonneg", e))
            if self.tau is not None:
                tr = cp.trace(self.weight @ Y) if lib is cp else np.trace(self.weight @ Y)
                out.append(("trace_cap", self.tau - tr))
        # the robust design's vertex LMIs (ngd::sdp::VertexRows), at lambda (1 - delta) like L1
        for j, (Av, Bv) in enumerate(self.V):
            G = Av @ Y + Bv @ F
            out.append((f"V_{j}", _blk([[self.lam * (1 - OBJ_DELTA) * Y, G], [G.T, Y]], lib)))
        return out

    def objective_of(self, Y, F, e, lib=np):
        if self.kind == "cost":
            return lib.trace(self.Q @ Y) + 2 * lib.trace(self.N @ F) + lib.trace(self.R @ e)
        if self.kind == "ellipsoid":
            return lib.trace(self.weight @ Y)
        return e

    def unpack(self, x):
        n, m = self.n, self.m
        Y = np.zeros((n, n))
        Y[self.iu] = x[:self.ny]
        Y = Y + np.triu(Y, 1).T
        F = x[self.ny:self.ny + m * n].reshape(m, n)
        e = x[self.ny + m * n:]
        if self.kind == "cost":
            X = np.zeros((m, m))
            X[np.triu_indices(m)] = e
            return Y, F, X + np.triu(X, 1).T
        return Y, F, (float(e[0]) if self.kind == "effort" else None)

    def pack(self, Y, F, e):
        if self.kind == "cost":
            ev = np.asarray(e, dtype=float)[np.triu_indices(self.m)]
        else:
            ev = np.array([float(e)]) if self.kind == "effort" else np.zeros(0)
        return np.concatenate([sym(Y)[self.iu], np.asarray(F, dtype=float).ravel(), ev])

    def _eval(self, x):
        Y, F, e = self.unpack(x)
        return [np.atleast_2d(np.asarray(b, dtype=float)) for _, b in self.blocks(Y, F, e, np)]

    def _numeric(self):
        p = self.p
        z = np.zeros(p)
        self.names = [nm for nm, _ in self.blocks(*self.unpack(z), np)]
        self.S0 = self._eval(z)
        self.Sx = [np.zeros((p,) + s.shape) for s in self.S0]
        self.E = np.zeros((len(self.iu1[0]), p))
        self.c = np.zeros(p)
        f0 = self.objective_of(*self.unpack(z))
        for i in range(p):
            ei = np.zeros(p)
            ei[i] = 1.0
            for k, s in enumerate(self._eval(ei)):
                self.Sx[k][i] = s - self.S0[k]
            Y, F, e = self.unpack(ei)
            Zr = self.A @ Y + self.B @ F
            self.E[:, i] = (Zr - Zr.T)[self.iu1]
            self.c[i] = self.objective_of(Y, F, e) - f0

    def S(self, x):
        return [S0 + np.tensordot(x, Sx, axes=1) for S0, Sx in zip(self.S0, self.Sx)]

    def adj(self, k, L):
        return np.tensordot(self.Sx[k], L, axes=([1, 2], [0, 1]))

    def cvxpy(self):
        n, m = self.n, self.m
        Y = cp.Variable((n, n), symmetric=True)
        F = cp.Variable((m, n))
        e = {"cost": lambda: cp.Variable((m, m), symmetric=True), "effort": cp.Variable,
             "ellipsoid": lambda: None}[self.kind]()
        cons = []
        if n > 1:
            Zr = self.A @ Y + self.B @ F
            D = Zr - Zr.T
            cons.append(cp.hstack([D[i, j] for i, j in zip(*self.iu1)]) == 0)
        for _, b in self.blocks(Y, F, e, cp):
            if b.ndim == 2 and b.shape[0] > 1:
                cons.append((b + b.T) / 2 >> 0)
            else:
                cons.append(cp.reshape(b, (), order="C") >= 0)
        prob = cp.Problem(cp.Minimize(self.objective_of(Y, F, e, cp)), cons)
        return prob, (Y, F, e, cons[1:] if n > 1 else cons)

    def min_eigs(self, x):
        """Per block: smallest eigenvalue of D^-1/2 S D^-1/2 (D = diag S), for a 1x1 block its value
        divided by max(1, |constant term|)."""
        out = {}
        for nm, S, S0 in zip(self.names, self.S(x), self.S0):
            if S.shape[0] == 1:
                out[nm] = float(S[0, 0] / max(1.0, abs(float(S0[0, 0]))))
            else:
                out[nm] = float(min_eig_unit_diag(S))
        return out


def min_eig_unit_diag(S):
    S = sym(S)
    d = np.diag(S)
    d = 1.0 / np.sqrt(np.maximum(d, 1e-300 * max(np.max(d), 1e-300)))
    return np.linalg.eigvalsh(d[:, None] * S * d[None, :])[0]


def obj_solve(prog, label):
    """CVXPY + Clarabel on prog with the tolerance ladder OBJ_TOLS: the first 'optimal' answer, else the
    first 'optimal_inaccurate' one. Returns dict(status, tol, iterations, x, duals, value) or None."""
    prob, (Y, F, e, cons) = prog.cvxpy()
    best = None
    for tol in OBJ_TOLS:
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # 'Solution may be inaccurate': the status says so
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, max_iter=OBJ_MAX_ITER,
                           direct_solve_method=OBJ_KKT_METHOD)
        except cp.error.SolverError:
            OBJ_TIMINGS.append((label, f"tol {tol:g} solver_error", time.perf_counter() - t0))
            continue
        OBJ_TIMINGS.append((label, f"tol {tol:g} {prob.status}", time.perf_counter() - t0))
        if prob.status not in ("optimal", "optimal_inaccurate") or Y.value is None:
            continue
        duals = [sym(np.atleast_2d(np.asarray(c.dual_value, dtype=float))) for c in cons]
        r = {"status": prob.status, "tol": tol, "iterations": int(prob.solver_stats.num_iters),
             "x": prog.pack(Y.value, F.value, None if e is None else e.value), "duals": duals,
             "value": float(prob.value)}
        if prob.status == "optimal":
            return r
        best = best or r
    return best


def obj_ranks(prog, x, duals, bias=1.0):
    """Active rank of each block: the eigen-directions of the primal block (scaled to a unit diagonal;
    1x1: relative slack) in which the dual (in the same scaling, divided by |objective|) exceeds
    bias times the primal eigenvalue."""
    obj = max(abs(float(prog.c @ x)), 1e-300)
    ranks = []
    for S, S0, L in zip(prog.S(x), prog.S0, duals):
        S = sym(S)
        if S.shape[0] == 1:
            sc = max(abs(float(S0[0, 0])), abs(float(S[0, 0])), 1e-300)
            ranks.append(int(L[0, 0] * sc / obj > bias * S[0, 0] / sc))
            continue
        d = np.sqrt(np.maximum(np.abs(np.diag(S)), 1e-300))
        w, U = np.linalg.eigh(S / d[:, None] / d[None, :])
        lj = np.einsum("ij,ik,kj->j", U, L * d[:, None] * d[None, :] / obj, U)
        ranks.append(int(np.sum(lj > bias * np.abs(w))))
    return ranks


def obj_newton(prog, x, duals, ranks, iters=40):
    """Newton (least-squares steps, column-scaled) on the KKT system of prog with the dual of every
    block k written V_k V_k^T, V_k of ranks[k] columns: c = E^T mu + sum_k A_k^*(V_k V_k^T),
    E x = 0, S_k(x) V_k = 0. Returns the best iterate (x, residual history, scaled singular values
    of the Jacobian, gauge = sum r(r-1)/2 of the V_k rotations)."""
    S = prog.S(x)
    K = len(S)
    act = [k for k in range(K) if ranks[k] > 0]
    V = {}
    for k in act:
        w, U = np.linalg.eigh(duals[k])
        V[k] = U[:, -ranks[k]:] * np.sqrt(np.maximum(w[-ranks[k]:], 0.0))
    p, ne = prog.p, prog.E.shape[0]
    g = prog.c - sum((prog.adj(k, V[k] @ V[k].T) for k in act), np.zeros(p))
    mu = np.linalg.lstsq(prog.E.T, g, rcond=None)[0] if ne else np.zeros(0)
    dims = {k: S[k].shape[0] for k in act}

    def split(z):
        out, off = {}, p + ne
        for k in act:
            sz = dims[k] * ranks[k]
            out[k] = z[off:off + sz].reshape(dims[k], ranks[k])
            off += sz
        return z[:p], z[p:p + ne], out

    def resid(z):
        xx, mm, VV = split(z)
        Sk = prog.S(xx)
        r1 = prog.c - prog.E.T @ mm - sum((prog.adj(k, VV[k] @ VV[k].T) for k in act), np.zeros(p))
        return np.concatenate([r1, prog.E @ xx] + [(Sk[k] @ VV[k]).ravel() for k in act])

    def jac(z):
        xx, mm, VV = split(z)
        Sk = prog.S(xx)
        nz = z.size
        J = np.zeros((nz, nz))
        J[:p, p:p + ne] = -prog.E.T
        J[p:p + ne, :p] = prog.E
        off = p + ne
        for k in act:
            d, r = dims[k], ranks[k]
            SV = np.einsum("iab,br->iar", prog.Sx[k], VV[k]).reshape(p, d * r)
            J[:p, off:off + d * r] = -2 * SV
            J[off:off + d * r, :p] = SV.T
            J[off:off + d * r, off:off + d * r] = np.kron(Sk[k], np.eye(r))
            off += d * r
        return J

    z = np.concatenate([x, mu] + [V[k].ravel() for k in act])
    hist, best = [], None
    for it in range(iters):
        r = resid(z)
        nr = float(np.linalg.norm(r))
        hist.append(nr)
        if best is None or nr < best[0]:
            best = (nr, z.copy())
        if nr <= 1e-3 * OBJ_KKT_TOL * (1 + np.linalg.norm(prog.c)) or (it >= 4 and nr >= 0.5 * hist[-2]):
            break
        J = jac(z)
        cs = np.linalg.norm(J, axis=0)
        cs[cs == 0] = 1.0
        z = z + np.linalg.lstsq(J / cs, -r, rcond=1e-15)[0] / cs
    J = jac(best[1])
    cs = np.linalg.norm(J, axis=0)
    cs[cs == 0] = 1.0
    sv = np.linalg.svd(J / cs, compute_uv=False)
    return {"x": split(best[1])[0], "residual": best[0], "history": hist, "sv": sv,
            "gauge": sum(r * (r - 1) // 2 for r in ranks), "ranks": list(ranks)}


def obj_polish(prog, sol):
    """The KKT-polished optimum from a Clarabel point: obj_newton for the rank guesses of obj_ranks at
    biases 1, 1e-3, 1e3 (distinct ones), the first accepted (residual <= OBJ_KKT_TOL (1 + ||c||),
    every block's scaled minimum eigenvalue >= -OBJ_FEAS_TOL); None if none is."""
    tried = []
    for bias in (1.0, 1e-3, 1e3):
        ranks = obj_ranks(prog, sol["x"], sol["duals"], bias)
        if ranks in tried:
            continue
        tried.append(ranks)
        r = obj_newton(prog, sol["x"], sol["duals"], ranks)
        ok = r["residual"] <= OBJ_KKT_TOL * (1 + np.linalg.norm(prog.c))
        if ok and min(prog.min_eigs(r["x"]).values()) >= -OBJ_FEAS_TOL:
            return r
    return None


def inv_sqrt_spd(M):
    w, U = np.linalg.eigh(sym(M))
    return (U / np.sqrt(w)) @ U.T


def obj_pipeline(prog, label, starts):
    """Solve prog (in the plant's coordinates) by Clarabel in coordinates x' = T x, u' = D u for the first
    (T, D) of starts that gives an answer, then again in coordinates recentred on that answer (T = Y^-1/2,
    D = diag(K Y K^T)^-1/2, so that the new solution is near Y = I, K Y K^T = I), then KKT-polish in the
    recentred coordinates. Returns the recentred Clarabel answer, the polished point (None if not
    accepted) and x (polished, else Clarabel's) in the plant's coordinates; None if no start solves."""
    for T0, D0 in starts:
        p0 = prog.transformed(T0, D0)
        first = obj_solve(p0, label + " start")
        if first is not None:
            break
    else:
        return None
    start = (T0, D0)
    Y1, F1, _ = obj_back(p0, first["x"], T0, D0)
    T, D = obj_recentre(Y1, F1)
    pt = prog.transformed(T, D)
    sol = obj_solve(pt, label + " recentred")
    if sol is None:
        pt, T, D, sol = p0, T0, D0, first
    pol = obj_polish(pt, sol)
    xr = prog.pack(*obj_back(pt, sol["x"], T, D))
    out = {"clarabel": sol, "x_clarabel": xr, "polish": pol, "T": T, "D": D, "start": start}
    out["x"] = prog.pack(*obj_back(pt, pol["x"], T, D)) if pol is not None else xr
    return out


def obj_recentre(Y, F):
    """Coordinates in which (Y, F) becomes (I, F') with unit rows of K' Y' K'^T: T = Y^-1/2,
    D = diag(K Y K^T)^-1/2 (an input with K Y K^T = 0 keeps its unit)."""
    K = F @ np.linalg.inv(Y)
    ku = np.sqrt(np.maximum(np.diag(K @ Y @ K.T), 0.0))
    return inv_sqrt_spd(Y), np.diag(1.0 / np.where(ku > 1e-12 * max(ku.max(), 1e-300), ku, 1.0))


def obj_back(pt, x, T, D):
    """(Y, F, X | gamma) of the transformed program pt at x, in the plant's coordinates."""
    Y, F, e = pt.unpack(x)
    Ti, Di = np.linalg.inv(T), np.linalg.inv(D)
    Yb, Fb = sym(Ti @ Y @ Ti.T), Di @ F @ Ti.T
    if pt.kind == "cost":
        e = sym(Di @ e @ Di.T)
    return Yb, Fb, e


def rel_change(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(float(np.max(np.abs(b))), 1e-300))


def obj_random_coords(rng, n, m):
    """A random change of coordinates: an orthogonal matrix times a diagonal scaling 10^U(-1/2, 1/2) for
    the states, a diagonal scaling 10^U(-1/2, 1/2) for the inputs."""
    Qo, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Qo @ np.diag(10.0 ** rng.uniform(-0.5, 0.5, n)), np.diag(10.0 ** rng.uniform(-0.5, 0.5, m))


def obj_solution(prog, label, rng, starts):
    """The reference solution of prog: obj_pipeline over starts, and a cross-check: obj_pipeline over the
    same starts each composed with one random change of coordinates (obj_random_coords), and last over
    the main solution's recentred coordinates composed with it (a different Clarabel path and polish
    near the same point: used only where Clarabel fails from every other start)."""
    main = obj_pipeline(prog, label, starts)
    if main is not None:
        main["start_index"] = next(i for i, st in enumerate(starts) if st[0] is main["start"][0])
    Tr, Dr = obj_random_coords(rng, prog.n, prog.m)
    alt_starts = [(Tr @ T, Dr @ D) for T, D in starts]
    if main is not None:
        alt_starts.append((Tr @ main["T"], Dr @ main["D"]))
    alt = obj_pipeline(prog, label + " cross-check", alt_starts)
    if alt is not None:
        alt["start_index"] = next(i for i, st in enumerate(alt_starts) if st[0] is alt["start"][0])
        alt["starts"] = len(alt_starts)
    return main, alt


def obj_cost_starts(prog):
    """Start coordinates of a cost solve: W-normalised (T = W^-1/2); recentred on LQR's stationary
    covariance and gain (Sigma_lqr, K_lqr); the plant's own."""
    A, B, W = prog.A, prog.B, prog.W
    P = sym(sla.solve_discrete_are(A, B, prog.Q, prog.R, s=prog.N))
    K = -np.linalg.solve(prog.R + B.T @ P @ B, B.T @ P @ A + prog.N.T)
    S = sym(sla.solve_discrete_lyapunov(A + B @ K, W))
    m = B.shape[1]
    return [(inv_sqrt_spd(W), np.eye(m)), obj_recentre(S, K @ S), (np.eye(prog.n), np.eye(m))]


def obj_common_fields(prog, res, alt):
    """Fields of every objectives.json case from a solved program (plant coordinates)."""
    x = res["x"]
    Y, F, e = prog.unpack(x)
    K = F @ np.linalg.inv(Y)
    Acl = prog.A + prog.B @ K
    sol, pol = res["clarabel"], res["polish"]
    Yc, Fc, _ = prog.unpack(res["x_clarabel"])
    Kc = Fc @ np.linalg.inv(Yc)
    out = {
        "status": sol["status"],
        "clarabel": {"status": sol["status"], "tolerance": sol["tol"], "iterations": sol["iterations"],
                     "start": res.get("start_index"),
                     "objective_value": float(prog.c @ res["x_clarabel"]), "K": mat(Kc)},
        "polished": pol is not None,
        "objective_value": float(prog.c @ x),
        "Y": mat(Y), "F": mat(F), "K": mat(K),
        "closed_loop_eigs": eig_json(np.linalg.eigvals(Acl)),
        "spectral_radius": spectral_radius(Acl),
        "spectral_radius_squared_over_lambda": spectral_radius(Acl) ** 2 / prog.lam,
        "equality_residual": float(np.max(np.abs(prog.E @ x))) if prog.E.size else 0.0,
        "constraint_min_eigs": prog.min_eigs(x),
    }
    if pol is not None:
        sv, g = pol["sv"], pol["gauge"]
        out["kkt"] = {"residual": pol["residual"], "ranks": dict(zip(prog.names, pol["ranks"])),
                      "gauge": g, "jacobian_min_singular_value": float(sv[-1 - g] / sv[0]),
                      "jacobian_gauge_singular_values": vec(sv[len(sv) - g:] / sv[0]) if g else []}
    cc = {"coordinates": "random: orthogonal times diag 10^U(-1/2,1/2) states, diag 10^U(-1/2,1/2) inputs, "
                         "composed with each start"}
    if alt is None:
        cc["status"] = "solver_error"
    else:
        Ya, Fa, _ = prog.unpack(alt["x"])
        Ka = Fa @ np.linalg.inv(Ya)
        Yac, Fac, _ = prog.unpack(alt["x_clarabel"])
        cc.update({"status": alt["clarabel"]["status"], "polished": alt["polish"] is not None,
                   "start": "near the main solution" if alt["start_index"] == alt["starts"] - 1 else alt["start_index"],
                   "objective_value": float(prog.c @ alt["x"]),
                   "K_rel_diff": rel_change(Ka, K), "Y_rel_diff": rel_change(Ya, Y),
                   "objective_rel_diff": abs(float(prog.c @ alt["x"]) - float(prog.c @ x)) / max(abs(float(prog.c @ x)), 1e-300),
                   "K_rel_diff_clarabel": rel_change(Fac @ np.linalg.inv(Yac), Kc)})
    out["cross_check"] = cc
    out["unique_certified"] = bool(pol is not None and out["kkt"]["jacobian_min_singular_value"] > OBJ_UNIQUE_SV
                                   and cc.get("polished") and cc["K_rel_diff"] <= OBJ_UNIQUE_DK)
    return out, Y, F, e, K, Acl


def limits_json(v):
    return [None if not np.isfinite(t) else float(t) for t in v]


def obj_case_head(name, plant, objective, alpha, lam, u_max, x_max, x0s):
    return {"name": name, "plant": plant["name"], "n": int(plant["A"].shape[0]), "m": int(plant["B"].shape[1]),
            "A": mat(plant["A"]), "B": mat(plant["B"]), "W": mat(plant["W"]),
            "objective": objective, "alpha": alpha, "lambda": lam,
            "input_limits": limits_json(u_max), "state_limits": limits_json(x_max),
            "x0": [vec(x) for x in x0s]}


def obj_program(plant, kind, alpha, lam, u_max, x_max, x0s, **kw):
    n = plant["A"].shape[0]
    H = [(np.eye(n)[j], float(xb)) for j, xb in enumerate(x_max) if np.isfinite(xb)]
    return ObjProgram(plant["A"], plant["B"], plant["W"], alpha, lam, kind, x0s=x0s, u_max=u_max, H=H, **kw)


def objective_cost_case(name, plant, alpha, lam, Q, R, N, u_max=None, x_max=None, x0s=None, rng=None, vertices=()):
    n, m = plant["B"].shape
    u_max = np.full(m, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    x_max = np.full(n, np.inf) if x_max is None else np.asarray(x_max, dtype=float)
    x0s = plant["x0s"] if x0s is None else x0s
    prog = obj_program(plant, "cost", alpha, lam, u_max, x_max, x0s, Q=Q, R=R, N=N, vertices=vertices)
    case = obj_case_head(name, plant, "cost", alpha, lam, u_max, x_max, x0s)
    case.update({"Q": mat(Q), "R": mat(R), "N": mat(N), "limits_active": prog.use_limits})
    res, alt = obj_solution(prog, name, rng, obj_cost_starts(prog))
    if res is None:
        case["status"] = "solver_error"
        return case
    fields, Y, F, X, K, Acl = obj_common_fields(prog, res, alt)
    case.update(fields)
    case["X"] = mat(X)
    W = plant["W"]
    Sinf = sym(sla.solve_discrete_lyapunov(Acl, W))
    M = np.block([[Q, N], [N.T, R]])
    Gm = np.block([[Sinf, Sinf @ K.T], [K @ Sinf, K @ Sinf @ K.T]])
    true_cost = float(np.trace(M @ Gm))
    P = sym(sla.solve_discrete_are(plant["A"], plant["B"], Q, R, s=N))
    Klqr = -np.linalg.solve(R + plant["B"].T @ P @ plant["B"], plant["B"].T @ P @ plant["A"] + N.T)
    lqr = float(np.trace(P @ W))
    case.update({"Sigma_inf": mat(Sinf), "true_cost": true_cost, "lqr_cost": lqr, "K_lqr": mat(Klqr),
                 "true_cost_over_lqr": true_cost / lqr, "bound_over_lqr": case["objective_value"] / lqr,
                 "bound_over_true_cost": case["objective_value"] / true_cost})
    return case


def noise_free_input_peaks(Acl, K, x0s, steps):
    """max over the x0 points and k = 0 .. steps-1 of |u_i[k]|, x[k+1] = Acl x[k], u = K x."""
    pu = np.zeros(K.shape[0])
    for x0 in x0s:
        x = x0.copy()
        for _ in range(steps):
            pu = np.maximum(pu, np.abs(K @ x))
            x = Acl @ x
    return pu


def objective_effort_case(name, plant, alpha, lam, u_max=None, x_max=None, x0s=None, rng=None, vertices=()):
    """effort with the tie-break: stage 0: tau0 = min tr(W^-1 Y) over T, X0, U, S (attained); stage 1: the
    effort program of the spec plus tr(W^-1 Y) <= rho tau0 (rho = OBJ_EFFORT_RHO). The spec's effort
    program alone (no cap) is also solved and stored under spec_program (its infimum is not attained
    when K can leave a stable open-loop mode uncontrolled: Y grows without bound along it)."""
    n, m = plant["B"].shape
    u_max = np.full(m, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    x_max = np.full(n, np.inf) if x_max is None else np.asarray(x_max, dtype=float)
    x0s = plant["x0s"] if x0s is None else x0s
    Winv = sym(np.linalg.inv(plant["W"]))
    case = obj_case_head(name, plant, "effort", alpha, lam, u_max, x_max, x0s)
    s = np.where(np.isfinite(u_max), u_max, 1.0)
    case["input_scales"] = vec(s)
    T0 = inv_sqrt_spd(plant["W"])
    # the spec's program as stated (no tie-break), W-normalised coordinates
    spec = obj_program(plant, "effort", alpha, lam, u_max, x_max, x0s, vertices=vertices)
    sp = obj_solve(spec.transformed(T0, np.eye(m)), name + " spec")
    if sp is None:
        case["spec_program"] = {"status": "solver_error"}
    else:
        Ys, Fs, gs = obj_back(spec.transformed(T0, np.eye(m)), sp["x"], T0, np.eye(m))
        case["spec_program"] = {"status": sp["status"], "tolerance": sp["tol"], "gamma": gs,
                                "K": mat(Fs @ np.linalg.inv(Ys)), "trace_winv_y": float(np.trace(Winv @ Ys))}
    # stage 0
    st0 = obj_program(plant, "ellipsoid", alpha, lam, u_max, x_max, x0s, weight=Winv, vertices=vertices)
    starts0 = [(T0, np.eye(m)), (np.eye(n), np.eye(m))]
    r0 = obj_pipeline(st0, name + " stage0", starts0)
    if r0 is None:
        case["status"] = "solver_error"
        return case
    tau0 = float(st0.c @ r0["x"])
    tau = OBJ_EFFORT_RHO * tau0
    prog = obj_program(plant, "effort", alpha, lam, u_max, x_max, x0s, weight=Winv, tau=tau, vertices=vertices)
    # stage 1 from coordinates recentred on the stage-0 solution
    Y0, F0, _ = st0.unpack(r0["x"])
    res, alt = obj_solution(prog, name, rng, [obj_recentre(Y0, F0), (inv_sqrt_spd(Y0), np.eye(m))] + starts0)
    case["tie_break"] = {"rule": "stage 0: tau0 = min tr(W^-1 Y) s.t. T(alpha, lambda), X0, U, S; "
                                 "stage 1: min gamma s.t. the effort program and tr(W^-1 Y) <= rho tau0",
                         "rho": OBJ_EFFORT_RHO, "tau0": tau0, "tau": tau,
                         "stage0_status": r0["clarabel"]["status"], "stage0_polished": r0["polish"] is not None}
    if res is None:
        case["status"] = "solver_error"
        return case
    fields, Y, F, g, K, Acl = obj_common_fields(prog, res, alt)
    case.update(fields)
    case["gamma"] = g
    case["trace_winv_y"] = float(np.trace(Winv @ Y))
    case["guaranteed_peak"] = vec(s * np.sqrt(g))
    case["input_bound"] = vec(np.sqrt(np.maximum(np.diag(F @ np.linalg.solve(Y, F.T)), 0.0)))
    case["peak_inputs"] = vec(noise_free_input_peaks(Acl, K, x0s, OBJ_SIM_STEPS))
    return case


def objective_random_plant(rng, n, m, rho_target):
    """A = randn(n,n)/sqrt(n) scaled to spectral radius rho_target, B = randn(n,m), W = G G^T/n + 0.1 I,
    redrawn until PBH-controllable."""
    draws = 0
    while True:
        draws += 1
        A = rng.standard_normal((n, n)) / np.sqrt(n)
        A *= rho_target / spectral_radius(A)
        B = rng.standard_normal((n, m))
        if pbh_min_sigma(A, B) > 1e-6:
            break
    W = random_spd(rng, n)
    return {"name": f"random_n{n}_m{m}", "time": "discrete", "Ts": 1.0, "A": A, "B": B, "W": W,
            "x0s": [rng.standard_normal(n)], "u_max": np.full(m, np.inf), "x_max": np.full(n, np.inf),
            "draws": draws}


OBJ_RANDOM = ((2, 1, 1.2), (3, 2, 0.9), (5, 1, 1.1), (8, 2, 1.3), (12, 3, 0.95), (16, 2, 1.15))
OBJ_RANDOM_EFFORT = (3, 5, 8)  # n of the random plants that also get an effort case


def make_objectives(outdir):
    root = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    qube = load_plant_toml(os.path.join(root, "plants", "qube_servo2.toml"))
    n, m = qube["B"].shape
    rng = np.random.default_rng(SEED + 7)  # cross-check coordinates
    I, Im, Nz = np.eye(n), np.eye(m), np.zeros((n, m))
    cases = []
    for a in (0.01, 0.018, 0.1, 0.3):
        cases.append(objective_cost_case(f"qube_cost_alpha{a:g}_lambda0.99", qube, a, 0.99, I, Im, Nz, rng=rng))
    cases.append(objective_cost_case("qube_cost_alpha0.018_lambda0.9", qube, 0.018, 0.9, I, Im, Nz, rng=rng))
    cases.append(objective_cost_case("qube_cost_q1_1_10_10_r0.1", qube, 0.018, 0.99, np.diag([1.0, 1.0, 10.0, 10.0]),
                                     0.1 * Im, Nz, rng=rng))
    cases.append(objective_cost_case("qube_cost_cross_term", qube, 0.018, 0.99, I, Im,
                                     np.array([[0.01], [0.0], [0.02], [0.0]]), rng=rng))
    cases.append(objective_cost_case("qube_cost_u10", qube, 0.018, 0.99, I, Im, Nz, u_max=[10.0], rng=rng))
    for lam in (0.99, 0.95):
        cases.append(objective_effort_case(f"qube_effort_lambda{lam:g}", qube, 0.018, lam, rng=rng))
        cases.append(objective_effort_case(f"qube_effort_u10_lambda{lam:g}", qube, 0.018, lam, u_max=[10.0], rng=rng))
    for fname in sorted(os.listdir(os.path.join(root, "plants"))):
        if not fname.endswith(".toml") or fname == "qube_servo2.toml":
            continue
        pl = load_plant_toml(os.path.join(root, "plants", fname))
        pn, pm = pl["B"].shape
        tag = pl["name"]
        cases.append(objective_cost_case(f"{tag}_cost", pl, 0.018, 0.99, np.eye(pn), np.eye(pm), np.zeros((pn, pm)), rng=rng))
        if np.any(np.isfinite(pl["u_max"])) or np.any(np.isfinite(pl["x_max"])):
            cases.append(objective_cost_case(f"{tag}_cost_limits", pl, 0.018, 0.99, np.eye(pn), np.eye(pm),
                                             np.zeros((pn, pm)), u_max=pl["u_max"], x_max=pl["x_max"], rng=rng))
            cases.append(objective_effort_case(f"{tag}_effort_limits", pl, 0.018, 0.99, u_max=pl["u_max"],
                                               x_max=pl["x_max"], rng=rng))
        for c in cases[-3:]:
            if c["plant"] == tag:
                c["plant_file"] = pl["file"]
                c["plant_time"] = pl["time"]
                if pl["time"] == "continuous":
                    c["continuous"] = {"Ac": mat(pl["Ac"]), "Bc": mat(pl["Bc"]), "Wc": mat(pl["Wc"]), "Ts": pl["Ts"]}
    prng = np.random.default_rng(SEED + 6)
    for rn, rm, rho in OBJ_RANDOM:
        pl = objective_random_plant(prng, rn, rm, rho)
        extra = {"open_loop_spectral_radius": spectral_radius(pl["A"]), "draws": pl["draws"]}
        c = objective_cost_case(pl["name"] + "_cost", pl, 0.018, 0.99, np.eye(rn), np.eye(rm), np.zeros((rn, rm)), rng=rng)
        c.update(extra)
        cases.append(c)
        if rn in OBJ_RANDOM_EFFORT:
            c = objective_effort_case(pl["name"] + "_effort", pl, 0.018, 0.99, rng=rng)
            c.update(extra)
            cases.append(c)
    gen = generator_info(
        "CVXPY + Clarabel solutions of the design-objective programs cost and effort (the objectives spec: "
        "common constraints T(alpha, lambda): Z = A Y + B F with Z = Z^T imposed by its n(n-1)/2 upper-triangle "
        "equalities, [[lambda (1 - delta) Y, Z],[Z, Y]] >= 0 (L1), (Y - Z)/(2 alpha) - (1 + delta) W >= 0 (LW), "
        f"delta = {OBJ_DELTA:g} (generator.delta: ngdctl's relative margin ngd::sdp::OBJECTIVE_MARGIN, in L1, LW and C "
        "of every program here, the tie-break stages and spec_program included; the objectives spec prints L1 and C "
        "without it); "
        "limits (X0) [[1, x0^T],[x0, Y]] >= 0, (U) [[u_i^2, f_i],[f_i^T, Y]] >= 0, (S) Y_jj <= x_j^2 when some limit "
        "is finite (cost) or always (effort, X0 for every x0 point); cost: [[Y - (1 + delta) W, Z],[Z, Y]] >= 0 (C), [[X, F],[F^T, Y]] "
        ">= 0 (X), minimise J = tr(Q Y) + 2 tr(N F) + tr(R X); effort: [[gamma, f_i/s_i],[f_i^T/s_i, Y]] >= 0 (G), "
        "s_i = u_i if finite else 1, minimise gamma). Y, F, K = F Y^-1 (u = K x) in the plant's coordinates. "
        "How each case is solved: Clarabel (tolerance ladder clarabel_settings.tolerances, first 'optimal' answer, "
        "else the first 'optimal_inaccurate') on the program written in coordinates x' = T x, u' = D u (an exact "
        "congruence of every block: the optimum maps back exactly), first T = W^-1/2, D = I, then again with T = Y^-1/2, "
        "D = diag(K Y K^T)^-1/2 of that answer (recentred, so the solution is near Y = I: Clarabel is much more "
        "accurate there); that answer is then polished by Newton steps on the KKT system with the active ranks read "
        "off Clarabel's primal/dual pair (dual of block k = V_k V_k^T, S_k(x) V_k = 0), accepted when the KKT residual "
        f"<= {OBJ_KKT_TOL} (1 + ||c||) and every block's unit-diagonal-scaled minimum eigenvalue >= -{OBJ_FEAS_TOL}; "
        "polished = false: the Clarabel point is stored. clarabel.* is the unpolished answer. kkt.jacobian_min_singular_value "
        "(column-scaled KKT Jacobian, smallest singular value beyond the gauge of the V_k rotations, relative to the "
        "largest): far from 0 = the primal-dual optimum is locally unique, hence (convexity) unique. cross_check: the same "
        "pipeline started from random coordinates (seeded), then polished: K_rel_diff = max|K_alt - K| / max|K|. "
        "constraint_min_eigs: unit-diagonal-scaled smallest eigenvalue per block (1x1 blocks: value / max(1, |constant|)). "
        "cost: true_cost = tr([[Q,N],[N^T,R]] [[S, S K^T],[K S, K S K^T]]), S = Sigma_inf = dlyap(A + BK, W); lqr_cost = "
        "tr(P W), P = solve_discrete_are(A, B, Q, R, s=N), K_lqr its gain (u = K x). effort: the spec's program has no "
        "minimiser when K can leave a stable open-loop mode with |mu| <= sqrt(lambda) uncontrolled (Y grows without "
        "bound along it, gamma decreasing towards its infimum): spec_program is Clarabel's answer on it as stated "
        "(solver-dependent, not a reference); the stored design is the tie-break (tie_break): stage 0 tau0 = min tr(W^-1 Y) "
        f"over T, X0, U, S; stage 1 the effort program plus tr(W^-1 Y) <= rho tau0, rho = {OBJ_EFFORT_RHO:g}. "
        "guaranteed_peak = s_i sqrt(gamma), input_bound = sqrt(f_i Y^-1 f_i^T), peak_inputs = max |u_i[k]| of the "
        f"noise-free response from every x0 point over k = 0..{OBJ_SIM_STEPS - 1}. Continuous-time plant files are "
        "discretised as in c2d.json (cont2discrete ZOH, Van Loan Wd). Random plants: A = randn/sqrt(n) scaled to the "
        "spectral radius open_loop_spectral_radius, B = randn, W = G G^T/n + 0.1 I, x0 = randn(n), PBH-controllable. "
        "null limit = unlimited.", SEED + 6)
    gen["clarabel_settings"] = {"tolerances": list(OBJ_TOLS), "tol_gap_abs = tol_gap_rel = tol_feas": True,
                                "max_iter": OBJ_MAX_ITER, "direct_solve_method": OBJ_KKT_METHOD, "other": "defaults"}
    gen["delta"] = OBJ_DELTA
    gen["effort_rho"] = OBJ_EFFORT_RHO
    gen["cross_check_seed"] = SEED + 7
    write_json(os.path.join(outdir, "objectives.json"), {"generator": gen, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# --------------------------------------------------------------------------
# robust_design.json: Theorem 1 plus the vertex LMIs at every corner (design --robust)
# --------------------------------------------------------------------------
ROBUST_CVXPY = "1.9"  # the cvxpy series of objectives.json (generator.cvxpy); refused otherwise
ROBUST_VERTEX_MARGIN = 1e-6  # ngd::sdp::VERTEX_MARGIN of the feasibility program


def uncertain_corners(A, B, params):
    """(delta, A(delta), B(delta)) at the 2^k corners, corner j taking hi_i where bit i of j is set
    (ngdctl's uncertainty::Uncertainty::corners order)."""
    out = []
    for j in range(1 << len(params)):
        d = [p["hi"] if j >> i & 1 else p["lo"] for i, p in enumerate(params)]
        Av = A + sum(di * p["A"] for di, p in zip(d, params))
        Bv = B + sum(di * p["B"] for di, p in zip(d, params))
        out.append((d, Av, Bv))
    return out


def load_uncertain(path, plant):
    import tomllib
    with open(path, "rb") as fh:
        t = tomllib.load(fh)
    n, m = plant["B"].shape
    return [{"name": u["name"], "lo": float(u["range"][0]), "hi": float(u["range"][1]),
             "A": np.array(u.get("A", np.zeros((n, n))), dtype=float),
             "B": np.array(u.get("B", np.zeros((n, m))), dtype=float)} for u in t["uncertain"]]


def robust_feasible_case(name, plant, params, alpha, lam):
    """Theorem 1 (full, as printed) plus [[lam (1 - margin) Y, A_v Y + B_v F], [., Y]] >= 0 at every corner, zero
    objective, CVXPY + Clarabel defaults: the point, the vertex blocks' unit-diagonal minimum eigenvalues."""
    A, B, W = plant["A"], plant["B"], plant["W"]
    corners = uncertain_corners(A, B, params)
    prob, Y, Sig, M, F = theorem1_problem(A, B, W, alpha, lam)
    cons = list(prob.constraints)
    for _, Av, Bv in corners:
        G = Av @ Y + Bv @ F
        V = cp.bmat([[lam * (1 - ROBUST_VERTEX_MARGIN) * Y, G], [G.T, Y]])
        cons.append((V + V.T) / 2 >> 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    prob.solve(solver=cp.CLARABEL)
    case = {"name": name, "objective": "feasible", "alpha": alpha, "lambda": lam, "status": prob.status}
    if Y.value is None:
        return case
    Yv, Fv = sym(Y.value), F.value
    K = Fv @ np.linalg.inv(Yv)
    case.update({"Y": mat(Yv), "F": mat(Fv), "Sigma": mat(sym(Sig.value)), "M": mat(sym(M.value)), "K": mat(K),
                 "vertex_min_eigs": [float(min_eig_unit_diag(np.block([[lam * Yv, Av @ Yv + Bv @ Fv],
                                                                      [(Av @ Yv + Bv @ Fv).T, Yv]])))
                                     for _, Av, Bv in corners],
                 "corner_spectral_radii": [spectral_radius(Av + Bv @ K) for _, Av, Bv in corners]})
    return case


def robust_random_plant(rng):
    """n = 3, m = 1: A = randn/sqrt(3) scaled to spectral radius 1.05, B = randn, W = G G^T/n + 0.1 I, and two
    parameters: p1 in [-0.3, 0.3] with A_1 = randn/sqrt(3) scaled to spectral norm 1, p2 in [-0.2, 0.3] with
    B_2 = B (an input gain of -20 % .. +30 %)."""
    pl = objective_random_plant(rng, 3, 1, 1.05)
    A1 = rng.standard_normal((3, 3)) / np.sqrt(3)
    A1 /= np.linalg.norm(A1, 2)
    params = [{"name": "p1", "lo": -0.3, "hi": 0.3, "A": A1, "B": np.zeros((3, 1))},
              {"name": "p2", "lo": -0.2, "hi": 0.3, "A": np.zeros((3, 3)), "B": pl["B"].copy()}]
    pl["name"] = "random_uncertain_n3_m1"
    return pl, params


def robust_plant_json(plant, params):
    return {"A": mat(plant["A"]), "B": mat(plant["B"]), "W": mat(plant["W"]), "x0": [vec(x) for x in plant["x0s"]],
            "uncertain": [{"name": p["name"], "range": [p["lo"], p["hi"]], "A": mat(p["A"]), "B": mat(p["B"])}
                          for p in params]}


def make_robust(outdir):
    if not cp.__version__.startswith(ROBUST_CVXPY + "."):
        raise SystemExit(f"robust_design.json: cvxpy {cp.__version__}, expected {ROBUST_CVXPY}.x as objectives.json")
    root = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    path = os.path.join(root, "plants", "qube_servo2_uncertain.toml")
    qube = load_plant_toml(path)
    qparams = load_uncertain(path, qube)
    rng = np.random.default_rng(SEED + 9)
    rplant, rparams = robust_random_plant(rng)
    plants = [("qube", qube, qparams, 0.99), ("random", rplant, rparams, 0.8)]
    cases = []
    xrng = np.random.default_rng(SEED + 10)  # cross-check coordinates
    for tag, pl, params, lam in plants:
        n, m = pl["B"].shape
        corners = uncertain_corners(pl["A"], pl["B"], params)
        verts = [(Av, Bv) for _, Av, Bv in corners]
        c = robust_feasible_case(f"{tag}_feasible", pl, params, 0.018, lam)
        c["plant"] = tag
        cases.append(c)
        c = objective_cost_case(f"{tag}_cost", pl, 0.018, lam, np.eye(n), np.eye(m), np.zeros((n, m)), rng=xrng,
                                vertices=verts)
        c["plant"] = tag
        if "K" in c:
            K = np.array(c["K"])
            c["corner_spectral_radii"] = [spectral_radius(Av + Bv @ K) for Av, Bv in verts]
        cases.append(c)
    gen = generator_info(
        "CVXPY + Clarabel solutions of the robust NGD programs of ngdctl design --robust (docs/theory.md (g)): "
        "Theorem 1 at the nominal plant plus, at every corner v of the [[uncertain]] box (corner j: parameter i at hi "
        "where bit i of j is set), [[lambda' Y, A_v Y + B_v F], [(A_v Y + B_v F)^T, Y]] >= 0 with Theorem 1's Y and F. "
        f"feasible: Theorem 1 as printed (full), lambda' = lambda (1 - {ROBUST_VERTEX_MARGIN:g}) (ngd::sdp::VERTEX_MARGIN), "
        "zero objective, Clarabel defaults; vertex_min_eigs are the unit-diagonal minimum eigenvalues of the vertex "
        "blocks at lambda. cost: the program and pipeline of objectives.json (reduced form, margin delta in L1, LW, C "
        "and the vertex LMIs: lambda' = lambda (1 - delta)), Q = I, R = I, N = 0, KKT-polished. Plants: "
        "plants/qube_servo2_uncertain.toml at lambda = 0.99; a random n = 3, m = 1 plant with two parameters "
        "(robust_random_plant) at lambda = 0.8, where corner vertex LMIs bind at the cost optimum.",
        SEED + 9)
    gen["delta"] = OBJ_DELTA
    gen["vertex_margin"] = ROBUST_VERTEX_MARGIN
    write_json(os.path.join(outdir, "robust_design.json"),
               {"generator": gen, "plants": {tag: robust_plant_json(pl, params) for tag, pl, params, _ in plants},
                "cases": cases})
    return cases


def scipy_darex_cases():
    """The real-valued cases of SciPy's own DARE test suite
    (scipy/linalg/tests/test_solvers.py::TestSolveDiscreteAre, DAREX examples of
    Benner, Laub & Mehrmann 1995 plus gh-2251), with the absolute tolerance
    SciPy's test applies to each (max_tol)."""
    from scipy.linalg.tests.test_solvers import TestSolveDiscreteAre as T
    out = []
    for j, (a, b, q, r, known) in enumerate(T.cases):
        if known or not all(np.isrealobj(x) for x in (a, b, q, r)):
            continue
        out.append((j, np.asarray(a, float), np.asarray(b, float), np.asarray(q, float),
                    np.asarray(r, float), float(T.max_tol[j])))
    return out


def riccati_map_n(A, B, Q, R, N, P):
    G = B.T @ P @ A + N.T
    return Q + A.T @ P @ A - G.T @ np.linalg.solve(R + B.T @ P @ B, G)


def scipy_test_residual(A, B, Q, R, P):
    """max |res| of the residual SciPy's test computes (absolute, entrywise)."""
    xa, xb = P @ A, P @ B
    res = A.T @ xa - P + Q - A.T @ xb @ np.linalg.solve(R + B.T @ xb, B.T @ xa)
    return float(np.max(np.abs(res)))


def newton_refined(A, B, Q, R, N, P, steps=8):
    """P after Newton-Hewer steps in float64, each kept only if it lowers the
    relative residual: an estimate of how far SciPy's P is from the solution."""
    def rel(P):
        return float(np.linalg.norm(riccati_map_n(A, B, Q, R, N, P) - P) / np.linalg.norm(P))
    best, res = P, rel(P)
    for _ in range(steps):
        K = np.linalg.solve(R + B.T @ best @ B, B.T @ best @ A + N.T)
        Acl = A - B @ K
        Pn = sym(sla.solve_discrete_lyapunov(Acl.T, Q - N @ K - K.T @ N.T + K.T @ R @ K))
        rn = rel(Pn)
        if not rn < res:
            break
        best, res = Pn, rn
    return best, res


def darex_case(name, A, B, Q, R, N=None, tol=None, source=""):
    n, m = B.shape
    Nz = np.zeros((n, m)) if N is None else N
    P = sym(sla.solve_discrete_are(A, B, Q, R, s=None if N is None else N))
    G = B.T @ P @ A + Nz.T
    K = -np.linalg.solve(R + B.T @ P @ B, G)
    rel_res = float(np.linalg.norm(riccati_map_n(A, B, Q, R, Nz, P) - P) / np.linalg.norm(P))
    P_ref, res_ref = newton_refined(A, B, Q, R, Nz, P)
    c = {
        "name": name,
        "source": source,
        "A": mat(A), "B": mat(B), "Q": mat(Q), "R": mat(R),
        "P_scipy": mat(P),
        "K": mat(K),
        "closed_loop_eigenvalues": eig_json(np.linalg.eigvals(A + B @ K)),
        "residual_scipy": rel_res,
        "p_rel_change_under_newton": rel_diff(P_ref, P),
        "residual_after_newton": res_ref,
    }
    if N is not None:
        c["N"] = mat(N)
        K_py, S_py, E_py = control.dlqr(A, B, Q, R, N)
        c["K_python"] = mat(np.asarray(K_py, float))
        c["P_python_control"] = mat(np.asarray(S_py, float))
    if tol is not None:
        c["abs_residual_scipy"] = scipy_test_residual(A, B, Q, R, P)
        c["scipy_test_tolerance"] = tol
    return c


def random_joint_psd(rng, n, m, rank):
    """[[Q, N], [N^T, R]] = C^T C with C rank x (n+m)."""
    C = rng.standard_normal((rank, n + m))
    J = C.T @ C
    return sym(J[:n, :n]), J[:n, n:], sym(J[n:, n:])


def make_darex(outdir, rng):
    cases = []
    for j, a, b, q, r, tol in scipy_darex_cases():
        cases.append(darex_case(f"scipy_case_{j}", a, b, q, r, tol=tol,
                                source=f"scipy TestSolveDiscreteAre.cases[{j}]"))
    # The issue-15 example: Q does not see the unstable mode 1.5.
    cases.append(darex_case("unobserved_unstable_mode", np.diag([1.5, 0.5]), np.array([[1.0], [1.0]]),
                            np.diag([0.0, 1.0]), np.eye(1), source="issue 15"))
    # python-control dlqr(A, B, Q, R, N) with N != 0.
    n = QUBE_A.shape[0]
    Nq = np.array([[0.01], [0.0], [0.02], [0.0]])
    cases.append(darex_case("qube_cross", QUBE_A, QUBE_B, np.eye(n), np.eye(1), N=Nq,
                            source="python-control dlqr with N"))
    for i, (nn, mm, rank) in enumerate([(3, 1, 4), (4, 2, 6), (6, 2, 5), (5, 3, 8)]):
        A = rng.standard_normal((nn, nn)) * 1.2 / np.sqrt(nn)
        B = rng.standard_normal((nn, mm))
        Q, N, R = random_joint_psd(rng, nn, mm, rank)
        R = R + 1e-2 * np.eye(mm)  # python-control's dlqr needs R > 0
        cases.append(darex_case(f"random_cross_{i}_n{nn}_m{mm}", A, B, Q, R, N=N,
                                source="python-control dlqr with N"))
    gen = generator_info(
        "DARE references: every real case of SciPy's TestSolveDiscreteAre (DAREX, Benner, Laub & "
        "Mehrmann 1995) with SciPy's test tolerance; python-control dlqr(A, B, Q, R, N) cases. "
        "P_scipy = scipy.linalg.solve_discrete_are(A, B, Q, R, s=N); K = -(R + B^T P B)^-1 (B^T P A + N^T) "
        "(ngdctl sign, u = K x); K_python = control.dlqr gain (u = -K x). abs_residual_scipy = max |res| of "
        "the residual SciPy's test computes, scipy_test_tolerance its atol; residual_scipy = relative Frobenius "
        "residual; p_rel_change_under_newton = max|P_newton - P_scipy| / max|P_scipy| after float64 "
        "Newton-Hewer refinement (an estimate of SciPy's own accuracy).")
    write_json(os.path.join(outdir, "darex.json"), {"generator": gen, "cases": cases})
    return cases


def print_objectives(cases):
    print("objectives.json:")
    for c in cases:
        cc = c.get("cross_check", {})
        extra = (f"true/lqr={c['true_cost_over_lqr']:.4f} bound/lqr={c['bound_over_lqr']:.4f}" if c["objective"] == "cost"
                 and "true_cost" in c else f"peak={c.get('guaranteed_peak')} sim={c.get('peak_inputs')}")
        print(f"  {c['name']:<40} {c.get('status'):<18} polished={c.get('polished')} "
              f"value={c.get('objective_value', float('nan')):.10g} rho^2/lam={c.get('spectral_radius_squared_over_lambda', float('nan')):.9f} "
              f"dK_cross={cc.get('K_rel_diff', float('nan')):.1e} {extra}")
    by = {}
    for label, what, dt in OBJ_TIMINGS:
        by.setdefault(label.split(" ")[0], []).append(dt)
    print("objectives: CVXPY solve wall times (s, not stored): " +
          ", ".join(f"{k} {sum(v):.2f} ({len(v)} solves)" for k, v in by.items()))


# --------------------------------------------------------------------------
# dare_indefinite.json (issue 31): DAREs with indefinite weights and a nonsingular E
# --------------------------------------------------------------------------
def extended_pencil(A, B, Q, R, S, E):
    """(H, J) of SciPy's extended pencil H v = lambda J v, with E and the cross term S."""
    n, m = B.shape
    Z = np.zeros
    H = np.block([[A, Z((n, n)), B], [-Q, E.T, -S], [S.T, Z((m, n)), R]])
    J = np.block([[E, Z((n, n)), Z((n, m))], [Z((n, n)), A.T, Z((n, m))], [Z((m, n)), -B.T, Z((m, m))]])
    return H, J


def pencil_eigs(A, B, Q, R, S, E):
    H, J = extended_pencil(A, B, Q, R, S, E)
    w = sla.eig(H, J, right=False)
    return w[np.isfinite(w)]


def dare_indefinite_case(name, A, B, Q, R, S=None, E=None, source=""):
    n, m = B.shape
    Sz = np.zeros((n, m)) if S is None else S
    Ee = np.eye(n) if E is None else E
    w = pencil_eigs(A, B, Q, R, Sz, Ee)
    dist = float(np.min(np.abs(np.abs(w) - 1)))
    inside = w[np.abs(w) < 1]
    c = {"name": name, "source": source, "A": mat(A), "B": mat(B), "Q": mat(Q), "R": mat(R),
         "q_min_eig": min_eig_sym(Q),
         "joint_min_eig": min_eig_sym(np.block([[Q, Sz], [Sz.T, R]])),
         "pencil_min_distance_to_circle": dist, "pencil_eigs_inside": int(inside.size)}
    if S is not None:
        c["N"] = mat(S)
    if E is not None:
        c["E"] = mat(E)
    c["expect"] = "infeasible" if dist < 1e-9 else "solve"
    if c["expect"] == "solve":
        c["closed_loop_eigenvalues"] = eig_json(inside)
        try:
            X = sym(sla.solve_discrete_are(A, B, Q, R, e=E, s=S))
            G = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + Sz.T)
            res = float(np.linalg.norm(Ee.T @ X @ Ee - (Q + A.T @ X @ A - (A.T @ X @ B + Sz) @ G)) / np.linalg.norm(X))
            rho = float(np.max(np.abs(sla.eig(A - B @ G, Ee, right=False))))
            ok = res < 1e-10 and rho < 1 - 1e-6
        except np.linalg.LinAlgError as e:
            ok, res, rho, why = False, None, None, str(e)
        if ok:
            c["P_scipy"] = mat(X)
            c["K"] = mat(-G)
            c["residual_scipy"] = res
        else:
            c["P_scipy"] = None
            c["scipy_failure"] = why if res is None else f"residual {res:.1e}, rho {rho:.6f}"
    return c


def random_indefinite_dare(rng, kind):
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 4))
    A = rng.standard_normal((n, n)) * rng.uniform(0.3, 1.5) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    M = rng.standard_normal((n + m, n + m))
    J = M + M.T
    S = None
    if kind == "Q":
        Q, R = J[:n, :n], np.eye(m) * rng.uniform(0.5, 3)
    elif kind == "joint":
        Q, S, R = J[:n, :n], J[:n, n:], J[n:, n:] + 3 * np.eye(m)
    elif kind == "R":
        Q, R = J[:n, :n] + 5 * np.eye(n), J[n:, n:]
    else:
        Q, S, R = J[:n, :n], J[:n, n:], J[n:, n:]
    E = np.eye(n) + 0.3 * rng.standard_normal((n, n)) if rng.uniform() < 0.4 else None
    return A, B, sym(Q), sym(R), S, E


def make_dare_indefinite(outdir, rng):
    a1 = np.array([[-0.6, 0], [-0.1, -0.4]])
    cases = [
        dare_indefinite_case("mateqn_dare_1", a1, np.array([[2., 1], [0, 1]]), np.array([[2., 1], [1, 0]]),
                             np.eye(2), source="python-control mateqn_test.py test_dare"),
        dare_indefinite_case("mateqn_dare_2", np.array([[1., 0], [-1, 1]]), np.array([[1.], [0]]),
                             np.array([[0., 1], [1, 1]]), np.array([[2.]]), source="python-control mateqn_test.py test_dare"),
        dare_indefinite_case("mateqn_dare_g", a1, np.array([[1., 5], [2, 4]]), np.array([[2., 1], [1, 3]]), np.eye(2),
                             S=np.array([[1., 0], [2, 0]]), E=np.array([[2., 1], [1, 2]]),
                             source="python-control mateqn_test.py test_dare_g"),
        dare_indefinite_case("mateqn_dare_g2", a1, np.array([[1.], [2]]), np.array([[2., 1], [1, 3]]), np.array([[1.]]),
                             S=np.array([[1.], [2]]), E=np.array([[2., 1], [1, 2]]),
                             source="python-control mateqn_test.py test_dare_g2"),
    ]
    # Random indefinite weights: per kind, two cases SciPy solves, one it cannot (its
    # symplectic check fails although the pencil has n eigenvalues inside the circle) and one
    # whose pencil has an eigenvalue on the unit circle (no stabilizing solution).
    for kind in ["Q", "joint", "R", "all"]:
        want = {"scipy": 2, "scipy_fails": 1, "infeasible": 1}
        tries = 0
        while any(want.values()) and tries < 2000:
            tries += 1
            A, B, Q, R, S, E = random_indefinite_dare(rng, kind)
            c = dare_indefinite_case("", A, B, Q, R, S=S, E=E, source=f"random, indefinite {kind}")
            cat = ("infeasible" if c["expect"] == "infeasible"
                   else "scipy" if c["P_scipy"] is not None else "scipy_fails")
            if cat == "scipy_fails" and c["pencil_min_distance_to_circle"] < 1e-3:
                continue
            if want[cat]:
                want[cat] -= 1
                c["name"] = f"random_{kind}_{cat}_{2 - want[cat] if cat == 'scipy' else 1}" + ("_E" if E is not None else "")
                cases.append(c)
    gen = generator_info(
        "DAREs with indefinite weights and a nonsingular E (issue 31): python-control mateqn_test.py's "
        "test_dare/test_dare_g/test_dare_g2 and random indefinite weights. Equation: E^T P E = Q + A^T P A - "
        "(A^T P B + N)(R + B^T P B)^-1 (B^T P A + N^T). P_scipy = scipy.linalg.solve_discrete_are(A, B, Q, R, "
        "e=E, s=N) where SciPy returns a stabilizing solution with relative residual < 1e-10 (else null and "
        "scipy_failure says why); K = -(R + B^T P B)^-1 (B^T P A + N^T) (u = K x). closed_loop_eigenvalues: "
        "the finite eigenvalues inside the unit circle of SciPy's extended pencil (scipy.linalg.eig(H, J)), "
        "which are those of the closed loop when a stabilizing solution exists; expect = infeasible when the "
        "pencil has an eigenvalue within 1e-9 of the unit circle (then no stabilizing solution exists).",
        SEED + 7)
    write_json(os.path.join(outdir, "dare_indefinite.json"), {"generator": gen, "cases": cases})
    return cases


# --------------------------------------------------------------------------
# Margins (issue 29): the loop broken at the plant input, u = K x
# --------------------------------------------------------------------------
MARGIN_GRID = 1_000_000  # points of the independent NumPy grid on theta = omega Ts in [0, pi]


def _resolvent_gain(Acl, B, K, theta):
    """G(theta) = K (e^{j theta} I - Acl)^-1 B for an array of theta (chunks of 1e5), shape (N, m, m),
    and sigma_min(e^{j theta} I - Acl), shape (N,)."""
    n = Acl.shape[0]
    G, S = [], []
    for lo in range(0, len(theta), 100_000):
        z = np.exp(1j * theta[lo:lo + 100_000])
        M = z[:, None, None] * np.eye(n)[None] - Acl[None]
        G.append(K[None] @ np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(z),) + B.shape)))
        S.append(np.linalg.svd(M, compute_uv=False)[:, -1])
    return np.concatenate(G), np.concatenate(S)


def _refine_max(f, grid, vals, top=8):
    """The largest local maxima of vals (at most `top`) refined by scipy's bounded Brent on the
    neighbouring grid points; returns (theta, value) of the best."""
    idx = [i for i in range(len(vals)) if vals[i] >= vals[max(i - 1, 0)] and vals[i] >= vals[min(i + 1, len(vals) - 1)]]
    idx = sorted(idx, key=lambda i: -vals[i])[:top]
    best = (float(grid[int(np.argmax(vals))]), float(np.max(vals)))
    for i in idx:
        # In the offset u = theta - grid[i]: bounded Brent's tolerance is sqrt(eps)|x| + xatol/3,
        # so in theta itself it would stop at ~1e-8 rad (6e-8 off on the lightly damped peak).
        t0 = grid[i]
        lo, hi = grid[max(i - 1, 0)] - t0, grid[min(i + 1, len(grid) - 1)] - t0
        r = scipy.optimize.minimize_scalar(lambda u: -f(t0 + u), bounds=(lo, hi), method="bounded",
                                           options={"xatol": 1e-16, "maxiter": 500})
        if -r.fun > best[1]:
            best = (float(t0 + r.x), float(-r.fun))
    return best


def _mu_upper(M):
    """inf over diagonal D > 0 of sigma_max(D M D^-1) by scipy (bounded Brent for m = 2, Nelder-Mead
    from several starts for m = 3): the mu upper bound for independent complex scalars."""
    m = M.shape[0]
    f = lambda x: np.linalg.norm(np.exp(np.r_[0.0, x])[:, None] * M / np.exp(np.r_[0.0, x])[None, :], 2)
    if m == 1:
        return abs(M[0, 0])
    if m == 2:
        r = scipy.optimize.minimize_scalar(lambda t: f([t]), bounds=(-20, 20), method="bounded",
                                           options={"xatol": 1e-12, "maxiter": 1000})
        return float(min(r.fun, f([0.0])))
    best = f(np.zeros(m - 1))
    for x0 in [np.zeros(m - 1), np.ones(m - 1), -np.ones(m - 1), np.linspace(-2, 2, m - 1)]:
        r = scipy.optimize.minimize(f, x0, method="Nelder-Mead",
                                    options={"xatol": 1e-11, "fatol": 1e-15, "maxiter": 20000, "maxfev": 40000})
        best = min(best, r.fun)
    return float(best)


def _pc_margins(Li, Ts):
    """python-control's stability_margins(L_i, returnall=True) reduced to ngdctl's fields: lower and
    upper gain margin (phase crossover gains below/above 1), the phase margin of smallest |PM|, the delay
    margin min over crossovers of (PM mod 360) / (omega_c Ts) samples, and the stability margin sm."""
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(Li, returnall=True, method="poly")
    gm, pm, wpc, wgc = map(np.atleast_1d, (gm, pm, wpc, wgc))
    low = [(g, w) for g, w in zip(gm, wpc) if g < 1]
    up = [(g, w) for g, w in zip(gm, wpc) if g > 1]
    out = {"gain_margin_lower": max(low)[0] if low else None, "gain_margin_lower_frequency": max(low)[1] if low else None,
           "gain_margin_upper": min(up)[0] if up else None, "gain_margin_upper_frequency": min(up)[1] if up else None}
    if len(pm):
        j = int(np.argmin(np.abs(pm)))
        out.update({"phase_margin_deg": float(pm[j]), "phase_margin_frequency": float(wgc[j])})
        d = [np.deg2rad(np.remainder(p, 360.0)) / (w * Ts) for p, w in zip(pm, wgc) if w > 0]
        out["delay_margin_samples"] = float(min(d)) if d else None
    else:
        out.update({"phase_margin_deg": None, "phase_margin_frequency": None, "delay_margin_samples": None})
    out["modulus_margin"] = float(np.min(np.atleast_1d(sm)))
    return {k: (None if v is None else float(v)) for k, v in out.items()}


def _numpy_crossings(Lf, grid, Lvals, Ts):
    """The same fields from the NumPy grid: sign changes of |L| - 1 and Im L refined by brentq."""
    out = {"gm": [], "pm": []}
    ok = np.isfinite(Lvals)
    for i in range(len(grid) - 1):
        if not (ok[i] and ok[i + 1]):
            continue
        a, b = Lvals[i], Lvals[i + 1]
        if (abs(a) < 1) != (abs(b) < 1):
            t = scipy.optimize.brentq(lambda t: abs(Lf(t)) - 1, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15)
            v = Lf(t)
            out["pm"].append((np.remainder(np.angle(v, deg=True), 360.0) - 180.0, t))
        if (a.imag < 0) != (b.imag < 0):
            t = scipy.optimize.brentq(lambda t: Lf(t).imag, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15)
            v = Lf(t)
            if v.real < 0 and abs(v.imag) <= 1e-6 * abs(v):
                out["gm"].append((1 / abs(v), t))
    for t in (0.0, np.pi):
        v = Lf(t)
        if np.isfinite(v) and v.real < 0:
            out["gm"].append((1 / abs(v), t))
    low = [g for g in out["gm"] if g[0] < 1]
    up = [g for g in out["gm"] if g[0] > 1]
    res = {"gain_margin_lower": max(low)[0] if low else None, "gain_margin_lower_frequency": max(low)[1] / Ts if low else None,
           "gain_margin_upper": min(up)[0] if up else None, "gain_margin_upper_frequency": min(up)[1] / Ts if up else None}
    if out["pm"]:
        p, t = min(out["pm"], key=lambda q: abs(q[0]))
        res.update({"phase_margin_deg": p, "phase_margin_frequency": t / Ts})
        d = [np.deg2rad(np.remainder(p, 360.0)) / t for p, t in out["pm"] if t > 0]
        res["delay_margin_samples"] = min(d) if d else None
    else:
        res.update({"phase_margin_deg": None, "phase_margin_frequency": None, "delay_margin_samples": None})
    return {k: (None if v is None else float(v)) for k, v in res.items()}


def _disk(alpha):
    return {"alpha": alpha, "gain_lower": max(0.0, (2 - alpha) / (2 + alpha)),
            "gain_upper": (2 + alpha) / (2 - alpha) if alpha < 2 else None,
            "phase_deg": float(np.rad2deg(2 * np.arctan(alpha / 2)))}


def margins_case(name, A, B, K, Ts, note):
    """Independent references for one closed loop: python-control (stability_margins, disk_margins on
    L_i = -k_i (zI - A_i)^-1 b_i with A_i = A + BK - b_i k_i) and NumPy on a 1e6-point grid refined by scipy."""
    n, m = B.shape
    Acl = A + B @ K
    rho = spectral_radius(Acl)
    case = {"name": name, "note": note, "A": mat(A), "B": mat(B), "K": mat(K), "sample_time": Ts,
            "closed_loop_stable": bool(rho < 1), "spectral_radius": rho}
    if rho >= 1:
        return case
    grid = np.linspace(0.0, np.pi, MARGIN_GRID)
    G, smin = _resolvent_gain(Acl, B, K, grid)
    g1 = lambda t: _resolvent_gain(Acl, B, K, np.array([t]))
    t_r, neg_r = _refine_max(lambda t: -g1(t)[1][0], grid, -smin)
    case["stability_radius"] = {"value": -neg_r, "frequency": t_r / Ts}
    loops = []
    for i in range(m):
        gi = G[:, i, i]
        f = lambda t: abs(g1(t)[0][0, i, i] + 0.5)
        t_p, peak = _refine_max(f, grid, np.abs(gi + 0.5))
        t_s, speak = _refine_max(lambda t: abs(g1(t)[0][0, i, i] + 1.0), grid, np.abs(gi + 1.0))
        Lf = lambda t: complex(-g1(t)[0][0, i, i] / (g1(t)[0][0, i, i] + 1.0))
        with np.errstate(all="ignore"):
            Lvals = -gi / (gi + 1.0)
        entry = {"numpy": {**_disk(1 / peak), "frequency": t_p / Ts, "modulus_margin": 1 / speak,
                           **_numpy_crossings(Lf, grid, Lvals, Ts)}}
        Ai = Acl - np.outer(B[:, i], K[i])
        Li = control.ss(Ai, B[:, [i]], -K[[i]], 0, Ts)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            entry["python_control"] = _pc_margins(Li, Ts)
            om = np.sort(np.r_[np.linspace(1e-6, np.pi / Ts, 20001), t_p / Ts])
            dm, dgm, dpm = control.disk_margins(Li, om, skew=0.0)
        entry["python_control"].update({"disk_alpha": float(dm), "disk_gain_margin_db": float(dgm),
                                         "disk_phase_margin_deg": float(dpm)})
        loops.append(entry)
    case["loops"] = loops
    if m > 1:
        top = np.linalg.norm(G + 0.5 * np.eye(m)[None], 2, axis=(1, 2))
        coarse = np.linspace(0.0, np.pi, 4001)
        coarse = np.sort(np.r_[coarse, grid[np.argsort(-top)[:50]]])
        mu = lambda t: _mu_upper(g1(t)[0][0] + 0.5 * np.eye(m))
        vals = np.array([mu(t) for t in coarse])
        t_m, peak = _refine_max(mu, coarse, vals, top=4)
        case["simultaneous"] = {**_disk(1 / peak), "frequency": t_m / Ts, "unstructured_alpha": float(1 / np.max(top))}
    return case


def _lqr_gain(A, B, Q, R):
    """scipy's stabilizing DARE solution and the LQR gain in ngdctl's sign, u = K x."""
    P = sla.solve_discrete_are(A, B, Q, R)
    return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def make_margins(outdir):
    here = os.path.dirname(os.path.abspath(__file__))
    qube = load_plant_toml(os.path.join(here, "..", "plants", "qube_servo2.toml"))
    A, B, Ts = qube["A"], qube["B"], qube["Ts"]
    with open(os.path.join(here, "..", "tests", "fixtures", "ngd_qube.json")) as fh:
        ngd = [c for c in json.load(fh)["cases"] if c["alpha"] == 0.018 and c.get("K")][0]
    cases = [
        margins_case("qube_lqr_q1_r1", A, B, _lqr_gain(A, B, np.eye(4), np.eye(1)), Ts,
                     "bundled plant, LQR Q = I, R = 1 (scipy solve_discrete_are, u = K x)"),
        margins_case("qube_ngd_alpha_0.018", A, B, np.array(ngd["K"]), Ts,
                     "bundled plant, NGD alpha = 0.018, lambda = 0.99: K of ngd_qube.json (CVXPY/Clarabel)"),
        margins_case("qube_ngd_alpha_0.1", A, B, np.array([[3.27, -85.21, 4.49, -7.09]]), Ts,
                     "bundled plant, issue 29's NGD alpha = 0.1 gain as printed (2 decimals)"),
        margins_case("qube_ngd_ipm", A, B, np.array([[13.95, -143.38, 9.25, -12.47]]), Ts,
                     "bundled plant, issue 29's NGD alpha = 0.018 --solver ipm gain as printed (2 decimals)"),
    ]
    # A lightly damped closed loop: poles 0.99999 e^{+-0.7j}, a resonance 1e-5 rad wide that a
    # 1024-point uniform grid (spacing 3e-3) misses (the 1e6-point grid has spacing 3e-6).
    rho, phi = 0.99999, 0.7
    Al = np.array([[0.0, 1.0], [-0.5, 1.2]])
    Bl = np.array([[0.0], [1.0]])
    Kl = np.array([[0.5 - rho ** 2, 2 * rho * np.cos(phi) - 1.2]])
    cases.append(margins_case("lightly_damped", Al, Bl, Kl, 0.01,
                              "companion plant, K placing the closed-loop poles at 0.99999 e^{+-0.7j}"))
    rng = np.random.default_rng(SEED + 29)
    for name, n, m in [("random_n3_m1", 3, 1), ("random_n4_m2", 4, 2), ("random_n5_m3", 5, 3)]:
        Ar = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
        Br = rng.standard_normal((n, m))
        Kr = _lqr_gain(Ar, Br, np.eye(n), np.eye(m))
        cases.append(margins_case(name, Ar, Br, Kr, 0.05,
                                  f"random plant A = randn/sqrt(n)*1.2, B = randn, LQR Q = I, R = I"))
    As = np.diag([0.5, -0.3, 0.2])
    Bs = rng.standard_normal((3, 1))
    cases.append(margins_case("stable_small_gain", As, Bs, 0.01 * rng.standard_normal((1, 3)), 0.1,
                              "stable open loop, tiny gain: |L| < 1 everywhere, no gain crossover"))
    cases.append(margins_case("unstable_closed_loop", A, B, np.zeros((1, 4)), Ts,
                              "bundled plant with K = 0: the closed loop is unstable, no margins"))
    gen = generator_info(
        "Stability margins of u = K x broken at the plant input (issue 29): L(z) = -K (zI - A)^-1 B, loop i "
        "broken with the others closed L_i = -k_i (zI - A_i)^-1 b_i, A_i = A + BK - b_i k_i. python_control: "
        "stability_margins(ss(A_i, b_i, -k_i, 0, Ts), returnall=True, method='poly') reduced as in _pc_margins, "
        "and disk_margins(L_i, omega, skew=0) on 20001 frequencies plus the NumPy peak. numpy: a "
        f"{MARGIN_GRID}-point grid on theta = omega Ts in [0, pi], local extrema refined by scipy's bounded "
        "Brent (xatol 1e-14), crossings by brentq; disk alpha = 1/max|S_ii - 1/2|, S = I + K (zI - Acl)^-1 B; "
        "(Brent in the offset from the grid point, to ~1e-14 rad); simultaneous (m > 1): 1/max over omega of inf_D sigma_max(D (S - I/2) D^-1) by scipy (python-control "
        "needs slycot for it, absent here); stability radius min sigma_min(zI - Acl).", SEED + 29)
    write_json(os.path.join(outdir, "margins.json"), {"generator": gen, "cases": cases})
    return cases


def print_margins(cases):
    for c in cases:
        if not c["closed_loop_stable"]:
            print(f"  {c['name']:<22} unstable closed loop (rho = {c['spectral_radius']:.4f})")
            continue
        for i, l in enumerate(c["loops"]):
            p, q = l["python_control"], l["numpy"]
            print(f"  {c['name']:<22} loop {i}: disk {q['alpha']:.6f} (pc {p['disk_alpha']:.6f}) "
                  f"GM [{q['gain_margin_lower']}, {q['gain_margin_upper']}] (pc [{p['gain_margin_lower']}, "
                  f"{p['gain_margin_upper']}]) PM {q['phase_margin_deg']} (pc {p['phase_margin_deg']}) "
                  f"delay {q['delay_margin_samples']} sm {q['modulus_margin']:.6f} (pc {p['modulus_margin']:.6f})")
        if "simultaneous" in c:
            print(f"  {c['name']:<22} all inputs: disk {c['simultaneous']['alpha']:.6f} "
                  f"(unstructured {c['simultaneous']['unstructured_alpha']:.6f})")
        print(f"  {c['name']:<22} stability radius {c['stability_radius']['value']:.9f}")


# --------------------------------------------------------------------------
# Kalman: the steady-state Kalman filter (issue 30.2), python-control dlqe and SciPy
# --------------------------------------------------------------------------
def load_measurement_toml(path):
    """C (p x n) and V (p x p; a number s = s I) of a plant file, for the kalman fixture."""
    import tomllib
    with open(path, "rb") as fh:
        t = tomllib.load(fh)
    C = np.array(t["C"], dtype=float)
    v = t["V"]
    V = float(v) * np.eye(C.shape[0]) if isinstance(v, (int, float)) else np.array(v, dtype=float)
    return C, sym(V)


def kalman_case(name, A, W, C, V, description):
    """One filter: python-control's dlqe(A, I, C, W, V) (L predictor gain, P, E) and SciPy's
    solve_discrete_are(A^T, C^T, W, V), from which M = P C^T S^-1, L = A M, Z = P - M C P."""
    n, p = A.shape[0], C.shape[0]
    case = {"name": name, "description": description, "A": mat(A), "W": mat(W), "C": mat(C), "V": mat(V)}
    obs = np.linalg.matrix_rank(np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)]))
    case["observable"] = bool(obs == n)
    bad = [z for z in np.linalg.eigvals(A) if abs(z) >= 1 - 1e-9
           and np.linalg.svd(np.vstack([A - z * np.eye(n), C]), compute_uv=False)[-1] <= 1e-9]
    case["detectable"] = not bad
    if bad:
        case["undetectable_mode"] = {"re": float(bad[0].real), "im": float(bad[0].imag)}
        try:
            control.dlqe(A, np.eye(n), C, W, V)
            case["python_control"] = "returned a result"
        except Exception as e:  # noqa: BLE001 - record what python-control does
            case["python_control"] = f"raised {type(e).__name__}: {str(e).splitlines()[0]}"
        return case
    Lpc, Ppc, Epc = control.dlqe(A, np.eye(n), C, W, V)
    P = sym(scipy.linalg.solve_discrete_are(A.T, C.T, W, V))
    S = C @ P @ C.T + V
    M = np.linalg.solve(S, C @ P).T
    L = A @ M
    Z = sym(P - M @ C @ P)
    res = A @ P @ A.T - A @ P @ C.T @ np.linalg.solve(S, C @ P @ A.T) + W - P
    rel = lambda x, y: float(np.linalg.norm(x - y) / np.linalg.norm(y))
    case.update({
        "L_python_control": mat(Lpc), "P_python_control": mat(sym(Ppc)), "E_python_control": eig_json(Epc),
        "P_scipy": mat(P), "M_scipy": mat(M), "L_scipy": mat(L), "Z_scipy": mat(Z), "S_scipy": mat(sym(S)),
        "poles_scipy": eig_json(np.linalg.eigvals(A - L @ C)),
        "residual_scipy": float(np.linalg.norm(res) / np.linalg.norm(P)),
        "rel_diff_L_python_control_vs_scipy": rel(Lpc, L),
        "rel_diff_P_python_control_vs_scipy": rel(Ppc, P),
    })
    return case


def make_kalman(outdir):
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "plants", "qube_servo2.toml")
    qube = load_plant_toml(path)
    C, V = load_measurement_toml(path)
    cases = [kalman_case("qube_servo2", qube["A"], qube["W"], C, V,
                         "bundled plant with its encoder outputs (theta, delta) and V = (2 pi/2048)^2/12 I")]
    rng = np.random.default_rng(SEED + 31)
    for name, n, p, scale in [("random_n3_p1", 3, 1, 1.1), ("random_n4_p2", 4, 2, 1.3),
                              ("random_n5_p3", 5, 3, 1.0), ("random_n6_p2", 6, 2, 1.2)]:
        A = rng.standard_normal((n, n)) / np.sqrt(n) * scale
        C = rng.standard_normal((p, n))
        G = rng.standard_normal((n, n))
        W = sym(G @ G.T / n + 0.1 * np.eye(n))
        H = rng.standard_normal((p, p))
        V = sym(H @ H.T / p + 0.05 * np.eye(p))
        cases.append(kalman_case(name, A, W, C, V, f"random: A = randn/sqrt(n)*{scale}, C = randn, "
                                 "W = GG^T/n + 0.1 I, V = HH^T/p + 0.05 I"))
    # Detectable, not observable: the stable mode 0.5 is invisible to y.
    A = np.array([[1.2, 0.3, 0.0], [0.0, 0.9, 0.0], [0.0, 0.0, 0.5]])
    cases.append(kalman_case("unobservable_stable", A, np.eye(3), np.array([[1.0, 0.0, 0.0]]), np.array([[0.1]]),
                             "the stable mode 0.5 is unobservable (detectable, not observable)"))
    # Not detectable: the unstable mode 1.1 is invisible to y.
    A = np.array([[0.8, 0.0, 0.0], [0.2, 1.1, 0.0], [0.0, 0.0, 0.3]])
    cases.append(kalman_case("undetectable_unstable", A, np.eye(3), np.array([[1.0, 0.0, 1.0]]),
                             np.array([[0.1]]), "the unstable mode 1.1 is unobservable: must be refused"))
    gen = generator_info(
        "Steady-state Kalman filter of x+ = A x + w, y = C x + v (W, V): python-control dlqe(A, I, C, W, V) "
        "(its L is the predictor gain A P C^T S^-1, S = C P C^T + V; E = eig(A - L C)) and scipy "
        "solve_discrete_are(A^T, C^T, W, V) for P; from scipy's P: M = P C^T S^-1 (current estimator), "
        "L = A M, Z = P - M C P. Detectability by PBH (sigma_min([A - zI; C]) <= 1e-9 at |z| >= 1 - 1e-9).",
        SEED + 31)
    write_json(os.path.join(outdir, "kalman.json"), {"generator": gen, "cases": cases})
    return cases


def print_kalman(cases):
    for c in cases:
        if not c["detectable"]:
            print(f"  {c['name']:<22} not detectable at {c['undetectable_mode']}; python-control {c['python_control']}")
            continue
        print(f"  {c['name']:<22} res={c['residual_scipy']:.1e} dL(pc vs scipy)={c['rel_diff_L_python_control_vs_scipy']:.1e} "
              f"dP={c['rel_diff_P_python_control_vs_scipy']:.1e} observable={c['observable']}")


def controller_recursion(A, B, C, D, K, Ki, Nbar, L, M, Ts, tracked, form, u_max, Y, R):
    """The controller's defining equations run sample by sample (not its realisation): the
    estimator (current form x_c = x_m + M (y - C x_m), x_m+ = A x_c + B sat(u); predictor
    x_m+ = A x_m + B sat(u) + L (y - C x_m - D sat(u))), the integrators xi+ = xi + Ts (r - y_t)
    and u = K x_hat + Ki xi + Nbar r (u = K x convention), from x_m = 0, xi = 0."""
    n = A.shape[0]
    xm = np.zeros(n)
    xi = np.zeros(len(tracked)) if Ki is not None else np.zeros(0)
    U, US = [], []
    for y, r in zip(Y, R):
        xhat = xm + M @ (y - C @ xm) if form == "current" else xm
        u = K @ xhat
        if Ki is not None:
            u = u + Ki @ xi
        if Nbar is not None:
            u = u + Nbar @ r
        us = np.clip(u, -u_max, u_max)
        if form == "current":
            xm = A @ xhat + B @ us
        else:
            xm = A @ xm + B @ us + L @ (y - C @ xm - D @ us)
        if Ki is not None:
            xi = xi + Ts * (r - y[tracked])
        U.append(u)
        US.append(us)
    return np.array(U), np.array(US)


def make_controller(outdir):
    import control
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "plants", "qube_servo2.toml")
    qube = load_plant_toml(path)
    A, B, W = qube["A"], qube["B"], qube["W"]
    C, V = load_measurement_toml(path)
    n, m = B.shape
    p = C.shape[0]
    Ts = 0.01
    rng = np.random.default_rng(SEED + 37)
    K_lqr, _, _ = control.dlqr(A, B, np.eye(n), np.eye(m))
    K = -np.asarray(K_lqr)  # u = K x
    # Integral action on theta (MATLAB lqi): z = [x; xi], xi+ = xi + Ts (r - theta).
    Ct = C[[0], :]
    Aa = np.block([[A, np.zeros((n, 1))], [-Ts * Ct, np.eye(1)]])
    Ba = np.vstack([B, np.zeros((1, m))])
    Kz_lqr, _, _ = control.dlqr(Aa, Ba, np.diag([1.0, 1.0, 0.1, 0.1, 10.0]), np.eye(m))
    Kz = -np.asarray(Kz_lqr)
    Kx_i, Ki = Kz[:, :n], Kz[:, n:]
    cases = []
    for name, form, Dm, gain, integral, ff, u_max in [
        ("lqr_current_feedforward", "current", np.zeros((p, m)), K, None, True, np.inf),
        ("lqr_predictor_feedforward_saturated", "predictor", np.zeros((p, m)), K, None, True, 0.5),
        ("lqi_current_integral_saturated", "current", np.zeros((p, m)), Kx_i, Ki, False, 0.5),
        ("lqi_predictor_integral_D", "predictor", np.array([[0.05], [0.0]]), Kx_i, Ki, False, np.inf),
    ]:
        L, P, E = control.dlqe(A, np.eye(n), C, W, V)
        L = np.asarray(L)
        S = C @ P @ C.T + V
        M = np.linalg.solve(S, C @ P).T
        tracked = [0]
        Nbar = None
        if ff:
            dc = C @ np.linalg.solve(np.eye(n) - A - B @ gain, B) + Dm
            Nbar = np.linalg.inv(dc[tracked, :])
        steps = 60
        Y = rng.standard_normal((steps, p)) * 0.05
        R = rng.standard_normal((steps, 1)) * 0.3
        U, US = controller_recursion(A, B, C, Dm, gain, integral, Nbar, L, M, Ts, tracked, form, u_max, Y, R)
        # Separation principle: the designed state-feedback loop and the estimator.
        if integral is None:
            sf = np.linalg.eigvals(A + B @ gain)
        else:
            Dt = Dm[tracked, :]
            sf = np.linalg.eigvals(np.block([[A + B @ gain, B @ integral],
                                             [-Ts * (Ct + Dt @ gain), np.eye(1) - Ts * Dt @ integral]]))
        est = np.asarray(E)
        poles = np.concatenate([sf, est])
        cases.append({
            "name": name, "form": form, "D": mat(Dm), "K_x": mat(gain),
            "K_i": None if integral is None else mat(integral),
            "N_bar": None if Nbar is None else mat(Nbar), "tracked": tracked,
            "u_max": None if not np.isfinite(u_max) else float(u_max),
            "L_python_control": mat(L), "M": mat(M),
            "Y": mat(Y), "R": mat(R), "u_commanded": mat(U), "u_applied": mat(US),
            "saturated_samples": int(np.sum(np.abs(U) > u_max)),
            "separation_poles": eig_json(poles),
        })
    gen = generator_info(
        "The whole controller on the bundled QUBE plant (A, B, W, C, V from plants/qube_servo2.toml): gains by "
        "python-control dlqr (u = K x: K = -K_dlqr), the integral action on theta by dlqr on MATLAB lqi's augmented "
        "plant [[A, 0], [-Ts C_t, 1]], [[B], [0]] with Q = diag(1, 1, 0.1, 0.1, 10), R = 1; the Kalman gains by "
        "python-control dlqe(A, I, C, W, V) (L) and M = P C^T (C P C^T + V)^-1; N_bar = [C_t (I - A - B K)^-1 B + D_t]^-1. "
        "u_commanded/u_applied: the defining equations run sample by sample (controller_recursion) on seeded "
        "random y (sd 0.05) and r (sd 0.3), from zero state; separation_poles: eig of the state-feedback loop, then "
        "dlqe's E.", SEED + 37)
    write_json(os.path.join(outdir, "controller.json"), {"generator": gen, "cases": cases})
    return cases


def print_controller(cases):
    for c in cases:
        print(f"  {c['name']:<38} saturated samples {c['saturated_samples']}")
def toml_matrix_text(M):
    return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in np.atleast_2d(M)) + "]"


def tracking_plant_toml(name, Ts, A, B, W, C, D, V):
    """A plant file for the Rust tests (numbers as shortest round-trip reprs)."""
    return (f"name = '{name}'\nsample_time = {Ts!r}\nA = {toml_matrix_text(A)}\nB = {toml_matrix_text(B)}\n"
            f"W = {toml_matrix_text(W)}\nC = {toml_matrix_text(C)}\nD = {toml_matrix_text(D)}\n"
            f"V = {toml_matrix_text(V)}\n")


def tracking_case(name, description, Ts, A, B, W, C, D, V, rows, Q, R, Qi, feedforward_rows):
    """Integral action on rows `rows` of C (0-based) in ngdctl's convention (MATLAB lqi's
    forward Euler): xi+ = xi + Ts (r - C_t x - D_t u); A_z = [[A, 0], [-Ts C_t, I]],
    B_z = [[B], [-Ts D_t]], W_z = blkdiag(W, Ts^2 V_tt); the LQR gain of u = K_z z for
    Q_z = blkdiag(Q, Qi), R by scipy's DARE on that NumPy-built plant, and (D_t = 0) by
    python-control dlqr(A, B, blkdiag(Q, Ts^2 Qi), R, integral_action=C_t), whose integrator
    is z+ = z + C_t x = -xi/Ts: K_x = -K_pc[:, :n], K_i = K_pc[:, n:] / Ts. The feedforward
    N_bar = inv((C_f + D_f K) inv(I - A - B K) B + D_f) of the plain LQR gain K (Q, R) on rows
    `feedforward_rows`, in NumPy."""
    import control
    from scipy.linalg import solve_discrete_are
    n, m = B.shape
    Ct, Dt = C[rows, :], D[rows, :]
    pt = len(rows)
    Az = np.block([[A, np.zeros((n, pt))], [-Ts * Ct, np.eye(pt)]])
    Bz = np.vstack([B, -Ts * Dt])
    Vtt = V[np.ix_(rows, rows)]
    Wz = np.block([[W, np.zeros((n, pt))], [np.zeros((pt, n)), Ts ** 2 * Vtt]])
    Qz = np.block([[Q, np.zeros((n, pt))], [np.zeros((pt, n)), Qi]])
    P = solve_discrete_are(Az, Bz, Qz, R)
    Kz = -np.linalg.solve(R + Bz.T @ P @ Bz, Bz.T @ P @ Az)
    case = {"name": name, "description": description, "sample_time": Ts,
            "toml": tracking_plant_toml(name, Ts, A, B, W, C, D, V),
            "rows": [int(r) for r in rows], "Q": mat(Q), "R": mat(R), "Qi": mat(Qi),
            "A_z": mat(Az), "B_z": mat(Bz), "W_z": mat(Wz),
            "K_z_scipy": mat(Kz), "K_x_scipy": mat(Kz[:, :n]), "K_i_scipy": mat(Kz[:, n:]),
            "closed_loop_radius": float(spectral_radius(Az + Bz @ Kz))}
    if not np.any(Dt):
        Kpc, _, _ = control.dlqr(A, B, Qz * np.block([[np.ones((n, n)), np.ones((n, pt))],
                                                      [np.ones((pt, n)), Ts ** 2 * np.ones((pt, pt))]]),
                                 R, integral_action=Ct)
        Kpc = np.asarray(Kpc)
        case["K_x_python_control"] = mat(-Kpc[:, :n])
        case["K_i_python_control"] = mat(Kpc[:, n:] / Ts)
        case["rel_diff_python_control_vs_scipy"] = float(
            np.linalg.norm(np.hstack([-Kpc[:, :n], Kpc[:, n:] / Ts]) - Kz) / np.linalg.norm(Kz))
    Kp, _, _ = control.dlqr(A, B, Q, R)
    K = -np.asarray(Kp)
    Cf, Df = C[feedforward_rows, :], D[feedforward_rows, :]
    dc = (Cf + Df @ K) @ np.linalg.solve(np.eye(n) - A - B @ K, B) + Df
    case["feedforward_rows"] = [int(r) for r in feedforward_rows]
    case["K_lqr"] = mat(K)
    case["N_bar"] = mat(np.linalg.inv(dc))
    return case


def make_tracking(outdir):
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "plants", "qube_servo2.toml")
    qube = load_plant_toml(path)
    C, V = load_measurement_toml(path)
    A, B, W = qube["A"], qube["B"], qube["W"]
    cases = [tracking_case("qube_servo2_theta", "bundled plant, tracking theta (row 1 of C), Q = I, R = 1, Qi = 100",
                           0.01, A, B, W, C, np.zeros((2, 1)), V, [0], np.eye(4), np.eye(1), 100 * np.eye(1), [0])]
    rng = np.random.default_rng(SEED + 41)
    n, m, p = 4, 2, 3
    A = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
    B = rng.standard_normal((n, m))
    G = rng.standard_normal((n, n))
    W = sym(G @ G.T / n + 0.1 * np.eye(n))
    C = rng.standard_normal((p, n))
    H = rng.standard_normal((p, p))
    V = sym(H @ H.T / p + 0.05 * np.eye(p))
    Q = sym(np.diag(rng.uniform(0.5, 2.0, n)))
    cases.append(tracking_case("random_n4_m2_p3", "random: A = randn/sqrt(n)*1.2, B, C = randn, D = 0; "
                               "tracking rows 3, 1 of C; Q = diag(U(0.5, 2)), R = diag(1, 2), Qi = diag(4, 9)",
                               0.05, A, B, W, C, np.zeros((p, m)), V, [2, 0], Q, np.diag([1.0, 2.0]),
                               np.diag([4.0, 9.0]), [2, 0]))
    D = rng.standard_normal((p, m)) * 0.3
    cases.append(tracking_case("random_n4_m2_p3_feedthrough", "the same plant with D = 0.3 randn (scipy only: "
                               "python-control's integral_action has no D); tracking rows 2, 3",
                               0.05, A, B, W, C, D, V, [1, 2], Q, np.diag([1.0, 2.0]), np.diag([4.0, 9.0]), [1, 2]))
    gen = generator_info(
        "Set-point tracking: ngdctl's augmented plant (MATLAB lqi's forward Euler, xi+ = xi + Ts (r - y_t)) "
        "built in NumPy, its LQR gain by scipy solve_discrete_are and (D = 0) by python-control "
        "dlqr(..., integral_action=C_t) mapped by xi = -Ts z (Q_pc = blkdiag(Q, Ts^2 Qi), K_x = -K_pc_x, "
        "K_i = K_pc_z / Ts); the feedforward N_bar = inv((C_t + D_t K) inv(I - A - BK) B + D_t) of the LQR gain "
        "(u = K x) in NumPy.", SEED + 41)
    write_json(os.path.join(outdir, "tracking.json"), {"generator": gen, "cases": cases})
    return cases


def print_tracking(cases):
    for c in cases:
        d = c.get("rel_diff_python_control_vs_scipy")
        print(f"  {c['name']:<30} rho={c['closed_loop_radius']:.6f} python-control vs scipy: "
              f"{'-' if d is None else f'{d:.1e}'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--outdir", default=os.path.join(here, "..", "tests", "fixtures"))
    ap.add_argument("--only", choices=["random_plants", "darex", "limits", "objectives", "dare_indefinite", "margins",
                                       "kalman", "tracking", "robust", "controller"],
                    help="write only this fixture (random_plants.json, darex.json, limits.json, "
                         "objectives.json, dare_indefinite.json, margins.json, kalman.json, robust_design.json "
                         "or controller.json)")
    args = ap.parse_args()
    outdir = os.path.normpath(args.outdir)
    os.makedirs(outdir, exist_ok=True)
    if args.only == "random_plants":
        plants = make_random_plants(outdir)
        for c in plants:
            print(f"  {c['name']:<22} cvxpy={c['cvxpy_status']}")
        return 0
    if args.only == "darex":
        for c in make_darex(outdir, np.random.default_rng(SEED + 5)):
            print(f"  {c['name']:<34} res={c['residual_scipy']:.2e} "
                  f"abs={c.get('abs_residual_scipy', float('nan')):.1e}/{c.get('scipy_test_tolerance', float('nan')):.1e} "
                  f"dP_newton={c['p_rel_change_under_newton']:.1e} res_newton={c['residual_after_newton']:.1e}")
        return 0
    if args.only == "dare_indefinite":
        for c in make_dare_indefinite(outdir, np.random.default_rng(SEED + 7)):
            print(f"  {c['name']:<30} expect={c['expect']:<10} dist={c['pencil_min_distance_to_circle']:.1e} "
                  f"minJ={c['joint_min_eig']:.2f} scipy={'ok' if c.get('P_scipy') else c.get('scipy_failure', '-')}")
        return 0
    if args.only == "limits":
        for c in make_limits(outdir):
            print(f"  {c['name']:<26} min lambda in [{c['lambda_lo']:.6f}, {c['lambda_hi']:.6f}] "
                  f"infeasible at {c.get('lambda_infeasible')} ({c['lambdas_tried']} lambdas) "
                  f"peak u={c.get('peak_inputs', ['-'])} rho={c.get('spectral_radius', float('nan')):.6f}")
        return 0

    if args.only == "objectives":
        print_objectives(make_objectives(outdir))
        return 0
    if args.only == "margins":
        print_margins(make_margins(outdir))
        return 0
    if args.only == "kalman":
        print_kalman(make_kalman(outdir))
        return 0
    if args.only == "controller":
        print_controller(make_controller(outdir))
    if args.only == "tracking":
        print_tracking(make_tracking(outdir))
        return 0
    if args.only == "robust":
        for c in make_robust(outdir):
            print(f"  {c['name']:<16} {c['status']:<10} K={c.get('K')} "
                  f"vertex={c.get('vertex_min_eigs', c.get('constraint_min_eigs', {}))}")
        return 0

    ngd = make_ngd(outdir)
    dare = make_dare(outdir, np.random.default_rng(SEED + 2))
    dly = make_dlyap(outdir, np.random.default_rng(SEED + 3))
    c2d = make_c2d(outdir, np.random.default_rng(SEED + 4))
    make_darex(outdir, np.random.default_rng(SEED + 5))
    make_limits(outdir)
    print_objectives(make_objectives(outdir))
    make_dare_indefinite(outdir, np.random.default_rng(SEED + 7))
    print_margins(make_margins(outdir))
    print_kalman(make_kalman(outdir))
    print_controller(make_controller(outdir))
    print_tracking(make_tracking(outdir))
    make_robust(outdir)

    print(f"wrote fixtures to {outdir}")
    print("NGD (Theorem 1, QUBE, lambda=0.99, sqrt(lambda)=%.6f):" % np.sqrt(0.99))
    for c in ngd:
        if "Y" not in c:
            print(f"  alpha={c['alpha']:<6} {c['objective']:<16} status={c['status']}")
            continue
        lm = c["lmi_min_eig"]
        print(f"  alpha={c['alpha']:<6} {c['objective']:<16} status={c['status']:<8} "
              f"rho(Acl)={c['spectral_radius']:.6f}  alpha*rho(SigmaP)={c['alpha_rho_sigma_p']:.6f}  "
              f"min LMI eigs=({lm['stability']:.2e}, {lm['covariance']:.2e}, {lm['m_block']:.2e})  "
              f"eq.res={c['equality_residual']:.1e}")
    print("DARE:")
    for c in dare:
        print(f"  {c['name']:<22} res_scipy={c['residual_scipy']:.2e} "
              f"res_control={c['residual_python_control']:.2e} res_sda={c['residual_sda']:.2e} "
              f"dK={c['rel_diff_K_python_vs_scipy']:.1e} dP={c['rel_diff_P_python_vs_scipy']:.1e} "
              f"dP_sda={c['rel_diff_P_sda_vs_scipy']:.1e} rho_cl={c['closed_loop_spectral_radius']:.4f}"
              + ("  ** DISAGREE **" if c["scipy_python_control_disagree"] else ""))
    print("DLYAP:")
    for c in dly:
        print(f"  {c['name']:<28} rho={c['spectral_radius']:.6f} rel_res={c['rel_residual']:.2e}")
    print("C2D:")
    for c in c2d:
        print(f"  {c['name']:<18} max|Wd_vanloan - Wd_quad|={c['max_abs_diff']:.2e} "
              f"(rel {c['max_rel_diff']:.2e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
