"""ngdctl.dlqr and ngdctl.dare as drop-ins for python-control's: conventions, errors, and the
DAREs SciPy solves (indefinite weights, a generalized E, DAREX) against SciPy's values."""

import json
import pathlib

import control
import numpy as np
import pytest
import scipy.linalg as sla

import ngdctl

FIXTURES = pathlib.Path(__file__).resolve().parents[3] / "tests" / "fixtures"


def rel(x, ref):
    return np.abs(np.asarray(x) - ref).max() / np.abs(ref).max()


# ------------------------------------------------------------------ calling conventions
def test_scalars_are_one_by_one_like_python_control():
    for args in [(1, 1, 1, 1), (0.5, 2.0, 3.0, 0.1), (2, 1, 0, 1)]:
        K, S, E = ngdctl.dlqr(*args)
        Kc, Sc, Ec = control.dlqr(*args)
        assert K.shape == S.shape == (1, 1) and E.shape == (1,)
        assert K.dtype == S.dtype == np.float64 and E.dtype == Ec.dtype == np.complex128
        assert np.abs(K - Kc).max() < 1e-12 and rel(S, Sc) < 1e-12 and np.abs(E - Ec).max() < 1e-12


def test_one_d_inputs_are_rows_like_python_control():
    # np.array(x, ndmin=2): a 1-D B of length 2 is one state with two inputs.
    A, B, Q, R = 0.9, [1.0, 2.0], 1.0, [[1.0, 0.0], [0.0, 3.0]]
    K, S, E = ngdctl.dlqr(A, B, Q, R)
    Kc, Sc, Ec = control.dlqr(A, B, Q, R)
    assert K.shape == (2, 1) and rel(K, Kc) < 1e-12 and rel(S, Sc) < 1e-12


def same_spectrum(x, y, atol):
    """Each eigenvalue of x within atol of a distinct one of y (any order)."""
    y = list(np.asarray(y, complex))
    for z in np.asarray(x, complex):
        i = int(np.argmin([abs(z - w) for w in y]))
        if abs(z - y[i]) > atol:
            return False
        y.pop(i)
    return not y


def test_eigenvalues_are_complex_like_python_control():
    # python-control's dlqr and dare return scipy.linalg.eigvals / eig: always complex128.
    for A, B in [([[1.0, 0.0], [-1.0, 1.0]], [[1.0], [0.0]]), (np.diag([0.5, 2.0]), np.eye(2))]:
        A, B = np.array(A), np.array(B)
        R = np.eye(B.shape[1])
        _, _, E = ngdctl.dlqr(A, B, np.eye(2), R)
        _, _, Ec = control.dlqr(A, B, np.eye(2), R)
        assert E.dtype == Ec.dtype == np.complex128
        assert same_spectrum(E, Ec, 1e-12)
    _, L, _ = ngdctl.dare(np.diag([0.5, 2.0]), np.eye(2), np.eye(2), np.eye(2), None, 2 * np.eye(2))
    _, Lc, _ = control.dare(np.diag([0.5, 2.0]), np.eye(2), np.eye(2), np.eye(2), None, 2 * np.eye(2))
    assert L.dtype == Lc.dtype == np.complex128 and same_spectrum(L, Lc, 1e-12)


@pytest.mark.parametrize("dt", [0.1, True, None])
def test_statespace_timebases(dt):
    sys = control.ss([[1.1, 0.2], [0.0, 0.7]], [[0.0], [1.0]], np.eye(2), 0, dt)
    K, S, E = ngdctl.dlqr(sys, np.eye(2), 1.0)
    Kc, Sc, _ = control.dlqr(sys, np.eye(2), 1.0)
    assert rel(K, Kc) < 1e-10 and rel(S, Sc) < 1e-10
    # dlqr's gain is python-control's (u = -K x); lqr's default sign is the same.
    K2, S2, _ = ngdctl.lqr(sys, np.eye(2), 1.0)
    assert rel(K2, K) < 1e-12 and rel(S2, S) < 1e-12


