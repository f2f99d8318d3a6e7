"""The Python module m3p (profiles/PYTHON.md), against whichever package is first on PYTHONPATH: the build
tree's (CTest: python_module_test) or an installed one (.ci/install-check). The m3p program it compares
with is m3p.executable() (M3P_EXECUTABLE, or the one beside the package)."""

import json
import os
import subprocess
import threading

import pytest

import m3p

HERE = os.path.dirname(os.path.abspath(__file__))
TINY = os.path.join(HERE, "data", "tiny.yaml")


def untimed(x):
    """The record without its timings (every key ending in _s: wall time, compute, refinement)."""
    if isinstance(x, dict):
        return {k: untimed(v) for k, v in x.items() if not k.endswith("_s")}
    if isinstance(x, list):
        return [untimed(v) for v in x]
    return x


def same_but_threads(a, b):
    """Equal records of runs with different thread counts (the record names its count)."""
    return untimed({**a, "threads": 0}) == untimed({**b, "threads": 0})


def cli_record(tmp_path, *args):
    out = tmp_path / "record.json"
    subprocess.run([m3p.executable(), "run", "--quiet", "--json", str(out), *args], check=True,
                   stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


# --- records -------------------------------------------------------------------------------------------

def test_recovery_record_equals_the_json_of_m3p_run(tmp_path):
    rec = m3p.run(seed=3, mission="recover", threads=2)
    assert rec["termination"] == "localized" and rec["seed"] == 3
    assert untimed(rec) == untimed(cli_record(tmp_path, "--seed", "3", "--mission", "recover", "--threads", "2"))


def test_full_mission_record_equals_the_json_of_m3p_run(tmp_path):
    rec = m3p.run(seed=2, threads=2)  # the defaults of m3p run: six_corridor, nbm3p, the full mission
    assert "recovery" in rec
    assert untimed(rec) == untimed(cli_record(tmp_path, "--seed", "2", "--threads", "2"))


def test_parameters_and_kidnap_reach_the_episode(tmp_path):
    rec = m3p.run(seed=5, mission="recover", planner="random", kidnap=(10.0, 29.0, 0.0), threads=1,
                  set={"rrt.iterations": 1000, "execution.lookahead_steps": 10})
    cli = cli_record(tmp_path, "--seed", "5", "--mission", "recover", "--planner", "random", "--kidnap",
                     "10,29,0", "--threads", "1", "--set", "rrt.iterations=1000", "--set",
                     "execution.lookahead_steps=10")
    assert untimed(rec) == untimed(cli)
    assert rec["planner"] == "random"


def test_the_record_does_not_depend_on_threads():
    assert same_but_threads(m3p.run(seed=4, mission="recover", threads=1), m3p.run(seed=4, mission="recover", threads=3))


# --- registries ----------------------------------------------------------------------------------------

def test_registries():
    assert "six_corridor" in m3p.scenarios()
    names = [p["name"] for p in m3p.planners()]
    assert names[:2] == ["nbm3p", "random"] and "mlh" in names
    assert {r["name"] for r in m3p.registered() if r["kind"] == "belief"} == {"gmm", "particles"}
    params = {p["name"]: p for p in m3p.params()}
    c_fail = params["rollout.c_fail"]
    assert c_fail["kind"] == "real" and c_fail["min"] <= c_fail["default"] <= c_fail["max"]
    assert params["rrt.iterations"]["default"] == 1500 and params["rrt.goal_bias"]["default"] == 0.05
    assert params["rrt.goal_bias"]["default_text"] == "0.050000000000000003"
    assert params["planner"]["kind"] == "choice" and "nbm3p" in params["planner"]["choices"]
    # The same parameters as `m3p params` lists, in the same order.
    text = subprocess.run([m3p.executable(), "params"], check=True, capture_output=True, text=True).stdout
    listed = [line.split("`")[1] for line in text.splitlines() if line.startswith("| `")]
    assert listed == list(params)


# --- bad arguments -------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, error, words", [
    ({"seed": -1}, ValueError, "seed: expected an integer in [0, 2**64 - 1]"),
    ({"seed": 2**64}, ValueError, "seed"),
    ({"seed": "1"}, TypeError, "seed"),
    ({"seed": True}, TypeError, "seed"),
    ({"mission": "fly"}, ValueError, "mission: expected 'full' or 'recover'"),
    ({"threads": 5000}, ValueError, "threads"),
    ({"threads": 1.5}, TypeError, "threads"),
    ({"planner": 42}, TypeError, "planner"),
    ({"planner": "nbm4p"}, ValueError, "unknown planner 'nbm4p'"),
    ({"set": {"rollout.c_fial": 1}}, ValueError, "set.rollout.c_fial"),
    ({"set": {"rollout.c_fail": -5}}, ValueError, "set.rollout.c_fail"),
    ({"set": {"rollout.c_fail": [1]}}, TypeError, "set['rollout.c_fail']"),
    ({"set": [("rollout.c_fail", 1)]}, TypeError, "set: expected a dict"),
    ({"kidnap": "1,2"}, ValueError, "kidnap"),
    ({"kidnap": (1, 2)}, TypeError, "kidnap"),
    ({"scenario": "/nonexistent/world.yaml"}, ValueError, "/nonexistent/world.yaml"),
    ({"scenario": None}, TypeError, "scenario"),
])
def test_bad_arguments_name_the_argument(kwargs, error, words):
    args = {"mission": "recover", "threads": 1, **kwargs}
    with pytest.raises(error) as e:
        m3p.run(**args)
    assert words in str(e.value)


