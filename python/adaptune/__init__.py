"""adaptune from Python: simulate a region, learn S_opt with a Python callable as
the evaluator, teach an ILC a task on a Python process, bound the uncertainty of
frequency responses, read the knowledge base, and supervise a loop of your own.

The work is adaptune's C++ (the CLIPS rules, the simulators, SQLite); this
package converts arguments and results (dicts, numpy arrays). The GIL is
released while adaptune works and taken only to call your Python back.
docs/python.md is the guide; help(adaptune.learn) and the others document each
function.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import tomllib
from typing import Any, Callable, Mapping, Optional, Union

try:
    import numpy as np

    from . import _core
except ImportError as error:  # another interpreter than the one built for
    raise ImportError(
        f"adaptune: {error}; the module is built for Debian's /usr/bin/python3 with python3-numpy "
        f"(scripts/setup.sh), and this interpreter is {sys.executable}") from error

__all__ = [
    "simulate",
    "learn",
    "ilc",
    "mnmv",
    "KnowledgeBase",
    "Supervisor",
    "Interrupted",
    "DatabaseError",
    "region_toml",
    "rules_directory",
]

__version__ = "0.1.0"

# An installed package (P/lib/python3/dist-packages/adaptune) reads the rules
# installed with it (P/share/adaptune/kb), wherever P was moved, unless
# ADAPTUNE_KB says otherwise; the build tree's reads the source tree's kb/.
_INSTALLED_KB = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                              "..", "..", "..", "..", "share", "adaptune", "kb"))
if "ADAPTUNE_KB" not in os.environ and os.path.isfile(os.path.join(_INSTALLED_KB, "hooke_jeeves.clp")):
    os.environ["ADAPTUNE_KB"] = _INSTALLED_KB

DatabaseError = _core.DatabaseError
"""A knowledge-base failure that is not bad input (disk full, I/O, busy)."""

Region = Union[str, "os.PathLike[str]", Mapping[str, Any], None]


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or another KeyboardInterrupt) stopped the work.

    A learning session stopped this way is stored as ``interrupted`` and is
    resumable: ``session`` is its id, for ``learn(resume=session, ...)``.
    """

    def __init__(self, message: str, session: Optional[int] = None):
        super().__init__(message)
        self.session = session


def rules_directory() -> str:
    """The folder of the rule files adaptune runs (kb/)."""
    return _core.rules_directory()


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: Any, where: str) -> str:
    if not isinstance(key, str):
        raise ValueError(f"region dict: key {key!r}{' in ' + repr(where) if where else ''} is not a string")
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _toml_value(value: Any, where: str) -> str:
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()  # numpy arrays and scalars
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML's
    if isinstance(value, Mapping):
        items = [f"{_toml_key(k, where)} = {_toml_value(v, f'{where}.{k}')}" for k, v in value.items()]
        return "{" + ", ".join(items) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, f"{where}[{i}]") for i, v in enumerate(value)) + "]"
    raise ValueError(f"region dict: {where!r} is a {type(value).__name__}, not a TOML value "
                     "(number, string, bool, dict, list)")


def _toml_table(d: Mapping[str, Any], path: str, out: list) -> None:
    # Top-level tables get [headers]; deeper ones are inline, so that a
    # table's entries keep their order (kp = {...} beside ki = 0.5).
    tables = []
    for key, value in d.items():
        where = f"{path}.{key}" if path else str(key)
        if isinstance(value, Mapping) and not path:
            tables.append((key, value, where))
        else:
            out.append(f"{_toml_key(key, path)} = {_toml_value(value, where)}")
    for key, value, where in tables:
        header = _toml_key(key, path)
        out.append(f"[{header}]")
        _toml_table(value, header, out)


def region_toml(region: Mapping[str, Any]) -> str:
    """The region file (TOML text) a region dict stands for, its order kept
    (the order of [parameters] is the order of the search's coordinates)."""
    if not isinstance(region, Mapping):
        raise TypeError("region_toml: a dict with the region file's structure")
    out: list = []
    _toml_table(region, "", out)
    return "\n".join(out) + "\n"


def _looks_like_toml(text: str) -> bool:
    return "\n" in text or "=" in text or text.lstrip().startswith("[")


