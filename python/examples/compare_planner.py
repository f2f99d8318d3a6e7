"""A planner written in Python compared with NBM3P on the same 20 seeds (profiles/PYTHON.md).

    PYTHONPATH=build/python python3 python/examples/compare_planner.py     # the build tree's package
    PYTHONPATH=P/lib/python3/dist-packages python3 compare_planner.py       # an installed one
"""
import pandas as pd

import m3p


def cautious(belief, candidates, world):
    """NBM3P's candidates, but the least risky one; the most informative, then the shortest, among equals."""
    return min(range(len(candidates)),
               key=lambda j: (candidates[j]["risk"], -candidates[j]["information"], candidates[j]["steps"]))


rows = []
for seed in range(8001, 8021):  # the evaluation seeds (profiles/ALGORITHMS.md)
    for name, planner in (("nbm3p", "nbm3p"), ("cautious", cautious)):
        r = m3p.run(scenario="six_corridor", planner=planner, seed=seed, mission="recover", kidnap="random",
                    threads=2)
        rows.append({"planner": name, "seed": seed, "correct": r["correct"], "collided": r["collided"],
                     "termination": r["termination"], "steps": r["steps"], "distance_m": r["distance_m"],
                     "replans": len(r["replans"]), "planning_s": r["planning_compute_s"]})
df = pd.DataFrame(rows)

print(df.groupby("planner").agg(trials=("seed", "size"), correct=("correct", "mean"),
                                collided=("collided", "sum"), median_steps=("steps", "median"),
                                mean_distance_m=("distance_m", "mean"), median_replans=("replans", "median"),
                                median_planning_s=("planning_s", "median")).round(3).to_string())
# Paired on the seeds both localized correctly: how many more steps the cautious planner takes.
wide = df.pivot(index="seed", columns="planner", values=["correct", "steps"])
both = wide[wide["correct"].all(axis=1)]
diff = both["steps"]["cautious"] - both["steps"]["nbm3p"]
print(f"\nseeds both correct: {len(both)}; steps cautious - nbm3p: median {diff.median():.0f}, "
      f"mean {diff.mean():.1f}, cautious shorter on {(diff < 0).sum()}, longer on {(diff > 0).sum()}")
failed = df[~df["correct"]]
print(failed.to_string(index=False) if len(failed) else "every recovery localized correctly")
