#!/usr/bin/env python3
"""The report of an m3p study, from its results database alone.

    study_report.py RESULTS.db --out DIR

writes DIR/index.html (self-contained: figures embedded), DIR/report.md (figures beside it in
DIR/*.png) and DIR/comparisons.csv (every paired comparison, machine-readable). Everything comes
from the database (schema in profiles/STUDIES.md), so a report can be rebuilt from a database years
later:

  - a summary: per setting (scenario, mission, kidnap, threads) and metric (success, distance to
    localize), which planners are best, worse, or cannot be told apart, on Holm-corrected evidence;
  - how the statistics are made (profiles/STUDIES.md, "The report", says the same);
  - provenance: commit(s) and dirty flag, host, CPU, cores, compiler, build type, how trials ran
    (a warning when compute figures come from trials that shared the machine), and the seeds;
  - per setting and planner: success rate with 95% Wilson intervals, wrong localizations,
    collisions, failed trials, steps and distance to localize and compute (median with a
    distribution-free 95% interval, or "too few trials"), ECDFs, compute per phase, mode count over
    time, peak memory; and every pair of planners in one table: the success difference with
    Newcombe's interval and the exact McNemar test, the Hodges-Lehmann shift in distance with its
    interval and Wilcoxon's signed-rank test (exact with ties and zeros), corrected p-values;
  - when the study has the particle filter (schema version 2): "Gaussian mixture vs particle
    filter": the shadow filter beside the mixture on the same episodes (censored: only who
    localized first is compared) and the planners on the particle belief on the same seeds;
  - when the study ran with `--trace` (schema version 5): per planner and thread count, the work,
    span and parallelism of its replans and phases from the trials' task traces, the speed-up
    achieved against one thread on the same seeds and the bound min(P, parallelism), and the timeline
    of one representative replan drawn from its trace;
  - the study's throughput (trials per second) per run and jobs, with the ratio between runs of the
    same profile at different --jobs;
  - a representative episode picture per planner and the failed trials with the command that
    replays each.

A damaged or foreign database gives one line naming the file and what is wrong, and exit code 2
(reports/study_data.py); nothing is written then. Needs Debian's python3-matplotlib and
python3-numpy. Deterministic: no resampling anywhere.
"""

import argparse
import base64
import csv
import html
import io
import json
import math
import os
import sys
from collections import OrderedDict
from datetime import datetime, timezone

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study_compare as cmp  # noqa: E402
from study_data import BadDatabase, load, load_trace  # noqa: E402
from study_stats import ALPHA, EXACT_MAX_NONZERO, MIN_N_FOR_INTERVAL, median_interval, wilson  # noqa: E402

plt = None  # matplotlib.pyplot, imported once the database has been read (a refusal stays quick)


def import_pyplot():
    global plt
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot
    plt = matplotlib.pyplot


COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf"]


# ---------------------------------------------------------------- formatting

def fmt_num(x, digits=0, sign=False):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    text = f"{x:+,.{digits}f}" if sign else f"{x:,.{digits}f}"
    return text.replace("-", "\u2212")


def too_few(n):
    return "none" if n == 0 else f"too few trials (n = {n})"


def fmt_median(values, fmt):
    """Median [95% interval] of the values with fmt(x) for each number, "too few trials (n = k)" below
    MIN_N_FOR_INTERVAL values, "none" with none."""
    vals = [v for v in values if v is not None]
    m = median_interval(vals)
    if m is None:
        return too_few(len(vals))
    med, lo, hi, _ = m
    return fmt(med) if lo == hi else f"{fmt(med)} [{fmt(lo)}, {fmt(hi)}]"


def seconds(x):
    return f"{x * 1e3:.0f} ms" if x < 1 else f"{x:.2f} s"


def micros(x):
    return f"{x * 1e6:.0f} us" if x < 1e-3 else f"{x * 1e3:.2f} ms"


def fmt_p(p):
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.2g}" if p >= 0.0001 else "< 0.0001"


def p_equals(p):
    """The p-value after "p": "p = 0.012", or "p < 0.0001" rather than "p = < 0.0001"."""
    text = fmt_p(p)
    return "p " + text if text.startswith("<") else "p = " + text


def fmt_corrected(c):
    """The corrected p-value of a comparison as a table shows it: "0.012 *" when significant, "-"
    outside the family."""
    if c is None or c.corrected_p is None:
        return "\u2013"
    return fmt_p(c.corrected_p) + (" *" if c.corrected_p < ALPHA else "")


def fmt_interval(c, scale=1.0, digits=0, unit=""):
    if c.effect is None:
        return too_few(c.n_pairs)
    e = fmt_num(c.effect * scale, digits, sign=True)
    if c.lo is None:
        return e + unit
    return f"{e}{unit} [{fmt_num(c.lo * scale, digits, sign=True)}, {fmt_num(c.hi * scale, digits, sign=True)}]"


def rate_cell(k, n):
    if n == 0:
        return "n/a"
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {100 * k / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


def seed_ranges(seeds):
    """"1-6, 9, 20-29" for the sorted distinct seeds."""
    s = sorted(set(seeds))
    parts, i = [], 0
    while i < len(s):
        j = i
        while j + 1 < len(s) and s[j + 1] == s[j] + 1:
            j += 1
        parts.append(str(s[i]) if i == j else f"{s[i]}-{s[j]}")
        i = j + 1
    return ", ".join(parts) if parts else "none"


class Doc:
    """Blocks that render both as HTML and as Markdown."""

    def __init__(self, out_dir):
        self.blocks = []
        self.out_dir = out_dir
        self.figures = 0

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text, cls=None):
        self.blocks.append(("p", text, cls))

    def table(self, header, rows, text=False):
        """text: a table of sentences (left-aligned cells) rather than of numbers."""
        self.blocks.append(("table", header, rows, text))

    def figure(self, fig, caption, name=None):
        self.figures += 1
        name = name or f"figure_{self.figures:02d}.png"
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        self.image(buf.getvalue(), caption, name)

    def image(self, png, caption, name):
        with open(os.path.join(self.out_dir, name), "wb") as f:
            f.write(png)
        self.blocks.append(("img", png, caption, name))

    def html(self, title):
        parts = [
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
            f"<title>{html.escape(title)}</title>",
            "<style>body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1200px;margin:2em auto;"
            "padding:0 1em;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
            "th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f0f0f0}"
            "td:first-child,th:first-child{text-align:left}td:nth-last-child(-n+2){text-align:left}"
            "table.text td{text-align:left;vertical-align:top}img{max-width:100%;border:1px solid #ddd}"
            "figure{margin:1.5em 0}figcaption{font-size:0.9em;color:#555}.warn{background:#fff3cd;"
            "border:1px solid #e0c36a;padding:0.6em}code{background:#f5f5f5;padding:0 3px}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                parts.append(f"<h{b[1]}>{html.escape(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                cls = f" class='{b[2]}'" if b[2] else ""
                parts.append(f"<p{cls}>{inline_html(b[1])}</p>")
            elif b[0] == "table":
                parts.append(("<table class='text'>" if b[3] else "<table>") + "<tr>" +
                             "".join(f"<th>{html.escape(c)}</th>" for c in b[1]) + "</tr>")
                for row in b[2]:
                    parts.append("<tr>" + "".join(f"<td>{inline_html(str(c))}</td>" for c in row) + "</tr>")
                parts.append("</table>")
            elif b[0] == "img":
                data = base64.b64encode(b[1]).decode("ascii")
                parts.append(f"<figure><img src='data:image/png;base64,{data}' alt='{html.escape(b[2])}'>"
                             f"<figcaption>{html.escape(b[2])}</figcaption></figure>")
        # A check a browser test reads back (tests/study_test.cpp): how many images decoded.
        parts.append("<p id='image-check' data-images='pending'></p><script>window.addEventListener('load', () => {"
                     "const imgs = Array.from(document.images);"
                     "const ok = imgs.filter(i => i.complete && i.naturalWidth > 0).length;"
                     "const e = document.getElementById('image-check');"
                     "e.setAttribute('data-images', ok + '/' + imgs.length);"
                     "e.textContent = ok + ' of ' + imgs.length + ' figures displayed';});</script>")
        parts.append("</body></html>")
        return "\n".join(parts)

    def markdown(self):
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2] + "\n")
            elif b[0] == "p":
                out.append(("> " if b[2] == "warn" else "") + b[1] + "\n")
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "---|" * len(b[1]))
                for row in b[2]:
                    out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
                out.append("")
            elif b[0] == "img":
                out.append(f"![{b[2]}]({b[3]})\n\n*{b[2]}*\n")
        return "\n".join(out)