def _region_input(region: Region, evaluator: bool = False):
    """The region as the C++ side reads it, and its keys (for checks).

    A path (str or os.PathLike) names a region file; a str with a newline or
    an ``=`` is TOML text; a dict has the region file's structure.
    With ``evaluator``, a region without an ``[evaluator]`` table gets one (the
    callable), appended so that error lines still match the user's text.
    """
    if region is None:
        return None, {}
    marker = {"command": _core.python_callable_command}
    if isinstance(region, Mapping):
        keys = dict(region)
        if evaluator and "evaluator" not in keys:
            keys["evaluator"] = marker
        return _core.RegionInput(False, region_toml(keys), "region dict", "evaluator" in keys), keys
    is_path = isinstance(region, os.PathLike) or (isinstance(region, str) and not _looks_like_toml(region))
    if is_path:
        source = os.fspath(region)
        if not os.path.isfile(source):
            raise ValueError(f"{source}: no such region file")
        with open(source, "rb") as f:
            text = f.read().decode("utf-8", errors="replace")
    elif isinstance(region, str):
        source, text = "region text", region
    else:
        raise TypeError(f"region: a path, TOML text or a dict, not {type(region).__name__}")
    try:
        keys = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        keys = {}  # not an evaluator region; the strict reader names the line
    if evaluator and "evaluator" not in keys:
        # Appended, so that error lines still match the user's text.
        text += f'\n[evaluator]\ncommand = "{_core.python_callable_command}"\n'
        return _core.RegionInput(False, text, source, True), keys
    if is_path:
        return _core.RegionInput(True, source, source, "evaluator" in keys), keys
    return _core.RegionInput(False, text, source, "evaluator" in keys), keys



def simulate(
    region: Region = None,
    params: Optional[Mapping[str, float]] = None,
    *,
    histories: bool = False,
    method: Optional[str] = None,
    horizon: Optional[float] = None,
    open_loop: bool = False,
) -> dict:
    """One closed-loop run of a plant region (as ``adaptune simulate --json``).

    region: a region file's path, its TOML text, or a dict with its structure;
        None is the built-in antenna region.
    params: values of S for this run, e.g. ``{"sigma1": 0.1, "L": 80}``; each
        must lie within its declared bounds (ValueError otherwise).
    histories: also return the time histories as numpy arrays: ``t`` (n,),
        ``y`` and ``y_m`` (n, q), ``u`` (n, m), ``gains`` (n, k; the MRAC's
        [K_I; K_P], empty for a PID).
    method: "exact" or "cvode" instead of the region's; horizon: seconds.
    open_loop: the plant alone (u = 0).

    Returns a dict: params, rms, me, st, pi (None when the run failed),
    settled, band, status, message, method, horizon (and the histories).
    """
    ri, _ = _region_input(region)
    if ri is None:
        ri = _core.RegionInput(False, "", "built-in region", False)
    return _core.simulate(ri, dict(params or {}), method or "", float(horizon or 0.0),
                          bool(open_loop), bool(histories))


