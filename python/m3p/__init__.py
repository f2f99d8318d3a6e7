"""m3p from Python: episodes, registries, studies and planners written in Python (profiles/PYTHON.md).

    import m3p
    rec = m3p.run(scenario="six_corridor", planner="nbm3p", seed=3, mission="recover")
    rec["success"], rec["steps"]                  # the record of `m3p run --json`, as Python data

    def safest(belief, candidates, world):        # a planner written in Python
        return min(range(len(candidates)), key=lambda j: candidates[j]["risk"])
    m3p.run(planner=safest, seed=3, mission="recover")

    df = m3p.study("my_profile.yaml", db="results.db", jobs=2)   # a pandas DataFrame of the trials
    df = m3p.load("results.db")

The episode runs in the C++ core (m3p._m3p) with the GIL released; a planner function is called with
the GIL held, on the calling thread, once per decision. Bad arguments raise TypeError or ValueError
naming the argument and what was expected.
"""

import json
import numbers
import os
import sqlite3
import subprocess

from . import _m3p
from . import _layout

__all__ = ["run", "scenarios", "planners", "params", "registered", "study", "load", "executable", "__version__"]
__version__ = _m3p.version

MAX_THREADS = 1024  # bench/cli/commands.hpp, kMaxThreads
MISSIONS = ("full", "recover")


def _fail(function, argument, expected, got, error=ValueError):
    raise error(f"m3p.{function}: {argument}: expected {expected}, got {got!r}")


def _check_str(function, argument, value):
    if not isinstance(value, str):
        _fail(function, argument, "a string", value, TypeError)
    return value


def _check_int(function, argument, value, lo, hi, what):
    # bool is an int in Python: True would silently be seed 1.
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        _fail(function, argument, what, value, TypeError)
    if not lo <= int(value) <= hi:
        _fail(function, argument, what, value)
    return int(value)


