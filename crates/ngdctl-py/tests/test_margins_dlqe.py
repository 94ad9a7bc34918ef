"""ngdctl.margins against python-control's stability_margins and disk_margins, and
ngdctl.dlqe against python-control's dlqe, on the bundled plant and a random plant.

python-control's margins come from a frequency grid (stability_margins refines its
crossings; disk_margins is evaluated on the grid given), so they are compared on a grid
dense enough near the peak (10^5 points) to the stated tolerances; ngdctl's disk margin is
a refined minimum, never above python-control's sampled one by more than the grid allows."""

import control
import numpy as np
import pytest

import ngdctl

QUBE_C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
QUBE_V = 7.843656858674175e-7


def rel(x, ref):
    return np.abs(x - ref).max() / np.abs(ref).max()


def loop(sys, K):
    """python-control's loop broken at the plant input for u = -K x (its dlqr's sign)."""
    return control.ss(sys.A, sys.B, K, 0, sys.dt)


def test_margins_match_python_control_on_the_bundled_lqr_loop(qube):
    sys = control.ss(qube.A, qube.B, np.eye(4), 0, qube.Ts)
    K, _, _ = control.dlqr(sys, np.eye(4), 1.0)
    m = ngdctl.margins(sys, K, sign="control")
    assert m["status"] == "computed" and m["closed_loop_stable"]
    L = loop(sys, K)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L, returnall=False)
    lp = m["loops"][0]
    assert abs(lp["phase_margin_deg"] - pm) < 1e-6 * pm
    assert abs(lp["phase_margin_frequency"] - wgc) < 1e-6 * wgc
    # The gain margin python-control reports is the lower one here (open-loop unstable).
    assert abs(lp["gain_margin_lower"] - gm) < 1e-6 * gm
    omega = np.linspace(1e-6, np.pi / qube.Ts, 100001)
    dm, _, _ = control.disk_margins(L, omega, skew=0.0)
    alpha = lp["disk"]["alpha"]
    assert alpha <= dm.min() * (1 + 1e-12)
    assert abs(alpha - dm.min()) < 1e-6 * alpha
    assert lp["disk"]["alpha_lower_bound"] <= alpha


def test_margins_sign_and_system_forms_agree(qube):
    K, _, _ = ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, sign="ngdctl")
    a = ngdctl.margins(qube.A, qube.B, K, Ts=qube.Ts)
    b = ngdctl.margins(qube, -K, sign="control")
    assert a == b
    assert a["loops"][0]["input"] == "u1"


def test_margins_of_an_unstable_loop_say_so(qube):
    m = ngdctl.margins(qube.A, qube.B, np.zeros((1, 4)), Ts=qube.Ts)
    assert m["status"] == "unstable" and not m["closed_loop_stable"] and m["loops"] == []


def test_margins_bad_shape_is_a_usage_error(qube):
    with pytest.raises(ngdctl.UsageError, match="K must be 1x4"):
        ngdctl.margins(qube.A, qube.B, np.zeros((4, 1)))


@pytest.mark.parametrize("plant", ["qube", "random"])
def test_dlqe_matches_python_control(qube, plant):
    if plant == "qube":
        A, C = qube.A, QUBE_C
        G, QN, RN = np.eye(4), qube.W, QUBE_V * np.eye(2)
    else:
        # python-control's dare rejects G QN G^T unless it is exactly symmetric, so it gets
        # G = I and the symmetrised product; ngdctl gets G itself (checked equal below).
        rng = np.random.default_rng(7)
        A = rng.normal(size=(5, 5)) / 2
        G0 = rng.normal(size=(5, 2))
        C = rng.normal(size=(3, 5))
        QN0 = np.array([[2.0, 0.3], [0.3, 1.0]])
        RN = np.diag([0.5, 1.0, 2.0])
        X = G0 @ QN0 @ G0.T
        G, QN = np.eye(5), (X + X.T) / 2
        L0, P0, _ = ngdctl.dlqe(A, G0, C, QN0, RN)
    L, P, E = ngdctl.dlqe(A, G, C, QN, RN)
    if plant == "random":
        assert rel(L0, L) < 1e-12 and rel(P0, P) < 1e-12
    Lpc, Ppc, Epc = control.dlqe(A, G, C, QN, RN)
    assert rel(L, Lpc) < 1e-9
    assert rel(P, Ppc) < 1e-9
    assert np.allclose(np.sort_complex(E), np.sort_complex(Epc), rtol=1e-9, atol=1e-12)


def test_dlqe_not_detectable_names_the_mode():
    A = np.diag([1.2, 0.5])
    C = np.array([[0.0, 1.0]])
    with pytest.raises(ngdctl.NotStabilizableError, match="detectable"):
        ngdctl.dlqe(A, np.eye(2), C, np.eye(2), np.eye(1))