def test_load_refuses_what_is_not_a_database(tmp_path):
    with pytest.raises(ValueError, match="load: db"):
        m3p.load(tmp_path / "missing.db")
    bad = tmp_path / "bad.db"
    bad.write_text("not sqlite")
    with pytest.raises(ValueError, match="expected an m3p results database"):
        m3p.load(bad)


def test_study_needs_a_database():
    with pytest.raises(TypeError, match="study: db"):
        m3p.study(TINY)


# --- planners written in Python ------------------------------------------------------------------------

def safest(belief, candidates, world):
    """The least risky candidate, the most informative among equally risky ones."""
    return min(range(len(candidates)), key=lambda j: (candidates[j]["risk"], -candidates[j]["information"], j))


def test_python_planner_sees_belief_candidates_and_world():
    seen = []

    def spy(belief, candidates, world):
        n = len(belief["weights"])
        assert belief["means"].shape == (n, 3) and belief["covariances"].shape == (n, 3, 3)
        assert abs(sum(belief["weights"]) - 1.0) < 1e-6 and len(belief["labels"]) == n
        assert belief["kind"] == "gmm" and belief["particles"] is None
        assert world["scenario"] == "six_corridor" and world["roadmap"].shape[1] == 3
        assert world["landmarks"].shape == (len(world["landmark_ids"]), 2)
        assert sum(c["chosen"] for c in candidates) == 1
        for j, c in enumerate(candidates):
            assert c["index"] == j and c["steps"] == len(c["controls"]) and c["waypoints"].shape[1] == 3
            assert c["kind"] in ("nbm3p", "exploration")
        seen.append((belief["replan"], belief["step"], len(candidates)))
        return None  # NBM3P's own choice

    rec = m3p.run(seed=3, mission="recover", planner=spy, threads=2)
    assert seen and [r for r, _, _ in seen] == list(range(len(seen)))
    assert rec["planner"] == "python:spy"


