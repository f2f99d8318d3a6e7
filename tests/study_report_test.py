"""The study report (reports/study_report.py) on a results database of known contents.

The database is made here with the schema the C++ writes (the SQL of bench/store/results_db.cpp,
read from the source, so that the two cannot drift apart) and filled with trials whose statistics
are known in closed form (worked in the comments); the test runs the report script as `m3p report`
does and checks its summary, its tables and comparisons.csv against them. Then it damages the
database in every way it can think of and checks that the report exits 2 with one line naming the
file, never a traceback, and writes nothing. Run by CTest (tests/CMakeLists.txt: study_report_test).
"""

import csv
import itertools
import os
import random
import re
import shutil
import sqlite3
import subprocess
import sys

import pytest

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
REPORT = os.path.join(ROOT, "reports", "study_report.py")
RESULTS_DB_CPP = os.path.join(ROOT, "bench", "store", "results_db.cpp")
TRIAL_COLUMNS_CPP = os.path.join(ROOT, "bench", "store", "trial_columns.cpp")
sys.path.insert(0, os.path.join(ROOT, "reports"))
import study_stats  # noqa: E402  (only for Newcombe's interval, checked against published values elsewhere)

SEEDS = list(range(1, 13))
SHADOW_SEEDS = list(range(101, 113))
DELTA = [5, 5, 10, -3, 0, 7, 7, 7, 12, 20, 15, 9]  # slow - good steps, per seed 1..12: ties and a zero


def schema_sql():
    """The CREATE statements the C++ writes: kSchemaTemplate of bench/store/results_db.cpp with the trial
    columns declared in bench/store/trial_columns.cpp (in their order)."""
    src = open(RESULTS_DB_CPP, encoding="utf-8").read()
    decl = open(TRIAL_COLUMNS_CPP, encoding="utf-8").read()
    cols = re.findall(r'(?:TRIAL|RECORD)\(\s*"(\w+)",\s*"(\w+)"', decl)
    assert len(cols) >= 60, "the trial columns were not found in trial_columns.cpp"
    template = re.search(r'kSchemaTemplate = R"sql\((.*?)\)sql"', src, re.S).group(1)
    traces = re.search(r'kTraceTablesSql = R"sql\((.*?)\)sql"', src, re.S).group(1)
    return template.replace("%TRIAL_COLUMNS%", ", ".join(f"{n} {t}" for n, t in cols)).replace("%TRACE_TABLES%",
                                                                                                  traces)


def trial_column_units():
    """(name, type, unit) of every column declared in bench/store/trial_columns.cpp."""
    decl = open(TRIAL_COLUMNS_CPP, encoding="utf-8").read()
    return re.findall(r'(?:TRIAL|RECORD)\(\s*"(\w+)",\s*"(\w+)",\s*"([^"]*)"', decl)


def tiny_png():
    import matplotlib
    matplotlib.use("Agg")
    import io
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=20)
    plt.close(fig)
    return buf.getvalue()


