"""The README's "From Python" commands: the import line prints the CLI's K, and the example
block runs (the issue's done-when check)."""

import re
import shlex
import subprocess
import sys

import numpy as np

from conftest import ROOT


def section():
    text = (ROOT / "README.md").read_text()
    return text.split("## From Python", 1)[1].split("\n## ", 1)[0]


def blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", section(), re.S)


def printed_matrix(out):
    return np.array([[float(x) for x in row.split()] for row in re.findall(r"\[\[?([^\[\]]+)\]", out)])


def test_the_import_command_prints_the_cli_gain(tmp_path, cli_design):
    sh = blocks("sh")[0].strip().splitlines()
    assert sh[0].startswith("pip install ./crates/ngdctl-py")
    argv = shlex.split(sh[1])
    assert argv[:2] == ["python", "-c"]
    out = subprocess.run([sys.executable, "-c", argv[2]], capture_output=True, text=True, check=True, cwd=tmp_path).stdout
    # NumPy prints 8 significant digits: equal to the CLI's K to that printed precision.
    k = printed_matrix(out)
    assert k.shape == (1, 4)
    assert np.allclose(k, cli_design["gain"], rtol=5e-8, atol=0), out


def test_the_example_block_runs(tmp_path):
    code = blocks("python")[0]
    assert len(code.strip().splitlines()) == 5
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path).stdout
    assert out.strip().endswith("True"), out


def test_the_package_has_the_crate_version():
    import ngdctl

    cargo = (ROOT / "crates" / "ngdctl-py" / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert ngdctl.__version__ == version