@pytest.mark.parametrize("base, kidnap", [("nbm3p", "paper"), ("nbm3p", "random"), ("random", "random")])
def test_python_planner_keeping_the_base_choice_is_the_base_planner(base, kidnap):
    # Seed 8004's random kidnap pose is one where the robot's bumper decides the first decision (six_corridor's
    # robot has one): the base planner must see the configuration in effect, as the loop's own planner does.
    for seed in (8004,):
        rec = m3p.run(seed=seed, mission="recover", kidnap=kidnap, planner=lambda b, c, w: None, base=base,
                      threads=2)
        alone = m3p.run(seed=seed, mission="recover", kidnap=kidnap, planner=base, threads=2)
        assert rec["planner"] == "python:<lambda>"
        assert untimed({**rec, "planner": base}) == untimed(alone)


def test_python_planner_is_deterministic_and_its_choice_is_executed():
    a = m3p.run(seed=3, mission="recover", planner=safest, threads=1)
    b = m3p.run(seed=3, mission="recover", planner=safest, threads=3)
    assert same_but_threads(a, b)
    assert a["planner"] == "python:safest"
    for r in a["replans"]:
        if r["candidates"] > 0 and r["risks"]:
            assert r["chosen_risk"] == min(r["risks"])


def test_python_planner_in_a_full_mission_and_with_particles():
    rec = m3p.run(seed=2, planner=safest, threads=2)
    assert rec["recovery"]["planner"] == "python:safest"
    kinds = set()

    def particles(belief, candidates, world):
        kinds.add(belief["kind"])
        assert belief["particles"].shape[1] == 3
        assert len(belief["particle_weights"]) == len(belief["particles"])
        return 0

    m3p.run(seed=3, mission="recover", planner=particles, base="pf", threads=2)
    assert kinds == {"particles"}


def test_python_planner_exception_is_a_runtime_error_with_its_cause():
    def broken(belief, candidates, world):
        return 1 // 0

    with pytest.raises(RuntimeError, match=r"planner function broken raised at decision 0 .*division") as e:
        m3p.run(seed=3, mission="recover", planner=broken, threads=2)
    assert isinstance(e.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize("value, words", [(99, "returned 99: expected a candidate index in [0, "),
                                          ("0", "returned '0' of type str"), (True, "of type bool")])
def test_python_planner_bad_return_is_a_value_error(value, words):
    with pytest.raises(ValueError) as e:
        m3p.run(seed=3, mission="recover", planner=lambda b, c, w: value, threads=2)
    assert words in str(e.value) and "decision 0" in str(e.value)


def test_episodes_in_python_threads_do_not_deadlock():
    # Two episodes at once, each with TBB workers and a Python planner taking the GIL at its decisions.
    out = {}

    def one(seed):
        out[seed] = m3p.run(seed=seed, mission="recover", planner=safest, threads=2)

    threads = [threading.Thread(target=one, args=(s,)) for s in (3, 4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads)
    assert same_but_threads(out[3], m3p.run(seed=3, mission="recover", planner=safest, threads=1))


# --- studies -------------------------------------------------------------------------------------------

def test_study_and_load(tmp_path):
    db = tmp_path / "tiny.db"
    df = m3p.study(TINY, db=db, jobs=2)
    assert len(df) == 2 and set(df["status"]) == {"ok"}
    assert sorted(df["configuration_name"]) == ["random", "risk_10"]
    risk = df[df["configuration_name"] == "risk_10"].iloc[0]
    assert float(risk["config"]["nbm3p.max_collision_risk"]) == 0.1 and risk["configuration_preset"] == "nbm3p"
    assert set(df["study_name"]) == {"tiny"} and df["study_git_commit"].notna().all()
    assert {"success", "recovery_steps", "seed", "planner", "study_host", "study_compiler"} <= set(df.columns)
    again = m3p.load(db, records=True)
    assert list(again["id"]) == list(df["id"])
    # The stored record is the episode's: the same as m3p.run's for that seed and configuration.
    rec = again[again["configuration_name"] == "risk_10"].iloc[0]["record"]
    assert untimed(rec) == untimed(m3p.run(seed=8001, mission="recover", threads=1,
                                           set={"nbm3p.max_collision_risk": 0.1}))