def inline_html(text):
    """Escapes text and turns `code` spans into <code>."""
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))




def replay_command(t):
    cmd = ["m3p run", f"--scenario {t['scenario']}", f"--mission {t['mission']}"]
    if t["kidnap"] != "paper":
        if t["kidnap"].startswith("pose("):
            cmd.append(f"--kidnap {t['kidnap'][5:-1]}")
        else:
            cmd.append(f"--kidnap {t['kidnap']}")
    cmd.append(f"--planner {t['preset'] or t['planner']}")
    for name, value in t["overrides_list"]:
        cmd.append(f"--set {name}={value}")
    cmd.append(f"--seed {t['seed']} --threads {t['threads']}")
    return " ".join(cmd)


# ---------------------------------------------------------------- figures

def ecdf_figure(groups, planners, title):
    """ECDFs of the steps and of the distance to localize, one curve per planner; a curve ends at the
    planner's success rate (failed trials never reach the top)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
    for ax, (field, label) in zip(axes, [("recovery_steps", "steps to localize"),
                                          ("recovery_distance_m", "distance travelled to localize [m]")]):
        for i, pl in enumerate(planners):
            ts = groups.get(pl, [])
            n = len(ts)
            vals = sorted(t[field] for t in ts if t["status"] == "ok" and t["success"] and t[field] is not None)
            if n == 0 or not vals:
                continue
            xs = [vals[0]] + vals
            ys = [0] + [(k + 1) / n for k in range(len(vals))]
            ax.step(xs, ys, where="post", color=COLORS[i % len(COLORS)], label=f"{pl} ({len(vals)}/{n} succeeded)")
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of trials")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # no curve where no trial of the setting succeeded
            ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def compute_figure(groups, planners, title):
    phases = [("belief_generation_s", "Algorithm 1"), ("targets_s", "targets"), ("candidates_s", "candidates"),
              ("rollouts_s", "rollouts"), ("planning_compute_s", "total")]
    fig, axes = plt.subplots(1, len(phases), figsize=(12, 3.4), sharey=False)
    for ax, (field, name) in zip(axes, phases):
        data, labels = [], []
        for pl in planners:
            vals = [t[field] * 1e3 for t in groups.get(pl, []) if t["status"] == "ok" and t[field] is not None]
            data.append(vals if vals else [float("nan")])
            labels.append(pl)
        ax.boxplot(data, labels=labels, showfliers=True)
        ax.set_title(name, fontsize=9)
        ax.tick_params(axis="x", labelrotation=30, labelsize=7)
        ax.grid(alpha=0.3, axis="y")
        if ax is axes[0]:
            ax.set_ylabel("ms per trial")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def modes_figure(groups, planners, modes, title):
    fig, ax = plt.subplots(figsize=(7, 3.6))
    any_data = False
    for i, pl in enumerate(planners):
        series = []
        for t in groups.get(pl, []):
            if t["status"] != "ok" or t["id"] not in modes:
                continue
            series.append((modes[t["id"]], t["recovery_steps"] or 0))
        if not series:
            continue
        any_data = True
        horizon = max(max(s[-1][0] for s, _ in series), max(n for _, n in series)) + 1
        grid = np.arange(0, horizon, max(1, horizon // 400))
        values = np.empty((len(series), grid.size))
        for k, (points, _) in enumerate(series):
            steps = np.array([p[0] for p in points])
            counts = np.array([p[1] for p in points])
            idx = np.searchsorted(steps, grid, side="right") - 1
            values[k] = counts[np.clip(idx, 0, None)]
        q1, med, q3 = np.percentile(values, [25, 50, 75], axis=0)
        c = COLORS[i % len(COLORS)]
        ax.step(grid, med, where="post", color=c, label=f"{pl} (median of {len(series)})")
        ax.fill_between(grid, q1, q3, step="post", color=c, alpha=0.2)
    if not any_data:
        plt.close(fig)
        return None
    ax.set_xlabel("recovery step")
    ax.set_ylabel("belief modes")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title + " (median, quartile band)", fontsize=10)
    return fig




def history_series(t, shadow, key="particle_history"):
    try:
        rec = json.loads(t["record_json"] or "{}")
    except ValueError:
        return None
    if t["mission"] == "full":
        rec = rec.get("recovery", {})
    series = rec.get("shadow_pf", {}).get(key) if shadow else rec.get(key)
    return series or None


def median_band(series, grid):
    """Median and quartiles over the series still running at each grid point (1-based indices)."""
    values = np.full((len(series), grid.size), np.nan)
    for k, x in enumerate(series):
        running = grid <= len(x)
        values[k, running] = np.asarray(x, dtype=float)[grid[running] - 1]
    return np.nanpercentile(values, [25, 50, 75], axis=0)


def particles_figure(curves, title, bounds=None):
    """Particle count over the measurement updates (median and quartile band over the episodes still
    running at each update), one curve per label; updates on a log axis, so that the collapse from the
    global initialisation to the budget in the first updates shows beside the long tail. `bounds`
    (parallel to curves) holds each label's KLD-sampling bound series (unclamped n(k) for the bins
    the particles occupy), drawn dashed: the count follows it wherever it lies between the clamps."""
    bounds = bounds or [[] for _ in curves]
    pairs = [(label, series, b) for (label, series), b in zip(curves, bounds) if series]
    if not pairs:
        return None
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i, (label, series, bound) in enumerate(pairs):
        horizon = max(len(x) for x in series)
        grid = np.unique(np.geomspace(1, horizon, num=min(horizon, 300)).astype(int))
        q1, med, q3 = median_band(series, grid)
        c = COLORS[i % len(COLORS)]
        ax.step(grid, med, where="post", color=c, label=f"{label} (median of {len(series)})")
        ax.fill_between(grid, q1, q3, step="post", color=c, alpha=0.2)
        if bound:
            _, bmed, _ = median_band(bound, grid)
            ax.step(grid, bmed, where="post", color=c, linestyle="--", linewidth=1,
                    label=f"{label}: KLD bound, unclamped (median)")
    ax.set_xscale("log")
    ax.set_xlabel("measurement update (1 = the first observation; episodes that ended drop out)")
    ax.set_ylabel("particles")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title + " (median, quartile band)", fontsize=10)
    return fig




# ---------------------------------------------------------------- data

def by_setting(trials):
    """OrderedDict setting -> OrderedDict planner -> [trials], in the study's order."""
    groups = OrderedDict()
    for t in trials:
        groups.setdefault(cmp.setting_key(t), OrderedDict()).setdefault(t["planner"], []).append(t)
    return groups


def budget_of(config):
    """The particle budget of a configuration: KLD-sampling's lower clamp pf.particles_min (the
    particles that survive once the hypotheses are tight; profiles/ALGORITHMS.md)."""
    return config.get("particles_min") if config else None


def fmt_budget(b):
    return f"{b:,} particles" if b is not None else "?"


def shadow_groups(trials, by_config):
    """setting -> OrderedDict planner -> [rows] of the trials with the shadow particle filter, the
    planners in the order of their budgets."""
    out = OrderedDict()
    rows = [t for t in trials if t["status"] == "ok" and t.get("shadow_pf")]
    rows.sort(key=lambda t: (budget_of(by_config.get(t["configuration_id"])) or 0))
    for t in rows:
        out.setdefault(cmp.setting_key(t), OrderedDict()).setdefault(t["planner"], []).append(t)
    for g in out.values():
        for rs in g.values():
            rs.sort(key=lambda t: t["seed"])
    return out


