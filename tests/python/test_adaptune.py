"""The Python module against the command line on the same problems, exact
solutions, and its error cases (docs/python.md)."""
import json
import math
import os
import shutil
import sqlite3
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import adaptune
import lifted_plant
import quad_rig
from conftest import EXE, HERE, SOURCE, cli_json, run_cli

FOPDT = os.path.join(SOURCE, "examples", "fopdt-pid.toml")
QUAD = {
    "name": "quad",
    "parameters": {"kp": {"initial": 1.0, "lower": 0.1, "upper": 10.0}, "ki": 1.0},
}


# ------------------------------------------------------------------ simulate

def test_simulate_builtin_equals_cli():
    cli = cli_json("simulate")
    py = adaptune.simulate()
    for key in ("rms", "me", "st", "pi", "settled"):
        assert py[key] == cli[key], key
    assert py["params"] == cli["params"]


def test_simulate_params_equal_cli_set():
    cli = cli_json("simulate", "--set", "sigma1=0.1,L=80")
    py = adaptune.simulate(params={"sigma1": 0.1, "L": 80})
    assert py["pi"] == cli["pi"]
    assert py["params"]["L"] == 80


def test_region_as_path_text_and_dict_agree(tmp_path):
    text = open(FOPDT).read()
    by_path = adaptune.simulate(FOPDT)
    by_text = adaptune.simulate(text)
    by_dict = adaptune.simulate(tomllib.loads(text))
    cli = cli_json("simulate", "--region", FOPDT)
    assert by_path["pi"] == by_text["pi"] == by_dict["pi"] == cli["pi"]


def test_histories_are_arrays_whose_error_gives_the_rms():
    r = adaptune.simulate(FOPDT, histories=True)
    t, y, ym, u = r["t"], r["y"], r["y_m"], r["u"]
    assert t.ndim == 1 and y.shape == (t.size, 1) and ym.shape == y.shape and u.shape == (t.size, 1)
    assert np.all(np.diff(t) > 0)
    # The RMS of the tracking error over the samples is the reported RMS
    # (an independent computation from the histories).
    e = (ym - y)[:, 0]
    assert math.isclose(float(np.sqrt(np.mean(e ** 2))), r["rms"], rel_tol=2e-2)
    # The PI's definition: 100 RMS + 10 ME + 0.1 ST.
    assert math.isclose(r["pi"], 100 * r["rms"] + 10 * r["me"] + 0.1 * r["st"], rel_tol=1e-12)


def test_bad_region_dict_key_is_a_value_error_naming_it():
    region = tomllib.loads(open(FOPDT).read())
    region["plant"]["numerator"] = [1.0]
    with pytest.raises(ValueError, match="numerator"):
        adaptune.simulate(region)
    with pytest.raises(ValueError, match="bogus"):
        adaptune.simulate({"name": "x", "bogus": 1})
    with pytest.raises(ValueError, match="object"):
        adaptune.simulate({"name": object()})


def test_simulate_refuses_bad_params():
    with pytest.raises(ValueError, match="below its lower bound"):
        adaptune.simulate(params={"sigma1": -1.0})
    with pytest.raises(ValueError, match="unknown parameter 'kappa'"):
        adaptune.simulate(params={"kappa": 1.0})
    with pytest.raises(ValueError, match="finite"):
        adaptune.simulate(params={"sigma1": float("nan")})
    with pytest.raises(ValueError, match="no such region file"):
        adaptune.simulate("/nonexistent/region.toml")


# ------------------------------------------------------------------ learn

def test_learn_region_equals_cli(tmp_path):
    cli = cli_json("learn", "--region", FOPDT, "--db", str(tmp_path / "cli.sqlite"))
    py = adaptune.learn(FOPDT, db=str(tmp_path / "py.sqlite"))
    assert py["optimal"] == cli["optimal"]
    assert py["evaluations"] == cli["evaluations"]
    assert py["sensitivity"] == cli["sensitivity"]
    assert len(py["trials"]) == py["evaluations"] + py["cached"]
    assert py["values"].shape == (len(py["trials"]), 2)
    assert np.nanmin(py["pi"]) == py["optimal"]["pi"]