def _param_text(name, value):
    """A `set` value as the text `m3p run --set NAME=VALUE` takes."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))  # the shortest text that reads back as the same double
    if isinstance(value, str):
        return value
    _fail("run", f"set[{name!r}]", "a number, a bool or a string", value, TypeError)


def _kidnap_text(kidnap):
    if isinstance(kidnap, str):
        return kidnap
    if isinstance(kidnap, (list, tuple)) and len(kidnap) == 3 and all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) for v in kidnap):
        return ",".join(repr(float(v)) for v in kidnap)
    _fail("run", "kidnap", "'paper', 'random', 'random_seeing', 'x,y,theta' or a sequence (x, y, theta)",
          kidnap, TypeError)


def run(scenario="six_corridor", planner="nbm3p", seed=1, mission="full", kidnap="paper", threads=0, set=None,
        base="nbm3p"):
    """One episode; returns its record (a dict), the one `m3p run --json` writes for the same arguments.

    scenario  a built-in scenario (m3p.scenarios()), a generated world ('rooms:8') or a path (.yaml, .xml)
    planner   a planner preset or registered planner (m3p.planners()), or a function
              f(belief, candidates, world) -> candidate index (or None: the base planner's choice) that
              chooses among the candidates of `base` at every decision (profiles/PYTHON.md)
    seed      integer in [0, 2**64 - 1]: the episode is a function of it
    mission   'full' (FIRM, the kidnapping, the recovery, FIRM to the goal) or 'recover' (the recovery)
    kidnap    'paper' (the scenario's pose), 'random', 'random_seeing', or (x, y, theta)
    threads   worker threads, 0 for all hardware threads (the record does not depend on it)
    set       {parameter: value} on top of the preset (m3p.params())
    base      with a planner function: the preset whose candidates it chooses among
    """
    _check_str("run", "scenario", scenario)
    if callable(planner):
        fn, preset = planner, _check_str("run", "base", base)
    elif isinstance(planner, str):
        fn, preset = None, planner
    else:
        _fail("run", "planner", "a planner name (m3p.planners()) or a function f(belief, candidates, world)",
              planner, TypeError)
    seed = _check_int("run", "seed", seed, 0, 2**64 - 1, "an integer in [0, 2**64 - 1]")
    _check_str("run", "mission", mission)
    if mission not in MISSIONS:
        _fail("run", "mission", "'full' or 'recover'", mission)
    kidnap = _kidnap_text(kidnap)
    threads = _check_int("run", "threads", threads, 0, MAX_THREADS,
                         f"0 (all hardware threads) or an integer in [1, {MAX_THREADS}]")
    if set is None:
        set = {}
    if not isinstance(set, dict):
        _fail("run", "set", "a dict {parameter: value}", set, TypeError)
    overrides = []
    for name, value in set.items():
        if not isinstance(name, str):
            _fail("run", "set", "parameter names as strings", name, TypeError)
        overrides.append((name, _param_text(name, value)))
    return json.loads(_m3p.run_json(scenario, preset, overrides, seed, mission, kidnap, threads, fn))


def scenarios():
    """The built-in scenario names."""
    return list(_m3p.scenarios())


def planners():
    """The planners m3p.run(planner=NAME) takes: dicts with name, doc, set (the preset's parameters) and preset
    (False for a registered planner without a preset of its own)."""
    return list(_m3p.planners())


def registered():
    """The registered planners and beliefs: dicts with kind, name, doc, reference and reads (the parameters)."""
    return list(_m3p.registered())


def _typed(kind, text):
    if kind == "real":
        return float(text)
    if kind == "int":
        return int(text)
    if kind == "bool":
        return text == "true"
    return text


def params():
    """Every parameter of an episode's configuration, in `m3p params` order: dicts with name, kind ('real',
    'int', 'bool', 'choice'), default (as a Python value), default_text (its canonical text, as the results
    database stores it), unit, min, max, choices, readers (what reads it) and doc."""
    out = []
    for p in _m3p.params():
        p = dict(p)
        p["default_text"] = p["default"]
        p["default"] = _typed(p["kind"], p["default"])
        out.append(p)
    return out


def executable():
    """The m3p program this package belongs to: $M3P_EXECUTABLE, else the installed P/bin/m3p (or the build
    tree's m3p for the build tree's package)."""
    env = os.environ.get("M3P_EXECUTABLE")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    path = _layout.EXECUTABLE if os.path.isabs(_layout.EXECUTABLE) else os.path.join(here, _layout.EXECUTABLE)
    return os.path.normpath(path)


def study(profile, db=None, out=None, jobs=None, trials=None, threads=None, fresh=False, resume=False,
          report=False, pictures=False, quiet=True):
    """Runs `m3p study PROFILE` (a built-in study name or a profile YAML path) and returns m3p.load(db).

    db / out  the results database, or the output folder (its results.db): one of them is required
    jobs      trials at once (default: the cores / threads per trial); trials: seeds per setting;
    threads   threads inside each trial; fresh / resume: as `m3p study --fresh / --resume`;
    report    write the report (DIR/report next to the database); pictures: store episode pictures
    """
    _check_str("study", "profile", profile)
    if db is None and out is None:
        _fail("study", "db", "the results database's path (or out=FOLDER)", db, TypeError)
    args = [executable(), "study", profile]
    if db is not None:
        args += ["--db", os.fspath(db)]
    if out is not None:
        args += ["--out", os.fspath(out)]
    for name, value in (("jobs", jobs), ("trials", trials), ("threads", threads)):
        if value is not None:
            lo = 0 if name == "threads" else 1
            _check_int("study", name, value, lo, MAX_THREADS if name != "trials" else 2**31 - 1,
                       f"an integer >= {lo}")
            args += [f"--{name}", str(int(value))]
    for flag, on in (("--fresh", fresh), ("--resume", resume), ("--no-report", not report),
                     ("--no-pictures", not pictures), ("--quiet", quiet)):
        if on:
            args.append(flag)
    if not os.path.exists(args[0]):
        raise RuntimeError(f"m3p.study: the m3p program is missing: {args[0]} (set M3P_EXECUTABLE)")
    done = subprocess.run(args, stdout=subprocess.PIPE if quiet else None, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        message = (done.stderr or "").strip() or f"exit code {done.returncode}"
        raise (ValueError if done.returncode == 2 else RuntimeError)(f"m3p.study: {message}")
    return load(db if db is not None else os.path.join(out, "results.db"))


_STUDY_COLUMNS = ("name", "profile_source", "profile_hash", "git_commit", "git_dirty", "m3p_version", "host",
                  "cpu_model", "cores", "compiler", "build_type", "command", "jobs", "shard", "started_at",
                  "finished_at")


def load(db, records=False):
    """The trials of a results database as a pandas DataFrame, one row per trial: the trials table's columns
    (profiles/STUDIES.md), the configuration (configuration_name, configuration_preset,
    configuration_fingerprint, configuration_overrides, and config: {parameter: value} of every parameter),
    and the provenance of the study run that made it (study_name, study_git_commit, study_host, ...).
    records=True turns record_json into the record (a dict)."""
    import pandas as pd  # imported here: run() and the registries do not need pandas

    path = os.fspath(db)
    if not os.path.isfile(path):
        _fail("load", "db", "an existing results database", path)
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not {"trials", "studies", "configurations", "config_params"} <= tables:
                _fail("load", "db", "an m3p results database (tables trials, studies, configurations)", path)
            trials = pd.read_sql_query("SELECT * FROM trials ORDER BY id", con)
            configs = pd.read_sql_query(
                "SELECT id AS configuration_id, name AS configuration_name, preset AS configuration_preset, "
                "fingerprint AS configuration_fingerprint, overrides AS configuration_overrides FROM configurations",
                con)
            params = {}
            for cid, name, value in con.execute(
                    "SELECT configuration_id, name, value FROM config_params ORDER BY configuration_id, rowid"):
                params.setdefault(cid, {})[name] = value
            studies = pd.read_sql_query(
                "SELECT id AS study_id, " + ", ".join(f"{c} AS study_{c}" for c in _STUDY_COLUMNS) + " FROM studies",
                con)
        finally:
            con.close()
    except sqlite3.DatabaseError as e:
        raise ValueError(f"m3p.load: db: expected an m3p results database, got {path!r} ({e})") from e
    configs["config"] = [params.get(c, {}) for c in configs["configuration_id"]]
    df = trials.merge(configs, how="left", on="configuration_id").merge(studies, how="left", on="study_id")
    if records and "record_json" in df:
        df["record"] = [json.loads(r) if isinstance(r, str) else None for r in df["record_json"]]
    df.attrs["db"] = path
    return df
