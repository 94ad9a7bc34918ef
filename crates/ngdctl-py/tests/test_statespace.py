"""A discrete-time control.StateSpace (or an ngdctl.Plant) in place of (A, B)."""

import control
import numpy as np
import pytest

import ngdctl


@pytest.fixture(scope="module")
def sys(qube):
    return control.ss(qube.A, qube.B, np.eye(4), np.zeros((4, 1)), qube.Ts)


def test_design_from_statespace_equals_arrays(qube, sys):
    a = ngdctl.design(sys, 1e-4, 0.018)
    b = ngdctl.design(qube.A, qube.B, 1e-4, 0.018)
    assert np.array_equal(a.K, b.K) and np.array_equal(a.poles, b.poles)
    c = ngdctl.design(sys, W=1e-4, alpha=0.018, lam=0.99)
    assert np.array_equal(c.K, b.K)


def test_every_function_accepts_a_statespace(qube, sys):
    K, P, E = ngdctl.lqr(sys, np.eye(4), 1.0)
    Kc, Sc, _ = control.dlqr(sys, np.eye(4), 1.0)
    assert np.allclose(K, Kc, rtol=1e-9, atol=0)
    d = ngdctl.design(sys, 1e-4, 0.018)
    assert ngdctl.certify(sys, 1e-4, d.K, 0.018).certified
    assert [p.status for p in ngdctl.sweep(sys, 1e-4, [0.018])] == ["certified"]


def test_plant_object_stands_in_for_a_statespace(qube):
    d = ngdctl.design(qube, qube.W, 0.018)
    assert np.array_equal(d.K, ngdctl.design(qube.A, qube.B, qube.W, 0.018).K)
    assert qube.dt == qube.Ts == 0.01
    assert qube.states == ["theta", "delta", "theta_dot", "delta_dot"] and qube.inputs == ["u"]


def test_unspecified_discrete_timebase_is_accepted(qube):
    sys = control.ss(qube.A, qube.B, np.eye(4), 0, True)
    assert np.array_equal(ngdctl.design(sys, 1e-4, 0.018).K, ngdctl.design(qube.A, qube.B, 1e-4, 0.018).K)


def test_continuous_time_is_refused(qube):
    sys = control.ss(qube.A - np.eye(4), qube.B, np.eye(4), 0)
    with pytest.raises(ValueError, match="continuous-time"):
        ngdctl.design(sys, 1e-4, 0.018)
    with pytest.raises(ValueError, match="continuous-time"):
        ngdctl.lqr(sys, np.eye(4), 1.0)


def test_positional_and_keyword_conflicts(qube, sys):
    with pytest.raises(TypeError, match="multiple values for argument 'alpha'"):
        ngdctl.design(sys, 1e-4, 0.018, alpha=0.02)
    with pytest.raises(TypeError, match="missing required argument: 'alpha'"):
        ngdctl.design(qube.A, qube.B, 1e-4)
    with pytest.raises(TypeError, match="at most 3 positional"):
        ngdctl.design(sys, 1e-4, 0.018, 0.99, "full")