def test_callable_simulating_the_region_learns_what_the_cli_learns(tmp_path):
    """An evaluator callable that runs the FOPDT region's own simulation: the
    rules ask for the same experiments and reach the same S_opt as `learn
    --region` on the region itself."""
    cli = cli_json("learn", "--region", FOPDT, "--db", str(tmp_path / "cli.sqlite"))
    calls = []

    def evaluator(params):
        calls.append(dict(params))
        return adaptune.simulate(FOPDT, params)

    region = {
        "name": "fopdt-through-python",
        "parameters": {"kp": {"initial": 2.5, "lower": 0.0}, "ki": {"initial": 0.25, "lower": 0.0}},
        "performance": {"weights": {"rms": 100.0, "me": 10.0, "st": 0.1}},
    }
    py = adaptune.learn(region, evaluator, db=str(tmp_path / "py.sqlite"))
    assert py["optimal"]["params"] == cli["optimal"]["params"]
    assert math.isclose(py["optimal"]["pi"], cli["optimal"]["pi"], rel_tol=1e-12)
    assert py["evaluations"] == cli["evaluations"] == len(calls)


def test_callable_equals_the_cli_process_path(tmp_path):
    """The same rig as a JSON-lines process under `adaptune learn` and as a
    callable: the same trials, the same S_opt."""
    region = tmp_path / "quad.toml"
    region.write_text(
        'name = "quad"\n[parameters]\nkp = {initial = 1.0, lower = 0.1, upper = 10.0}\nki = 1.0\n'
        f'[evaluator]\ncommand = "{sys.executable} {os.path.join(HERE, "quad_rig.py")}"\n')
    cli = cli_json("learn", "--region", str(region), "--db", str(tmp_path / "cli.sqlite"))
    py = adaptune.learn(QUAD, quad_rig.rig, db=str(tmp_path / "py.sqlite"))
    assert py["optimal"] == cli["optimal"]
    assert py["evaluations"] == cli["evaluations"]
    assert py["optimal"]["params"] == {"kp": 2.0, "ki": 0.5}  # the exact minimum
    kb = adaptune.KnowledgeBase(str(tmp_path / "py.sqlite"))
    cli_trials = [t["params"] for t in
                  json.loads(run_cli("query", "trials", str(cli["session"]), "--db",
                                     str(tmp_path / "cli.sqlite"), "--json")[1])]
    assert [t["params"] for t in kb.trials(py["session"])] == cli_trials


def test_the_model_strategy_from_python_is_the_clis(tmp_path):
    """strategy="model" through a callable and `learn --strategy model` through
    the process: the same result; the rig's ki enters PI through |ki - 0.5|, a
    kink no quadratic fits, and still the search ends within its tolerance of
    the exact minimum."""
    region = tmp_path / "quad.toml"
    region.write_text(
        'name = "quad"\n[parameters]\nkp = {initial = 1.0, lower = 0.1, upper = 10.0}\nki = 1.0\n'
        f'[evaluator]\ncommand = "{sys.executable} {os.path.join(HERE, "quad_rig.py")}"\n')
    cli = cli_json("learn", "--region", str(region), "--strategy", "model",
                   "--db", str(tmp_path / "cli.sqlite"))
    py = adaptune.learn(QUAD, quad_rig.rig, db=str(tmp_path / "py.sqlite"), strategy="model")
    assert py["optimal"] == cli["optimal"]
    assert py["evaluations"] == cli["evaluations"]
    # PI = 100 ((kp-2)^2 + 0.1) + 10 |ki-0.5| + 0.1 (1 + 0.1 kp): least at kp =
    # 2 - 5e-5, ki = 0.5, PI* = 10.12 - 2.5e-7. The search ends once its radius
    # is below step_tolerance (1e-3 x ki's scale 1) with a step that was at
    # most twice that, so ki is within 2e-3 (PI within 10 x 2e-3), kp's part
    # within pi_tolerance x PI(S0) = 1e-4 x 115.11.
    best = 10.12 - 2.5e-7
    assert -1e-12 < py["optimal"]["pi"] - best < 10 * 2e-3 + 1e-4 * 115.11
    assert {t["purpose"] for t in py["trials"]} <= {"initial", "coordinate", "model", "geometry"}


