"""The Python examples (examples/python) run as a user runs them, with checks of what they print."""
import importlib.util
import json
import os
import re
import subprocess
import sys

import pytest

from conftest import SOURCE

EXAMPLES = os.path.join(SOURCE, "examples", "python")


def run_example(name, *args, cwd, env_extra=None):
    env = dict(os.environ)
    env.update(env_extra or {})
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], capture_output=True,
                       text=True, cwd=cwd, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    return p.stdout


def load(name):
    spec = importlib.util.spec_from_file_location(name[:-3], os.path.join(EXAMPLES, name))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tune_pid_scipy_improves_on_ziegler_nichols_and_its_optimum_reproduces(tmp_path):
    out = json.loads(run_example("tune_pid_scipy.py", "--db", "kb.sqlite", "--json", cwd=tmp_path))
    assert out["optimal"]["pi"] < 0.95 * out["initial"]["pi"]
    # The example's own evaluator, run again at S_opt, gives the stored metrics.
    example = load("tune_pid_scipy.py")
    again = example.evaluator(out["optimal"]["params"])
    for key in ("rms", "me", "st"):
        assert again[key] == out["optimal"][key]


def test_secant_ilc_numpy_converges_within_mp_plus_one(tmp_path):
    out = run_example("secant_ilc_numpy.py", "--steps", "8", cwd=tmp_path)
    k = int(re.search(r"converged at repetition (\d+)", out).group(1))
    assert k <= 2 * 8 + 1


def test_bounds_from_arrays_never_exceed_the_true_uncertainty(tmp_path):
    out = run_example("bounds_from_arrays.py", cwd=tmp_path)
    assert "0 failed" in out
    largest = float(re.search(r"largest bound ([0-9.]+)", out).group(1))
    assert 0.0 < largest <= 0.3


def test_learning_curve_plots_or_prints_without_matplotlib(tmp_path):
    run_example("tune_pid_scipy.py", "--db", "kb.sqlite", cwd=tmp_path)
    try:
        import matplotlib  # noqa: F401
        out = run_example("learning_curve.py", "--db", "kb.sqlite", "--out", "c.png", cwd=tmp_path)
        assert "wrote c.png" in out and (tmp_path / "c.png").stat().st_size > 1000
    except ImportError:
        pass
    # Without matplotlib (a stand-in package that fails to import comes first on the path).
    blocker = tmp_path / "blocker" / "matplotlib"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text("raise ImportError('matplotlib is blocked for this test')\n")
    path = os.pathsep.join([str(tmp_path / "blocker"), os.environ.get("PYTHONPATH", "")])
    out = run_example("learning_curve.py", "--db", "kb.sqlite", cwd=tmp_path, env_extra={"PYTHONPATH": path})
    assert "matplotlib is not installed" in out
    assert re.search(r"trial +1 +PI", out)
