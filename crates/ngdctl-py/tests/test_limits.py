"""Input and state limits from Python (issue 16): the design keeps the noise-free response
from x0 within the limits, min_lambda gives a real minimum only under limits, and the
limits come from the same library checks as the CLI's --u-max/--x-max."""

import numpy as np
import pytest

import ngdctl

X0 = [0.0, 0.1, 0.0, 0.0]  # the bundled plant file's x0 (a 0.1 rad pendulum offset)


def peak_input(A, B, K, x0, steps=5000):
    """max_k |u[k]| of x[k+1] = (A + B K) x[k], u = K x, from x0, by plain NumPy."""
    acl = A + B @ K
    x = np.asarray(x0, dtype=float)
    peak = 0.0
    for _ in range(steps):
        peak = max(peak, float(np.max(np.abs(K @ x))))
        x = acl @ x
    return peak


def test_plant_exposes_x0_and_limits(qube):
    assert qube.x0.shape == (1, 4) and np.allclose(qube.x0[0], X0)
    assert qube.u_max.shape == (1,) and np.isinf(qube.u_max).all()
    assert qube.x_max.shape == (4,) and np.isinf(qube.x_max).all()


def test_design_with_an_input_limit_keeps_u_within_it(qube):
    d = ngdctl.design(qube, qube.W, 0.018, u_max=10.0, x0=X0)
    assert d.certified and d.limits is not None
    assert d.limits["input_limits"] == [10.0]
    # An independent simulation: the noise-free |u| stays below 10 V (5000 steps = 50 s).
    assert peak_input(qube.A, qube.B, d.K, X0) <= 10.0 * (1 + 1e-9)
    assert all(r <= 1 + 1e-9 for r in d.limits["input_ratios"])
    # Without limits the same design has no limit section.
    assert ngdctl.design(qube, qube.W, 0.018).limits is None


def test_min_lambda_under_a_limit_is_limited_and_binding(qube):
    m = ngdctl.min_lambda(qube, qube.W, 0.018, u_max=10.0, x0=X0)
    assert m.kind == "limited"
    assert m.binding and "u" in m.binding[0]
    # lam is the gain's rho^2 rounded up to the bracket's digits: within one bracket width
    # of the bisection's end; lower is where no design was found, not a proof.
    assert m.lower is not None and 0.0 < m.lower < m.lam < 1.0 and m.lam - m.lower <= 2 * m.tolerance
    assert m.lower_proven is False and "lower_proven=False" in repr(m)
    assert m.design.certified and m.design.lam == m.lam
    assert peak_input(qube.A, qube.B, m.design.K, X0) <= 10.0 * (1 + 1e-9)
    # The unlimited bisection is only numerical: the infimum is 0 (docs/theory.md (d)).
    free = ngdctl.min_lambda(qube, qube.W, 0.018)
    assert free.kind == "numerical" and free.binding == []
    assert free.lam < m.lam


def test_a_tighter_limit_never_lowers_min_lambda(qube):
    lams = [ngdctl.min_lambda(qube, qube.W, 0.018, u_max=u, x0=X0).lam for u in (10.0, 5.0, 2.0)]
    # Each lam is the upper end of a bracket of width `tolerance`: allow one bracket.
    tol = ngdctl.min_lambda(qube, qube.W, 0.018, u_max=10.0, x0=X0).tolerance
    assert lams[0] <= lams[1] + tol and lams[1] <= lams[2] + tol
    assert lams[2] > lams[0]


def test_an_impossible_limit_is_infeasible(qube):
    with pytest.raises(ngdctl.InfeasibleError) as e:
        ngdctl.design(qube, qube.W, 0.018, u_max=1e-6, x0=X0)
    assert e.value.exit_code == 5


def test_certify_with_limits_reports_them(qube):
    d = ngdctl.design(qube, qube.W, 0.018, u_max=10.0, x0=X0)
    c = ngdctl.certify(qube, qube.W, d.K, 0.018, u_max=10.0, x0=X0)
    assert c.certified and c.limits is not None


def test_sweep_with_limits(qube):
    points = ngdctl.sweep(qube, qube.W, [0.005, 0.018], u_max=10.0, x0=X0)
    for p in points:
        if p.design is not None:
            assert p.design.limits is not None
            assert peak_input(qube.A, qube.B, p.design.K, X0) <= 10.0 * (1 + 1e-9)
