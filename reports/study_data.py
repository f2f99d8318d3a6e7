"""Reading an m3p results database for the report, and refusing a damaged one.

load(path) returns the database's contents as plain Python values, after checking everything the
report reads: that the file is a SQLite database that passes SQLite's own quick_check, has the
schema m3p writes (bench/store/results_db.cpp; profiles/STUDIES.md) at version 1 or 2, and that every
value the report uses has its column's type and range. Anything else raises BadDatabase with one
line that names the file, where the problem is and what was expected; study_report.py prints it and
exits 2. Nothing is written.
"""

import json
import math
import os
import shlex
import sqlite3
import zlib
from collections import defaultdict

SCHEMA_VERSIONS = ("1", "2", "3", "4", "5")  # version 1: no particle-filter columns (the comparison section is left
# out); version 3: the trial_columns table (every column's type, unit and doc: bench/store/trial_columns.cpp);
# version 4: the optimal bound's columns (oracle_*, competitive_ratio*); version 5: trial_phases and
# trial_traces (`m3p study --trace`) and studies.trials_elapsed_s
STATUSES = ("ok", "error", "crash", "timeout", "memory", "interrupted")  # bench/store/trial_columns.cpp
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class BadDatabase(Exception):
    """A database the report cannot read: str() is the one line to print (SQLite's messages can quote
    a damaged file's bytes: what is not printable is escaped, so that the line stays one line)."""

    def __init__(self, message):
        super().__init__("".join(c if c.isprintable() else ascii(c)[1:-1] for c in str(message)))


def recover_hint(db):
    """How SQLite may recover a damaged file with Debian's sqlite3 (no .recover there): the same words
    as m3p's (bench/store/sqlite.cpp, RecoverHint)."""
    return (f"SQLite may recover what is readable with `sqlite3 {shlex.quote(db)} .dump | "
            "sed '$s/^ROLLBACK;.*/COMMIT;/' | sqlite3 fixed.db`")


def _sqlite_problem(db, e):
    """The one line for an sqlite3 error that is the file's (damaged, locked, unreadable), else None."""
    name = getattr(e, "sqlite_errorname", "")  # Python 3.11: SQLite's result code, e.g. SQLITE_CORRUPT
    text = str(e)
    if name.startswith("SQLITE_CORRUPT") or name.startswith("SQLITE_NOTADB") or "malformed" in text:
        return f"{db}: damaged database: {text}: {recover_hint(db)}"
    if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in text:
        return f"{db}: in use by another process ({text}): wait for it to finish"
    if name.startswith(("SQLITE_IOERR", "SQLITE_CANTOPEN", "SQLITE_PERM", "SQLITE_NOMEM")):
        return f"{db}: cannot read ({text})"
    return None