def learn(
    region: Region = None,
    evaluator: Optional[Callable[[dict], Mapping[str, float]]] = None,
    *,
    db: Union[str, "os.PathLike[str]"] = "adaptune.sqlite",
    strategy: Optional[str] = None,
    max_evals: Optional[int] = None,
    initial_step: Optional[float] = None,
    pi_tolerance: Optional[float] = None,
    step_tolerance: Optional[float] = None,
    restarts: Optional[int] = None,
    rules: Optional[str] = None,
    resume: Optional[int] = None,
    progress: Optional[Callable[[dict], None]] = None,
) -> dict:
    """An offline learning session (as ``adaptune learn --json``), journaled into ``db``.

    region: as for simulate; None is the built-in antenna region. With an
        ``evaluator`` the region declares ``[parameters]`` (starting values,
        bounds, scales) and optionally ``[performance.weights]`` and
        ``[search]``; no ``[evaluator]`` command is needed.
    evaluator: ``f(params: dict) -> {"rms": .., "me": .., "st": ..}`` runs one
        experiment. An exception it raises, a missing key, a value that is not
        a finite number >= 0, or ``{"error": "why"}`` make that trial failed
        with the reason; the search goes on. KeyboardInterrupt ends the
        session ``interrupted`` (resumable) and raises ``Interrupted``.
    strategy: "gao" (the 10 % / x10 line search), "parabolic" or "model";
    max_evals, initial_step, pi_tolerance, step_tolerance, restarts, rules: as
        the command line's options (they override the region's [search]).
    resume: continue session N from its journal: no region (the session has
        its own), the same evaluator again for a callable's session; only
        max_evals may change.
    progress: ``progress(trial)`` after every request, with the trial's dict
        (as in ``trials``) and ``replayed`` (answered from the journal). An
        exception it raises stops the session (interrupted, resumable) and
        is raised again, with a note naming the session.

    Returns a dict: session, region, frame, evaluations, initial and optimal
    ({params, rms, me, st, pi}), sensitivity ({param: {rms, me, st}}),
    at_bound, failures, termination, message; ``trials`` (every request in
    order, each a dict: id, purpose, params, status, message, rms, me, st, pi,
    cached_from), ``pi`` (numpy, NaN where a trial failed) and ``values``
    (numpy, one row per trial, columns in ``names``).
    """
    if progress is not None and not callable(progress):
        raise TypeError("progress: a callable progress(trial)")
    if evaluator is not None and not callable(evaluator):
        raise TypeError("evaluator: a callable f(params) -> {'rms', 'me', 'st'}")
    if resume is not None and region is not None:
        raise ValueError(f"learn(resume={resume}): the session has its own region; leave region out")
    ri, keys = _region_input(region, evaluator=evaluator is not None)
    if evaluator is not None:
        if ri is None and resume is None:
            raise ValueError("learn: an evaluator needs a region that declares [parameters]")
        for key in ("plant", "controller"):
            if key in keys:
                raise ValueError(
                    f"learn: the region has a [{key}], which adaptune simulates itself; "
                    "an evaluator callable goes with a region of [parameters] "
                    "(and [performance.weights])")
    search = {}
    for name, value in (("strategy", strategy), ("max_evals", max_evals),
                        ("initial_step", initial_step), ("pi_tolerance", pi_tolerance),
                        ("step_tolerance", step_tolerance), ("restarts", restarts),
                        ("rules", rules)):
        if value is not None:
            search[name] = value
    text, trials, names = _core.learn(ri, evaluator, os.fspath(db), search, int(resume or 0),
                                      progress)
    if text is None:
        session = trials
        raise Interrupted(
            f"learning session {session} interrupted; continue it with "
            f"adaptune.learn(resume={session}{', evaluator=f' if evaluator else ''})",
            session)
    result = json.loads(text)
    result["trials"] = trials
    result["names"] = names
    result["pi"] = np.array([math.nan if t["pi"] is None else t["pi"] for t in trials])
    result["values"] = np.array([[t["params"][n] for n in names] for t in trials]).reshape(
        len(trials), len(names))
    return result


def ilc(
    process: Union[str, Callable[[np.ndarray], np.ndarray]] = "linear-msd",
    trajectory: Optional[np.ndarray] = None,
    *,
    inputs: int = 1,
    steps: int = 9,
    horizon: float = 2.0,
    p0: Union[str, np.ndarray] = "auto",
    p0_scale: Optional[float] = None,
    u0: Optional[np.ndarray] = None,
    method: str = "secant",
    **options: Any,
) -> dict:
    """Iterative learning control of a repeated task (as ``adaptune ilc --json``).

    process: ``f(u: ndarray (p, m)) -> ndarray (p, q)`` runs one repetition
        from the same initial state: the input history in, the output history
        y(1) .. y(p) out. Or the name of a built-in plant: "linear-msd",
        "nonlinear-msd", "pendulum" (one input, one output, the task lasting
        ``horizon`` seconds).
    trajectory: the desired outputs, (p, q) or (p,); None: the built-in swing
        of ``steps`` samples over ``horizon`` (built-in plants).
    inputs: m, the process's inputs.
    p0: the initial model of the secant learner: "auto" (the default:
        "model" for a built-in plant, "identity" for a callable or when
        p0_scale is given), "identity" (x p0_scale, default 0.05; input j at
        step t moves output j at step t + 1, ilc.h IdentityModel), "model"
        (the linear-msd lifted model), "identified" (from the first
        repetition), "self-tuning" (built-in plants: repetition 0 run by a
        self-tuning regulator, P0 its identified model, its b1 starting at
        p0_scale or 0.05, its least-squares covariance rls_covariance x I,
        default 1e6; docs/ilc.md), or a (q p, m p) array.
    method: secant, p-type, inverse, direct-search, bfgs-fd, powell,
        rosenbrock or era; options: max_repetitions, tolerance, rho,
        small_step, condition_limit, gain, reorthogonalise, probe, update.

    An exception in the process, or a result of the wrong shape or with a
    non-finite value, ends the learning with the last good input
    (``failed`` True, ``message`` says why); when it is the first repetition
    (nothing learned yet) it raises RuntimeError with the reason.
    KeyboardInterrupt raises ``Interrupted``.

    Returns a dict: method, steps, inputs, outputs, sse (numpy; repetition 0
    is the initial input), rejected, step (how each step was chosen),
    converged_at, u (p, m), P (the learned lifted model), message, failed,
    diverged (the last repetition tracks worse than the initial input; the
    message says by how much).
    """
    if trajectory is None:
        if not isinstance(process, str):
            raise ValueError("ilc: a process callable needs the trajectory (p, q) it is to follow")
        yd = _core.default_trajectory(int(steps), float(horizon))
    else:
        yd = np.asarray(trajectory, dtype=float)
        if yd.ndim == 1:
            yd = yd.reshape(-1, 1)
        if yd.ndim != 2:
            raise ValueError(f"ilc: the trajectory is (p, q) or (p,), not of shape {yd.shape}")
    if not isinstance(process, str) and not callable(process):
        raise TypeError("ilc: process is a callable f(u) -> y or a built-in plant's name")
    options = dict(options)
    options["method"] = method
    if isinstance(p0, str):
        p0_arg: Any = p0
    else:
        p0_arg = np.asarray(p0, dtype=float)
    u0_arg = None if u0 is None else np.asarray(u0, dtype=float).reshape(yd.shape[0], -1)
    scale = None if p0_scale is None else float(p0_scale)
    rls_covariance = float(options.pop("rls_covariance", 1e6))
    r = _core.ilc(process, yd, int(inputs), float(horizon), p0_arg, scale, u0_arg, rls_covariance, options)
    if r.get("interrupted"):
        raise Interrupted("ilc interrupted")
    return r


