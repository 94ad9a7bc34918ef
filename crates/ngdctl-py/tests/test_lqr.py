"""ngdctl.lqr against python-control's dlqr and SciPy's solve_discrete_are (independent
references), on the bundled plant with the paper's three weight pairs and a random plant."""

import control
import numpy as np
import pytest
import scipy.linalg as sla

import ngdctl

PAPER_WEIGHTS = [(1e-3, 100.0), (1.0, 1.0), (5000.0, 1e-3)]


def rel(x, ref):
    return np.abs(x - ref).max() / np.abs(ref).max()


@pytest.mark.parametrize("q,r", PAPER_WEIGHTS)
@pytest.mark.parametrize("method", ["doubling", "plain"])
def test_equals_dlqr_and_scipy(qube, q, r, method):
    A, B = qube.A, qube.B
    Q, R = q * np.eye(4), r * np.eye(1)
    K, P, E = ngdctl.lqr(A, B, Q, R, method=method)
    Kc, Sc, Ec = control.dlqr(A, B, Q, R)
    X = sla.solve_discrete_are(A, B, Q, R)
    Ks = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
    # README: "P and K match scipy to 1e-9" (relative, largest entry).
    assert rel(P, X) < 1e-9
    assert rel(P, Sc) < 1e-9
    assert rel(K, Kc) < 1e-9
    assert rel(K, Ks) < 1e-9
    assert K.shape == (1, 4) and P.shape == (4, 4) and E.shape == (4,)
    # E: the eigenvalues of the closed loop A - B K (python-control's sign), any order.
    assert np.allclose(np.sort_complex(E), np.sort_complex(Ec), rtol=0, atol=1e-9)
    assert np.allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ K)), atol=1e-12)


def test_sign_ngdctl_is_the_negative(qube):
    K, P, E = ngdctl.lqr(qube.A, qube.B, np.eye(4), np.eye(1))
    K2, P2, E2 = ngdctl.lqr(qube.A, qube.B, np.eye(4), np.eye(1), sign="ngdctl")
    assert np.array_equal(K2, -K)
    assert np.array_equal(P2, P) and np.array_equal(E2, E)
    assert max(abs(np.linalg.eigvals(qube.A + qube.B @ K2))) < 1


def test_scalar_weights_mean_multiples_of_identity(qube):
    K1, P1, _ = ngdctl.lqr(qube.A, qube.B, 5000.0, 1e-3)
    K2, P2, _ = ngdctl.lqr(qube.A, qube.B, 5000.0 * np.eye(4), [[1e-3]])
    assert np.array_equal(K1, K2) and np.array_equal(P1, P2)


def test_random_plant_with_two_inputs():
    rng = np.random.default_rng(7)
    A = rng.standard_normal((6, 6)) / np.sqrt(6) * 1.2
    B = rng.standard_normal((6, 2))
    Q = np.diag(rng.uniform(0.1, 10, 6))
    R = np.array([[2.0, 0.3], [0.3, 1.0]])
    K, P, _ = ngdctl.lqr(A, B, Q, R)
    Kc, Sc, _ = control.dlqr(A, B, Q, R)
    assert rel(P, Sc) < 1e-9 and rel(K, Kc) < 1e-9


def test_zero_cross_weight_equals_no_cross_weight(qube):
    K, _, _ = ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, np.zeros((4, 1)))
    K0, _, _ = ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0)
    assert rel(K, K0) < 1e-12


def test_cross_weight_equals_dlqr_and_scipy():
    rng = np.random.default_rng(11)
    A = rng.standard_normal((5, 5)) / np.sqrt(5) * 1.1
    B = rng.standard_normal((5, 2))
    # A PSD joint weight [[Q, N], [N^T, R]] = L L^T with a nonzero N.
    L = rng.standard_normal((7, 7))
    J = L @ L.T
    Q, N, R = J[:5, :5], J[:5, 5:], J[5:, 5:]
    K, P, E = ngdctl.lqr(A, B, Q, R, N)
    Kc, Sc, Ec = control.dlqr(A, B, Q, R, N)
    X = sla.solve_discrete_are(A, B, Q, R, s=N)
    assert rel(P, X) < 1e-9 and rel(P, Sc) < 1e-9
    assert rel(K, Kc) < 1e-9
    assert np.allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ K)), atol=1e-12)


def test_issue_example_unobserved_unstable_mode_and_singular_r():
    # A = diag(1.5, 0.5), B = [1, 1]^T, Q = diag(0, 1): Q does not see the unstable mode,
    # yet the stabilizing solution exists (SciPy: closed-loop eigenvalues 0.234, 0.667).
    A, B = np.diag([1.5, 0.5]), np.array([[1.0], [1.0]])
    for R in (1.0, 0.0):
        K, P, E = ngdctl.lqr(A, B, np.diag([0.0, 1.0]), R)
        X = sla.solve_discrete_are(A, B, np.diag([0.0, 1.0]), np.array([[R]]))
        assert rel(P, X) < 1e-9
        assert max(abs(E)) < 1
    K, _, E = ngdctl.lqr(A, B, np.diag([0.0, 1.0]), 1.0)
    assert np.allclose(np.sort(E.real), [0.234, 0.667], atol=5e-4)


def test_bad_cross_weight_is_a_usage_error(qube):
    with pytest.raises(ngdctl.UsageError, match="N"):
        ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, N=np.ones((3, 1)))
    with pytest.raises(ngdctl.UsageError):
        ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, N=100 * np.ones((4, 1)))  # joint weight indefinite