# The columns the report reads, with their kind: "int", "real", "text", "bool" (0 or 1), "id"
# (an integer row id); `None` is allowed where the schema allows NULL (most result columns: a
# trial that failed before producing a record has none). "nonneg" marks values that are counts,
# lengths or durations.
STUDY_COLUMNS = {
    "id": ("id", False), "name": ("text", False), "git_commit": ("text", True), "git_dirty": ("bool", True),
    "host": ("text", True), "cpu_model": ("text", True), "cores": ("int", True), "compiler": ("text", True),
    "build_type": ("text", True), "jobs": ("int", True), "shard": ("text", True), "trials_run": ("int", True),
    "started_at": ("text", True), "finished_at": ("text", True),
}
PHASE_COLUMNS = {
    "trial_id": ("int", False), "phase": ("text", False), "instances": ("nonneg_int", False),
    "tasks": ("nonneg_int", False), "work_s": ("nonneg_real", False), "span_s": ("nonneg_real", False),
    "wall_s": ("nonneg_real", False),
}
CONFIG_COLUMNS = {
    "id": ("id", False), "name": ("text", False), "preset": ("text", False), "fingerprint": ("text", False),
    "overrides": ("text", False),
}
TRIAL_COLUMNS = {
    "id": ("id", False), "study_id": ("int", False), "trial_index": ("int", False),
    "scenario": ("text", False), "mission": ("text", False), "kidnap": ("text", False),
    "planner": ("text", False), "configuration_id": ("int", True), "seed": ("int", False),
    "threads": ("int", False), "status": ("text", False), "error": ("text", True),
    "success": ("bool", True), "correct": ("bool", True), "wrong_localization": ("bool", True),
    "collided": ("bool", True), "termination": ("text", True),
    "recovery_steps": ("nonneg_int", True), "recovery_distance_m": ("nonneg_real", True),
    "belief_generation_s": ("nonneg_real", True), "targets_s": ("nonneg_real", True),
    "candidates_s": ("nonneg_real", True), "rollouts_s": ("nonneg_real", True),
    "planning_compute_s": ("nonneg_real", True), "peak_rss_kb": ("nonneg_int", True),
    "refinements": ("nonneg_int", True), "refinements_rejected": ("nonneg_int", True),
    "concurrent_max": ("nonneg_int", True), "host": ("text", True), "record_json": ("text", True),
}
TRIAL_COLUMNS_V2 = {
    "belief": ("text", True), "belief_update_per_step_s": ("nonneg_real", True),
    "particles_mean": ("nonneg_real", True), "shadow_pf": ("bool", True), "shadow_correct": ("bool", True),
    "shadow_wrong": ("bool", True), "shadow_localized_step": ("nonneg_int", True),
    "shadow_step_compute_per_step_s": ("nonneg_real", True), "shadow_initial_compute_s": ("nonneg_real", True),
    "shadow_particles_mean": ("nonneg_real", True),
}
# For a trial with status ok, the outcome columns the statistics rest on must be present.
OK_TRIAL_REQUIRED = ("success", "recovery_steps", "recovery_distance_m")


def _check(db, where, column, kind, nullable, value):
    """Raises BadDatabase unless value fits kind."""
    if value is None:
        if nullable:
            return
        raise BadDatabase(f"{db}: {where}: {column}: expected a value, got NULL")
    base = kind.replace("nonneg_", "")
    ok = True
    if base in ("int", "id"):
        ok = isinstance(value, int)
    elif base == "bool":
        ok = isinstance(value, int) and value in (0, 1)
    elif base == "real":
        ok = isinstance(value, (int, float)) and math.isfinite(value)
    elif base == "text":
        ok = isinstance(value, str)
    if not ok:
        expected = {"int": "an integer", "id": "an integer", "bool": "0 or 1", "real": "a finite number",
                    "text": "text"}[base]
        raise BadDatabase(f"{db}: {where}: {column}: expected {expected}, got {value!r:.40}")
    if kind.startswith("nonneg_") and value < 0:
        raise BadDatabase(f"{db}: {where}: {column}: expected a value >= 0, got {value!r}")


def _rows(con, db, sql, table):
    try:
        return [dict(r) for r in con.execute(sql)]
    except sqlite3.Error as e:
        text = str(e)
        if text.startswith("Could not decode to UTF-8"):
            column = text.split("column ", 1)[1].split(" with", 1)[0] if "column " in text else "?"
            raise BadDatabase(f"{db}: damaged database: table {table}: column {column}: a text value is not "
                              "UTF-8") from None
        problem = _sqlite_problem(db, e)
        if problem:
            raise BadDatabase(problem) from None
        raise BadDatabase(f"{db}: table {table}: {e} (expected m3p's schema, profiles/STUDIES.md)") from None


def _columns(con, table):
    return {r[1] for r in con.execute(f"SELECT * FROM pragma_table_info('{table}')")}


def _require_columns(con, db, table, names):
    have = _columns(con, table)
    if not have:
        raise BadDatabase(f"{db}: no table '{table}' (expected an m3p results database, profiles/STUDIES.md)")
    missing = [n for n in names if n not in have]
    if missing:
        raise BadDatabase(f"{db}: table {table}: missing column(s) {', '.join(missing)} "
                          "(expected m3p's schema, profiles/STUDIES.md)")