def test_restarts_from_python_are_the_clis(tmp_path):
    """restarts=2 with the model strategy on the built-in antenna region: the
    same trials and S_opt as `learn --strategy model --restarts 2`, and the
    closing message says the restarts were made."""
    cli = cli_json("learn", "--strategy", "model", "--restarts", "2",
                   "--db", str(tmp_path / "cli.sqlite"))
    py = adaptune.learn(db=str(tmp_path / "py.sqlite"), strategy="model", restarts=2)
    assert py["optimal"] == cli["optimal"]
    assert py["evaluations"] == cli["evaluations"]
    assert py["message"].endswith("after 2 restarts") and cli["message"] == py["message"]
    with pytest.raises(ValueError, match="restarts apply to the model strategy only"):
        adaptune.learn(db=str(tmp_path / "gao.sqlite"), restarts=1)
    assert not os.path.exists(tmp_path / "gao.sqlite")


def test_region_file_without_evaluator_table_takes_the_callable(tmp_path):
    path = tmp_path / "quad.toml"
    path.write_text('name = "quad"\n[parameters]\nkp = {initial = 1.0, lower = 0.1, upper = 10.0}\nki = 1.0\n')
    r = adaptune.learn(str(path), quad_rig.rig, db=str(tmp_path / "kb.sqlite"))
    assert r["optimal"]["params"] == {"kp": 2.0, "ki": 0.5}
    text = open(path).read()
    assert adaptune.learn(text, quad_rig.rig, db=str(tmp_path / "kb.sqlite"))["optimal"] == r["optimal"]


def test_callable_failures_are_failed_trials_with_reasons(db):
    def evaluator(p):
        if p["kp"] > 1.5:
            raise ValueError("kp too hot for the rig")
        if p["ki"] > 1.05:
            return {"rms": float("nan"), "me": 0.0, "st": 0.0}
        if p["ki"] < 0.95:
            return {"rms": 1.0, "me": 1.0}
        return quad_rig.rig(p)

    r = adaptune.learn(QUAD, evaluator, db=db)
    reasons = {f["reason"]: f["count"] for f in r["failures"]}
    assert "ValueError: kp too hot for the rig" in reasons
    assert '"rms" is not finite' in reasons
    assert 'the answer lacks "st"' in reasons
    assert r["optimal"]["params"]["kp"] <= 1.5
    failed = [t for t in r["trials"] if t["status"] != "ok" and t["cached_from"] is None]
    assert len(failed) == r["failed"] and all(t["pi"] is None for t in failed)
    assert all(math.isnan(x) for x, t in zip(r["pi"], r["trials"]) if t["status"] != "ok")
    # The journal holds each failure with its reason.
    trials = adaptune.KnowledgeBase(db).trials(r["session"])
    assert any(t["message"] == "ValueError: kp too hot for the rig" for t in trials)


def test_a_reply_that_is_not_a_dict_or_an_error_reply_fails_the_trial(db):
    r = adaptune.learn(QUAD, lambda p: [1, 2, 3], db=db, max_evals=5)
    assert r["termination"] == "start_failed"
    assert "not a dict" in r["failures"][0]["reason"]
    r = adaptune.learn(QUAD, lambda p: {"error": "rig offline"}, db=db)
    assert r["failures"][0]["reason"] == "rig offline"