# ---------------------------------------------------------------- the comparisons of the report

class Family:
    """Every comparison of the report, corrected together (study_compare.correct_family)."""

    def __init__(self, groups, shadows, by_config):
        self.main = OrderedDict()
        for key, by_planner in groups.items():
            self.main[key] = cmp.setting_comparisons(key, by_planner)
        self.shadow = OrderedDict()
        for key, by_planner in shadows.items():
            self.shadow[key] = []
            for pl, rows in by_planner.items():
                budget = budget_of(by_config.get(rows[0]["configuration_id"]))
                c = cmp.shadow_comparison(key, f"{pl}: particle filter ({fmt_budget(budget)})", rows)
                c.b = f"{pl}: Gaussian mixture"
                c.shadow_planner, c.budget = pl, budget
                self.shadow[key].append(c)
        self.all = [c for cs in self.main.values() for c in cs] + [c for cs in self.shadow.values() for c in cs]
        self.m = cmp.correct_family(self.all)

    def find(self, key, a, b, metric):
        for c in self.main.get(key, []):
            if c.metric == metric and {c.a, c.b} == {a, b}:
                return c
        return None

    def write_csv(self, path):
        tmp = path + ".tmp"
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cmp.CSV_COLUMNS)
            for c in self.all:
                w.writerow(c.csv_row())
        os.replace(tmp, path)


# ---------------------------------------------------------------- sections

METRIC_NAMES = {"success": "success", "distance_m": "distance to localize"}


def effect_text(c, for_winner):
    """The effect of c as the winner's (for_winner) or the loser's advantage, with its interval."""
    flip = (c.winner() == c.b) == for_winner  # effect is a - b; turn it to winner - loser
    sign = -1.0 if flip else 1.0
    if c.effect is None:
        return ""
    lo, hi = sorted((sign * c.lo, sign * c.hi)) if c.lo is not None else (None, None)
    if c.metric == "success":
        e = f"{fmt_num(100 * sign * c.effect, 0, True)} pp"
        iv = f" [{fmt_num(100 * lo, 0, True)}, {fmt_num(100 * hi, 0, True)}]" if lo is not None else ""
    else:
        e = f"{fmt_num(sign * c.effect, 1, True)} m"
        iv = f" [{fmt_num(lo, 1, True)}, {fmt_num(hi, 1, True)}]" if lo is not None else ""
    return f"{e}{iv}, "


def summary_section(doc, groups, family):
    doc.h(2, "Summary")
    doc.p(f"Per setting and metric, which planners are best, worse, or cannot be told apart, on the evidence of "
          f"the paired comparisons below after Holm's correction over the whole report ({family.m} tests). "
          "Best: no planner did significantly better, and it did significantly better than at least one. "
          "Worse: at least one planner did significantly better. Cannot tell: neither (the data do not "
          "separate it from the others). Significantly: Holm-corrected p < 0.05. Success: the higher success "
          "rate on the same seeds (the difference in percentage points, pp, with its 95% interval); distance: "
          "the shorter distance travelled to localize on the seeds where both succeeded (the Hodges-Lehmann "
          "shift in metres). Identical: every paired trial had the same outcome.")
    rows = []
    for key, by_planner in groups.items():
        planners = list(by_planner)
        seed_set = {t["seed"] for ts in by_planner.values() for t in ts}
        seeds = ("seeds " if len(seed_set) > 1 else "seed ") + seed_ranges(seed_set)
        comps = family.main.get(key, [])
        for metric in cmp.METRICS:
            v = cmp.verdicts(planners, comps, metric)
            mine = [c for c in comps if c.metric == metric]
            def tied(p):
                # Only the first earlier planner it is identical to: identity is transitive.
                earlier = [(q, c) for q, c in v[p].tied_with if planners.index(q) < planners.index(p)]
                return f" (identical to {earlier[0][0]})" if earlier else ""
            def name(p):
                if metric == "success":
                    ts = by_planner[p]
                    return f"{p} {sum(1 for t in ts if cmp.succeeded(t))}/{len(ts)}"
                if not any(cmp.succeeded(t) for t in by_planner[p]):
                    return f"{p} (no successful trial)"
                return p
            best = [f"{name(p)}: better than " + ", ".join(f"{q} ({effect_text(c, True)}{p_equals(c.corrected_p)})"
                                                           for q, c in v[p].beats) + tied(p)
                    for p in planners if v[p].verdict == "best"]
            worse = [f"{name(p)}: worse than " + ", ".join(f"{q} ({effect_text(c, False)}{p_equals(c.corrected_p)})"
                                                           for q, c in v[p].beaten_by) + tied(p)
                     for p in planners if v[p].verdict == "worse"]
            unsure = [name(p) + tied(p) for p in planners if v[p].verdict == "cannot tell"]
            if len(planners) < 2:
                unsure = [f"{planners[0]}: nothing to compare with"]
            elif not best and not worse:
                tested = [c.corrected_p for c in mine if c.corrected_p is not None]
                if mine and all(c.identical and c.n_pairs > 0 for c in mine):
                    why = "identical on every paired seed"
                elif tested:
                    raw = min(c.raw_p for c in mine if c.corrected_p is not None)
                    why = f"smallest corrected {p_equals(min(tested))}, its raw {p_equals(raw)}"
                else:
                    why = f"no comparison had {cmp.MIN_INFORMATIVE} informative pairs"
                unsure = [f"all {len(planners)} ({why}): " + "; ".join(unsure)]
            rows.append([f"{cmp.setting_label(key)} ({seeds})", METRIC_NAMES[metric],
                         "; ".join(best) or "\u2013", "; ".join(worse) or "\u2013", "; ".join(unsure) or "\u2013"])
    if not rows:
        doc.p("No trials in this database.")
        return
    doc.table(["setting (seeds)", "metric", "best", "worse", "cannot tell"], rows, text=True)
    doc.p("Every comparison, with its effect, interval, raw and corrected p-value, is in `comparisons.csv` beside "
          "this report (one row per comparison; `in_family` = 1 for the tests Holm's correction counts).")


def methods_section(doc, family):
    doc.h(2, "How the comparisons are made")
    doc.p("Planners are compared in pairs on the seeds both ran (paired trials: every planner of a study meets the "
          "same seeds, and for random kidnaps the same kidnap pose on each). Success: the difference of the two "
          "success rates with Newcombe's 95% interval for paired proportions (1998, his method 10), tested with the "
          "exact McNemar test (the two-sided binomial test of the seeds where exactly one planner succeeded). "
          "Distance: on the seeds where both succeeded, the paired difference of the distance travelled to "
          "localize; the Hodges-Lehmann estimate (the median of the Walsh averages) with its distribution-free "
          "95% interval, tested with Wilcoxon's signed-rank test: zero differences are dropped (Wilcoxon's "
          "method, the test is conditional on them), tied differences get midranks, and the p-value is exact over "
          f"the 2^n sign flips of those very midranks up to {EXACT_MAX_NONZERO} nonzero differences (the normal "
          "approximation with tie and continuity corrections above).")
    doc.p(f"Multiplicity: the report's family is every comparison it tests ({family.m}: all pairs of planners in "
          "every setting, on success and on distance, and the shadow filter's comparisons). Holm's correction: "
          "sort the family's p-values from the smallest; multiply the i-th smallest by (the family's size - i + 1), "
          "keep the running maximum, cap at 1. A difference is called significant when its corrected p < 0.05, "
          "which keeps the chance that any \"better\" or \"worse\" in this report is false below 5%. A comparison "
          f"with fewer than {cmp.MIN_INFORMATIVE} informative pairs (discordant pairs for success, nonzero "
          f"differences for distance) is not tested: no outcome of so few pairs can give p < 0.05 (the smallest "
          "possible two-sided p is 2/2^n = 0.0625 at n = 5), so it could only weaken the others' correction.")
    doc.p(f"Medians and their intervals: a median is given with its distribution-free 95% interval from order "
          f"statistics (coverage at least 95%) only where there are at least {MIN_N_FOR_INTERVAL} values; with "
          f"fewer, no 95% interval exists whatever the data (the widest, from the smallest to the largest value, "
          f"misses the median with probability 2/2^n, 6.25% at n = 5), and the report says \"too few trials\". "
          f"The same holds for the Hodges-Lehmann interval. Rates: 95% Wilson intervals.")