def test_keyword_weights_and_cross_term():
    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((4, 4)) / 2, rng.standard_normal((4, 2))
    L = rng.standard_normal((6, 6))
    J = L @ L.T
    Q, N, R = J[:4, :4], J[:4, 4:], J[4:, 4:]
    K, S, E = ngdctl.dlqr(A, B, Q=Q, R=R, N=N)
    Kc, Sc, _ = control.dlqr(A, B, Q, R, N)
    assert rel(K, Kc) < 1e-9 and rel(S, Sc) < 1e-9
    X, Lx, G = ngdctl.dare(A, B, Q, R, N)
    assert rel(X, S) < 1e-12 and rel(G, K) < 1e-12


# ------------------------------------------------------------------ errors
def test_dimension_and_argument_errors():
    A, B = np.eye(2) * 0.5, np.ones((2, 1))
    cases = [
        (lambda: ngdctl.dlqr(A, np.ones((3, 1)), np.eye(2), 1.0), ngdctl.DimensionError, "Incompatible dimensions of B"),
        (lambda: ngdctl.dlqr(A, B, np.ones((2, 3)), 1.0), ngdctl.DimensionError, "Q must be a square matrix"),
        (lambda: ngdctl.dlqr(A, B, np.eye(3), 1.0), ngdctl.DimensionError, r"Q matrix; expected \(2, 2\)"),
        (lambda: ngdctl.dlqr(A, B, np.eye(2), np.eye(2)), ngdctl.DimensionError, r"R matrix; expected \(1, 1\)"),
        (lambda: ngdctl.dlqr(A, B, np.eye(2), 1.0, np.ones((3, 1))), ngdctl.DimensionError, "N matrix"),
        (lambda: ngdctl.dare(A, B, np.eye(2), 1.0, None, np.eye(3)), ngdctl.DimensionError, "E matrix"),
        (lambda: ngdctl.dlqr(np.ones((2, 2, 2)), B, np.eye(2), 1.0), ngdctl.DimensionError, "got shape"),
        (lambda: ngdctl.dlqr(A, B), ngdctl.ArgumentError, "not enough input arguments"),
        (lambda: ngdctl.dlqr(A), ngdctl.ArgumentError, "not enough input arguments"),
        (lambda: ngdctl.dlqr(A, B, [[1.0, 2.0], [0.0, 1.0]], 1.0), ngdctl.ArgumentError, "Q is not symmetric"),
        (lambda: ngdctl.dlqr(A, B, np.eye(2), 1.0, method="slycot"), ngdctl.ArgumentError, "Unknown method"),
        (lambda: ngdctl.dlqr(A, B, np.eye(2), 1.0, method=3), ngdctl.ArgumentError, "Unknown method"),
        (lambda: ngdctl.dlqr(A, B, np.eye(2, dtype=complex), 1.0), ngdctl.ArgumentError, "complex128"),
        (lambda: ngdctl.dare(A, B, np.eye(2), 1.0, stabilizing=False), ngdctl.ArgumentError, "stabilizing=False"),
        (lambda: ngdctl.dare(A, B, np.eye(2), 1.0, None, np.zeros((2, 2))), ngdctl.UsageError, "E is singular"),
    ]
    for call, cls, match in cases:
        with pytest.raises(cls, match=match) as info:
            call()
        e = info.value
        assert type(e) is cls and isinstance(e, ngdctl.Error) and e.exit_code == 2, (match, e)
        assert isinstance(e, ValueError)
        assert isinstance(e, TypeError) == (cls is ngdctl.ArgumentError), (match, e)
        # One line, and no command-line flag in a library message.
        assert "\n" not in str(e) and "--" not in str(e), str(e)


def test_continuous_time_and_transfer_functions_are_refused_with_the_hint():
    csys = control.ss([[-1.0]], [[1.0]], [[1.0]], 0)
    tf = control.tf([1], [1, 2], 0.1)
    for f in (lambda s: ngdctl.dlqr(s, 1.0, 1.0), lambda s: ngdctl.lqr(s, 1.0, 1.0),
              lambda s: ngdctl.design(s, 1e-4, 0.018)):
        for s, what in [(csys, "continuous-time"), (tf, "TransferFunction")]:
            with pytest.raises(ngdctl.ArgumentError, match="must be a discrete-time state-space system") as info:
                f(s)
            assert what in str(info.value) and info.value.exit_code == 2
            assert isinstance(info.value, ngdctl.Error) and isinstance(info.value, TypeError)