def test_keyboard_interrupt_leaves_a_resumable_session_that_ends_where_an_uninterrupted_one_does(db, tmp_path):
    whole = adaptune.learn(QUAD, quad_rig.rig, db=str(tmp_path / "whole.sqlite"))
    calls = [0]

    def flaky(p):
        calls[0] += 1
        if calls[0] == 6:
            raise KeyboardInterrupt
        return quad_rig.rig(p)

    with pytest.raises(adaptune.Interrupted) as info:
        adaptune.learn(QUAD, flaky, db=db)
    assert isinstance(info.value, KeyboardInterrupt)
    session = info.value.session
    kb = adaptune.KnowledgeBase(db)
    assert kb.session(session)["status"] == "interrupted"
    assert len(kb.trials(session)) == 5
    assert kb.integrity_check() == "ok"
    # The command line cannot run a callable: it says where to go instead.
    status, _, err = run_cli("learn", "--resume", str(session), "--db", db, check=False)
    assert status == 2 and "adaptune.learn(resume=" in err
    with pytest.raises(ValueError, match="evaluator callable"):
        adaptune.learn(resume=session, db=db)
    resumed = adaptune.learn(resume=session, evaluator=quad_rig.rig, db=db)
    assert resumed["replayed"] == 5
    assert resumed["optimal"] == whole["optimal"]
    assert resumed["evaluations"] == whole["evaluations"]
    assert adaptune.KnowledgeBase(db).session(session)["status"] == "finished"


def test_learn_bad_input_writes_nothing(tmp_path):
    db = str(tmp_path / "kb.sqlite")
    with pytest.raises(ValueError, match="strategy"):
        adaptune.learn(QUAD, quad_rig.rig, db=db, strategy="annealing")
    with pytest.raises(ValueError, match=r"\[plant\]"):
        adaptune.learn(FOPDT, quad_rig.rig, db=db)
    with pytest.raises(ValueError, match="needs a region"):
        adaptune.learn(None, quad_rig.rig, db=db)
    with pytest.raises(ValueError, match="bogus"):
        adaptune.learn({**QUAD, "bogus": 1}, quad_rig.rig, db=db)
    with pytest.raises(TypeError):
        adaptune.learn(QUAD, 42, db=db)
    # A session to resume, or a region to store bounds in, of a knowledge base
    # that is not there: refused, and none is made.
    with pytest.raises(ValueError, match="no knowledge database"):
        adaptune.learn(resume=3, evaluator=quad_rig.rig, db=db)
    with pytest.raises(ValueError, match="no knowledge database"):
        adaptune.mnmv(os.path.join(SOURCE, "examples", "mnmv-open-loop.json"), db=db,
                      region="antenna-initial-deflection")
    assert not os.path.exists(db)


# ------------------------------------------------------------------ ilc


def test_ilc_default_converges_on_every_built_in_plant():
    """p0="auto": the linear model for a built-in plant, zero error (1e-20 of
    the start) within the default 20 repetitions on all three, as `ilc`."""
    for plant in ("linear-msd", "nonlinear-msd", "pendulum"):
        r = adaptune.ilc(plant)
        assert r["converged_at"] is not None and r["converged_at"] <= 20, plant
        assert r["sse"][-1] <= 1e-20 * r["sse"][0]
        assert r["converged_at"] == cli_json("ilc", "--plant", plant)["converged_at"]
    # p0_scale given: the scaled identity, which does not on the nonlinear spring.
    assert adaptune.ilc("nonlinear-msd", p0_scale=0.05)["converged_at"] is None

def test_ilc_self_tuning_start_equals_cli_and_is_for_built_in_plants():
    """p0="self-tuning": repetition 0 by the self-tuning regulator; the
    pendulum then reaches zero error at repetition 9 (Beigi et al.'s figure)."""
    py = adaptune.ilc("pendulum", p0="self-tuning")
    cli = cli_json("ilc", "--plant", "pendulum", "--p0", "self-tuning")
    assert py["sse"].tolist() == cli["sse"]
    assert py["converged_at"] == cli["converged_at"] == 9
    # The regulator's covariance, as --rls-covariance (docs/ilc.md's grid: 9 at 1e4 from b1 = 0.01).
    py = adaptune.ilc("pendulum", p0="self-tuning", p0_scale=0.01, rls_covariance=1e4)
    cli = cli_json("ilc", "--plant", "pendulum", "--p0", "self-tuning", "--p0-scale", "0.01",
                   "--rls-covariance", "1e4")
    assert py["sse"].tolist() == cli["sse"]
    assert py["converged_at"] == 9
    with pytest.raises(ValueError, match="self-tuning"):
        adaptune.ilc(lifted_plant.repeat, np.ones((4, 2)), inputs=2, p0="self-tuning")