def provenance_section(doc, contents, groups):
    studies, trials = contents.studies, contents.trials
    doc.h(2, "Provenance")
    rows = []
    for s in studies:
        rows.append([s["id"], s["name"], (s["git_commit"] or "?")[:12] + (" (dirty)" if s["git_dirty"] else ""),
                     s["host"], s["cpu_model"], s["cores"], s["compiler"], s["build_type"], s["jobs"],
                     s["shard"] or "-", s["trials_run"] if s["trials_run"] is not None else "?",
                     s["started_at"], s["finished_at"] or "unfinished"])
    doc.table(["run", "study", "commit", "host", "CPU", "cores", "compiler", "build", "jobs", "shard", "trials",
               "started", "finished"], rows)
    commits = {s["git_commit"] for s in studies}
    if len(commits) > 1:
        doc.p(f"Warning: the trials come from {len(commits)} different commits.", "warn")
    if any(s["git_dirty"] for s in studies):
        doc.p("Warning: some runs were built from a working tree with uncommitted changes (dirty).", "warn")
    if contents.repeated:
        doc.p(f"Warning: {len(contents.repeated)} trial(s) repeat a planner and seed of the same setting from another "
              "run (a database merged across commits); the report uses the latest run's and leaves those out.",
              "warn")
    cores = {s["host"]: s["cores"] for s in studies}
    shared = [t for t in trials if (t["concurrent_max"] or 1) > 1 or
              (t["concurrent_max"] or 1) * t["threads"] > (cores.get(t["host"]) or 1)]
    if shared:
        doc.p(f"Warning: {len(shared)} of {len(trials)} trials shared the machine with other trials (run with "
              "--jobs > 1) or used more threads than cores: their compute and wall-clock figures are not "
              "comparable with one-trial-at-a-time runs. Outcomes (success, steps, distance) are unaffected: a "
              "trial is a function of its seed.", "warn")
    else:
        doc.p("Every trial ran alone on its machine (one trial at a time, threads <= cores): compute figures are "
              "comparable.")
    # The seeds, so that a reader can tell evaluation seeds from the seeds the defaults were tuned on.
    rows = []
    for key, by_planner in groups.items():
        all_seeds = sorted({t["seed"] for ts in by_planner.values() for t in ts})
        partial = [f"{pl}: {seed_ranges(t['seed'] for t in ts)}" for pl, ts in by_planner.items()
                   if {t["seed"] for t in ts} != set(all_seeds)]
        rows.append([cmp.setting_label(key), seed_ranges(all_seeds), len(all_seeds),
                     "; ".join(partial) if partial else "every planner on every seed"])
    doc.h(3, "Seeds")
    doc.p("The seeds each setting was evaluated on. The planners' defaults were tuned on the seeds that "
          "profiles/ALGORITHMS.md records for each; a result is an evaluation only on seeds disjoint from those.")
    doc.table(["setting", "seeds", "count", "planners"], rows)
    return shared


def planner_table(doc, by_planner):
    rows = []
    for pl, ts in by_planner.items():
        n = len(ts)
        ok = [t for t in ts if t["status"] == "ok"]
        succ = [t for t in ok if t["success"]]
        mem = [t["peak_rss_kb"] / 1024 for t in ts if t["peak_rss_kb"]]
        refined = sum(t["refinements"] or 0 for t in ok)
        rejected = sum(t["refinements_rejected"] or 0 for t in ok)
        rows.append([pl, n, rate_cell(len(succ), n),
                     sum(1 for t in ok if t["wrong_localization"]), sum(1 for t in ok if t["collided"]),
                     n - len(ok), fmt_median([t["recovery_steps"] for t in succ], lambda x: fmt_num(x)),
                     fmt_median([t["recovery_distance_m"] for t in succ], lambda x: fmt_num(x, 1)),
                     fmt_median([t["planning_compute_s"] for t in ok], seconds),
                     fmt_num(float(np.median(mem)), 1) if mem else "n/a",
                     f"{refined} ({rejected})" if refined else "-"])
    doc.table(["planner", "trials", "success [95% CI]", "wrong", "collisions", "failed runs",
               "steps to localize (median [95% CI])", "distance m (median [95% CI])",
               "planning compute (median [95% CI])", "peak MB (median)", "Ceres refinements (rejected)"], rows)


def pair_table(doc, comparisons, contents=None):
    """One row per pair of planners: the success, distance and steps comparisons side by side (units as
    the database declares the compared columns)."""
    def unit_of(metric, fallback):
        column = cmp.PAIRED_METRICS.get(metric)
        u = contents.unit(column) if (contents is not None and column) else fallback
        return " " + u if u and u != "steps" else ""
    rows = []
    pairs = OrderedDict()
    for c in comparisons:
        pairs.setdefault((c.a, c.b), {})[c.metric] = c
    def shift(c, digits, unit):
        if c is None or c.n_pairs == 0:
            return "\u2013"
        if c.identical:
            return f"identical on all {c.n_pairs}"
        zeros = c.counts.get("n_zero", 0)
        return fmt_interval(c, 1, digits, unit) + (f" ({zeros} equal)" if zeros else "")
    for (a, b), m in pairs.items():
        s, d, st = m.get("success"), m.get("distance_m"), m.get("steps")
        k = s.counts
        rows.append([f"{a} vs {b}", s.n_pairs, f"{k['only_a']} / {k['only_b']}", fmt_interval(s, 100, 0, " pp"),
                     fmt_corrected(s), 0 if d is None else d.n_pairs, shift(d, 2, unit_of("distance_m", "m")),
                     fmt_corrected(d), shift(st, 0, unit_of("steps", "")), fmt_corrected(st)])
    doc.table(["a vs b", "paired seeds", "succeeded alone: a / b", "success a \u2212 b [95% CI]", "p (Holm)",
               "both succeeded", "distance a \u2212 b (Hodges-Lehmann [95% CI])", "p (Holm)",
               "steps a \u2212 b (Hodges-Lehmann [95% CI])", "p (Holm)"], rows)


def results_section(doc, groups, family, modes, shared, contents=None):
    doc.h(2, "Results")
    doc.p("Success: for `recover`, the belief localized to a single mode within 0.5 m and 0.3 rad of the true "
          "pose without a collision; for `full`, in addition the robot reached the goal. A wrong localization "
          "(one mode left, far from the truth) counts as a failure. Steps and distance are those of the recovery "
          "(from the kidnapping's detection to localization), over successful trials. Intervals: 95% Wilson "
          "for rates, distribution-free 95% intervals for medians (\"too few trials\" below "
          f"{MIN_N_FOR_INTERVAL}).")
    for key, by_planner in groups.items():
        planners = list(by_planner)
        label = cmp.setting_label(key)
        doc.h(3, label)
        seeds = sorted({t["seed"] for ts in by_planner.values() for t in ts})
        doc.p(f"Seeds {seed_ranges(seeds)} ({len(seeds)}).")
        planner_table(doc, by_planner)
        if len(planners) > 1:
            doc.h(4, "Paired comparisons (same seeds)")
            pair_table(doc, family.main.get(key, []), contents)
            doc.p("a \u2212 b: success in percentage points (positive: a succeeded more often), distance in metres "
                  "and steps to localize (negative: a needed less), on the seeds where both succeeded. "
                  "p (Holm): corrected over the report's family; * below 0.05; "
                  f"\u2013: not tested (fewer than {cmp.MIN_INFORMATIVE} informative pairs) or nothing to test. "
                  "Raw p-values and every number: `comparisons.csv`.")
        doc.figure(ecdf_figure(by_planner, planners, label),
                   f"ECDFs of the steps and the distance to localize: {label}. A curve ends at the planner's "
                   "success rate.")
        doc.figure(compute_figure(by_planner, planners, label),
                   f"Planning compute per phase and trial: {label}." +
                   (" Some trials shared the machine (see Provenance)." if shared else ""))
        mf = modes_figure(by_planner, planners, modes, label)
        if mf is not None:
            doc.figure(mf, f"Mode count over the recovery: {label}.")


