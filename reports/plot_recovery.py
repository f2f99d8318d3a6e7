#!/usr/bin/env python3
"""Plots m3p episode records (the JSON written by `m3p run --json`).

    python3 reports/plot_recovery.py run1.json [run2.json ...] -o recovery.png

Top: the number of belief modes over the executed steps, one line per record (the paper's story
is 6 -> 4 -> 2 -> 1). Bottom: the planning compute of every replan of the first record, split into
its phases (targets, candidates, rollouts), with belief generation as the first bar.
Needs python3-matplotlib (Debian package).
"""
import argparse
import json
import sys


def load(path):
    with open(path) as f:
        record = json.load(f)
    return record.get("recovery", record) if "mode_history" not in record else record


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("records", nargs="+", help="JSON records from m3p run --json")
    parser.add_argument("-o", "--output", default="recovery.png", help="output picture (PNG or PDF)")
    args = parser.parse_args()
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("plot_recovery.py needs matplotlib: apt-get install python3-matplotlib")

    records = []
    for path in args.records:
        try:
            records.append((path, load(path)))
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"{path}: cannot read an m3p record: {e}")

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), gridspec_kw={"height_ratios": [3, 2]})
    for path, r in records:
        history = r["mode_history"]
        top.step(range(len(history)), history, where="post", label=f"seed {r.get('seed', '?')}")
    top.set_xlabel("executed step (dt each)")
    top.set_ylabel("belief modes")
    top.set_title("Mode count during the NBM3P recovery")
    top.grid(alpha=0.3)
    if len(records) <= 10:
        top.legend(fontsize=8)

    path, r = records[0]
    labels = ["belief\ngeneration"] + [f"replan {i}\n({p['modes_before']} modes)" for i, p in enumerate(r["replans"])]
    targets = [0.0] + [1e3 * p["targets_s"] for p in r["replans"]]
    candidates = [0.0] + [1e3 * p["candidates_s"] for p in r["replans"]]
    rollouts = [0.0] + [1e3 * p["rollouts_s"] for p in r["replans"]]
    belief = [1e3 * r["belief_generation_s"]] + [0.0] * len(r["replans"])
    x = range(len(labels))
    bottom.bar(x, belief, label="Algorithm 1")
    bottom.bar(x, targets, label="targets (Alg. 4)")
    bottom.bar(x, candidates, bottom=targets, label="candidates (RRT*)")
    base = [a + b for a, b in zip(targets, candidates)]
    bottom.bar(x, rollouts, bottom=base, label="rollouts (Alg. 5/6)")
    bottom.set_xticks(list(x), labels, fontsize=8)
    bottom.set_ylabel("compute [ms]")
    bottom.set_title(f"Planning compute of {path} ({r.get('threads', '?')} threads): "
                     f"{r['planning_compute_s']:.3f} s in all")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