def test_ilc_builtin_equals_cli():
    cli = cli_json("ilc")
    py = adaptune.ilc()
    assert py["sse"].tolist() == cli["sse"]
    assert py["converged_at"] == cli["converged_at"]
    assert py["u"].tolist() == cli["u"]
    assert py["step"] == cli["step"]


def test_ilc_callable_equals_the_cli_process_path(tmp_path):
    p = 6
    t = np.arange(1, p + 1) / p
    yd = np.column_stack([np.sin(2 * t), 0.5 * t])
    csv = tmp_path / "task.csv"
    csv.write_text("t,y_1,y_2\n" + "".join(f"{0.1 * (k + 1)},{yd[k, 0]!r},{yd[k, 1]!r}\n" for k in range(p)))
    cli = cli_json("ilc", "--process", f"{sys.executable} {os.path.join(HERE, 'lifted_plant.py')}",
                   "--inputs", "2", "--trajectory", str(csv))
    py = adaptune.ilc(lifted_plant.repeat, yd, inputs=2)
    assert py["sse"].tolist() == cli["sse"]
    assert py["step"] == cli["step"]
    # Secant learning on a linear plant: zero error within m p + 1 = 13
    # repetitions, at the input the lifted model's inverse gives.
    assert py["converged_at"] is not None and py["converged_at"] <= 2 * p + 1
    exact = np.linalg.solve(lifted_plant.lifted(p), yd.reshape(-1)).reshape(p, 2)
    assert np.allclose(py["u"], exact, rtol=1e-7, atol=1e-9)


def test_ilc_with_the_exact_model_converges_in_one_repetition():
    p = 5
    yd = np.column_stack([np.linspace(0.1, 1, p), np.linspace(0, -0.5, p)])
    r = adaptune.ilc(lifted_plant.repeat, yd, inputs=2, p0=lifted_plant.lifted(p), max_repetitions=3)
    assert r["sse"][1] <= 1e-20 * r["sse"][0]
    assert r["converged_at"] == 1


def test_ilc_process_faults_end_the_learning_cleanly():
    yd = np.ones((4, 1))
    calls = [0]

    def breaks_on_third(u):
        calls[0] += 1
        if calls[0] == 3:
            raise RuntimeError("rig tripped")
        return np.cumsum(u, axis=0) * 0.5

    r = adaptune.ilc(breaks_on_third, yd)
    assert r["failed"] and "RuntimeError: rig tripped" in r["message"]
    assert len(r["sse"]) == 2
    # A later repetition of the wrong shape ends the learning with the last
    # good input; a first one that fails leaves nothing learned: an error.
    calls[0] = 0

    def short_on_second(u):
        calls[0] += 1
        return np.zeros((3 if calls[0] == 2 else 4, 1))

    r = adaptune.ilc(short_on_second, yd)
    assert r["failed"] and "shape (3, 1), expected (4, 1)" in r["message"]
    assert r["u"].shape == (4, 1)
    with pytest.raises(RuntimeError, match="non-finite"):
        adaptune.ilc(lambda u: np.full((4, 1), np.nan), yd)
    with pytest.raises(RuntimeError, match="not an array"):
        adaptune.ilc(lambda u: "y", yd)
    with pytest.raises(adaptune.Interrupted):
        adaptune.ilc(lambda u: (_ for _ in ()).throw(KeyboardInterrupt), yd)
    with pytest.raises(ValueError, match="unknown option 'speed'"):
        adaptune.ilc(lambda u: u, yd, speed=2)
    with pytest.raises(ValueError, match="needs the trajectory"):
        adaptune.ilc(lambda u: u)


# ------------------------------------------------------------------ mnmv

