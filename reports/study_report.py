#!/usr/bin/env python3
"""The report of an m3p study, from its results database alone.

    study_report.py RESULTS.db --out DIR

writes DIR/index.html (self-contained: figures embedded) and DIR/report.md (figures beside it in
DIR/*.png). Everything comes from the database (schema in profiles/STUDIES.md), so a report can be
rebuilt from a database years later:

  - provenance: commit(s) and dirty flag, host, CPU, cores, compiler, build type, how trials ran
    (jobs, trials sharing the machine: a warning when compute figures come from such trials);
  - per scenario / mission / kidnap setting and planner: success rate with 95% Wilson intervals,
    wrong localizations, collisions, failed trials, steps and distance to localize (median with
    bootstrap 95% intervals, ECDF plots), planning compute per phase (box plots), mode count over
    time (median and quartile bands), peak memory;
  - paired comparisons of planners on the same seeds: the difference in steps with a Wilcoxon
    signed-rank test, and success with an exact McNemar (sign) test, stated in words;
  - when the study has the particle filter (schema version 2): "Gaussian mixture vs particle
    filter", the two representations as beliefs on the same data (the shadow filter beside the
    mixture, paired on the same trials) and as planner beliefs (paired on the same seeds), at each
    particle budget, with the particle count over time;
  - a representative episode picture per planner and the failed trials with the command that
    replays each.

Needs Debian's python3-matplotlib, python3-numpy and python3-scipy. Deterministic: the bootstrap
uses a fixed seed.
"""

import argparse
import base64
import html
import io
import json
import math
import os
import sqlite3
import sys
from collections import OrderedDict, defaultdict
from datetime import datetime, timezone

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

SCHEMA_VERSIONS = ("1", "2")  # version 1: no particle-filter columns (the comparison section is left out)
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 20261215
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf"]


# ---------------------------------------------------------------- statistics

def wilson(successes, n, z=1.959963984540054):
    """95% Wilson score interval of a proportion."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def median_ci(values, rng):
    """Median and its bootstrap 95% percentile interval."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return (float("nan"), float("nan"), float("nan"))
    med = float(np.median(v))
    if v.size == 1:
        return (med, med, med)
    idx = rng.integers(0, v.size, size=(BOOTSTRAP_RESAMPLES, v.size))
    meds = np.median(v[idx], axis=1)
    return (med, float(np.percentile(meds, 2.5)), float(np.percentile(meds, 97.5)))


def wilcoxon_p(diffs):
    d = [x for x in diffs if x != 0]
    if len(d) == 0:
        return 1.0
    try:
        return float(stats.wilcoxon(d).pvalue)
    except ValueError:
        return float("nan")


def mcnemar_p(b, c):
    """Exact McNemar test: the discordant pairs b, c under Binomial(b + c, 1/2)."""
    if b + c == 0:
        return 1.0
    return float(stats.binomtest(b, b + c, 0.5).pvalue)


# ---------------------------------------------------------------- formatting

def fmt_num(x, digits=0):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:,.{digits}f}"


def fmt_ci(t, digits=0):
    med, lo, hi = t
    if math.isnan(med):
        return "n/a"
    if lo == hi:
        return fmt_num(med, digits)
    return f"{fmt_num(med, digits)} [{fmt_num(lo, digits)}, {fmt_num(hi, digits)}]"


def fmt_seconds(t):
    med, lo, hi = t
    if math.isnan(med):
        return "n/a"
    def s(x):
        return f"{x * 1e3:.0f} ms" if x < 1 else f"{x:.2f} s"
    return s(med) if lo == hi else f"{s(med)} [{s(lo)}, {s(hi)}]"


