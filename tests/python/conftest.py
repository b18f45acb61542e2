"""Fixtures of the Python module's tests: the adaptune program beside the module
(for equality with the command line), the source tree, a fresh folder."""
import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("ADAPTUNE_SOURCE", os.path.abspath(os.path.join(HERE, "..", "..")))
EXE = os.environ.get("ADAPTUNE_EXE", os.path.join(SOURCE, "build", "adaptune"))
sys.path.insert(0, HERE)


def run_cli(*args, cwd=None, check=True):
    """Runs the adaptune program; returns (exit status, stdout, stderr)."""
    p = subprocess.run([EXE, *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"adaptune {' '.join(args)}: exit {p.returncode}\n{p.stderr}")
    return p.returncode, p.stdout, p.stderr


def cli_json(*args, cwd=None):
    return json.loads(run_cli(*args, "--json", cwd=cwd)[1])


@pytest.fixture
def source():
    return SOURCE


@pytest.fixture
def db(tmp_path):
    return str(tmp_path / "kb.sqlite")
