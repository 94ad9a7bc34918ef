"""Reference optima of the design-objective programs for tests/objectives.rs, from CVXPY + Clarabel.

Writes tests/support/objectives_reference.json next to this file.  Deterministic: no random
numbers, the plants are read from the repository (plants/qube_servo2.toml, the bundled plant,
and bench/problems/ngd_random_n8.toml), and Clarabel runs with tightened tolerances
(tol_gap_abs = tol_gap_rel = tol_feas = 1e-10) so that the reference is well inside the test's
1e-6 (objective) and 1e-5 (K) margins.  Run from anywhere:

    /work/venv/bin/python crates/ngd-ipm/tests/support/objectives_reference.py

The programs are exactly those of the objectives spec (the same as ngd_ipm::Objective):
Z = AY + BF symmetric, (L1) [[lam Y, Z], [Z, Y]] >= 0, (LW) (Y - Z)/(2 alpha) - (1 + 1e-6) W >= 0,
limits (X0) [[1, x0'], [x0, Y]] >= 0 and (U) [[u_i^2, f_i], [f_i', Y]] >= 0 when a limit is
finite, then
  cost:   (C) [[Y - W, Z], [Z, Y]] >= 0, (X) [[X, F], [F', Y]] >= 0, min tr(QY) + 2 tr(NF) + tr(RX);
  effort: (X0) always, (G) [[g, f_i/s_i], [f_i'/s_i, Y]] >= 0 (s_i = u_i if finite, else 1), min g.
"""
import json
import os
import tomllib

import cvxpy as cp
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..", "..", "..")
DELTA = 1e-6
TOL = dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, max_iter=500)


def load(path):
    with open(os.path.join(ROOT, path), "rb") as fh:
        t = tomllib.load(fh)
    a, b = np.array(t["A"], float), np.array(t["B"], float)
    w = t["W"]
    w = np.eye(a.shape[0]) * w if np.isscalar(w) else np.array(w, float)
    return a, b, w


def common(a, b, w, alpha, lam):
    n, m = b.shape
    y = cp.Variable((n, n), symmetric=True)
    f = cp.Variable((m, n))
    h = a @ y + b @ f
    z = (h + h.T) / 2
    sigma = (y - z) / (2 * alpha)
    cons = [h - h.T == 0, cp.bmat([[lam * y, z], [z, y]]) >> 0, sigma - (1 + DELTA) * w >> 0]
    return y, f, z, cons


def bordered(corner, row, y):
    return cp.bmat([[corner, row], [row.T, y]]) >> 0


def cost(a, b, w, alpha, lam, q, r, nn):
    n, m = b.shape
    y, f, z, cons = common(a, b, w, alpha, lam)
    x = cp.Variable((m, m), symmetric=True)
    cons += [cp.bmat([[y - w, z], [z, y]]) >> 0, cp.bmat([[x, f], [f.T, y]]) >> 0]
    obj = cp.trace(q @ y) + 2 * cp.trace(nn @ f) + cp.trace(r @ x)
    return cp.Problem(cp.Minimize(obj), cons), y, f


def effort(a, b, w, alpha, lam, x0, u_max):
    n, m = b.shape
    y, f, z, cons = common(a, b, w, alpha, lam)
    g = cp.Variable((1, 1))
    cons.append(bordered(np.ones((1, 1)), x0.reshape(1, n), y))
    for i in range(m):
        s = u_max[i] if np.isfinite(u_max[i]) else 1.0
        if np.isfinite(u_max[i]):
            cons.append(bordered(np.array([[u_max[i] ** 2]]), f[i : i + 1, :], y))
        cons.append(bordered(g, f[i : i + 1, :] / s, y))
    return cp.Problem(cp.Minimize(g[0, 0]), cons), y, f


def solve(prob_yf, **tol):
    prob, y, f = prob_yf
    prob.solve(solver=cp.CLARABEL, **tol)
    return prob.status, prob.value, f.value @ np.linalg.inv(y.value), y.value