def per_decision(t):
    """Planning compute per decision of a trial (seconds), or None."""
    if t["planning_compute_s"] is None:
        return None
    return t["planning_compute_s"] / max(1, t["replans"] or 0)


def optimality_section(doc, groups, family):
    """How far each planner is from the optimal bound (issue 21): the competitive ratio per setting,
    with the fairness statement; nothing when no trial has the bound's columns."""
    have = [t for by_planner in groups.values() for ts in by_planner.values() for t in ts
            if t.get("oracle_status") is not None]
    if not have:
        return
    doc.h(2, "Distance from optimal: the competitive ratio")
    doc.p("Fairness: every planner ran on the same robot, sensors, filter, step limits, collision-risk bound and "
          "kidnap poses, on the same seeds (paired trials; Algorithm 1 gives every planner the same initial modes on "
          "a seed); what each decision cost is given beside every result (planning compute per decision, one "
          "thread per trial unless Provenance says otherwise). The optimal bound (`oracle_distance_m`) is the "
          "least travel after which every wrong initial mode has been contradicted, computed with the truth "
          "known (exact on a 0.25 m lattice up to 12 wrong modes, a lower bound above: `exact` counts the "
          "trials where it is exact). The competitive ratio is the distance travelled to localize over that "
          "bound, for correct localizations; the Dudek ratio divides by (k \u2212 1) times the bound for k "
          "initial modes (no strategy can guarantee better than k \u2212 1; Dudek, Romanik and Whitesides "
          "1998). `oracle` CHEATS (it is told the truth): it is the bound's witness, not a baseline; a "
          "ratio near 1 for it checks that the bound and the sensor model agree.")
    rows = []
    verdict_lines = []
    for key, by_planner in groups.items():
        label = cmp.setting_label(key)
        med_ratio = {}
        for pl, ts in by_planner.items():
            ok = [t for t in ts if t["status"] == "ok"]
            succ = [t for t in ok if cmp.succeeded(t)]
            ratios = [t["competitive_ratio"] for t in succ if t.get("competitive_ratio") is not None]
            dudek = [t["competitive_ratio_dudek"] for t in succ if t.get("competitive_ratio_dudek") is not None]
            bounds = [t["oracle_distance_m"] for t in ts if t.get("oracle_distance_m") is not None]
            exact = sum(1 for t in ts if t.get("oracle_exact"))
            if ratios:
                med_ratio[pl] = float(np.median(ratios))
            rows.append([label, pl, rate_cell(len(succ), len(ts)), sum(1 for t in ok if t["wrong_localization"]),
                         fmt_median([t["recovery_distance_m"] for t in succ], lambda x: fmt_num(x, 1)),
                         fmt_median(ratios, lambda x: fmt_num(x, 2)),
                         fmt_median(dudek, lambda x: fmt_num(x, 2)),
                         (fmt_num(float(np.median(bounds)), 1) + f" ({exact}/{len(ts)} exact)") if bounds else "n/a",
                         fmt_median([per_decision(t) for t in ok], seconds)])
        fair = {pl: r for pl, r in med_ratio.items() if pl != "oracle"}
        if not fair:
            verdict_lines.append(f"{label}: no planner localized with a bound to compare against.")
            continue
        lowest = min(fair.values())
        leaders = sorted(pl for pl, r in fair.items() if r <= lowest + 1e-9)
        # The verdict among the planners that do not know the truth (the witness beats them all).
        honest = [pl for pl in by_planner if pl != "oracle"]
        v = cmp.verdicts(honest, [c for c in family.main.get(key, []) if "oracle" not in (c.a, c.b)], "distance_m")
        best = [pl for pl in honest if v[pl].verdict == "best"]
        text = f"{label}: the lowest median ratio is {', '.join(leaders)}'s ({fmt_num(lowest, 2)})"
        if best:
            beats = sorted({q for pl in best for q, _ in v[pl].beats})
            text += (f"; the paired distance comparisons (Holm-corrected) call {', '.join(best)} best, "
                     f"significantly shorter than {', '.join(beats)}")
            others = [pl for pl in fair if pl not in best and pl not in beats]
            rare = [pl for pl in honest if pl not in best and pl not in beats and pl not in others]
            rare += [pl for pl in others
                     if sum(1 for t in by_planner[pl] if cmp.succeeded(t)) < cmp.MIN_INFORMATIVE]
            others = [pl for pl in others if pl not in rare]
            if others:
                text += f", and cannot tell it from {', '.join(others)}"
            if rare:
                text += (f"; {', '.join(sorted(rare))} localized too rarely (fewer than {cmp.MIN_INFORMATIVE} "
                         "successes) to be compared")
        else:
            text += "; the paired distance comparisons cannot tell the planners apart (none is significantly best)"
        verdict_lines.append(text + ".")
    doc.table(["setting", "planner", "success [95% CI]", "wrong", "distance m (median [95% CI])",
               "competitive ratio (median [95% CI])", "Dudek ratio (median [95% CI])", "bound m (median)",
               "compute per decision (median [95% CI])"], rows)
    doc.p("Which planner is closest to optimal, per setting, in words (median ratios, and what the paired tests "
          "of the distance to localize can tell):")
    for line in verdict_lines:
        doc.p(line)


