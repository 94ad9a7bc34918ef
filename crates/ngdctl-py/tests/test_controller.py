"""ngdctl.controller (the whole output-feedback controller as a control.StateSpace) closed
around the plant with python-control: the separation principle gives the closed-loop poles
as eig(A + BK) (or of the augmented loop) together with the Kalman estimator's poles from
python-control's dlqe; with integral action a constant reference is followed with zero
steady-state error (control.forced_response of the interconnection)."""

import control
import numpy as np
import pytest

import ngdctl

QUBE_C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
QUBE_V = 7.843656858674175e-7 * np.eye(2)


def closed_loop(qube, ctrl, p):
    """Plant y = C x, controller u = K_c [y; r]: the loop from r to [x; q] by hand (python-
    control's feedback would drop the reference channel)."""
    A, B, C = qube.A, qube.B, QUBE_C
    Ac, Bc, Cc, Dc = ctrl.A, ctrl.B, ctrl.C, ctrl.D
    By, Br, Dy, Dr = Bc[:, :p], Bc[:, p:], Dc[:, :p], Dc[:, p:]
    top = np.hstack([A + B @ Dy @ C, B @ Cc])
    bottom = np.hstack([By @ C, Ac])
    Acl = np.vstack([top, bottom])
    Bcl = np.vstack([B @ Dr, Br])
    return Acl, Bcl


def sorted_poles(z):
    return np.array(sorted(z, key=lambda x: (round(x.real, 9), round(x.imag, 9))))


@pytest.mark.parametrize("form", ["current", "predictor"])
def test_separation_principle_with_python_control_poles(qube, form):
    K, _, _ = control.dlqr(qube.A, qube.B, np.eye(4), 1.0)  # u = -K x
    ctrl = ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, -K, form=form)
    assert isinstance(ctrl, control.StateSpace) and ctrl.dt == qube.Ts
    assert ctrl.ninputs == 2 and ctrl.noutputs == 1 and ctrl.nstates == 4
    Acl, _ = closed_loop(qube, ctrl, 2)
    _, _, E = control.dlqe(qube.A, np.eye(4), QUBE_C, qube.W, QUBE_V)
    want = np.concatenate([np.linalg.eigvals(qube.A - qube.B @ K), E])
    got = np.linalg.eigvals(Acl)
    assert np.abs(sorted_poles(got) - sorted_poles(want)).max() < 1e-9


def test_integral_action_follows_a_constant_reference(qube):
    Az, Bz, _ = ngdctl.augment(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, outputs=[0])
    Kz, _, _ = ngdctl.lqr(Az, Bz, np.diag([1, 1, 1, 1, 100.0]), 1.0, sign="ngdctl")
    ctrl = ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, Kz, track=[0])
    assert ctrl.ninputs == 3 and ctrl.nstates == 5
    Acl, Bcl = closed_loop(qube, ctrl, 2)
    _, _, E = control.dlqe(qube.A, np.eye(4), QUBE_C, qube.W, QUBE_V)
    want = np.concatenate([np.linalg.eigvals(Az + Bz @ Kz), E])
    assert np.abs(sorted_poles(np.linalg.eigvals(Acl)) - sorted_poles(want)).max() < 1e-9
    # theta follows r = 0.5 rad: python-control simulates the loop for 60 s.
    loop = control.ss(Acl, Bcl, np.hstack([QUBE_C[:1], np.zeros((1, 5))]), 0, qube.Ts)
    t = np.arange(6000) * qube.Ts
    resp = control.forced_response(loop, T=t, U=0.5 * np.ones_like(t))
    assert abs(resp.outputs[-1] - 0.5) < 1e-6


def test_feedforward_sets_the_dc_gain_to_one(qube):
    K, _, _ = ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, sign="ngdctl")
    ctrl = ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, K, track=[0])
    Acl, Bcl = closed_loop(qube, ctrl, 2)
    loop = control.ss(Acl, Bcl, np.hstack([QUBE_C[:1], np.zeros((1, 4))]), 0, qube.Ts)
    assert abs(control.dcgain(loop) - 1.0) < 1e-9


def test_bad_arguments_are_usage_errors(qube):
    K = np.zeros((1, 4))
    with pytest.raises(ngdctl.UsageError, match="form"):
        ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, K, form="smith")
    with pytest.raises(ngdctl.UsageError, match="K must be 1x4"):
        ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, np.zeros((1, 3)))
    with pytest.raises(ngdctl.UsageError, match="no row 5"):
        ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, K, track=[5])


def test_closed_loop_matches_python_control_without_noise_or_saturation(qube):
    """ngdctl.closed_loop (noise-free, no limit) = control.forced_response of the same
    interconnection built from ngdctl.controller's StateSpace, sample by sample."""
    Az, Bz, _ = ngdctl.augment(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, outputs=[0])
    Kz, _, _ = ngdctl.lqr(Az, Bz, np.diag([1, 1, 1, 1, 100.0]), 1.0, sign="ngdctl")
    N = 400
    r = np.where(np.arange(N + 1) % 200 < 100, 0.5, -0.5)
    x0 = np.array([0.0, 0.1, 0.0, 0.0])
    run = ngdctl.closed_loop(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, Kz, r, track=[0], x0=x0)
    ctrl = ngdctl.controller(qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, Kz, track=[0])
    Acl, Bcl = closed_loop(qube, ctrl, 2)
    loop = control.ss(Acl, Bcl, np.eye(9), 0, qube.Ts)
    resp = control.forced_response(loop, T=run["t"], U=r, X0=np.concatenate([x0, np.zeros(5)]))
    assert run["x"].shape == (N + 1, 4) and run["r"][:, 0].tolist() == r.tolist()
    assert np.abs(run["x"] - resp.states[:4].T).max() < 1e-9
    assert np.array_equal(run["u"], run["u_applied"]) and run["metrics"]["saturated_fraction"] == 0.0


def test_closed_loop_saturates_and_is_reproducible_from_its_seed(qube):
    K, _, _ = ngdctl.lqr(qube.A, qube.B, 5000 * np.eye(4), 0.001, sign="ngdctl")
    args = (qube.A, qube.B, qube.W, QUBE_C, QUBE_V, qube.Ts, K)
    a = ngdctl.closed_loop(*args, steps=300, u_max=1.0, x0=[0, 0.1, 0, 0], seed=3)
    b = ngdctl.closed_loop(*args, steps=300, u_max=1.0, x0=[0, 0.1, 0, 0], seed=3)
    c = ngdctl.closed_loop(*args, steps=300, u_max=1.0, x0=[0, 0.1, 0, 0], seed=4)
    assert np.array_equal(a["y"], b["y"]) and not np.array_equal(a["y"], c["y"])
    assert np.abs(a["u_applied"]).max() <= 1.0 < np.abs(a["u"]).max()
    assert np.array_equal(np.clip(a["u"], -1, 1), a["u_applied"])
    assert 0 < a["metrics"]["saturated_fraction"] < 1
    with pytest.raises(ngdctl.ArgumentError, match="give r"):
        ngdctl.closed_loop(*args)
