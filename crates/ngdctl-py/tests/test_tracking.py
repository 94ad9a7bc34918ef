"""ngdctl.augment (set-point tracking with integral action) against python-control's
dlqr(..., integral_action=C_t): its integrator z_pc[k+1] = z_pc[k] + C_t x[k] is
ngdctl's xi = -Ts z_pc, so its integrator weight is Ts^2 Qi and its gain is [-K_x, Ts K_i];
and the augmented loop driven by a constant reference reaches it (zero steady-state error)."""

import control
import numpy as np
import pytest

import ngdctl

QUBE_C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
QUBE_V = 7.843656858674175e-7


def rel(x, ref):
    return np.abs(x - ref).max() / np.abs(ref).max()


def check_against_python_control(A, B, W, C, V, Ts, rows, Q, R, Qi):
    n, pt = A.shape[0], len(rows)
    Az, Bz, Wz = ngdctl.augment(A, B, W, C, V, Ts, outputs=rows)
    Ct = C[rows, :]
    assert np.array_equal(Az[n:, :n], -Ts * Ct) and np.array_equal(Az[n:, n:], np.eye(pt))
    assert np.array_equal(Bz[:n], B) and not Bz[n:].any()
    Qz = np.block([[Q, np.zeros((n, pt))], [np.zeros((pt, n)), Qi]])
    Kz, _, _ = ngdctl.lqr(Az, Bz, Qz, R, sign="ngdctl")
    Qpc = np.block([[Q, np.zeros((n, pt))], [np.zeros((pt, n)), Ts**2 * Qi]])
    Kpc, _, _ = control.dlqr(A, B, Qpc, R, integral_action=Ct)
    assert rel(Kz[:, :n], -Kpc[:, :n]) < 1e-9
    assert rel(Kz[:, n:], Kpc[:, n:] / Ts) < 1e-9
    # The loop z+ = (A_z + B_z K_z) z + [0; Ts I] r from z = 0 settles at y_t = r.
    r = 0.1 * (1.0 + np.arange(pt))
    G = np.vstack([np.zeros((n, pt)), Ts * np.eye(pt)])
    Acl = Az + Bz @ Kz
    z = np.zeros(n + pt)
    for _ in range(20000):
        z = Acl @ z + G @ r
    assert np.abs(Ct @ z[:n] - r).max() < 1e-9


def test_bundled_plant_tracks_theta(qube):
    check_against_python_control(qube.A, qube.B, qube.W, QUBE_C, QUBE_V * np.eye(2), qube.Ts, [0],
                                 np.eye(4), np.eye(1), 100 * np.eye(1))


def test_random_plant_tracks_two_outputs():
    rng = np.random.default_rng(7)
    n, m, p = 4, 2, 3
    A = rng.standard_normal((n, n)) / np.sqrt(n) * 1.2
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    check_against_python_control(A, B, np.eye(n), C, 0.1, 0.05, [2, 0], np.diag([1.0, 2, 0.5, 1]),
                                 np.diag([1.0, 2.0]), np.diag([4.0, 9.0]))


def test_two_outputs_one_input_is_not_stabilizable(qube):
    with pytest.raises(ngdctl.NotStabilizableError, match="tracking 2 outputs"):
        ngdctl.augment(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts)
    with pytest.raises(ngdctl.UsageError, match="no row 5 of C"):
        ngdctl.augment(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, outputs=[5])