def particle_filter_section(doc, contents, shadows, family):
    """The paper's claim about particles (issue 7), from the shadow rows and the particle-belief
    planners; nothing when the study has neither."""
    trials, configs, version = contents.trials, contents.configs, contents.version
    by_config = {c["id"]: c for c in configs}
    if version == "1":
        if any(c["params"].get("belief") == "particles" or c["params"].get("shadow_pf.enabled") == "true"
               for c in configs):
            doc.h(2, "Gaussian mixture vs particle filter")
            doc.p("This database has schema version 1, without the particle-filter columns: `m3p merge NEW.db "
                  "THIS.db` copies it into a version-2 database with them filled from the records.", "warn")
        return
    def params_of(t):
        return by_config.get(t["configuration_id"], {}).get("params", {})
    pf_planner_rows = [t for t in trials if params_of(t).get("belief") == "particles"]
    if not shadows and not pf_planner_rows:
        return
    doc.h(2, "Gaussian mixture vs particle filter")
    doc.p("The paper's claim (section III-A): \"the particle filter alternative ... is slower in convergence and less "
          "robust compared to the approach presented here. Our method also incurs less computational cost.\" "
          "The particle filter is m3p's AMCL-grade MCL (profiles/ALGORITHMS.md, \"The particle-filter baseline\") "
          "on the mixture's models and measurement rules; its budget is KLD-sampling's lower clamp "
          "`pf.particles_min`. Intervals: 95% Wilson for rates, distribution-free 95% intervals for medians "
          "(\"too few trials\" below 6 values); tests as in \"How the comparisons are made\", corrected in the same "
          "family.")

    # (a) As beliefs on identical data: each shadow row holds both representations.
    if shadows:
        doc.h(3, "As beliefs on the same data (the shadow filter)")
        doc.p("Each trial below is one NBM3P episode on the mixture; the shadow particle filter ran beside it on "
              "exactly its controls and observations from the same moment, so the two representations are "
              "compared on identical data, apart from the policy. Mixture: localized = one mode left; particle "
              "filter: localized = converged (every hypothesis particle within `pf.converged_radius_m` of the "
              "mean), at its first convergence. Correct = within the record's 0.5 m / 0.3 rad of the true pose; "
              "wrong = converged elsewhere. Compute per step: the belief's motion + measurement update of one "
              "executed step (particle filter: with the clustering its convergence test needs); the mixture's row "
              "comes from the trials beside the smallest shadow, which disturbs its timing least.")
        doc.p("Censored data: the filter sees data only while the episode lasts, and the episode ends when the "
              "mixture localizes, so the filter can never be seen taking longer than the mixture. Its rate of "
              "correct localization is therefore a lower bound, its steps are known only where it was no slower, "
              "and no difference in steps (nor a median) is estimated. What the data do say is who localized "
              "correctly first on each episode: the filter (strictly earlier, or correctly while the mixture did "
              "not), both at the same step, the mixture (the filter had not localized correctly when the episode "
              "ended: it would have needed more steps, by an unknown amount, or never would), or neither. The "
              "comparison is the fraction where the filter was first against the fraction where the mixture was "
              "(Newcombe's paired interval of the difference), tested with the exact sign test of the two counts.",
              "warn")
        for key, by_planner in shadows.items():
            label = cmp.setting_label(key)
            doc.h(4, label)
            gmm_by_seed = {}
            for rows_p in by_planner.values():
                for t in rows_p:
                    gmm_by_seed.setdefault(t["seed"], t)
            gmm = list(gmm_by_seed.values())
            table = []
            def row(name, n, correct, wrong, per_step, initial, particles):
                return [name, n, rate_cell(correct, n), rate_cell(wrong, n), fmt_median(per_step, micros),
                        fmt_median(initial, seconds), particles]
            table.append(row("Gaussian mixture", len(gmm), sum(1 for t in gmm if t["correct"]),
                             sum(1 for t in gmm if t["wrong_localization"]),
                             [t["belief_update_per_step_s"] for t in gmm if t["recovery_steps"]],
                             [t["belief_generation_s"] for t in gmm], "-"))
            for pl, ts in by_planner.items():
                b = budget_of(by_config.get(ts[0]["configuration_id"]))
                table.append(row(f"particle filter, {fmt_budget(b)} ({pl})", len(ts),
                                 sum(1 for t in ts if t["shadow_correct"]), sum(1 for t in ts if t["shadow_wrong"]),
                                 [t["shadow_step_compute_per_step_s"] for t in ts if t["recovery_steps"]],
                                 [t["shadow_initial_compute_s"] for t in ts],
                                 fmt_median([t["shadow_particles_mean"] for t in ts], lambda x: fmt_num(x))))
            doc.table(["belief", "episodes", "localized correctly [95% CI] (filter: a lower bound)",
                       "wrong convergences [95% CI]", "compute per step (median [95% CI])",
                       "initial belief compute (median [95% CI])",
                       "particles, mean over the episode (median [95% CI])"],
                      table)
            rows = []
            for c in family.shadow.get(key, []):
                k = c.counts
                n = c.n_pairs
                ratios = [t["shadow_step_compute_per_step_s"] / t["belief_update_per_step_s"]
                          for t in by_planner[c.shadow_planner] if t["recovery_steps"] and
                          t["shadow_step_compute_per_step_s"] and t["belief_update_per_step_s"]]
                rows.append([f"particle filter, {fmt_budget(c.budget)} ({c.shadow_planner})", n, k["first_pf"],
                             k["same"], k["first_mix"], k["neither"], rate_cell(k["first_pf"], n),
                             rate_cell(k["first_mix"], n), fmt_interval(c, 100, 0, " pp"), fmt_corrected(c),
                             fmt_median(ratios, lambda x: f"{x:,.0f}x")])
            doc.table(["filter", "episodes", "filter first", "same step", "mixture first", "neither",
                       "filter first [95% CI]", "mixture first [95% CI] (filter slower: at least this often)",
                       "difference filter \u2212 mixture [95% CI]", "sign test p (Holm)",
                       "filter's compute per step / mixture's (median [95% CI])"], rows)
            for c in family.shadow.get(key, []):
                k = c.counts
                n = c.n_pairs
                lo, hi = k["first_mix_ci"]
                share = f"{100 * k['first_mix'] / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"
                doc.p(f"Particle filter, {fmt_budget(c.budget)}: the filter needed more steps than the mixture to "
                      f"localize correctly on at least {k['first_mix']} of {n} episodes ({share}); it was first on "
                      f"{k['first_pf']}, at the same step on "
                      f"{k['same']}; on {k['neither']} neither localized correctly within the episode. By how many "
                      "steps it was slower the data cannot say (censored).")
            curves = [(f"shadow, {fmt_budget(budget_of(by_config.get(ts[0]['configuration_id'])))}",
                       [x for x in (history_series(t, True) for t in ts) if x]) for ts in by_planner.values()]
            bounds = [[x for x in (history_series(t, True, "kld_bound_history") for t in ts) if x]
                      for ts in by_planner.values()]
            fig = particles_figure(curves, label, bounds)
            if fig is not None:
                doc.figure(fig, f"Particles of the shadow filter over its measurement updates (Algorithm 1's "
                                f"standing updates first, then one per executed step), and dashed KLD-sampling's "
                                f"unclamped bound for the bins they occupy (records from issue 20 on): {label}.")

    # (b) As planner beliefs: the particle-belief planners vs the mixture's on the same seeds.
    if pf_planner_rows:
        doc.h(3, "As planner beliefs")
        doc.p("Planners whose belief is the particle set (its clusters are the modes that NBM3P's targets, "
              "candidates and rollouts act on; localized = converged) against the planners on the mixture, on "
              "the same seeds, at each particle budget of the study. Success and steps as in Results; compute "
              "per step is the belief's own update, planning compute the whole recovery's. Each particle planner "
              "is compared with the first mixture planner of the same policy; these are the comparisons of "
              "Results (the same tests, counted once in the family).")
        for key, by_planner in by_setting(trials).items():
            def pparams(pl):
                return params_of(by_planner[pl][0])
            pf_planners = [pl for pl in by_planner if pparams(pl).get("belief") == "particles"]
            if not pf_planners:
                continue
            gmm_planners = [pl for pl in by_planner if pparams(pl).get("belief", "gmm") == "gmm"]
            label = cmp.setting_label(key)
            doc.h(4, label)
            table = []
            def budget(pl):
                return budget_of(by_config.get(by_planner[pl][0]["configuration_id"]))
            for pl in gmm_planners + sorted(pf_planners, key=lambda p: (pparams(p).get("planner", ""), budget(p) or 0)):
                ts = by_planner[pl]
                n = len(ts)
                okp = [t for t in ts if t["status"] == "ok"]
                succ = [t for t in okp if t["success"]]
                particles = pparams(pl).get("belief") == "particles"
                table.append([pl, pparams(pl).get("planner", "?"), "particles" if particles else "mixture",
                              fmt_budget(budget(pl)) if particles else "-", n, rate_cell(len(succ), n),
                              rate_cell(sum(1 for t in okp if t["wrong_localization"]), n),
                              fmt_median([t["recovery_steps"] for t in succ], lambda x: fmt_num(x)),
                              fmt_median([t["belief_update_per_step_s"] for t in okp if t["recovery_steps"]], micros),
                              fmt_median([t["planning_compute_s"] for t in okp], seconds),
                              fmt_median([t["particles_mean"] for t in okp], lambda x: fmt_num(x))
                              if particles else "-"])
            doc.table(["planner", "policy", "belief", "budget", "trials", "success [95% CI]",
                       "wrong localizations [95% CI]", "steps to localize (median [95% CI])",
                       "belief compute per step (median [95% CI])", "planning compute (median [95% CI])",
                       "particles, mean over the episode (median [95% CI])"], table)
            chosen = []
            for pl in pf_planners:
                same_policy = [g for g in gmm_planners if pparams(g).get("planner") == pparams(pl).get("planner")]
                if same_policy:
                    chosen += [c for c in family.main.get(key, []) if {c.a, c.b} == {pl, same_policy[0]}]
            if chosen:
                pair_table(doc, chosen)
            curves = [(pl, [x for x in (history_series(t, False) for t in by_planner[pl] if t["status"] == "ok") if x])
                      for pl in pf_planners]
            bounds = [[x for x in (history_series(t, False, "kld_bound_history") for t in by_planner[pl]
                                   if t["status"] == "ok") if x] for pl in pf_planners]
            fig = particles_figure(curves, label, bounds)
            if fig is not None:
                doc.figure(fig, f"Particles of the particle-belief planners over the recovery (index 0: after "
                                f"Algorithm 1's standing updates, then one per executed step), and dashed "
                                f"KLD-sampling's unclamped bound for the bins they occupy: {label}.")