def test_no_stabilizing_solution_is_exit_5_where_python_control_returns_a_non_stabilizing_gain():
    # A unit-circle mode (1.0) that Q does not see: no stabilizing solution exists.
    cases = [
        (np.diag([1.0, 0.5]), np.array([[1.0], [1.0]]), np.diag([0.0, 1.0]), np.eye(1)),
        (np.eye(1), np.eye(1), np.zeros((1, 1)), np.eye(1)),
    ]
    for A, B, Q, R in cases:
        with pytest.raises(ngdctl.InfeasibleError, match="does not observe the unit-circle mode at 1.000000") as info:
            ngdctl.dlqr(A, B, Q, R)
        assert info.value.exit_code == 5
        with pytest.raises(ngdctl.InfeasibleError):
            ngdctl.dare(A, B, Q, R)
        # python-control returns, without a warning, a gain whose closed loop keeps the mode at 1.
        _, _, Ec = control.dlqr(A, B, Q, R)
        assert np.max(np.abs(Ec)) >= 1 - 1e-9
    # Where python-control's own SciPy call fails, ngdctl gives the same kind of answer.
    A, B, Q, R = np.diag([1.0, 0.5]), np.eye(2), np.diag([0.0, 1.0]), np.eye(2)
    with pytest.raises(np.linalg.LinAlgError):
        control.dlqr(A, B, Q, R)
    with pytest.raises(ngdctl.InfeasibleError):
        ngdctl.dlqr(A, B, Q, R)


def test_not_stabilizable_is_exit_4():
    with pytest.raises(ngdctl.NotStabilizableError) as info:
        ngdctl.dlqr(np.diag([2.0, 0.5]), [[0.0], [1.0]], np.eye(2), 1.0)
    assert info.value.exit_code == 4


def test_design_messages_name_no_cli_flag(qube):
    with pytest.raises(ngdctl.UsageError) as info:
        ngdctl.design(qube.A, qube.B, 1e-4, -1.0)
    assert "--" not in str(info.value)


# ------------------------------------------------------------------ DAREs against SciPy
MATEQN_INDEFINITE = [
    # mateqn_test.py test_dare: indefinite Q (eigenvalues -0.41 and -0.62 of Q)
    dict(A=[[-0.6, 0], [-0.1, -0.4]], B=[[2, 1], [0, 1]], Q=[[2, 1], [1, 0]], R=[[1, 0], [0, 1]]),
    dict(A=[[1, 0], [-1, 1]], B=[[1], [0]], Q=[[0, 1], [1, 1]], R=[[2]]),
]
MATEQN_GENERALIZED = [
    # mateqn_test.py test_dare_g and test_dare_g2 (S and E)
    dict(A=[[-0.6, 0], [-0.1, -0.4]], B=[[1, 5], [2, 4]], Q=[[2, 1], [1, 3]], R=[[1, 0], [0, 1]],
         S=[[1, 0], [2, 0]], E=[[2, 1], [1, 2]]),
    dict(A=[[-0.6, 0], [-0.1, -0.4]], B=[[1], [2]], Q=[[2, 1], [1, 3]], R=[[1]], S=[[1], [2]],
         E=[[2, 1], [1, 2]]),
]


@pytest.mark.parametrize("case", MATEQN_INDEFINITE + MATEQN_GENERALIZED)
@pytest.mark.parametrize("method", [None, "newton", "pencil"])
def test_mateqn_cases_match_scipy(case, method):
    c = {k: np.array(v, float) for k, v in case.items()}
    X, L, G = ngdctl.dare(c["A"], c["B"], c["Q"], c["R"], c.get("S"), c.get("E"), method=method)
    Xs = sla.solve_discrete_are(c["A"], c["B"], c["Q"], c["R"], e=c.get("E"), s=c.get("S"))
    assert rel(X, Xs) < 1e-12
    E = c.get("E", np.eye(2))
    S = c.get("S", np.zeros(c["B"].shape))
    Gs = np.linalg.solve(c["B"].T @ Xs @ c["B"] + c["R"], c["B"].T @ Xs @ c["A"] + S.T)
    assert rel(G, Gs) < 1e-12
    Ls = sla.eig(c["A"] - c["B"] @ Gs, E, right=False)
    assert same_spectrum(L, Ls, 1e-12)