def load(db_path):
    """The Contents of the database at db_path, checked; raises BadDatabase."""
    if not os.path.exists(db_path):
        raise BadDatabase(f"{db_path}: no such results database")
    if not os.path.isfile(db_path):
        raise BadDatabase(f"{db_path}: expected a results database file, got a directory")
    try:
        with open(db_path, "rb") as f:
            head = f.read(16)
    except OSError as e:
        raise BadDatabase(f"{db_path}: cannot read: {e.strerror}") from None
    if head != b"SQLite format 3\x00":
        what = "an empty file" if not head else "not an SQLite database"
        raise BadDatabase(f"{db_path}: {what} (expected an m3p results database)")
    try:
        con = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
    except sqlite3.Error as e:
        raise BadDatabase(f"{db_path}: cannot open: {e}") from None
    try:
        return _load(con, db_path)
    except sqlite3.Error as e:
        raise BadDatabase(_sqlite_problem(db_path, e) or f"{db_path}: damaged database: {e}") from None
    except UnicodeDecodeError as e:
        raise BadDatabase(f"{db_path}: damaged database: a text value is not UTF-8 ({e.reason} at byte "
                          f"{e.start})") from None
    finally:
        con.close()


def load_trace(db_path, trial_id):
    """The task trace stored for the trial (a Chrome trace-event JSON document, parsed); raises
    BadDatabase where it cannot be read back."""
    con = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
    try:
        row = con.execute("SELECT json_bytes, json_zlib FROM trial_traces WHERE trial_id = ?", (trial_id,)).fetchone()
    except sqlite3.Error as e:
        raise BadDatabase(_sqlite_problem(db_path, e) or f"{db_path}: damaged database: {e}") from None
    finally:
        con.close()
    where = f"{db_path}: trial_traces row of trial {trial_id}"
    if row is None:
        raise BadDatabase(f"{where}: missing")
    if not isinstance(row[1], bytes):
        raise BadDatabase(f"{where}: json_zlib: expected zlib-compressed JSON, got {type(row[1]).__name__}")
    try:
        text = zlib.decompress(row[1])
    except zlib.error as e:
        raise BadDatabase(f"{where}: json_zlib: expected zlib-compressed JSON ({e})") from None
    if len(text) != row[0]:
        raise BadDatabase(f"{where}: json_zlib: expected {row[0]} bytes (json_bytes), got {len(text)}")
    try:
        doc = json.loads(text)
        if not isinstance(doc, dict) or not isinstance(doc.get("traceEvents"), list):
            raise ValueError("no traceEvents list")
    except (ValueError, UnicodeDecodeError) as e:
        raise BadDatabase(f"{where}: expected a Chrome trace-event JSON document ({e})") from None
    return doc