def run(name, plant, kind, alpha, lam, build, **data):
    status, value, k, y = solve(build(), **TOL)
    # The same program at Clarabel's default tolerances (1e-8): how far K moves between the
    # two is a measure of how flat the optimum is in K (see README.md, "Objectives").
    status8, value8, k8, _ = solve(build())
    a, b, w = plant[1]
    case = dict(name=name, plant=plant[0], objective=kind, alpha=alpha, lam=lam,
                A=a.tolist(), B=b.tolist(), W=w.tolist(), status=status,
                objective_value=value, K=k.tolist(), Y_eigenvalues=np.linalg.eigvalsh(y).tolist(),
                default_tolerances=dict(status=status8, objective_value=value8, K=k8.tolist()))
    case.update({key: (v.tolist() if isinstance(v, np.ndarray) else v) for key, v in data.items()})
    print(f"{name}: {status}, objective {value:.12g}, K {k.round(6).tolist()}; at 1e-8: {value8:.12g}, "
          f"K moved {np.linalg.norm(k8 - k) / np.linalg.norm(k):.1e}")
    return case


def main():
    qube = ("bundled", load("plants/qube_servo2.toml"))
    n8 = ("bench/problems/ngd_random_n8.toml", load("bench/problems/ngd_random_n8.toml"))
    cases = []
    a, b, w = a0, b0, w0 = qube[1]
    q, r, nn = np.eye(4), np.eye(1), np.zeros((4, 1))
    cases.append(run("cost_qube", qube, "cost", 0.018, 0.99, lambda: cost(a, b, w, 0.018, 0.99, q, r, nn), Q=q, R=r, N=nn))
    # Non-identity weights with a cross term ([[Q, N], [N', R]] is positive definite).
    q2, r2, n2 = np.diag([10.0, 1.0, 0.1, 0.1]), np.array([[0.5]]), np.array([[0.1], [0.0], [0.0], [0.05]])
    assert np.linalg.eigvalsh(np.block([[q2, n2], [n2.T, r2]])).min() > 0
    cases.append(run("cost_qube_cross", qube, "cost", 0.018, 0.99, lambda: cost(a, b, w, 0.018, 0.99, q2, r2, n2), Q=q2, R=r2, N=n2))
    x0 = np.array([0.0, 0.1, 0.0, 0.0])
    for u in (np.inf, 10.0):
        name = "effort_qube" if np.isinf(u) else "effort_qube_u10"
        um = np.array([u])
        cases.append(run(name, qube, "effort", 0.018, 0.99, lambda: effort(a, b, w, 0.018, 0.99, x0, um),
                         x0=x0, input_limits=[None if np.isinf(u) else u]))
    a, b, w = n8[1]
    q, r, nn = np.eye(8), np.eye(2), np.zeros((8, 2))
    cases.append(run("cost_random_n8", n8, "cost", 0.01, 0.99, lambda: cost(a, b, w, 0.01, 0.99, q, r, nn), Q=q, R=r, N=nn))
    # The effort program has no minimiser on the bundled plant: with tr(Y) <= T added, the
    # optimum keeps decreasing as T grows (two eigenvalues of Y grow with T).
    study = []
    for t in (1e4, 1e5, 1e6):
        prob, y, f = effort(a0, b0, w0, 0.018, 0.99, x0, np.array([np.inf]))
        prob = cp.Problem(prob.objective, prob.constraints + [cp.trace(y) <= t])
        prob.solve(solver=cp.CLARABEL, **TOL)
        study.append(dict(trace_bound=t, status=prob.status, objective_value=prob.value,
                          Y_eigenvalues=np.linalg.eigvalsh(y.value).tolist()))
        print(f"effort with tr(Y) <= {t:g}: {prob.status}, {prob.value:.9g}")
    out = dict(effort_trace_bound_study=study, source="crates/ngd-ipm/tests/support/objectives_reference.py",
               solver=f"CVXPY {cp.__version__} + Clarabel", tolerances=TOL, delta=DELTA, cases=cases)
    with open(os.path.join(HERE, "objectives_reference.json"), "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