def _complex_matrix(value: Any) -> dict:
    a = np.asarray(value, dtype=complex)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(-1, 1)
    return {"re": a.real.tolist(), "im": a.imag.tolist()}


def _complex_vector(value: Any) -> dict:
    a = np.asarray(value, dtype=complex).reshape(-1)
    return {"re": a.real.tolist(), "im": a.imag.tolist()}


def mnmv(
    frequency_data: Union[str, "os.PathLike[str]", Mapping[str, Any], None] = None,
    *,
    blocks: Optional[Any] = None,
    omega: Optional[Any] = None,
    P11: Optional[Any] = None,
    P12: Optional[Any] = None,
    P21: Optional[Any] = None,
    P22: Optional[Any] = None,
    K: Optional[Any] = None,
    r: Optional[Any] = None,
    n: Optional[Any] = None,
    y: Optional[Any] = None,
    u: Optional[Any] = None,
    optimise_phi: bool = False,
    order: int = 2,
    db: Union[str, "os.PathLike[str]"] = "adaptune.sqlite",
    region: Optional[str] = None,
) -> dict:
    """Minimum-norm model-validating uncertainty bounds (as ``adaptune mnmv --json``).

    Either ``frequency_data`` (a JSON file's path, or a dict in the format of
    INTERFACE.md), or arrays: ``blocks`` [(m_j, n_j), ...]; ``omega`` (F,) in
    rad/s; per frequency the complex matrices ``P11`` (F, n_eta, n_xi),
    ``P12`` (F, n_eta, n_u), ``P21`` (F, n_y, n_xi), ``P22`` (F, n_y, n_u),
    and the complex vectors ``r`` and ``y`` (F, length) of one experiment;
    in closed loop (u = K y + r) also ``K`` (F, n_u, n_y) and ``u``;
    ``n``, the measurement noise, when known (absent: zero). A frequency whose data break one of the
    bound's assumptions is listed in ``failures``; the others are solved.
    optimise_phi: also minimise over the free phase. order: the overbound's.
    region: store the bounds as a frame of that region of ``db``.

    Returns the document as a dict (bounds: [{omega, delta, blocks, ...}],
    failures, overbound) plus numpy arrays ``omega``, ``delta`` (F,) and
    ``block_bounds`` (F, number of blocks).
    """
    if frequency_data is not None:
        if isinstance(frequency_data, Mapping):
            text, source = json.dumps(frequency_data), "frequency data dict"
        else:
            source = os.fspath(frequency_data)
            with open(source, encoding="utf-8") as f:
                text = f.read()
    else:
        if blocks is None or omega is None:
            raise ValueError("mnmv: give frequency_data, or blocks, omega and the arrays")
        w = np.asarray(omega, dtype=float).reshape(-1)
        given = {"P11": P11, "P12": P12, "P21": P21, "P22": P22, "K": K,
                 "r": r, "n": n, "y": y, "u": u}
        for key in ("P11", "P12", "P21", "P22", "r", "y"):
            if given[key] is None:
                raise ValueError(f"mnmv: '{key}' is missing")
        arrays = {k: v for k, v in given.items() if v is not None}
        for key, value in arrays.items():
            if len(value) != len(w):
                raise ValueError(f"mnmv: '{key}' has {len(value)} frequencies, omega has {len(w)}")
        freqs = []
        for i, wi in enumerate(w):
            entry: dict = {"omega": float(wi)}
            for key, value in arrays.items():
                entry[key] = (_complex_matrix(value[i]) if key[0] in "PK"
                              else _complex_vector(value[i]))
            freqs.append(entry)
        text = json.dumps({"blocks": [list(map(int, b)) for b in blocks], "frequencies": freqs})
        source = "arrays"
    doc = json.loads(_core.mnmv(text, source, bool(optimise_phi), int(order), os.fspath(db),
                                region or ""))
    bounds = doc["bounds"]
    doc["omega"] = np.array([b["omega"] for b in bounds])
    doc["delta"] = np.array([b["delta"] for b in bounds])
    doc["block_bounds"] = np.array([b["blocks"] for b in bounds]).reshape(len(bounds), -1)
    return doc