def test_mnmv_from_file_dict_and_arrays_equals_cli():
    path = os.path.join(SOURCE, "examples", "mnmv-closed-loop.json")
    cli = cli_json("mnmv", "--frequency-data", path)
    by_path = adaptune.mnmv(path)
    data = json.load(open(path))
    by_dict = adaptune.mnmv(data)
    f = data["frequencies"]

    def c(key):
        return np.array([np.array(x[key]["re"]) + 1j * np.array(x[key]["im"]) for x in f])

    by_arrays = adaptune.mnmv(blocks=data["blocks"], omega=[x["omega"] for x in f],
                              P11=c("P11"), P12=c("P12"), P21=c("P21"), P22=c("P22"), K=c("K"),
                              r=c("r"), y=c("y"), u=c("u"))
    expected = [b["delta"] for b in cli["bounds"]]
    for r in (by_path, by_dict, by_arrays):
        assert r["delta"].tolist() == expected
        assert r["block_bounds"].shape == (len(expected), 2)
    # Each delta is the largest block's bound (Delta = diag(Delta_1, Delta_2)).
    assert np.allclose(by_arrays["delta"], by_arrays["block_bounds"].max(axis=1))


def test_mnmv_bad_arrays_are_value_errors():
    with pytest.raises(ValueError, match="missing"):
        adaptune.mnmv(blocks=[[1, 1]], omega=[1.0], P11=[[[1]]])
    with pytest.raises(ValueError):
        adaptune.mnmv({"blocks": [[1, 1]], "frequencies": [{"omega": 1.0}]})


# ------------------------------------------------------------------ knowledge base

def test_knowledge_base_reads_what_the_cli_queries(db):
    r = adaptune.learn(FOPDT, db=db)
    kb = adaptune.KnowledgeBase(db)
    cli_sessions = json.loads(run_cli("query", "sessions", "--db", db, "--json")[1])
    assert [s["id"] for s in kb.sessions()] == [s["id"] for s in cli_sessions]
    assert [s["status"] for s in kb.sessions()] == ["finished"]
    frame = kb.current_frame("fopdt-pid")
    assert frame["id"] == r["frame"]
    assert frame["optimal_params"] == r["optimal"]["params"]
    assert frame["sensitivity"]["kp"]["rms"] == r["sensitivity"]["kp"]["rms"]
    cli_trials = json.loads(run_cli("query", "trials", str(r["session"]), "--db", db, "--json")[1])
    assert [t["objective"] for t in kb.trials(r["session"])] == [t["objective"] for t in cli_trials]
    exported, cli_exported = kb.export(), json.loads(run_cli("query", "export", "--db", db)[1])
    exported.pop("exported"), cli_exported.pop("exported")  # when each was written
    assert exported == cli_exported
    assert [x["name"] for x in kb.regions()] == ["fopdt-pid"]
    assert kb.region("nowhere") is None and kb.frame(999) is None
    with pytest.raises(ValueError, match="no session 77"):
        kb.trials(77)


def test_a_postgresql_knowledge_base_is_the_same_to_python(tmp_path):
    # The server ctest starts for the PostgreSQL tests (tests/pg_server.sh); a
    # schema of this test's own, made and dropped with psql.
    address_file = os.environ.get("ADAPTUNE_TEST_PG_FILE", "")
    server = open(address_file).read().strip() if os.path.isfile(address_file) else ""
    if not server or shutil.which("psql") is None:
        pytest.skip("no PostgreSQL server for this test (Debian package postgresql)")
    schema = f"py_{os.getpid()}"
    sql = f"SET client_min_messages = warning; DROP SCHEMA IF EXISTS {schema} CASCADE"
    subprocess.run(["psql", server, "-qc", f"{sql}; CREATE SCHEMA {schema}"], check=True)
    try:
        url = f"{server}?options=-csearch_path%3D{schema}"
        r = adaptune.learn(FOPDT, db=url)
        file_r = adaptune.learn(FOPDT, db=str(tmp_path / "kb.sqlite"))
        assert r["optimal"] == file_r["optimal"] and r["evaluations"] == file_r["evaluations"]
        kb = adaptune.KnowledgeBase(url)
        assert kb.current_frame("fopdt-pid")["optimal_params"] == r["optimal"]["params"]
        cli_trials = json.loads(run_cli("query", "trials", str(r["session"]), "--db", url, "--json")[1])
        assert [t["objective"] for t in kb.trials(r["session"])] == [t["objective"] for t in cli_trials]
        with pytest.raises(ValueError, match="not a valid PostgreSQL connection string"):
            adaptune.KnowledgeBase("postgresql://u@h:notaport/db")
    finally:
        subprocess.run(["psql", server, "-qc", sql], check=True)