def fmt_p(p):
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.2g}" if p >= 0.001 else "< 0.001"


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

    def table(self, header, rows):
        self.blocks.append(("table", header, rows))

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
            "td:first-child,th:first-child{text-align:left}td:nth-last-child(-n+2){text-align:left}img{max-width:100%;border:1px solid #ddd}"
            "figure{margin:1.5em 0}figcaption{font-size:0.9em;color:#555}.warn{background:#fff3cd;"
            "border:1px solid #e0c36a;padding:0.6em}code{background:#f5f5f5;padding:0 3px}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                parts.append(f"<h{b[1]}>{html.escape(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                cls = f" class='{b[2]}'" if b[2] else ""
                parts.append(f"<p{cls}>{inline_html(b[1])}</p>")
            elif b[0] == "table":
                parts.append("<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in b[1]) + "</tr>")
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


# ---------------------------------------------------------------- data

def load(db_path):
    con = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
    con.row_factory = sqlite3.Row
    version = con.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
    if version is None or version[0] not in SCHEMA_VERSIONS:
        raise SystemExit(f"{db_path}: not an m3p results database of schema version "
                         f"{' or '.join(SCHEMA_VERSIONS)}")
    studies = [dict(r) for r in con.execute("SELECT * FROM studies ORDER BY id")]
    trials = [dict(r) for r in con.execute(
        "SELECT t.*, c.preset AS preset, c.overrides AS overrides FROM trials t "
        "LEFT JOIN configurations c ON c.id = t.configuration_id ORDER BY t.trial_index, t.id")]
    modes = defaultdict(list)
    for r in con.execute("SELECT trial_id, step, modes FROM mode_counts ORDER BY trial_id, step"):
        modes[r[0]].append((r[1], r[2]))
    pictures = [dict(r) for r in con.execute("SELECT * FROM pictures ORDER BY id")]
    configs = [dict(r) for r in con.execute("SELECT * FROM configurations ORDER BY id")]
    # The parameters the particle-filter comparison groups by, per configuration.
    params = defaultdict(dict)
    for r in con.execute("SELECT configuration_id, name, value FROM config_params WHERE name IN "
                         "('planner', 'belief', 'pf.particles_min', 'pf.particles_max', 'shadow_pf.enabled')"):
        params[r[0]][r[1]] = r[2]
    for c in configs:
        c["params"] = params.get(c["id"], {})
    return studies, trials, modes, pictures, configs, version[0]


def group_key(t):
    return (t["scenario"], t["mission"], t["kidnap"], t["threads"])


def replay_command(t):
    cmd = ["m3p run", f"--scenario {t['scenario']}", f"--mission {t['mission']}"]
    if t["kidnap"] != "paper":
        if t["kidnap"].startswith("pose("):
            cmd.append(f"--kidnap {t['kidnap'][5:-1]}")
        else:
            cmd.append(f"--kidnap {t['kidnap']}")
    cmd.append(f"--planner {t['preset'] or t['planner']}")
    for name, value in json.loads(t["overrides"] or "[]"):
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


# ---------------------------------------------------------------- Gaussian mixture vs particle filter

def budget_of(config):
    """The particle budget of a configuration: KLD-sampling's lower clamp pf.particles_min (the
    particles that survive once the hypotheses are tight; profiles/ALGORITHMS.md)."""
    v = config.get("params", {}).get("pf.particles_min") if config else None
    return int(float(v)) if v is not None else None


def fmt_budget(b):
    return f"{b:,} particles" if b is not None else "?"


def rate_cell(k, n):
    if n == 0:
        return "n/a"
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {100 * k / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


def fmt_us(t):
    med, lo, hi = t
    if math.isnan(med):
        return "n/a"
    def s(x):
        return f"{x * 1e6:.0f} us" if x < 1e-3 else f"{x * 1e3:.2f} ms"
    return s(med) if lo == hi else f"{s(med)} [{s(lo)}, {s(hi)}]"


def history_series(t, shadow):
    try:
        rec = json.loads(t["record_json"] or "{}")
    except ValueError:
        return None
    if t["mission"] == "full":
        rec = rec.get("recovery", {})
    series = rec.get("shadow_pf", {}).get("particle_history") if shadow else rec.get("particle_history")
    return series or None


def particles_figure(curves, title):
    """Particle count over the measurement updates (median and quartile band over the episodes still
    running at each update), one curve per label; updates on a log axis, so that the collapse from the
    global initialisation to the budget in the first updates shows beside the long tail."""
    curves = [(label, series) for label, series in curves if series]
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i, (label, series) in enumerate(curves):
        horizon = max(len(x) for x in series)
        grid = np.unique(np.geomspace(1, horizon, num=min(horizon, 300)).astype(int))
        values = np.full((len(series), grid.size), np.nan)
        for k, x in enumerate(series):
            running = grid <= len(x)
            values[k, running] = np.asarray(x, dtype=float)[grid[running] - 1]
        q1, med, q3 = np.nanpercentile(values, [25, 50, 75], axis=0)
        c = COLORS[i % len(COLORS)]
        ax.step(grid, med, where="post", color=c, label=f"{label} (median of {len(series)})")
        ax.fill_between(grid, q1, q3, step="post", color=c, alpha=0.2)
    ax.set_xscale("log")
    ax.set_xlabel("measurement update (1 = the first observation; episodes that ended drop out)")
    ax.set_ylabel("particles")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title + " (median, quartile band)", fontsize=10)
    return fig


def p_text(p):
    """"p = 0.12" or "p < 0.001"."""
    text = fmt_p(p)
    return text.replace("< ", "p < ") if text.startswith("<") else f"p = {text}"


def paired_sentence(label_a, label_b, pairs):
    """pairs: (success_a, steps_a, success_b, steps_b) per paired trial, steps None unless success."""
    only_a = sum(1 for sa, _, sb, _ in pairs if sa and not sb)
    only_b = sum(1 for sa, _, sb, _ in pairs if sb and not sa)
    both = [(xa, xb) for sa, xa, sb, xb in pairs if sa and sb]
    diffs = [xa - xb for xa, xb in both]
    text = f"{label_a} vs {label_b} ({len(pairs)} paired trials): "
    if both:
        fewer = sum(1 for d in diffs if d < 0)
        more = sum(1 for d in diffs if d > 0)
        text += (f"{label_a} needs fewer steps than {label_b} on {fewer} of the {len(both)} trials where both "
                 f"succeeded (more on {more}, equal on {len(both) - fewer - more}), median difference "
                 f"{float(np.median(diffs)):+.0f} steps, Wilcoxon signed-rank {p_text(wilcoxon_p(diffs))}. ")
    else:
        text += "no trial on which both succeeded. "
    text += (f"Success: {label_a} alone succeeded on {only_a}, {label_b} alone on {only_b} "
             f"(exact McNemar {p_text(mcnemar_p(only_a, only_b))}).")
    return text


def particle_filter_section(doc, trials, configs, rng, version):
    """The paper's claim about particles (issue 7), from the shadow rows and the particle-belief
    planners; nothing when the study has neither."""
    by_config = {c["id"]: c for c in configs}
    if version == "1":
        if any(c["params"].get("belief") == "particles" or c["params"].get("shadow_pf.enabled") == "true"
               for c in configs):
            doc.h(2, "Gaussian mixture vs particle filter")
            doc.p("This database has schema version 1, without the particle-filter columns: `m3p merge NEW.db "
                  "THIS.db` copies it into a version-2 database with them filled from the records.", "warn")
        return
    ok = [t for t in trials if t["status"] == "ok"]
    shadow_rows = [t for t in ok if t.get("shadow_pf")]
    pf_planner_rows = [t for t in trials if (by_config.get(t["configuration_id"], {}).get("params", {})
                                              .get("belief") == "particles")]
    if not shadow_rows and not pf_planner_rows:
        return
    doc.h(2, "Gaussian mixture vs particle filter")
    doc.p("The paper's claim (section III-A): \"the particle filter alternative ... is slower in convergence and less "
          "robust compared to the approach presented here. Our method also incurs less computational cost.\" "
          "The particle filter is m3p's AMCL-grade MCL (profiles/ALGORITHMS.md, \"The particle-filter baseline\") "
          "on the mixture's models and measurement rules; its budget is KLD-sampling's lower clamp "
          "`pf.particles_min`. Intervals: 95% Wilson for rates, 95% bootstrap percentile intervals for medians; "
          "paired tests on the same trials or seeds (Wilcoxon signed-rank for steps, exact McNemar for success).")

    # (a) As beliefs on identical data: each shadow row holds both representations.
    if shadow_rows:
        doc.h(3, "As beliefs on the same data (the shadow filter)")
        doc.p("Each trial below is one NBM3P episode on the mixture; the shadow particle filter ran beside it on "
              "exactly its controls and observations from the same moment, so the two representations are "
              "compared on identical data, apart from the policy. Mixture: localized = one mode left (its "
              "steps are the episode's); particle filter: localized = converged (every hypothesis particle "
              "within `pf.converged_radius_m` of the mean), at its first convergence. Correct = within the "
              "record's 0.5 m / 0.3 rad of the true pose; wrong = converged elsewhere. The filter sees data only "
              "while the episode lasts: one not converged when the mixture localized (or when the episode "
              "ended) counts as not localized. Compute per step: the belief's motion + measurement update "
              "of one executed step (particle filter: with the clustering its convergence test needs); the "
              "mixture's row comes from the trials beside the smallest shadow, which disturbs its timing least.")
        groups = OrderedDict()
        for t in shadow_rows:
            groups.setdefault(group_key(t), []).append(t)
        for gkey, rows_g in groups.items():
            scenario, mission, kidnap, threads = gkey
            label = f"{scenario}, mission {mission}, kidnap {kidnap}" + (f", {threads} threads" if threads != 1 else "")
            doc.h(4, label)
            by_budget = OrderedDict()
            for t in sorted(rows_g, key=lambda t: budget_of(by_config.get(t["configuration_id"])) or 0):
                by_budget.setdefault(budget_of(by_config.get(t["configuration_id"])), []).append(t)
            # The mixture's side: one row per distinct episode (the shadow budgets share the episodes),
            # the one beside the smallest shadow: a large shadow evicts the mixture's data from the
            # caches and slows its measured update (its outcome is the same).
            gmm_by_seed = {}
            for t in sorted(rows_g, key=lambda t: budget_of(by_config.get(t["configuration_id"])) or 0):
                gmm_by_seed.setdefault(t["seed"], t)
            gmm = list(gmm_by_seed.values())
            table = []
            def gmm_row(ts, name):
                n = len(ts)
                succ = [t for t in ts if t["correct"]]
                wrong = sum(1 for t in ts if t["wrong_localization"])
                return [name, n, rate_cell(len(succ), n), rate_cell(wrong, n),
                        fmt_ci(median_ci([t["recovery_steps"] for t in succ], rng)),
                        fmt_us(median_ci([t["belief_update_per_step_s"] for t in ts
                                          if t["belief_update_per_step_s"] is not None and t["recovery_steps"]],
                                         rng)),
                        fmt_seconds(median_ci([t["belief_generation_s"] for t in ts
                                               if t["belief_generation_s"] is not None], rng)), "-"]
            table.append(gmm_row(gmm, "Gaussian mixture"))
            for b, ts in by_budget.items():
                n = len(ts)
                succ = [t for t in ts if t["shadow_correct"]]
                wrong = sum(1 for t in ts if t["shadow_wrong"])
                table.append([f"particle filter, {fmt_budget(b)}", n, rate_cell(len(succ), n), rate_cell(wrong, n),
                              fmt_ci(median_ci([t["shadow_localized_step"] for t in succ], rng)),
                              fmt_us(median_ci([t["shadow_step_compute_per_step_s"] for t in ts
                                                if t["shadow_step_compute_per_step_s"] and t["recovery_steps"]],
                                               rng)),
                              fmt_seconds(median_ci([t["shadow_initial_compute_s"] for t in ts
                                                     if t["shadow_initial_compute_s"] is not None], rng)),
                              fmt_ci(median_ci([t["shadow_particles_mean"] for t in ts
                                                if t["shadow_particles_mean"] is not None], rng))])
            doc.table(["belief", "trials", "localized correctly [95% CI]", "wrong convergences [95% CI]",
                       "steps to localize (median [CI])", "compute per step (median [CI])",
                       "initial belief compute (median [CI])", "particles, mean over the episode (median [CI])"],
                      table)
            for b, ts in by_budget.items():
                pairs = [(bool(t["shadow_correct"]), t["shadow_localized_step"], bool(t["correct"]),
                          t["recovery_steps"]) for t in ts]
                text = paired_sentence(f"particle filter ({fmt_budget(b)})", "the mixture", pairs)
                ratios = [t["shadow_step_compute_per_step_s"] / t["belief_update_per_step_s"] for t in ts
                          if t["recovery_steps"] and t["shadow_step_compute_per_step_s"] and
                          t["belief_update_per_step_s"]]
                if ratios:
                    med, lo, hi = median_ci(ratios, rng)
                    text += (f" Compute per step: the filter costs {med:,.0f}x the mixture's [{lo:,.0f}, {hi:,.0f}] "
                             f"(median of the per-trial ratios).")
                doc.p(text)
            fig = particles_figure([(f"shadow, {fmt_budget(b)}", [x for x in (history_series(t, True) for t in ts)
                                                                   if x]) for b, ts in by_budget.items()], label)
            if fig is not None:
                doc.figure(fig, f"Particles of the shadow filter over its measurement updates (Algorithm 1's "
                                f"standing updates first, then one per executed step): {label}.")

    # (b) As planner beliefs: the particle-belief planners vs the mixture's on the same seeds.
    if pf_planner_rows:
        doc.h(3, "As planner beliefs")
        doc.p("Planners whose belief is the particle set (its clusters are the modes that NBM3P's targets, "
              "candidates and rollouts act on; localized = converged) against the planners on the mixture, on "
              "the same seeds, at each particle budget of the study. Success and steps as in Results; compute "
              "per step is the belief's own update, planning compute the whole recovery's.")
        groups = OrderedDict()
        for t in trials:
            groups.setdefault(group_key(t), OrderedDict()).setdefault(t["planner"], []).append(t)
        for gkey, by_planner in groups.items():
            def params_of(pl):
                return by_config.get(by_planner[pl][0]["configuration_id"], {}).get("params", {})
            pf_planners = [pl for pl in by_planner if params_of(pl).get("belief") == "particles"]
            if not pf_planners:
                continue
            gmm_planners = [pl for pl in by_planner if params_of(pl).get("belief", "gmm") == "gmm"]
            scenario, mission, kidnap, threads = gkey
            label = f"{scenario}, mission {mission}, kidnap {kidnap}" + (f", {threads} threads" if threads != 1 else "")
            doc.h(4, label)
            table = []
            for pl in gmm_planners + sorted(pf_planners, key=lambda p: (params_of(p).get("planner", ""),
                                                                         budget_of(by_config.get(by_planner[p][0][
                                                                             "configuration_id"])) or 0)):
                ts = by_planner[pl]
                n = len(ts)
                okp = [t for t in ts if t["status"] == "ok"]
                succ = [t for t in okp if t["success"]]
                particles = params_of(pl).get("belief") == "particles"
                budget = budget_of(by_config.get(ts[0]["configuration_id"])) if particles else None
                table.append([pl, params_of(pl).get("planner", "?"), "particles" if particles else "mixture",
                              fmt_budget(budget) if particles else "-", n, rate_cell(len(succ), n),
                              rate_cell(sum(1 for t in okp if t["wrong_localization"]), n),
                              fmt_ci(median_ci([t["recovery_steps"] for t in succ], rng)),
                              fmt_us(median_ci([t["belief_update_per_step_s"] for t in okp
                                                if t["belief_update_per_step_s"] and t["recovery_steps"]], rng)),
                              fmt_seconds(median_ci([t["planning_compute_s"] for t in okp
                                                     if t["planning_compute_s"] is not None], rng)),
                              fmt_ci(median_ci([t["particles_mean"] for t in okp if t["particles_mean"] is not None],
                                               rng)) if particles else "-"])
            doc.table(["planner", "policy", "belief", "budget", "trials", "success [95% CI]",
                       "wrong localizations [95% CI]", "steps to localize (median [CI])",
                       "belief compute per step (median [CI])", "planning compute (median [CI])",
                       "particles, mean over the episode (median [CI])"], table)
            for pl in pf_planners:
                policy = params_of(pl).get("planner")
                same_policy = [g for g in gmm_planners if params_of(g).get("planner") == policy]
                if not same_policy:
                    continue
                g = same_policy[0]
                sa = {t["seed"]: t for t in by_planner[pl]}
                sb = {t["seed"]: t for t in by_planner[g]}
                pairs = []
                for seed in sorted(set(sa) & set(sb)):
                    a, b = sa[seed], sb[seed]
                    ga = bool(a["status"] == "ok" and a["success"])
                    gb = bool(b["status"] == "ok" and b["success"])
                    pairs.append((ga, a["recovery_steps"] if ga else None, gb, b["recovery_steps"] if gb else None))
                if pairs:
                    doc.p(paired_sentence(pl, g, pairs))
            fig = particles_figure([(pl, [x for x in (history_series(t, False) for t in by_planner[pl]
                                                      if t["status"] == "ok") if x]) for pl in pf_planners], label)
            if fig is not None:
                doc.figure(fig, f"Particles of the particle-belief planners over the recovery (index 0: after "
                                f"Algorithm 1's standing updates, then one per executed step): {label}.")


# ---------------------------------------------------------------- the report

def build(db_path, out_dir):
    studies, trials, modes, pictures, configs, version = load(db_path)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    doc = Doc(out_dir)
    names = sorted({s["name"] for s in studies})
    title = "m3p study report: " + ", ".join(names)
    doc.h(1, title)
    doc.p(f"From `{os.path.basename(db_path)}`: {len(trials)} trials in {len(studies)} run(s) of the study. "
          f"Generated {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} by `reports/study_report.py`; "
          "every number below is computed from the database alone.")

    # --- provenance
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

    # --- configurations
    doc.h(2, "Planner configurations")
    rows = []
    for c in configs:
        ov = json.loads(c["overrides"] or "[]")
        rows.append([c["name"], c["preset"], ", ".join(f"`{k}={v}`" for k, v in ov) or "(defaults)",
                     c["fingerprint"]])
    doc.table(["planner", "preset", "overrides", "fingerprint"], rows)
    doc.p("Every parameter value of each configuration is in the database (`config_params`); `m3p params` "
          "lists the defaults.")

    # --- per group
    groups = OrderedDict()
    for t in trials:
        groups.setdefault(group_key(t), OrderedDict()).setdefault(t["planner"], []).append(t)
    doc.h(2, "Results")
    doc.p("Success: for `recover`, the belief localized to a single mode within 0.5 m and 0.3 rad of the true "
          "pose without a collision; for `full`, in addition the robot reached the goal. A wrong localization "
          "(one mode left, far from the truth) counts as a failure. Steps and distance are those of the recovery "
          "(from the kidnapping's detection to localization), over successful trials. Intervals: 95% Wilson "
          "for rates, 95% bootstrap percentile intervals for medians.")
    for gkey, by_planner in groups.items():
        scenario, mission, kidnap, threads = gkey
        planners = list(by_planner.keys())
        label = f"{scenario}, mission {mission}, kidnap {kidnap}" + (f", {threads} threads" if threads != 1 else "")
        doc.h(3, label)
        rows = []
        for pl in planners:
            ts = by_planner[pl]
            n = len(ts)
            ok = [t for t in ts if t["status"] == "ok"]
            succ = [t for t in ok if t["success"]]
            lo, hi = wilson(len(succ), n)
            steps = median_ci([t["recovery_steps"] for t in succ], rng)
            dist = median_ci([t["recovery_distance_m"] for t in succ], rng)
            comp = median_ci([t["planning_compute_s"] for t in ok if t["planning_compute_s"] is not None], rng)
            mem = [t["peak_rss_kb"] / 1024 for t in ts if t["peak_rss_kb"]]
            refined = sum(t["refinements"] or 0 for t in ok)
            rejected = sum(t["refinements_rejected"] or 0 for t in ok)
            rows.append([pl, n, f"{100 * len(succ) / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]",
                         sum(1 for t in ok if t["wrong_localization"]), sum(1 for t in ok if t["collided"]),
                         n - len(ok), fmt_ci(steps), fmt_ci(dist, 1), fmt_seconds(comp),
                         fmt_num(float(np.median(mem)), 1) if mem else "n/a",
                         f"{refined} ({rejected})" if refined else "-"])
        doc.table(["planner", "trials", "success [95% CI]", "wrong", "collisions", "failed runs",
                   "steps to localize (median [CI])", "distance m (median [CI])", "planning compute (median [CI])",
                   "peak MB (median)", "Ceres refinements (rejected)"], rows)
        # Paired comparisons on the same seeds.
        if len(planners) > 1:
            sentences = []
            for i in range(len(planners)):
                for j in range(i + 1, len(planners)):
                    a, b = planners[i], planners[j]
                    sa = {t["seed"]: t for t in by_planner[a]}
                    sb = {t["seed"]: t for t in by_planner[b]}
                    seeds = sorted(set(sa) & set(sb))
                    if not seeds:
                        continue
                    succ_a = [bool(sa[s]["status"] == "ok" and sa[s]["success"]) for s in seeds]
                    succ_b = [bool(sb[s]["status"] == "ok" and sb[s]["success"]) for s in seeds]
                    only_a = sum(1 for x, y in zip(succ_a, succ_b) if x and not y)
                    only_b = sum(1 for x, y in zip(succ_a, succ_b) if y and not x)
                    both = [s for s, x, y in zip(seeds, succ_a, succ_b) if x and y]
                    diffs = [sa[s]["recovery_steps"] - sb[s]["recovery_steps"] for s in both]
                    fewer = sum(1 for d in diffs if d < 0)
                    more = sum(1 for d in diffs if d > 0)
                    text = f"**{a} vs {b}** ({len(seeds)} paired seeds): "
                    if both:
                        text += (f"{a} needs fewer steps than {b} on {fewer} of the {len(both)} seeds where both "
                                 f"succeeded (more on {more}, equal on {len(both) - fewer - more}), median difference "
                                 f"{float(np.median(diffs)):+.0f} steps, Wilcoxon signed-rank p = "
                                 f"{fmt_p(wilcoxon_p(diffs))}. ")
                    else:
                        text += "no seed on which both succeeded. "
                    text += (f"Success: {a} alone succeeded on {only_a} seeds, {b} alone on {only_b} "
                             f"(exact McNemar p = {fmt_p(mcnemar_p(only_a, only_b))}).")
                    sentences.append(text)
            doc.h(4, "Paired comparisons (same seeds)")
            for s in sentences:
                doc.p(s.replace("**", ""))
        doc.figure(ecdf_figure(by_planner, planners, label),
                   f"ECDFs of the steps and the distance to localize: {label}. A curve ends at the planner's "
                   "success rate.")
        doc.figure(compute_figure(by_planner, planners, label),
                   f"Planning compute per phase and trial: {label}." +
                   (" Some trials shared the machine (see Provenance)." if shared else ""))
        mf = modes_figure(by_planner, planners, modes, label)
        if mf is not None:
            doc.figure(mf, f"Mode count over the recovery: {label}.")

    particle_filter_section(doc, trials, configs, rng, version)

    # --- pictures
    if pictures:
        doc.h(2, "Representative episodes")
        doc.p("One episode per scenario and planner, replayed from its seed when the study ran (the trial with the "
              "median steps among the successful ones of its setting).")
        for k, pic in enumerate(pictures):
            doc.image(pic["png"], pic["caption"], f"episode_{k:02d}.png")

    # --- failures
    failures = [t for t in trials if not (t["status"] == "ok" and t["success"])]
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
    return title, doc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("db")
    ap.add_argument("--out", required=True)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    if not os.path.isfile(args.db):
        print(f"study_report.py: {args.db}: no such results database", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    title, doc = build(args.db, args.out)
    for name, text in (("index.html", doc.html(title)), ("report.md", doc.markdown())):
        tmp = os.path.join(args.out, name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, os.path.join(args.out, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