class KnowledgeBase:
    """A knowledge base, read-only (it never creates or writes the file).

    Records come as dicts, oldest first, as ``adaptune query ... --json``
    shows them: regions(), region(name), sessions(), session(id),
    trials(session), frames(region=None), frame(id),
    current_frame(region, learner=None), export(region=None, frame=None)
    (the ``query export`` document as a dict), integrity_check().
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"] = "adaptune.sqlite"):
        self._kb = _core.KnowledgeBase(os.fspath(path))

    @property
    def path(self) -> str:
        return self._kb.path

    def regions(self) -> list:
        return self._kb.regions()

    def region(self, name: str) -> Optional[dict]:
        return self._kb.region(name)

    def sessions(self) -> list:
        return self._kb.sessions()

    def session(self, id: int) -> Optional[dict]:
        return self._kb.session(int(id))

    def trials(self, session: int) -> list:
        return self._kb.trials(int(session))

    def frames(self, region: Optional[str] = None) -> list:
        return self._kb.frames(region)

    def frame(self, id: int) -> Optional[dict]:
        return self._kb.frame(int(id))

    def current_frame(self, region: str, learner: Optional[str] = None) -> Optional[dict]:
        return self._kb.current_frame(region, learner)

    def export(self, region: Optional[str] = None, frame: Optional[int] = None) -> dict:
        return json.loads(self._kb.export(region, frame))

    def integrity_check(self) -> str:
        return self._kb.integrity_check()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class Supervisor:
    """The online supervisor for a loop your program runs: one step per window.

    Supervisor(db, region=NAME) starts in a region of the knowledge base;
    Supervisor(db, scenario="builtin" or a scenario file) in the scenario's
    first region, with its regions known. ``start`` is the first decision;
    ``step(t, rms, me, st, region=None, signature=None)`` returns the next:
    {params (the whole S), region (of the frame in use), how (announced,
    identified, nearest, kept), changes [{rule, param, from, to, reason}]}.
    The supervision is a session of ``db`` (learner "supervisor", a trial per
    window); ``end()`` (or leaving a ``with`` block) closes it, failed when an
    exception is on its way out.
    """

    def __init__(self, db: Union[str, "os.PathLike[str]"] = "adaptune.sqlite", *,
                 region: Optional[str] = None, scenario: Optional[str] = None,
                 rules: Optional[str] = None, tuning_rules: bool = True):
        self._s = _core.Supervisor(os.fspath(db), region or "", os.fspath(scenario or ""),
                                   rules or "", bool(tuning_rules))

    @property
    def start(self) -> dict:
        return self._s.start

    @property
    def session(self) -> int:
        return self._s.session

    @property
    def windows(self) -> int:
        return self._s.windows

    @property
    def notes(self) -> list:
        return self._s.notes

    def step(self, t: float, rms: float, me: float, st: float, *,
             region: Optional[str] = None, signature: Optional[Mapping[str, float]] = None) -> dict:
        return self._s.step(float(t), float(rms), float(me), float(st), region or "",
                            None if signature is None else dict(signature))

    def end(self, ok: bool = True, message: str = "") -> None:
        self._s.end(bool(ok), message)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.end(exc is None, "" if exc is None else f"{type(exc).__name__}: {exc}")
        return False
