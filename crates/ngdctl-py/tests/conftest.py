"""Shared fixtures: the bundled plant, and the ngdctl CLI's own JSON for the same design.

The CLI binary is $NGDCTL_BIN, else <repo>/target/release/ngdctl (`cargo build --release
--bin ngdctl`); a missing binary fails the tests that need it (never a silent skip).
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import ngdctl

ROOT = pathlib.Path(__file__).resolve().parents[3]


def cli_binary():
    path = pathlib.Path(os.environ.get("NGDCTL_BIN", ROOT / "target" / "release" / "ngdctl")).resolve()
    if not path.is_file():
        pytest.fail(f"the ngdctl CLI binary {path} is missing (cargo build --release --bin ngdctl, or set NGDCTL_BIN)")
    return path


@pytest.fixture(scope="session")
def qube():
    return ngdctl.load_plant()


def run_cli(tmp_path, *args):
    """`ngdctl ARGS --format json` in tmp_path; the parsed summary.json document."""
    out = subprocess.run(
        [str(cli_binary()), *args, "--format", "json", "--steps", "3", "--out", str(tmp_path / "out")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


@pytest.fixture(scope="session")
def cli_design(tmp_path_factory):
    """The CLI's summary for `ngdctl design --alpha 0.018` (the bundled plant)."""
    return run_cli(tmp_path_factory.mktemp("cli"), "design", "--alpha", "0.018")


def asarray(rows):
    return np.array(rows, dtype=float)