def _load(con, db):
    con.row_factory = sqlite3.Row
    check = [r[0] for r in con.execute("PRAGMA quick_check")]
    if check != ["ok"]:
        raise BadDatabase(f"{db}: damaged database: SQLite's quick_check says {check[0]!r:.120}"
                          + (f" (and {len(check) - 1} more)" if len(check) > 1 else "") + f": {recover_hint(db)}")
    _require_columns(con, db, "meta", ["key", "value"])
    version = con.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
    if version is None or version[0] not in SCHEMA_VERSIONS:
        got = "none" if version is None else repr(version[0])
        raise BadDatabase(f"{db}: meta: schema_version: expected {' or '.join(SCHEMA_VERSIONS)}, got {got}")
    version = version[0]
    trial_columns = dict(TRIAL_COLUMNS)
    if version != "1":
        trial_columns.update(TRIAL_COLUMNS_V2)
    # The columns' units and docs, as the database declares them (version 3 on; older ones: by suffix).
    units = {}
    if version not in ("1", "2"):
        _require_columns(con, db, "trial_columns", ["name", "type", "unit", "doc"])
        for name, unit in con.execute("SELECT name, unit FROM trial_columns"):
            if not isinstance(name, str) or not isinstance(unit, str):
                raise BadDatabase(f"{db}: trial_columns: name, unit: expected text, got {name!r:.40}, {unit!r:.40}")
            units[name] = unit
    _require_columns(con, db, "studies", STUDY_COLUMNS)
    _require_columns(con, db, "configurations", CONFIG_COLUMNS)
    _require_columns(con, db, "config_params", ["configuration_id", "name", "value"])
    _require_columns(con, db, "trials", trial_columns)
    _require_columns(con, db, "mode_counts", ["trial_id", "step", "modes"])
    _require_columns(con, db, "pictures", ["id", "caption", "png"])

    studies = _rows(con, db, "SELECT * FROM studies ORDER BY id", "studies")
    for s in studies:
        for c, (kind, nullable) in STUDY_COLUMNS.items():
            _check(db, f"studies row {s.get('id')}", c, kind, nullable, s[c])
    configs = _rows(con, db, "SELECT * FROM configurations ORDER BY id", "configurations")
    for c in configs:
        where = f"configurations row {c.get('id')}"
        for col, (kind, nullable) in CONFIG_COLUMNS.items():
            _check(db, where, col, kind, nullable, c[col])
        try:
            ov = json.loads(c["overrides"])
            if not isinstance(ov, list) or not all(isinstance(x, list) and len(x) == 2 for x in ov):
                raise ValueError
        except ValueError:
            raise BadDatabase(f"{db}: {where} ({c['name']}): overrides: expected a JSON list of [name, value], "
                              f"got {c['overrides']!r:.40}") from None
        c["overrides_list"] = ov
    config_ids = {c["id"] for c in configs}
    trials = _rows(con, db,
                   "SELECT t.*, c.preset AS preset, c.overrides AS overrides FROM trials t "
                   "LEFT JOIN configurations c ON c.id = t.configuration_id ORDER BY t.trial_index, t.id", "trials")
    for t in trials:
        where = f"trials row {t.get('id')}"
        for col, (kind, nullable) in trial_columns.items():
            _check(db, where, col, kind, nullable, t[col])
        if t["status"] not in STATUSES:
            raise BadDatabase(f"{db}: {where}: status: expected one of {', '.join(STATUSES)}, got {t['status']!r:.40}")
        if t["status"] == "ok":
            for col in OK_TRIAL_REQUIRED:
                if t[col] is None:
                    raise BadDatabase(f"{db}: {where}: {col}: expected a value for a trial with status ok, got NULL")
        if t["configuration_id"] is not None and t["configuration_id"] not in config_ids:
            raise BadDatabase(f"{db}: {where}: configuration_id: expected a row of configurations, "
                              f"got {t['configuration_id']}")
        if t["threads"] < 1:
            raise BadDatabase(f"{db}: {where}: threads: expected >= 1, got {t['threads']}")
        if t["overrides"] is not None:
            try:
                t["overrides_list"] = json.loads(t["overrides"])
            except ValueError:
                t["overrides_list"] = []
        else:
            t["overrides_list"] = []
        if version == "1":
            for col in TRIAL_COLUMNS_V2:
                t.setdefault(col, None)
    # The paired comparisons take one trial per (setting, planner, seed). A database merged from runs
    # of different commits can hold a trial twice: the latest run's (highest study id) is used.
    latest = {}
    for t in trials:
        key = (t["scenario"], t["mission"], t["kidnap"], t["threads"], t["planner"], t["seed"])
        if key not in latest or (t["study_id"], t["id"]) > (latest[key]["study_id"], latest[key]["id"]):
            latest[key] = t
    kept = {id(t) for t in latest.values()}
    repeated = [t for t in trials if id(t) not in kept]
    trials = [t for t in trials if id(t) in kept]
    modes = defaultdict(list)
    for r in _rows(con, db, "SELECT trial_id, step, modes FROM mode_counts ORDER BY trial_id, step", "mode_counts"):
        for col in ("trial_id", "step", "modes"):
            _check(db, f"mode_counts row of trial {r['trial_id']}", col, "nonneg_int", False, r[col])
        modes[r["trial_id"]].append((r["step"], r["modes"]))
    pictures = _rows(con, db, "SELECT * FROM pictures ORDER BY id", "pictures")
    for p in pictures:
        where = f"pictures row {p.get('id')}"
        if not isinstance(p["png"], bytes) or not p["png"].startswith(PNG_SIGNATURE):
            raise BadDatabase(f"{db}: {where}: png: expected a PNG image")
        _check(db, where, "caption", "text", True, p["caption"])
        p["caption"] = p["caption"] or ""
    params = defaultdict(dict)
    for r in _rows(con, db, "SELECT configuration_id, name, value FROM config_params WHERE name IN "
                   "('planner', 'belief', 'pf.particles_min', 'pf.particles_max', 'shadow_pf.enabled')",
                   "config_params"):
        _check(db, f"config_params row of configuration {r['configuration_id']}", "value", "text", False, r["value"])
        params[r["configuration_id"]][r["name"]] = r["value"]
    for c in configs:
        c["params"] = params.get(c["id"], {})
        v = c["params"].get("pf.particles_min")
        if v is not None:
            try:
                c["particles_min"] = int(float(v))
            except ValueError:
                raise BadDatabase(f"{db}: config_params of configuration {c['id']}: pf.particles_min: expected a "
                                  f"number, got {v!r:.40}") from None
    phases = defaultdict(list)
    traced = {}
    if version not in ("1", "2", "3", "4"):
        _require_columns(con, db, "studies", ["trials_elapsed_s"])
        for s in studies:
            _check(db, f"studies row {s.get('id')}", "trials_elapsed_s", "nonneg_real", True, s["trials_elapsed_s"])
        _require_columns(con, db, "trial_phases", list(PHASE_COLUMNS))
        _require_columns(con, db, "trial_traces", ["trial_id", "events", "json_bytes", "json_zlib"])
        for r in _rows(con, db, "SELECT * FROM trial_phases ORDER BY trial_id, work_s DESC", "trial_phases"):
            for col, (kind, nullable) in PHASE_COLUMNS.items():
                _check(db, f"trial_phases row of trial {r['trial_id']}", col, kind, nullable, r[col])
            phases[r["trial_id"]].append(r)
        for r in _rows(con, db, "SELECT trial_id, events, json_bytes FROM trial_traces ORDER BY trial_id",
                       "trial_traces"):
            for col in ("trial_id", "events", "json_bytes"):
                _check(db, f"trial_traces row of trial {r['trial_id']}", col, "nonneg_int", False, r[col])
            traced[r["trial_id"]] = r
    else:
        for s in studies:
            s["trials_elapsed_s"] = None
    return Contents(studies=studies, trials=trials, repeated=repeated, modes=modes, pictures=pictures,
                    configs=configs, version=version, units=units, phases=phases, traced=traced, path=db)


class Contents:
    """What load() read: studies, trials (one per setting, planner and seed), repeated (the older
    copies of trials stored twice, left out), modes (trial id -> [(step, modes)]), pictures, configs
    (each with its `params` and `overrides_list`), version (the schema version, "1" to "3"), units
    (column -> unit, from the database's trial_columns table)."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def unit(self, column):
        """The column's unit as the database declares it (older databases: read off its name)."""
        if column in self.units:
            return self.units[column]
        for suffix, unit in (("_m", "m"), ("_s", "s"), ("_rad", "rad"), ("_kb", "KiB")):
            if column.endswith(suffix):
                return unit
        return "steps" if column.endswith("steps") else ""
