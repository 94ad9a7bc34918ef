"""Every exception type, each triggered, with the CLI's exit code and message."""

import subprocess

import numpy as np
import pytest

import ngdctl

from conftest import cli_binary

UNSTABILIZABLE = dict(A=[[2.0, 0.0], [0.0, 0.5]], B=[[0.0], [1.0]])
# The uncontrollable stable mode 0.9 stays in every closed loop: rho <= sqrt(0.5) is impossible.
SLOW_MODE = dict(A=[[0.9, 0.0], [0.0, 2.0]], B=[[0.0], [1.0]])
SCALAR = dict(A=[[0.5]], B=[[1.0]])


def toml(A, B, W=1):
    return f"name='p'\nsample_time=0.1\nA={A}\nB={B}\nW={W}\n"


def cli_failure(tmp_path, plant, *args):
    """(exit code, error message without the 'ngdctl: error: ' prefix) of the CLI."""
    (tmp_path / "p.toml").write_text(toml(**plant))
    out = subprocess.run(
        [str(cli_binary()), "design", "p.toml", *args, "--out", "o", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    line = out.stderr.strip().splitlines()[-1]
    return out.returncode, line.removeprefix("ngdctl: error: ")


@pytest.mark.parametrize(
    "cls,code,plant,alpha,lam",
    [
        (ngdctl.NotStabilizableError, 4, UNSTABILIZABLE, 0.018, 0.99),
        (ngdctl.InfeasibleError, 5, SLOW_MODE, 0.018, 0.5),
        (ngdctl.SolverError, 6, SCALAR, 1e300, 0.99),
        (ngdctl.UsageError, 2, SCALAR, -1.0, 0.99),
        (ngdctl.UsageError, 2, SCALAR, 0.018, 1.0),
    ],
)
def test_design_errors_match_the_cli(tmp_path, cls, code, plant, alpha, lam):
    with pytest.raises(cls) as info:
        ngdctl.design(plant["A"], plant["B"], 1.0, alpha, lam)
    e = info.value
    assert type(e) is cls and isinstance(e, ngdctl.Error)
    assert e.exit_code == code
    cli_code, cli_msg = cli_failure(tmp_path, plant, "--alpha", str(alpha), "--lambda", str(lam))
    assert cli_code == code
    want = cli_msg.replace("p.toml", "<arrays>")
    if cls is ngdctl.UsageError:
        # The library names the parameter ("alpha: ..."), the CLI its flag ("--alpha: ...").
        assert want.startswith("--"), want
        want = want.removeprefix("--")
    assert str(e) == want


def test_plant_errors():
    A, B = np.eye(2) * 0.5, np.ones((2, 1))
    with pytest.raises(ngdctl.PlantError, match=r"<arrays>: W: not positive definite") as info:
        ngdctl.design(A, B, -1.0, 0.018)
    assert info.value.exit_code == 3 and isinstance(info.value, ValueError)
    with pytest.raises(ngdctl.PlantError, match=r"W: not symmetric"):
        ngdctl.design(A, B, [[1.0, 0.5], [0.0, 1.0]], 0.018)
    with pytest.raises(ngdctl.PlantError, match=r"B: has 3 rows, A has 2"):
        ngdctl.design(A, np.ones((3, 1)), 1.0, 0.018)
    with pytest.raises(ngdctl.PlantError, match=r"A: must be square, got 2x3"):
        ngdctl.design(np.ones((2, 3)), B, 1.0, 0.018)
    with pytest.raises(ngdctl.PlantError, match=r"W: must be 2x2 like A, got 3x3"):
        ngdctl.design(A, B, np.eye(3), 0.018)


def test_not_stabilizable_is_a_plant_error():
    with pytest.raises(ngdctl.PlantError) as info:
        ngdctl.lqr(UNSTABILIZABLE["A"], UNSTABILIZABLE["B"], np.eye(2), 1.0)
    assert type(info.value) is ngdctl.NotStabilizableError and info.value.exit_code == 4


def test_load_plant_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'p'\nA = [[1, 2]\n")
    with pytest.raises(ngdctl.PlantError, match=r"bad.toml: line 3, column 1: malformed TOML"):
        ngdctl.load_plant(bad)
    with pytest.raises(ngdctl.PlantError, match=r"cannot read: no such file"):
        ngdctl.load_plant(tmp_path / "missing.toml")
    good = tmp_path / "good.toml"
    good.write_text(toml(**SCALAR))
    p = ngdctl.load_plant(str(good))
    assert p.A.tolist() == [[0.5]] and p.W.tolist() == [[1.0]] and p.Ts == 0.1 and p.name == "p"


def test_usage_errors(qube):
    with pytest.raises(ngdctl.UsageError, match="formulation"):
        ngdctl.design(qube.A, qube.B, 1e-4, 0.018, formulation="sparse")
    with pytest.raises(ngdctl.UsageError, match="solver"):
        ngdctl.design(qube.A, qube.B, 1e-4, 0.018, solver="mosek")
    with pytest.raises(ngdctl.UsageError, match="unknown DARE method"):
        ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, method="schur")
    # R may be singular (the DARE needs only R + B^T P B > 0), but not indefinite.
    with pytest.raises(ngdctl.UsageError, match="R is not positive semidefinite"):
        ngdctl.lqr(qube.A, qube.B, np.eye(4), -1.0)
    with pytest.raises(ngdctl.UsageError, match="K is 1x3, the plant needs 1x4"):
        ngdctl.certify(qube.A, qube.B, 1e-4, np.ones((1, 3)), 0.018)


def test_not_representable(qube):
    K, _, _ = ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0)
    with pytest.raises(ngdctl.NotRepresentableError, match="complex eigenvalues") as info:
        ngdctl.certify(qube.A, qube.B, 1e-4, K, 0.018, sign="control")
    assert info.value.exit_code == 9
    # The same gain with the wrong sign is not even stabilizing: also refused.
    with pytest.raises(ngdctl.NotRepresentableError):
        ngdctl.certify(qube.A, qube.B, 1e-4, K, 0.018)


def test_certify_accepts_a_design_gain_in_both_signs(qube):
    d = ngdctl.design(qube.A, qube.B, 1e-4, 0.018)
    c1 = ngdctl.certify(qube.A, qube.B, 1e-4, d.K, 0.018)
    c2 = ngdctl.certify(qube.A, qube.B, 1e-4, -d.K, 0.018, sign="control")
    assert c1.certified and np.array_equal(c1.K, d.K) and np.array_equal(c2.K, d.K)


@pytest.mark.parametrize(
    "kind,cls,code",
    [
        ("numerical", ngdctl.NumericalError, 1),
        ("certificate", ngdctl.CertificateError, 7),
        ("output", ngdctl.Error, 8),
        ("partial", ngdctl.Error, 10),
        ("panic", ngdctl.Error, 101),
    ],
)
def test_kinds_no_input_reaches(kind, cls, code):
    # Exit codes 1 and 7 have no known trigger from input (tests/exit_codes.rs tests them at
    # the library level); 8 and 10 belong to the CLI's writing. The hook raises each through
    # the same guarded path as a solve; a panic becomes ngdctl.Error, never a crash.
    # The hook is not in __all__: in the installed package it lives in the extension module.
    hook = getattr(ngdctl, "ngdctl", ngdctl)._raise_for_test
    with pytest.raises(cls) as info:
        hook(kind)
    assert type(info.value) is cls and info.value.exit_code == code


@pytest.mark.parametrize(
    "bad,match,cls",
    [
        (np.eye(4, dtype=complex), "dtype complex128 is not supported", ngdctl.ArgumentError),
        (np.ones(4), r"expected a nonempty 2-D array, got shape \(4,\)", ngdctl.DimensionError),
        (np.full((4, 4), np.nan), r"entry \[0, 0\] is NaN", ngdctl.UsageError),
        ([[1, 2], [3]], "not an array of numbers", ngdctl.ArgumentError),
        ([["a"]], "dtype <U1 is not supported", ngdctl.ArgumentError),
        (np.zeros((0, 4)), r"got shape \(0, 4\)", ngdctl.DimensionError),
    ],
)
def test_bad_arrays_are_value_errors(qube, bad, match, cls):
    # Every bad array is an ngdctl.Error with the CLI's usage exit code, and still a
    # ValueError: a wrong shape is a DimensionError, a wrong kind an ArgumentError (also a
    # TypeError, python-control's ControlArgument), a bad value a plain UsageError.
    with pytest.raises(ValueError, match=match) as info:
        ngdctl.design(bad, qube.B, 1e-4, 0.018)
    assert type(info.value) is cls
    assert isinstance(info.value, ngdctl.Error) and info.value.exit_code == 2
    assert isinstance(info.value, TypeError) == (cls is ngdctl.ArgumentError)


def test_bad_scalars_and_signs(qube):
    with pytest.raises(ValueError, match=r"alpha: expected a scalar"):
        ngdctl.design(qube.A, qube.B, 1e-4, [0.018, 0.02])
    with pytest.raises(ValueError, match=r"W: expected a scalar .* got shape \(4,\)"):
        ngdctl.design(qube.A, qube.B, np.ones(4), 0.018)
    with pytest.raises(ValueError, match="sign"):
        ngdctl.lqr(qube.A, qube.B, np.eye(4), 1.0, sign="minus")
    # A bad alpha fails its sweep point (as in the CLI), not the call.
    points = ngdctl.sweep(qube.A, qube.B, 1e-4, [0.01, np.inf])
    assert [p.status for p in points] == ["certified", "failed"]
    assert isinstance(points[1].error, ngdctl.UsageError)
    with pytest.raises(ngdctl.UsageError, match="^alpha: must be a finite number > 0, got NaN"):
        ngdctl.design(qube.A, qube.B, 1e-4, np.nan)


@pytest.mark.parametrize("kwargs, message", [
    ({"u_max": 0.0}, r"u_max: entry 1: a limit must be a number > 0 or inf \(unlimited\), got 0"),
    ({"u_max": [1.0, 2.0]}, r"u_max: has 2 entries, expected 1 \(or one for all\)"),
    ({"x_max": [1.0, 2.0]}, r"x_max: has 2 entries, expected 4 \(or one for all\)"),
    ({"x_max": -1.0}, r"x_max: entry 1: a limit must be a number > 0 or inf"),
    ({"u_max": np.nan}, r"u_max: entry 1: a limit must be a number > 0 or inf \(unlimited\), got NaN"),
    ({"u_max": 10.0, "x0": [0.0, 0.1]}, r"x0: point 1 has 2 entries, expected 4"),
    ({"u_max": 10.0, "x0": [[0.0, 0.1, 0.0, np.inf]]}, r"x0: point 1 has the entry inf, expected finite numbers"),
])
def test_bad_limits_are_usage_errors(qube, kwargs, message):
    with pytest.raises(ngdctl.UsageError, match=message) as e:
        ngdctl.design(qube.A, qube.B, 1e-4, 0.018, **kwargs)
    assert e.value.exit_code == 2


def test_x0_of_the_wrong_dimension_is_a_value_error(qube):
    with pytest.raises(ValueError, match=r"x0: expected one point .* got shape \(1, 1, 4\)"):
        ngdctl.design(qube.A, qube.B, 1e-4, 0.018, u_max=10.0, x0=np.zeros((1, 1, 4)))


def test_hierarchy():
    for name in ["NumericalError", "UsageError", "PlantError", "InfeasibleError", "SolverError",
                 "CertificateError", "NotRepresentableError", "NotStabilizableError"]:
        cls = getattr(ngdctl, name)
        assert issubclass(cls, ngdctl.Error) and cls.__module__ == "ngdctl"
    assert issubclass(ngdctl.UsageError, ValueError) and issubclass(ngdctl.PlantError, ValueError)
    assert issubclass(ngdctl.NotStabilizableError, ngdctl.PlantError)
    assert not issubclass(ngdctl.InfeasibleError, ValueError)
    for name in ["DimensionError", "ArgumentError"]:
        cls = getattr(ngdctl, name)
        assert issubclass(cls, ngdctl.UsageError) and cls.exit_code == 2 and cls.__module__ == "ngdctl"
    assert issubclass(ngdctl.DimensionError, ValueError) and not issubclass(ngdctl.DimensionError, TypeError)
    assert issubclass(ngdctl.ArgumentError, TypeError)