def test_knowledge_base_is_read_only(tmp_path):
    missing = str(tmp_path / "missing.sqlite")
    with pytest.raises(ValueError):
        adaptune.KnowledgeBase(missing)
    assert not os.path.exists(missing)


# ------------------------------------------------------------------ supervisor

LOOP = r'''
import json, sys
windows = json.loads(sys.argv[1])
sys.stdin.readline()  # the starting S
for w in windows:
    print(json.dumps(w), flush=True)
    print(sys.stdin.readline().strip(), file=sys.stderr)
'''


def test_supervisor_steps_decide_as_supervise_process(tmp_path, db):
    run_cli("learn", "--region", FOPDT, "--db", db)
    windows = [{"t": 10.0, "rms": 0.3, "me": 0.9, "st": 14.0},
               {"t": 20.0, "rms": 0.25, "me": 0.5, "st": 30.0},
               {"t": 30.0, "rms": 0.1, "me": 0.2, "st": 5.0}]
    loop = tmp_path / "loop.py"
    loop.write_text(LOOP)
    cli_db = str(tmp_path / "cli.sqlite")
    shutil.copy(db, cli_db)
    status, out, err = run_cli("supervise", "--db", cli_db, "--region", "fopdt-pid", "--process",
                               f"{sys.executable} {loop} '{json.dumps(windows)}'", check=False)
    assert status == 0, err
    answers = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    with adaptune.Supervisor(db, region="fopdt-pid") as s:
        frame = adaptune.KnowledgeBase(db).current_frame("fopdt-pid")
        assert s.start["params"]["kp"] == frame["optimal_params"]["kp"]
        decisions = [s.step(w["t"], w["rms"], w["me"], w["st"]) for w in windows]
        session = s.session
    assert len(answers) == len(decisions) == 3
    for a, d in zip(answers, decisions):
        assert d["params"] == a["params"]
        assert d["how"] == a["how"]
        assert [c["rule"] for c in d["changes"]] == [c["rule"] for c in a["changes"]]
    kb = adaptune.KnowledgeBase(db)
    assert kb.session(session)["learner"] == "supervisor"
    assert kb.session(session)["status"] == "finished"
    assert len(kb.trials(session)) == 3
    # `query decisions` reads back what was decided, window by window.
    told = json.loads(run_cli("query", "decisions", str(session), "--db", db, "--json")[1])
    assert [d["window"] for d in told] == [1, 2, 3]
    assert [d["t"] for d in told] == [w["t"] for w in windows]
    for d, back in zip(decisions, told):
        assert back["how"] == d["how"] and back["region"] == d["region"]
        assert back["params"] == d["params"]
        assert [(c["rule"], c["param"], c["from"], c["to"]) for c in back["changes"]] == \
            [(c["rule"], c["param"], c["from"], c["to"]) for c in d["changes"]]
    status, _, err = run_cli("query", "decisions", "1", "--db", db, check=False)
    assert status == 2 and "hooke-jeeves session" in err


def test_supervisor_refuses_a_late_window_and_fails_on_an_exception(db):
    run_cli("learn", "--region", FOPDT, "--db", db)
    with pytest.raises(RuntimeError):
        with adaptune.Supervisor(db, region="fopdt-pid") as s:
            s.step(5.0, 0.2, 0.5, 10.0)
            with pytest.raises(ValueError, match="after"):
                s.step(4.0, 0.2, 0.5, 10.0)
            session = s.session
            raise RuntimeError("the loop broke")
    assert adaptune.KnowledgeBase(db).session(session)["status"] == "failed"
    with pytest.raises(ValueError, match="no region named"):
        adaptune.Supervisor(db, region="nowhere")