def make_database(path):
    """Setting 1 (six_corridor, recover, paper), seeds 1-12, planners in this order:
      good: succeeds on every seed, steps 200 + 10 s, distance 20 + s m;
      slow: succeeds on every seed, steps good + DELTA[s], distance good + DELTA[s] / 4;
      bad:  succeeds on seeds 1-3 (steps good + 50, distance good + 2), fails on 4-11 (step limit),
            seed 12 an error row;
      same: identical to good.
    Setting 2 (six_corridor, recover, random), seeds 101-112: one planner, `watched`, with the
    shadow particle filter (1,000 particles) beside it: the mixture localizes correctly at step 300 + i
    on each; the filter first on 3 (step 250), at the same step on 1, and never on 8."""
    con = sqlite3.connect(path)
    con.executescript(schema_sql())
    con.execute("INSERT INTO meta VALUES ('schema_version', '3')")
    con.executemany("INSERT INTO trial_columns VALUES (?, ?, ?, '', 1, 1)", trial_column_units())
    con.execute("INSERT INTO studies(id, name, profile_text, profile_hash, git_commit, git_dirty, host, cpu_model, "
                "cores, compiler, build_type, jobs, trials_planned, trials_run, started_at, finished_at) VALUES "
                "(1, 'known', 'name: known', 'h', 'abcdef1234567890', 0, 'testhost', 'CPU', 2, 'GCC', 'Release', 1, "
                "60, 60, '2026-01-01T00:00:00Z', '2026-01-01T00:10:00Z')")
    planners = ["good", "slow", "bad", "same", "watched"]
    for i, name in enumerate(planners, start=1):
        con.execute("INSERT INTO configurations VALUES (?, ?, 'nbm3p', ?, ?)",
                    (i, name, f"fp{i}", '[["execution.max_steps", "6000"]]' if name != "watched" else
                     '[["shadow_pf.enabled", "true"]]'))
        params = {"planner": "random" if name == "bad" else "nbm3p", "belief": "gmm"}
        if name == "watched":
            params.update({"shadow_pf.enabled": "true", "pf.particles_min": "1000"})
        for k, v in params.items():
            con.execute("INSERT INTO config_params VALUES (?, ?, ?)", (i, k, v))
    cols = ["study_id", "trial_key", "trial_index", "scenario", "mission", "kidnap", "planner", "configuration_id",
            "seed", "threads", "status", "error", "success", "localized", "correct", "wrong_localization", "collided",
            "termination", "steps", "recovery_steps", "distance_m", "recovery_distance_m", "planning_compute_s",
            "belief_generation_s", "targets_s", "candidates_s", "rollouts_s", "peak_rss_kb", "belief",
            "belief_update_per_step_s", "shadow_pf", "shadow_localized", "shadow_localized_step", "shadow_correct",
            "shadow_wrong", "shadow_step_compute_per_step_s", "shadow_initial_compute_s", "shadow_particles_mean",
            "concurrent_max", "host", "jobs"]
    index = 0

    def trial(setting, planner, seed, **v):
        nonlocal index
        scenario, mission, kidnap = setting
        row = {"study_id": 1, "trial_key": f"{scenario}|{mission}|{kidnap}|{planner}|{seed}|t1", "trial_index": index,
               "scenario": scenario, "mission": mission, "kidnap": kidnap, "planner": planner,
               "configuration_id": planners.index(planner) + 1, "seed": seed, "threads": 1, "status": "ok",
               "belief": "gmm", "shadow_pf": 0, "concurrent_max": 1, "host": "testhost", "jobs": 1,
               "planning_compute_s": 0.1 + 0.01 * seed, "belief_generation_s": 0.05, "targets_s": 0.01,
               "candidates_s": 0.01, "rollouts_s": 0.02, "peak_rss_kb": 20480, "belief_update_per_step_s": 2e-6}
        row.update(v)
        index += 1
        con.execute(f"INSERT INTO trials({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                    [row.get(c) for c in cols])

    def ok(steps, dist, success=True, **v):
        return dict(success=int(success), localized=int(success), correct=int(success), wrong_localization=0,
                    collided=0, termination="localized" if success else "step_limit", steps=steps,
                    recovery_steps=steps, distance_m=dist, recovery_distance_m=dist, **v)

    s1 = ("six_corridor", "recover", "paper")
    for s in SEEDS:  # seed-major, as m3p orders trials
        g_steps, g_dist = 200 + 10 * s, 20.0 + s
        trial(s1, "good", s, **ok(g_steps, g_dist))
        trial(s1, "slow", s, **ok(g_steps + DELTA[s - 1], g_dist + DELTA[s - 1] / 4))
        if s <= 3:
            trial(s1, "bad", s, **ok(g_steps + 50, g_dist + 2))
        elif s < 12:
            trial(s1, "bad", s, **ok(6000, 80.0, success=False))
        else:
            trial(s1, "bad", s, status="error", error="boom", planning_compute_s=None, belief_generation_s=None,
                  targets_s=None, candidates_s=None, rollouts_s=None, belief_update_per_step_s=None)
        trial(s1, "same", s, **ok(g_steps, g_dist))
    s2 = ("six_corridor", "recover", "random")
    for i, s in enumerate(SHADOW_SEEDS):
        steps = 300 + i
        if i < 3:
            shadow = dict(shadow_localized=1, shadow_localized_step=250, shadow_correct=1, shadow_wrong=0)
        elif i == 3:
            shadow = dict(shadow_localized=1, shadow_localized_step=steps, shadow_correct=1, shadow_wrong=0)
        else:
            shadow = dict(shadow_localized=0, shadow_localized_step=None, shadow_correct=0, shadow_wrong=0)
        trial(s2, "watched", s, shadow_pf=1, shadow_step_compute_per_step_s=2e-3, shadow_initial_compute_s=0.2,
              shadow_particles_mean=1500.0, **shadow, **ok(steps, 10.0 + i))
    con.execute("INSERT INTO pictures(study_id, trial_key, scenario, mission, kidnap, planner, caption, png) VALUES "
                "(1, 'k', 'six_corridor', 'recover', 'paper', 'good', 'a picture', ?)", (tiny_png(),))
    con.commit()
    con.close()


def run_report(db, out):
    return subprocess.run([sys.executable, "-B", REPORT, db, "--out", out], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    d = tmp_path_factory.mktemp("known")
    db = str(d / "known.db")
    make_database(db)
    out = str(d / "report")
    r = run_report(db, out)
    assert r.returncode == 0, r.stderr
    with open(os.path.join(out, "comparisons.csv"), newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    md = open(os.path.join(out, "report.md"), encoding="utf-8").read()
    return {"db": db, "out": out, "rows": rows, "md": md, "dir": d}


# ---------------------------------------------------------------- independent references

def brute_signed_rank_p(diffs):
    nz = [d for d in diffs if d != 0]
    absd = [abs(d) for d in nz]
    ranks = [sum(1 for y in absd if y < x) + (absd.count(x) + 1) / 2 for x in absd]
    mu = sum(ranks) / 2
    t = sum(r for r, d in zip(ranks, nz) if d > 0)
    hits = sum(1 for signs in itertools.product((0, 1), repeat=len(nz))
               if abs(sum(r for r, s in zip(ranks, signs) if s) - mu) >= abs(t - mu) - 1e-9)
    return hits / 2 ** len(nz)


def brute_hodges_lehmann(diffs):
    n = len(diffs)
    w = sorted((diffs[i] + diffs[j]) / 2 for i in range(n) for j in range(i, n))
    sums = [sum(r for r, s in zip(range(1, n + 1), signs) if s) for signs in itertools.product((0, 1), repeat=n)]
    k = max(t + 1 for t in range(len(w)) if sum(1 for x in sums if x <= t) / 2 ** n <= 0.025)
    m = len(w)
    est = w[m // 2] if m % 2 else (w[m // 2 - 1] + w[m // 2]) / 2
    return est, w[k - 1], w[m - k]


def row(rows, a, b, metric, kidnap="paper"):
    found = [r for r in rows if (r["planner_a"], r["planner_b"], r["metric"], r["kidnap"]) == (a, b, metric, kidnap)]
    assert len(found) == 1, (a, b, metric, kidnap)
    return found[0]


# ---------------------------------------------------------------- the numbers

def test_csv_has_every_comparison_once(known):
    rows = known["rows"]
    assert list(rows[0].keys())[:10] == ["setting", "planner_a", "planner_b", "metric", "n_pairs", "effect",
                                         "interval_low", "interval_high", "raw_p", "corrected_p"]
    # Setting 1: 6 pairs x (success, distance, steps); setting 2: the shadow comparison.
    assert len(rows) == 6 * 3 + 1
    assert {(r["planner_a"], r["planner_b"]) for r in rows if r["kidnap"] == "paper"} == {
        ("good", "slow"), ("good", "bad"), ("good", "same"), ("slow", "bad"), ("slow", "same"), ("bad", "same")}


def test_paired_shifts_with_ties_and_a_zero(known):
    rows = known["rows"]
    # good - slow steps = -DELTA: 11 nonzero, |d| midranks 1 (3), 2.5 x2 (5), 5 x3 (7), 7, 8, 9, 10, 11; the one
    # positive difference (+3, good slower on seed 4) has rank 1. P(T+ <= 1) = P(T+ in {0, 1}) = 2 / 2^11,
    # two-sided 4 / 2048 = 0.001953125.
    for metric, scale in (("steps", 1.0), ("distance_m", 0.25)):
        r = row(rows, "good", "slow", metric)
        diffs = [-d * scale for d in DELTA]
        assert float(r["raw_p"]) == 4 / 2048 == pytest.approx(brute_signed_rank_p(diffs), rel=1e-12)
        assert (int(r["n_pairs"]), int(r["informative_pairs"]), r["in_family"], r["a_better"]) == (12, 11, "1", "1")
        est, lo, hi = brute_hodges_lehmann(diffs)
        assert (float(r["effect"]), float(r["interval_low"]), float(r["interval_high"])) == \
            pytest.approx((est, lo, hi), abs=1e-12)
        # slow vs same is the same comparison the other way round.
        r2 = row(rows, "slow", "same", metric)
        assert float(r2["raw_p"]) == 4 / 2048 and r2["a_better"] == "-1"
        assert float(r2["effect"]) == pytest.approx(-est, abs=1e-12)


def test_success_differences(known):
    rows = known["rows"]
    # good vs bad: both succeeded on 3 seeds, good alone on 9 (seeds 4-11 failures, seed 12 an error
    # row), bad alone on 0: McNemar 2 P(X <= 0 | Bin(9)) = 2 / 512; difference 9 / 12.
    r = row(rows, "good", "bad", "success")
    assert float(r["raw_p"]) == 2 / 512
    assert float(r["effect"]) == 0.75
    lo, hi = study_stats.paired_rate_difference(3, 9, 0, 0)[1:]
    assert (float(r["interval_low"]), float(r["interval_high"])) == pytest.approx((lo, hi), rel=1e-12)
    assert row(rows, "bad", "same", "success")["a_better"] == "-1"
    # Identical planners: nothing to test, outside the family.
    for metric in ("success", "distance_m", "steps"):
        r = row(rows, "good", "same", metric)
        assert (r["in_family"], r["corrected_p"], float(r["raw_p"])) == ("0", "", 1.0)


def test_too_few_pairs_give_no_effect_and_stay_out_of_the_family(known):
    # good vs bad distance: 3 seeds where both succeeded, all -2 m (tied): raw p = 2 / 8, no shift.
    r = row(known["rows"], "good", "bad", "distance_m")
    assert (int(r["n_pairs"]), r["effect"], r["interval_low"], r["in_family"], r["corrected_p"]) == (3, "", "", "0", "")
    assert float(r["raw_p"]) == 0.25
    assert "too few trials" in r["note"]


def test_censored_shadow_comparison(known):
    r = [x for x in known["rows"] if x["metric"] == "localized_first"]
    assert len(r) == 1
    r = r[0]
    # Filter first on 3, mixture first on 8, the same step on 1: sign test of 3 vs 8,
    # 2 P(X <= 3 | Bin(11)) = 2 (1 + 11 + 55 + 165) / 2048 = 464 / 2048; difference (3 - 8) / 12.
    assert float(r["raw_p"]) == 464 / 2048
    assert float(r["effect"]) == pytest.approx(-5 / 12, rel=1e-12)
    assert (int(r["n_pairs"]), int(r["informative_pairs"]), r["in_family"], r["kidnap"]) == (12, 11, "1", "random")
    md = known["md"]
    assert "Censored data" in md
    assert "| particle filter, 1,000 particles (watched) | 12 | 3 | 1 | 8 | 0 |" in md
    assert "at least 8 of 12 episodes" in md


def test_holm_over_the_whole_report(known):
    # The family: steps and distance of good-slow and slow-same (4 x 4/2048), success of good-bad,
    # slow-bad and bad-same (3 x 2/512), the shadow's 464/2048: m = 8. Holm: 8, 7, 6, 5 x 4/2048 =
    # 0.015625, ... (running maximum 0.015625); 4, 3, 2 x 2/512 = 0.015625, 0.0117, 0.0078 (still
    # 0.015625); 1 x 464/2048 = 0.2265625.
    fam = [r for r in known["rows"] if r["in_family"] == "1"]
    assert len(fam) == 8
    for r in fam:
        expected = 464 / 2048 if r["metric"] == "localized_first" else 0.015625
        assert float(r["corrected_p"]) == pytest.approx(expected, rel=1e-12), r
    assert "(8 tests)" in known["md"]


# ---------------------------------------------------------------- the text

def summary_rows(md):
    start = md.index("## Summary")
    table = md[start:md.index("## How the comparisons are made")]
    return [line for line in table.splitlines() if line.startswith("| six_corridor")]


def test_summary_names_best_worse_and_cannot_tell(known):
    rows = summary_rows(known["md"])
    assert len(rows) == 4  # each setting: success and distance
    succ = [r for r in rows if "kidnap paper" in r and "| success |" in r][0]
    cells = [c.strip() for c in succ.split("|")[1:-1]]
    assert cells[0] == "six_corridor, mission recover, kidnap paper (seeds 1-12)"
    best, worse, unsure = cells[2], cells[3], cells[4]
    assert "good 12/12: better than bad (+75 pp" in best and "p = 0.016" in best
    assert "slow 12/12: better than bad" in best
    assert "same 12/12: better than bad" in best and "(identical to good)" in best
    assert worse.startswith("bad 3/12: worse than good (") and unsure == "\u2013"
    dist = [r for r in rows if "kidnap paper" in r and "| distance to localize |" in r][0]
    best, worse, unsure = [c.strip() for c in dist.split("|")[1:-1]][2:]
    assert best.startswith("good: better than slow (") and "same: better than slow" in best
    assert worse.startswith("slow: worse than good (") and "same" in worse
    assert unsure == "bad"  # 3 pairs: cannot tell
    other = [r for r in rows if "kidnap random" in r]
    assert all("(seeds 101-112)" in r and "watched: nothing to compare with" in r for r in other)


def test_medians_and_seeds(known):
    md = known["md"]
    # good's steps 210..320: median 265; n = 12: P(Bin(12) <= 2) = 79/4096 <= 0.025 < P(<= 3) = 299/4096, so
    # [x(3), x(10)] = [230, 300]. bad: 3 successes, too few.
    assert "| good | 12 | 12/12 = 100% [76, 100] | 0 | 0 | 0 | 265 [230, 300] | 26.5 [23.0, 30.0] |" in md
    assert "| bad | 12 | 3/12 = 25% [9, 53] | 0 | 0 | 1 | too few trials (n = 3) | too few trials (n = 3) |" in md
    assert "| six_corridor, mission recover, kidnap paper | 1-12 | 12 | every planner on every seed |" in md
    assert "| six_corridor, mission recover, kidnap random | 101-112 | 12 | every planner on every seed |" in md
    assert "bootstrap" not in md.lower()
    assert "Failed trials (9)" in md  # bad on seeds 4-12
    assert os.path.exists(os.path.join(known["out"], "index.html"))


# ---------------------------------------------------------------- damaged databases

def damaged(known, name, damage):
    """A copy of the known database with damage(path) applied."""
    path = str(known["dir"] / f"{name}.db")
    shutil.copyfile(known["db"], path)
    damage(path)
    return path


def sql(*statements):
    def apply(path):
        con = sqlite3.connect(path)
        for s in statements:
            con.execute(s)
        con.commit()
        con.close()
    return apply


def overwrite(offset, data):
    def apply(path):
        with open(path, "r+b") as f:
            f.seek(offset)
            f.write(data)
    return apply


def truncate(size):
    def apply(path):
        with open(path, "r+b") as f:
            f.truncate(size)
    return apply


def garble_table(table):
    """Overwrites the b-tree page header of the table's root page (damage SQLite itself can see)."""
    def apply(path):
        con = sqlite3.connect(path)
        root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = ?", (table,)).fetchone()[0]
        page_size = con.execute("PRAGMA page_size").fetchone()[0]
        con.close()
        overwrite((root - 1) * page_size, b"\x0b\xff\xff\xff\xff\x07\x00\x00")(path)
    return apply


def write_text(text):
    def apply(path):
        with open(path, "w") as f:
            f.write(text)
    return apply


DAMAGE = {
    "empty_file": (truncate(0), "an empty file"),
    "text_file": (write_text("name: not a database\n"), "not an SQLite database"),
    "truncated": (truncate(3000), "damaged database"),
    "truncated_mid_trials": (truncate(20000), "sqlite3 "),  # the recovery recipe (reports/study_data.py)
    "garbled_trials_page": (garble_table("trials"), "damaged database"),
    "not_utf8_text": (sql("UPDATE trials SET error = CAST(x'ff00fe41' AS TEXT) WHERE id = 3"), "not UTF-8"),
    "no_trials_table": (sql("DROP TABLE trials"), "no table 'trials'"),
    "no_steps_column": (sql("ALTER TABLE trials DROP COLUMN recovery_steps"), "missing column(s) recovery_steps"),
    "future_version": (sql("UPDATE meta SET value = '99' WHERE key = 'schema_version'"),
                       "schema_version: expected 1 or 2 or 3 or 4 or 5"),
    "no_version": (sql("DELETE FROM meta"), "schema_version: expected 1 or 2 or 3 or 4 or 5, got none"),
    "text_steps": (sql("UPDATE trials SET recovery_steps = 'many' WHERE id = 3"),
                   "recovery_steps: expected an integer"),
    "negative_distance": (sql("UPDATE trials SET recovery_distance_m = -1 WHERE id = 5"),
                          "recovery_distance_m: expected a value >= 0"),
    "null_success": (sql("UPDATE trials SET success = NULL WHERE id = 2"), "success: expected a value"),
    "bad_status": (sql("UPDATE trials SET status = 'maybe' WHERE id = 4"), "status: expected one of"),
    "bad_bool": (sql("UPDATE trials SET success = 7 WHERE id = 4"), "success: expected 0 or 1"),
    "bad_overrides": (sql("UPDATE configurations SET overrides = '[oops' WHERE id = 2"), "overrides: expected a JSON"),
    "bad_png": (sql("UPDATE pictures SET png = x'00112233'"), "png: expected a PNG image"),
    "dangling_configuration": (sql("UPDATE trials SET configuration_id = 77 WHERE id = 6"),
                               "configuration_id: expected a row of configurations"),
    "bad_budget": (sql("UPDATE config_params SET value = 'lots' WHERE name = 'pf.particles_min'"),
                   "pf.particles_min: expected a number"),
}


def expect_refused(path, out, contains):
    r = run_report(path, out)
    assert r.returncode == 2, (path, r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(path + ": "), r.stderr
    if contains:
        assert contains in lines[0], r.stderr
    assert not os.path.exists(out), "nothing may be written for a bad database"


@pytest.mark.parametrize("name", sorted(DAMAGE))
def test_damaged_databases_exit_two_with_one_line(known, name):
    damage, contains = DAMAGE[name]
    path = damaged(known, name, damage)
    expect_refused(path, str(known["dir"] / f"{name}_report"), contains)


def test_missing_paths_exit_two(known):
    missing = str(known["dir"] / "no_such.db")
    expect_refused(missing, str(known["dir"] / "missing_report"), "no such results database")
    expect_refused(str(known["dir"]), str(known["dir"] / "dir_report"), "got a directory")


def test_random_corruption_never_gives_a_traceback(known):
    size = os.path.getsize(known["db"])
    rng = random.Random(17)
    outcomes = {0: 0, 2: 0}
    for k in range(30):
        path = str(known["dir"] / f"fuzz{k}.db")
        shutil.copyfile(known["db"], path)
        with open(path, "r+b") as f:
            for _ in range(rng.randint(1, 8)):
                f.seek(rng.randrange(100, size))  # past the header, which the named cases cover
                f.write(bytes(rng.randrange(256) for _ in range(rng.randint(1, 64))))
        out = str(known["dir"] / f"fuzz{k}_report")
        r = run_report(path, out)
        assert r.returncode in (0, 2), (k, r.returncode, r.stderr)
        assert "Traceback" not in r.stderr, (k, r.stderr)
        if r.returncode == 2:
            assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith(path + ": "), r.stderr
        outcomes[r.returncode] += 1
    assert outcomes[2] > 0  # corruption was noticed at least sometimes


# ---------------------------------------------------------------- traced trials (schema version 5)

TINY_TRACE = (b'{"traceEvents":['
              b'{"name":"replan","cat":"phase","ph":"X","pid":1,"tid":0,"ts":0,"dur":200000,'
              b'"args":{"replan":0,"step":0,"modes":6}},'
              b'{"name":"nbm3p.candidates_and_rollouts","cat":"task","ph":"X","pid":1,"tid":0,"ts":10,"dur":150000},'
              b'{"name":"nbm3p.candidates_and_rollouts","cat":"task","ph":"X","pid":1,"tid":1,"ts":10,"dur":190000}'
              b']}')


def make_traced(known, name="traced"):
    """The known database at version 5: `good` again at 2 threads (trials 1001-1012 of the same seeds),
    every `good` trial with trace summaries (1 thread: replan work 0.3 s, span 0.1 s, wall 0.3 s; 2 threads:
    work 0.32 s, span 0.1 s, wall 0.2 s), the 2-thread ones with a trace; the study run of 60 trials in
    120 s and a second run of the same profile at --jobs 2 in 70 s."""
    import zlib
    path = str(known["dir"] / f"{name}.db")
    shutil.copyfile(known["db"], path)
    con = sqlite3.connect(path)
    con.execute("UPDATE meta SET value = '5' WHERE key = 'schema_version'")
    con.execute("UPDATE studies SET trials_elapsed_s = 120.0")
    con.execute("INSERT INTO studies(id, name, profile_text, profile_hash, git_commit, git_dirty, host, cpu_model, "
                "cores, compiler, build_type, jobs, trials_planned, trials_run, started_at, finished_at, "
                "trials_elapsed_s) VALUES (2, 'known', 'name: known', 'h', 'abcdef1234567890', 0, 'testhost', 'CPU', "
                "2, 'GCC', 'Release', 2, 60, 60, '2026-01-02T00:00:00Z', '2026-01-02T00:02:00Z', 70.0)")
    cols = [r[1] for r in con.execute("PRAGMA table_info(trials)") if r[1] != "id"]
    picked = ", ".join("trial_key || 't2'" if c == "trial_key" else "trial_index + 1000" if c == "trial_index"
                       else "2" if c == "threads" else c for c in cols)
    con.execute(f"INSERT INTO trials({', '.join(cols)}) SELECT {picked} FROM trials WHERE planner = 'good'")
    for tid, threads in con.execute("SELECT id, threads FROM trials WHERE planner = 'good'").fetchall():
        work, span, wall = (0.3, 0.1, 0.3) if threads == 1 else (0.32, 0.1, 0.2)
        con.execute("INSERT INTO trial_phases VALUES (?, 'replan', 2, 10, ?, ?, ?)", (tid, work, span, wall))
        con.execute("INSERT INTO trial_phases VALUES (?, 'episode', 1, 0, ?, ?, ?)",
                    (tid, work + 0.2, span + 0.2, wall + 0.2))
        if threads == 2:
            con.execute("INSERT INTO trial_traces VALUES (?, 3, ?, ?)", (tid, len(TINY_TRACE), zlib.compress(TINY_TRACE)))
    con.commit()
    con.close()
    return path


def test_parallelism_and_throughput_sections(known):
    db = make_traced(known)
    out = str(known["dir"] / "traced_report")
    r = run_report(db, out)
    assert r.returncode == 0, r.stderr
    md = open(os.path.join(out, "report.md"), encoding="utf-8").read()
    # 2 threads, 12 trials, 24 replans: work 3.84 s, span 1.2 s, wall 2.4 s: parallelism 3.2, busy 1.6,
    # achieved 3.6 s / 2.4 s = 1.5 against the same seeds on 1 thread, bound(2) = 2, bound(16) = 3.2.
    assert "| good | 2 | 12 | 24 | 3.840 | 1.200 | 2.400 | 3.20x | 1.60x | 1.50x | 2.00x | 3.20x |" in md, md
    assert "| good | 1 | 12 | 24 | 3.600 | 1.200 | 3.600 | 3.00x | 1.00x | - | 1.00x | 3.00x |" in md
    assert "A representative replan" in md and "seed 7" in md  # the median of 12 equal works by seed
    # 60 trials in 120 s and in 70 s: 0.500 and 0.857 trials per second, 1.71x.
    assert "| 1 | known | 1 | 1, 2 | 2 | 60 | 120.0 | 0.500 |" in md, md
    assert "--jobs 2: 0.857 trials/s (1.71x --jobs 1)" in md


TRACED_DAMAGE = {
    "bad_trace_blob": (sql("UPDATE trial_traces SET json_zlib = x'00112233'"), "json_zlib: expected zlib"),
    "negative_work": (sql("UPDATE trial_phases SET work_s = -1 WHERE phase = 'replan'"),
                      "work_s: expected a value >= 0"),
    "no_phases_table": (sql("DROP TABLE trial_phases"), "no table 'trial_phases'"),
}


@pytest.mark.parametrize("name", sorted(TRACED_DAMAGE))
def test_damaged_traces_exit_two_with_one_line(known, name):
    damage, contains = TRACED_DAMAGE[name]
    path = make_traced(known, name)
    damage(path)
    expect_refused(path, str(known["dir"] / f"{name}_report"), contains)