# ---------------------------------------------------------------- the report

# ---------------------------------------------------------------- parallelism and throughput

TIMELINE_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                   "#bcbd22", "#17becf"]


def phase_sums(contents, trials, phase):
    """(instances, work, span, wall) of the phase summed over the trials' trace summaries."""
    n = work = span = wall = 0.0
    for t in trials:
        for r in contents.phases.get(t["id"], ()):
            if r["phase"] == phase:
                n += r["instances"]
                work += r["work_s"]
                span += r["span_s"]
                wall += r["wall_s"]
    return n, work, span, wall


def ratio(a, b):
    return a / b if b > 0 else float("nan")


def fmt_x(x):
    return "-" if not math.isfinite(x) else f"{x:.2f}x"


def representative_replan(trace):
    """The longest replan phase of the trace, and the events inside it (any thread)."""
    events = [e for e in trace["traceEvents"] if e.get("ph") == "X"]
    replans = [e for e in events if e.get("cat") == "phase" and e.get("name") == "replan"]
    if not replans:
        return None, []
    r = max(replans, key=lambda e: e["dur"])
    lo, hi = r["ts"], r["ts"] + r["dur"]
    inside = [e for e in events if e["ts"] >= lo - 1e-3 and e["ts"] + e["dur"] <= hi + 1e-3]
    return r, inside


def timeline_figure(replan, events, title):
    """Threads on the y axis, the replan's tasks as bars by phase name, its phases in lanes above."""
    fig, ax = plt.subplots(figsize=(9.5, 3.2))
    t0 = replan["ts"]
    names = sorted({e["name"] for e in events if e.get("cat") == "task"})
    color = {n: TIMELINE_COLORS[k % len(TIMELINE_COLORS)] for k, n in enumerate(names)}
    threads = sorted({e["tid"] for e in events})
    lane = {tid: k for k, tid in enumerate(threads)}
    for n in names:
        bars = [((e["ts"] - t0) * 1e-3, max(e["dur"] * 1e-3, 1e-4)) for e in events
                if e.get("cat") == "task" and e["name"] == n]
        for tid in threads:
            mine = [((e["ts"] - t0) * 1e-3, max(e["dur"] * 1e-3, 1e-4)) for e in events
                    if e.get("cat") == "task" and e["name"] == n and e["tid"] == tid]
            if mine:
                ax.broken_barh(mine, (lane[tid] - 0.4, 0.8), facecolors=color[n], edgecolor="white", linewidth=0.3)
        ax.plot([], [], color=color[n], linewidth=6, label=f"task: {n} ({len(bars)})")
    # Phases, nested: one lane per depth above the threads.
    phases = sorted((e for e in events if e.get("cat") == "phase"), key=lambda e: (e["ts"], -e["dur"]))
    depth_of, open_ = [], []
    for e in phases:
        while open_ and open_[-1]["ts"] + open_[-1]["dur"] < e["ts"] + e["dur"] - 1e-3:
            open_.pop()
        depth_of.append(len(open_))
        open_.append(e)
    top = len(threads)
    for e, d in zip(phases, depth_of):
        y = top + d
        ax.broken_barh([((e["ts"] - t0) * 1e-3, e["dur"] * 1e-3)], (y - 0.35, 0.7), facecolors="#dddddd",
                       edgecolor="#555555", linewidth=0.6)
        if e["dur"] * 1e-3 > 0.08 * replan["dur"] * 1e-3:
            ax.text((e["ts"] - t0) * 1e-3 + 0.01 * replan["dur"] * 1e-3, y, e["name"], va="center", fontsize=7)
    lanes = max(depth_of, default=-1) + 1
    ax.set_yticks(list(range(top + lanes)))
    ax.set_yticklabels([f"thread {tid}" for tid in threads] + [f"nested phases ({d})" if d else "phases"
                                                                for d in range(lanes)], fontsize=8)
    ax.set_xlabel("ms since the replan began")
    ax.set_xlim(0, replan["dur"] * 1e-3 * 1.01)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


def parallelism_section(doc, contents):
    traced = [t for t in contents.trials if t["id"] in contents.phases]
    if not traced:
        return
    doc.h(2, "Parallelism (task traces)")
    doc.p(f"{len(traced)} trial(s) ran with `m3p study --trace`: each stored its task trace (`m3p export --traces DIR` "
          "writes them out for chrome://tracing, Perfetto or speedscope) and, per phase, its work, span and wall "
          "time (bench/study/trace_profile.hpp). Work: the phase's time outside its tasks plus its tasks' times; "
          "span: that serial time plus its longest chain of tasks (a model of independent tasks); parallelism = "
          "work / span; busy = work / wall, the mean number of threads working on it; bound(P) = min(P, "
          "parallelism). Achieved: the wall time of the same phase on one thread over that on T threads, summed "
          "over the seeds traced at both (same scenario, mission, kidnap and planner). Work measured on T threads "
          "includes what sharing the cores costs, so parallelism and busy are upper estimates there; on one thread "
          "work is the wall time.")
    by_planner = OrderedDict()
    for t in traced:
        by_planner.setdefault(t["planner"], []).append(t)
    rows = []
    for pl, ts in by_planner.items():
        threads = sorted({t["threads"] for t in ts})
        one = {(t["scenario"], t["mission"], t["kidnap"], t["seed"]): t for t in ts if t["threads"] == 1}
        for T in threads:
            at = [t for t in ts if t["threads"] == T]
            n, work, span, wall = phase_sums(contents, at, "replan")
            par = ratio(work, span)
            achieved = float("nan")
            if T > 1:
                pairs = [(one[k], t) for t in at
                         if (k := (t["scenario"], t["mission"], t["kidnap"], t["seed"])) in one]
                if pairs:
                    achieved = ratio(phase_sums(contents, [a for a, _ in pairs], "replan")[3],
                                     phase_sums(contents, [b for _, b in pairs], "replan")[3])
            rows.append([pl, T, len(at), int(n), f"{work:.3f}", f"{span:.3f}", f"{wall:.3f}", fmt_x(par),
                         fmt_x(ratio(work, wall)), fmt_x(achieved), fmt_x(min(T, par) if math.isfinite(par) else par),
                         fmt_x(min(16, par) if math.isfinite(par) else par)])
    doc.h(3, "Replans")
    doc.table(["planner", "threads", "trials", "replans", "work s", "span s", "wall s", "parallelism", "busy",
               "achieved vs 1 thread", "bound(T)", "bound(16)"], rows)
    doc.h(3, "Phases")
    doc.p("Per planner at its largest traced thread count: the phases that hold the most work (rows nest: a "
          "replan contains its targets and its candidates-and-rollouts pipeline; an episode contains everything).")
    rows = []
    for pl, ts in by_planner.items():
        T = max(t["threads"] for t in ts)
        at = [t for t in ts if t["threads"] == T]
        names = OrderedDict()
        for t in at:
            for r in contents.phases.get(t["id"], ()):
                names[r["phase"]] = names.get(r["phase"], 0.0) + r["work_s"]
        episode_work = phase_sums(contents, at, "episode")[1]
        for name, _ in sorted(names.items(), key=lambda kv: -kv[1])[:8]:
            n, work, span, wall = phase_sums(contents, at, name)
            tasks = sum(r["tasks"] for t in at for r in contents.phases.get(t["id"], ()) if r["phase"] == name)
            par = ratio(work, span)
            rows.append([pl, T, name, int(n), tasks, f"{work:.3f}", f"{span:.3f}", fmt_x(par), fmt_x(ratio(work, wall)),
                         fmt_x(min(T, par) if math.isfinite(par) else par),
                         f"{100 * ratio(work, episode_work):.0f}%" if episode_work > 0 else "-"])
    doc.table(["planner", "threads", "phase", "instances", "tasks", "work s", "span s", "parallelism", "busy",
               "bound(T)", "share of episode work"], rows)
    doc.h(3, "A representative replan")
    if getattr(contents, "representative_traces", None) is None:
        contents.representative_traces = load_representative_traces(contents)
    for pl, (t, n, trace) in contents.representative_traces.items():
        replan, events = representative_replan(trace)
        if replan is None:
            continue
        args = replan.get("args", {})
        T = t["threads"]
        title = (f"{pl}: replan {args.get('replan', '?')} at step {args.get('step', '?')}, {args.get('modes', '?')} "
                 f"modes, {replan['dur'] * 1e-3:.1f} ms on {T} thread(s)")
        doc.figure(timeline_figure(replan, events, title),
                   f"{pl}: the longest replan of the trial with the median episode work among its {n} traced "
                   f"trial(s) at {T} thread(s) ({t['scenario']}, {t['kidnap']} kidnap, seed {t['seed']}): each bar a "
                   "task on the thread that ran it, the phases above; replay with `" + replay_command(t) +
                   " --trace FILE`.")


