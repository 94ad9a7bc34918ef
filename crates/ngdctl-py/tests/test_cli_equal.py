"""ngdctl.design on the bundled plant equals `ngdctl design --alpha 0.018` bit for bit.

The CLI's JSON prints every double in its shortest round-trip form, so "equal to the last
printed digit" is exact equality of the doubles.
"""

import json

import numpy as np
import pytest

import ngdctl

from conftest import run_cli


def test_k_poles_and_certificate_equal_the_cli(qube, cli_design):
    d = ngdctl.design(qube.A, qube.B, 1e-4, 0.018)
    assert d.K.tolist() == cli_design["gain"]
    assert d.K.shape == (1, 4)
    assert [z.real for z in d.poles] == [e["re"] for e in cli_design["closed_loop_eigenvalues"]]
    assert [z.imag for z in d.poles] == [e["im"] for e in cli_design["closed_loop_eigenvalues"]]
    checks = cli_design["certificate"]["checks"]
    assert list(d.certificate) == [c["name"] for c in checks]
    for c in checks:
        mine = d.certificate[c["name"]]
        assert (mine["value"], mine["limit"], mine["relation"], mine["passed"]) == (
            c["value"],
            c["limit"],
            c["relation"],
            c["passed"],
        ), c["name"]
    # Every scalar and list of the certificate, not only the checks.
    assert d.details == cli_design["certificate"]
    assert d.certified and cli_design["status"] == "certified"
    assert d.alpha == cli_design["alpha"] and d.lam == cli_design["lambda"] == 0.99
    assert d.formulation == cli_design["formulation"] == "full"
    assert [a["status"] for a in d.solver] == [a["status"] for a in cli_design["solver"]["attempts"]]
    assert [a["iterations"] for a in d.solver] == [a["iterations"] for a in cli_design["solver"]["attempts"]]


def test_plant_w_matrix_equals_scalar_w(qube):
    # The bundled file's W is the matrix 1e-4 I; the scalar form means the same.
    a = ngdctl.design(qube.A, qube.B, qube.W, 0.018)
    b = ngdctl.design(qube.A, qube.B, 1e-4, 0.018)
    assert np.array_equal(a.K, b.K)
    assert np.array_equal(qube.W, 1e-4 * np.eye(4))


def test_reduced_formulation_equals_the_cli(tmp_path, qube):
    cli = run_cli(tmp_path, "design", "--alpha", "0.018", "--formulation", "reduced")
    d = ngdctl.design(qube.A, qube.B, 1e-4, 0.018, formulation="reduced")
    assert d.formulation == "reduced"
    assert d.K.tolist() == cli["gain"]
    assert d.details == cli["certificate"]


def test_ipm_solver_equals_the_cli(tmp_path, qube):
    cli = run_cli(tmp_path, "design", "--alpha", "0.018", "--solver", "ipm")
    d = ngdctl.design(qube.A, qube.B, 1e-4, 0.018, solver="ipm")
    assert d.K.tolist() == cli["gain"]
    assert d.details == cli["certificate"]
    assert [a["settings"] for a in d.solver] == [a["settings"] for a in cli["solver"]["attempts"]]
    assert d.solver[0]["settings"]["solver"] == "ipm" and d.solver[0]["certified"]
    # A different central path: a different certified gain than Clarabel's.
    assert not np.allclose(d.K, ngdctl.design(qube.A, qube.B, 1e-4, 0.018).K, rtol=1e-3)


def test_matrices_satisfy_theorem_1(qube):
    """The returned Y, F, Sigma, P, Sigma_inf are the design's, checked here with NumPy."""
    A, B, W = qube.A, qube.B, qube.W
    d = ngdctl.design(A, B, W, 0.018)
    alpha = 0.018
    resid = A @ d.Y + B @ d.F - d.Y + 2 * alpha * d.Sigma
    assert np.linalg.norm(resid) <= 1e-9 * np.linalg.norm(d.Y)
    assert np.allclose(d.K, d.F @ np.linalg.inv(d.Y), rtol=1e-9, atol=0)
    assert np.allclose(d.P @ d.Y, np.eye(4), atol=1e-8)
    acl = A + B @ d.K
    assert np.allclose(acl @ d.Sigma_inf @ acl.T + W, d.Sigma_inf, rtol=0, atol=1e-12 * np.abs(d.Sigma_inf).max())
    assert max(abs(np.linalg.eigvals(acl))) <= np.sqrt(0.99)
    assert np.allclose(sorted(np.linalg.eigvals(acl).real), sorted(d.poles.real), rtol=1e-12)


def test_to_dict_is_json_and_matches_the_attributes(qube):
    d = ngdctl.design(qube.A, qube.B, 1e-4, 0.018)
    doc = json.loads(json.dumps(d.to_dict()))
    assert doc["K"] == d.K.tolist()
    assert doc["Sigma_inf"] == d.Sigma_inf.tolist()
    assert [p["re"] for p in doc["poles"]] == d.poles.real.tolist()
    assert doc["certificate"] == d.certificate
    assert doc["details"] == d.details
    assert doc["sign"].startswith("u = K x")
    assert doc["certified"] is True


def test_sweep_points_equal_single_designs(qube):
    alphas = [0.01, 0.018, 0.025]
    points = ngdctl.sweep(qube.A, qube.B, 1e-4, alphas)
    assert [p.alpha for p in points] == alphas
    assert [p.status for p in points] == ["certified"] * 3
    for p in points:
        single = ngdctl.design(qube.A, qube.B, 1e-4, p.alpha)
        # One Clarabel thread per sweep point vs the default: the same point, to rounding.
        assert np.allclose(p.design.K, single.K, rtol=1e-7, atol=0), p.alpha
        assert p.error is None and p.time > 0


def test_sweep_reports_a_failed_point_without_raising(qube):
    points = ngdctl.sweep(qube.A, qube.B, 1e-4, np.array([0.018, -1.0]))
    assert [p.status for p in points] == ["certified", "failed"]
    assert points[1].design is None
    assert isinstance(points[1].error, ngdctl.UsageError)
    assert points[1].error.exit_code == 2


def test_sweep_equals_the_cli_sweep(tmp_path, qube):
    cli = run_cli(tmp_path, "sweep", "--alpha", "0.01,0.025")
    points = ngdctl.sweep(qube.A, qube.B, 1e-4, [0.01, 0.025])
    assert [r["alpha"] for r in cli["rows"]] == [p.alpha for p in points]
    for row, p in zip(cli["rows"], points):
        assert [z.real for z in p.design.poles] == [e["re"] for e in row["eigenvalues"]]
        assert p.design.details["alpha_bound"] == row["alpha_bound"]
        assert p.design.details["alpha_margin"] == row["alpha_margin"]