def test_a_supervisor_refused_makes_no_knowledge_base(tmp_path):
    db = str(tmp_path / "kb.sqlite")
    with pytest.raises(ValueError, match="no knowledge database"):
        adaptune.Supervisor(db, region="fopdt-pid")
    bad = tmp_path / "bad.toml"
    bad.write_text("bogus = 1\n")
    with pytest.raises(ValueError, match="bad.toml:1"):
        adaptune.Supervisor(db, scenario=str(bad))
    assert not os.path.exists(db)


def test_help_documents_the_functions():
    for f in (adaptune.simulate, adaptune.learn, adaptune.ilc, adaptune.mnmv):
        assert f.__doc__ and len(f.__doc__) > 200
    assert "evaluator" in adaptune.learn.__doc__


def test_the_gil_is_released_while_adaptune_works():
    """Another Python thread runs while a long simulation is in C++."""
    import threading

    started = threading.Event()
    result = {}

    def work():
        started.set()
        result["r"] = adaptune.simulate(horizon=20000.0)

    worker = threading.Thread(target=work)
    worker.start()
    started.wait()
    count = 0
    while worker.is_alive():
        count += 1
    worker.join()
    assert result["r"]["status"] in ("finished", "ok") or result["r"]["pi"] is not None
    # Held for the whole run, the GIL would leave this loop a few switch
    # intervals at most; released, it counts for the whole run (about 1e6
    # samples, tens of ms).
    assert count > 100000, count


def test_ilc_more_inputs_than_outputs_converges_and_a_worse_end_is_reported():
    def wide(u):  # two inputs, one output
        y = np.zeros((u.shape[0], 1))
        x = 0.0
        for k in range(u.shape[0]):
            x = 0.5 * x + u[k, 0] + 0.3 * u[k, 1]
            y[k, 0] = x
        return y

    yd = np.linspace(0.2, 1.0, 6)
    r = adaptune.ilc(wide, yd, inputs=2)
    assert not r["diverged"] and r["converged_at"] is not None and r["converged_at"] <= 13
    assert np.sum((wide(r["u"])[:, 0] - yd) ** 2) <= 1e-20 * r["sse"][0]
    # The model-inverse law with a crude model on the nonlinear spring ends
    # worse than it started: flagged, and the command line exits 1 saying so.
    r = adaptune.ilc("nonlinear-msd", method="inverse", p0_scale=0.01)
    assert r["diverged"] and r["sse"][-1] > r["sse"][0]
    status, out, err = run_cli("ilc", "--plant", "nonlinear-msd", "--method", "inverse",
                               "--p0-scale", "0.01", "--json", check=False)
    assert status == 1 and "diverged" in err
    assert json.loads(out)["diverged"] is True


def test_progress_sees_every_request_and_an_exception_in_it_interrupts(db, tmp_path):
    seen = []
    r = adaptune.learn(QUAD, quad_rig.rig, db=db, progress=seen.append)
    assert [t["id"] for t in seen] == [t["id"] for t in r["trials"]]
    assert [t["pi"] for t in seen] == [t["pi"] for t in r["trials"]]
    assert not any(t["replayed"] for t in seen)

    class Enough(Exception):
        pass

    def stop_at_7(trial):
        if trial["id"] == 7:
            raise Enough("seen enough")

    other = str(tmp_path / "other.sqlite")
    with pytest.raises(Enough) as info:
        adaptune.learn(QUAD, quad_rig.rig, db=other, progress=stop_at_7)
    assert any("adaptune.learn(resume=" in note for note in info.value.__notes__)
    session = adaptune.KnowledgeBase(other).sessions()[-1]
    assert session["status"] == "interrupted"
    replayed = []
    resumed = adaptune.learn(resume=session["id"], evaluator=quad_rig.rig, db=other,
                             progress=lambda t: replayed.append(t["replayed"]))
    assert resumed["optimal"] == r["optimal"]
    assert replayed[:7] == [True] * 7 and not any(replayed[7:])