def load_representative_traces(contents):
    """Per planner: (trial, traced trials, its trace) of the trial whose replan timeline the report draws:
    at the planner's largest traced thread count, the one with the median episode work (read, and so
    checked, before the report writes anything)."""
    out = OrderedDict()
    by_planner = OrderedDict()
    for t in contents.trials:
        if t["id"] in contents.phases:
            by_planner.setdefault(t["planner"], []).append(t)
    for pl, ts in by_planner.items():
        T = max(t["threads"] for t in ts)
        at = sorted((t for t in ts if t["threads"] == T and t["id"] in contents.traced and
                     phase_sums(contents, [t], "replan")[0] > 0),
                    key=lambda t: (phase_sums(contents, [t], "episode")[1], t["seed"]))
        if at:
            t = at[len(at) // 2]
            out[pl] = (t, len(at), load_trace(contents.path, t["id"]))
    return out


def throughput_section(doc, contents):
    runs = [s for s in contents.studies if s.get("trials_elapsed_s") and s["trials_run"]]
    if not runs:
        return
    doc.h(2, "Throughput")
    doc.p("Trials per second of each run of the study (`m3p study` invocation): trials run over the wall time from "
          "the first trial's start to the last one's end (pictures and report not included). Runs of the same "
          "profile that differ in --jobs are compared on the same trials only where they ran the same ones.")
    rows = []
    threads_of = {}
    for t in contents.trials + contents.repeated:
        threads_of.setdefault(t["study_id"], set()).add(t["threads"])
    for s in runs:
        th = sorted(threads_of.get(s["id"], ()))
        rows.append([s["id"], s["name"], s["jobs"], ", ".join(map(str, th)) or "-", s["cores"], s["trials_run"],
                     f"{s['trials_elapsed_s']:.1f}", f"{s['trials_run'] / s['trials_elapsed_s']:.3f}"])
    doc.table(["run", "study", "jobs", "threads per trial", "cores", "trials", "elapsed s", "trials per s"], rows)
    by_profile = OrderedDict()
    for s in runs:
        by_profile.setdefault((s["name"], s.get("profile_hash")), []).append(s)
    for (name, _), ss in by_profile.items():
        jobs = sorted({s["jobs"] for s in ss})
        if len(jobs) < 2:
            continue
        rate = {j: sum(s["trials_run"] for s in ss if s["jobs"] == j) /
                sum(s["trials_elapsed_s"] for s in ss if s["jobs"] == j) for j in jobs}
        doc.p(f"{name}: " + "; ".join(f"--jobs {j}: {rate[j]:.3f} trials/s ({rate[j] / rate[jobs[0]]:.2f}x --jobs "
                                      f"{jobs[0]})" for j in jobs[1:]) + ".")


def build(contents, db_path, out_dir):
    """The report of the checked contents of db_path (study_data.load): writes its figures into
    out_dir and returns (title, doc, family)."""
    trials = contents.trials
    by_config = {c["id"]: c for c in contents.configs}
    groups = by_setting(trials)
    shadows = shadow_groups(trials, by_config) if contents.version != "1" else OrderedDict()
    family = Family(groups, shadows, by_config)

    doc = Doc(out_dir)
    names = sorted({s["name"] for s in contents.studies})
    title = "m3p study report: " + (", ".join(names) or "(no study)")
    doc.h(1, title)
    doc.p(f"From `{os.path.basename(db_path)}`: {len(trials)} trials in {len(contents.studies)} run(s) of the study. "
          f"Generated {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} by `reports/study_report.py`; "
          "every number below is computed from the database alone.")
    summary_section(doc, groups, family)
    methods_section(doc, family)
    shared = provenance_section(doc, contents, groups)

    doc.h(2, "Planner configurations")
    rows = []
    for c in contents.configs:
        rows.append([c["name"], c["preset"], ", ".join(f"`{k}={v}`" for k, v in c["overrides_list"]) or "(defaults)",
                     c["fingerprint"]])
    doc.table(["planner", "preset", "overrides", "fingerprint"], rows)
    doc.p("Every parameter value of each configuration is in the database (`config_params`); `m3p params` "
          "lists the defaults.")

    results_section(doc, groups, family, contents.modes, shared, contents)
    optimality_section(doc, groups, family)
    particle_filter_section(doc, contents, shadows, family)
    parallelism_section(doc, contents)
    throughput_section(doc, contents)

    if contents.pictures:
        doc.h(2, "Representative episodes")
        doc.p("One episode per scenario and planner, replayed from its seed when the study ran (the trial with the "
              "median steps among the successful ones of its setting).")
        for k, pic in enumerate(contents.pictures):
            doc.image(pic["png"], pic["caption"], f"episode_{k:02d}.png")

    failures = [t for t in trials if not cmp.succeeded(t)]
    doc.h(2, f"Failed trials ({len(failures)})")
    if failures:
        doc.p("Every trial that did not succeed, with the command that replays it (a trial is a function of its "
              "specification and seed).")
        rows = []
        for t in failures:
            reason = t["status"] if t["status"] != "ok" else (t["termination"] or "?")
            if t["status"] == "ok" and t["wrong_localization"]:
                reason += " (wrong pose)"
            if t["error"]:
                reason += ": " + t["error"][:160]
            rows.append([t["scenario"], t["mission"], t["kidnap"], t["planner"], t["seed"], reason,
                         f"`{replay_command(t)}`"])
        doc.table(["scenario", "mission", "kidnap", "planner", "seed", "reason", "replay"], rows)
    else:
        doc.p("None.")
    return title, doc, family


def write_report(args):
    # Everything is read and checked before anything is written.
    contents = load(args.db)
    contents.representative_traces = load_representative_traces(contents)
    import_pyplot()
    os.makedirs(args.out, exist_ok=True)
    title, doc, family = build(contents, args.db, args.out)
    for name, text in (("index.html", doc.html(title)), ("report.md", doc.markdown())):
        tmp = os.path.join(args.out, name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, os.path.join(args.out, name))
    family.write_csv(os.path.join(args.out, "comparisons.csv"))
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("db")
    ap.add_argument("--out", required=True)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    try:
        return write_report(args)
    except BadDatabase as e:
        print(str(e), file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{e.filename or args.out}: cannot write the report: {e.strerror}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001 - a bug of the report itself: one line, exit 1
        if os.environ.get("M3P_REPORT_TRACEBACK"):
            raise
        print(f"study_report.py: internal error while reporting {args.db}: {type(e).__name__}: {e} (a bug of the "
              "report; M3P_REPORT_TRACEBACK=1 shows where)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