def darex_cases():
    return json.loads((FIXTURES / "darex.json").read_text())["cases"]


@pytest.mark.parametrize("case", darex_cases(), ids=lambda c: c["name"])
def test_darex_matches_scipy(case):
    A, B, Q, R = (np.array(case[k], float) for k in "ABQR")
    N = np.array(case["N"], float) if "N" in case else None
    X, L, G = ngdctl.dare(A, B, Q, R, N)
    P = np.array(case["P_scipy"])
    # tests/darex.rs's bound: 1e-8, widened by twice SciPy's own error estimate.
    tol = 1e-8 + 2 * case["p_rel_change_under_newton"]
    assert rel(X, P) < tol
    K = np.array(case["K"])
    assert np.abs(-G - K).max() <= tol * max(1.0, np.abs(K).max())
    assert np.max(np.abs(L)) < 1


def random_indefinite(rng, kind):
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
    return A, B, Q, R, S, E


def pencil_min_distance_to_circle(A, B, Q, R, S, E):
    n, m = B.shape
    S = np.zeros((n, m)) if S is None else S
    E = np.eye(n) if E is None else E
    Z = np.zeros
    H = np.block([[A, Z((n, n)), B], [-Q, E.T, -S], [S.T, Z((m, n)), R]])
    J = np.block([[E, Z((n, n)), Z((n, m))], [Z((n, n)), A.T, Z((n, m))], [Z((m, n)), -B.T, Z((m, m))]])
    w = sla.eig(H, J, right=False)
    w = w[np.isfinite(w)]
    return np.min(np.abs(np.abs(w) - 1))


@pytest.mark.parametrize("kind", ["Q", "joint", "R", "all"])
def test_random_indefinite_weights_agree_with_scipy(kind):
    """Wherever SciPy returns a stabilizing solution, ngdctl returns the same one; wherever the
    pencil has an eigenvalue on the unit circle, ngdctl says that no solution exists."""
    rng = np.random.default_rng({"Q": 1, "joint": 2, "R": 3, "all": 4}[kind])
    solved = infeasible = 0
    for _ in range(40):
        A, B, Q, R, S, E = random_indefinite(rng, kind)
        n, m = B.shape
        Ee = np.eye(n) if E is None else E
        Sz = np.zeros((n, m)) if S is None else S
        scipy_ok = False
        try:
            Xs = sla.solve_discrete_are(A, B, Q, R, e=E, s=S)
            Gs = np.linalg.solve(R + B.T @ Xs @ B, B.T @ Xs @ A + Sz.T)
            res = np.linalg.norm(Ee.T @ Xs @ Ee - (Q + A.T @ Xs @ A - (A.T @ Xs @ B + Sz) @ Gs)) / np.linalg.norm(Xs)
            rho = np.max(np.abs(sla.eig(A - B @ Gs, Ee, right=False)))
            scipy_ok = res < 1e-10 and rho < 1 - 1e-6
        except (np.linalg.LinAlgError, ValueError):
            pass
        on_circle = pencil_min_distance_to_circle(A, B, Q, R, S, E) < 1e-9
        try:
            X, L, G = ngdctl.dare(A, B, Q, R, S, E)
        except ngdctl.InfeasibleError:
            assert on_circle and not scipy_ok
            infeasible += 1
            continue
        assert not on_circle
        solved += 1
        # ngdctl's own result, checked independently.
        res = np.linalg.norm(Ee.T @ X @ Ee - (Q + A.T @ X @ A - (A.T @ X @ B + Sz) @ G)) / np.linalg.norm(X)
        assert res < 1e-12 and np.max(np.abs(L)) < 1
        if scipy_ok:
            assert rel(X, Xs) < 1e-9
    assert solved >= 10 and infeasible >= 1, (solved, infeasible)
