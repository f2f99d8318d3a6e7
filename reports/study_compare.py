"""The report's paired comparisons, its family for Holm's correction, and its summary verdicts.

A setting is (scenario, mission, kidnap, threads). In a setting every pair of planners (a before b in
the study's order) is compared on the seeds both ran:

  - success: the difference of success rates a - b (a fraction) with Newcombe's paired interval and
    the exact McNemar test; informative pairs = the discordant ones (one planner succeeded, the
    other did not);
  - distance_m and steps: the recovery's distance travelled [m] and its executed steps, on the seeds
    where both succeeded: the Hodges-Lehmann shift of a - b with its distribution-free interval, and
    Wilcoxon's signed-rank test (zeros dropped, ties at midranks, exact); informative pairs = the
    nonzero differences. Steps are integers, so their differences tie often.

The summary (study_report.py) states verdicts on success and distance; the steps are in the pair
tables and in the family all the same (every p-value the report shows is corrected).

The shadow particle filter (NBM3P's episodes with the filter beside the mixture) is compared with the
mixture on the same episodes by the order in which they localized correctly: localized_first (see
shadow_comparison; the filter's steps are censored at the mixture's, so no shift in steps is
estimated).

The family: every comparison of the report with at least MIN_INFORMATIVE informative pairs (fewer
cannot give p < 0.05 with any outcome: study_stats). Holm's correction runs over that family once,
so that the chance of any false "better" or "worse" anywhere in the report stays below ALPHA.
"""

from study_stats import (ALPHA, MIN_N_FOR_INTERVAL, hodges_lehmann, holm, mcnemar_exact, paired_rate_difference,
                         sign_test, signed_rank_test, wilson)

MIN_INFORMATIVE = MIN_N_FOR_INTERVAL
METRICS = ("success", "distance_m")  # the summary's
PAIRED_METRICS = {"distance_m": "recovery_distance_m", "steps": "recovery_steps"}  # metric -> trial column
CSV_COLUMNS = ["setting", "planner_a", "planner_b", "metric", "n_pairs", "effect", "interval_low", "interval_high",
               "raw_p", "corrected_p", "test", "informative_pairs", "in_family", "interval_level", "a_better",
               "scenario", "mission", "kidnap", "threads", "note"]


def setting_key(t):
    return (t["scenario"], t["mission"], t["kidnap"], t["threads"])


def setting_label(key):
    scenario, mission, kidnap, threads = key
    return f"{scenario}, mission {mission}, kidnap {kidnap}" + (f", {threads} threads" if threads != 1 else "")


def succeeded(t):
    return bool(t["status"] == "ok" and t["success"])


class Comparison:
    """One paired comparison: a vs b on `metric` in `setting`. effect/lo/hi are a - b (None where
    there are too few pairs); a_better is +1 when the data lean towards a (more successes, shorter
    distance, localized first), -1 towards b, 0 when they do not lean; corrected_p is set by
    correct_family (None outside the family)."""

    def __init__(self, setting, a, b, metric, n_pairs, effect, lo, hi, level, raw_p, test, informative,
                 a_better, identical, counts, note=""):
        self.setting, self.a, self.b, self.metric = setting, a, b, metric
        self.n_pairs, self.effect, self.lo, self.hi, self.level = n_pairs, effect, lo, hi, level
        self.raw_p, self.test, self.informative, self.a_better = raw_p, test, informative, a_better
        self.identical, self.counts, self.note = identical, counts, note
        self.corrected_p = None

    @property
    def in_family(self):
        return self.raw_p is not None and self.informative >= MIN_INFORMATIVE

    @property
    def significant(self):
        return self.corrected_p is not None and self.corrected_p < ALPHA and self.a_better != 0

    def winner(self):
        """The planner the family's corrected evidence says is better, or None."""
        if not self.significant:
            return None
        return self.a if self.a_better > 0 else self.b

    def csv_row(self):
        scenario, mission, kidnap, threads = self.setting
        def num(x):
            return "" if x is None else repr(float(x))
        return [setting_label(self.setting), self.a, self.b, self.metric, self.n_pairs, num(self.effect), num(self.lo),
                num(self.hi), num(self.raw_p), num(self.corrected_p), self.test, self.informative,
                int(self.in_family), num(self.level), self.a_better, scenario, mission, kidnap, threads, self.note]


def success_comparison(setting, a, b, pairs):
    """pairs: [(trial_a, trial_b)] on the same seeds."""
    both = sum(1 for x, y in pairs if succeeded(x) and succeeded(y))
    only_a = sum(1 for x, y in pairs if succeeded(x) and not succeeded(y))
    only_b = sum(1 for x, y in pairs if succeeded(y) and not succeeded(x))
    neither = len(pairs) - both - only_a - only_b
    diff, lo, hi = paired_rate_difference(both, only_a, only_b, neither)
    p = mcnemar_exact(only_a, only_b)
    lean = (only_a > only_b) - (only_a < only_b)
    note = "" if only_a + only_b >= MIN_INFORMATIVE else \
        f"not in the family: {only_a + only_b} discordant pairs (fewer than {MIN_INFORMATIVE} cannot give p < 0.05)"
    return Comparison(setting, a, b, "success", len(pairs), diff, lo, hi, 0.95, p, "exact McNemar",
                      only_a + only_b, lean, only_a + only_b == 0,
                      {"both": both, "only_a": only_a, "only_b": only_b, "neither": neither}, note)


def shift_comparison(setting, a, b, pairs, metric):
    """a vs b on a paired measure of the recovery (PAIRED_METRICS), lower is better, over the seeds
    where both succeeded."""
    column = PAIRED_METRICS[metric]
    both = [(x, y) for x, y in pairs if succeeded(x) and succeeded(y)]
    diffs = [x[column] - y[column] for x, y in both]
    n = len(diffs)
    if n == 0:
        return Comparison(setting, a, b, metric, 0, None, None, None, None, None, "Wilcoxon signed-rank", 0, 0,
                          False, {"n_zero": 0}, "no seed on which both succeeded")
    sr = signed_rank_test(diffs)
    hl = hodges_lehmann(diffs)
    mu = n_nonzero_rank_sum(diffs) / 2
    lean = (sr.t_plus < mu) - (sr.t_plus > mu)  # T+ below its null mean: a's distances are shorter
    notes = []
    if hl is None:
        notes.append(f"too few trials: {n} seeds where both succeeded (an interval needs {MIN_N_FOR_INTERVAL})")
    if sr.n_nonzero < MIN_INFORMATIVE:
        notes.append(f"not in the family: {sr.n_nonzero} nonzero differences (fewer than {MIN_INFORMATIVE} cannot "
                     "give p < 0.05)")
    effect, lo, hi, level = hl if hl is not None else (None, None, None, None)
    return Comparison(setting, a, b, metric, n, effect, lo, hi, level, sr.p,
                      f"Wilcoxon signed-rank ({sr.method}, zeros dropped)", sr.n_nonzero, lean, sr.n_nonzero == 0,
                      {"n_zero": sr.n_zero, "t_plus": sr.t_plus,
                       "lower_a": sum(1 for d in diffs if d < 0), "lower_b": sum(1 for d in diffs if d > 0)},
                      "; ".join(notes))


def n_nonzero_rank_sum(diffs):
    k = sum(1 for d in diffs if d != 0)
    return k * (k + 1) / 2


def pair_trials(by_planner, a, b):
    sa = {t["seed"]: t for t in by_planner[a]}
    sb = {t["seed"]: t for t in by_planner[b]}
    return [(sa[s], sb[s]) for s in sorted(set(sa) & set(sb))]


def setting_comparisons(setting, by_planner):
    """Every pair of planners of one setting, both metrics, in the study's order."""
    planners = list(by_planner)
    out = []
    for i in range(len(planners)):
        for j in range(i + 1, len(planners)):
            a, b = planners[i], planners[j]
            pairs = pair_trials(by_planner, a, b)
            if not pairs:
                continue
            out.append(success_comparison(setting, a, b, pairs))
            for metric in PAIRED_METRICS:
                out.append(shift_comparison(setting, a, b, pairs, metric))
    return out


def shadow_comparison(setting, label, rows):
    """The shadow particle filter against the mixture on the same episodes (rows: one per episode).

    The filter sees the episode's data only while it lasts, and the episode ends when the mixture
    localizes: the filter's steps are censored at the mixture's. What the data do say, per episode,
    is who localized correctly first: the filter strictly before the mixture (or the filter
    correctly and the mixture not at all), both at the same step, the mixture first (the filter had
    not localized correctly when the episode ended), or neither (unknown). effect = the fraction
    where the filter was first minus the fraction where the mixture was (Newcombe's paired interval
    on the two indicators), tested with the exact sign test on the two counts."""
    first_pf = first_mix = same = neither = 0
    for t in rows:
        mix = bool(t["correct"])
        pf = bool(t["shadow_correct"])
        if pf and mix:
            step = t["shadow_localized_step"]
            if step is not None and step < t["recovery_steps"]:
                first_pf += 1
            else:
                same += 1
        elif pf:
            first_pf += 1
        elif mix:
            first_mix += 1
        else:
            neither += 1
    n = len(rows)
    diff, lo, hi = paired_rate_difference(0, first_pf, first_mix, same + neither)
    p = sign_test(first_pf, first_mix)
    note = "" if first_pf + first_mix >= MIN_INFORMATIVE else \
        f"not in the family: {first_pf + first_mix} episodes with a first (fewer than {MIN_INFORMATIVE} cannot give " \
        "p < 0.05)"
    return Comparison(setting, label, "Gaussian mixture", "localized_first", n, diff, lo, hi, 0.95, p,
                      "exact sign test", first_pf + first_mix, (first_pf > first_mix) - (first_pf < first_mix),
                      first_pf + first_mix == 0,
                      {"first_pf": first_pf, "first_mix": first_mix, "same": same, "neither": neither,
                       "first_pf_ci": wilson(first_pf, n), "first_mix_ci": wilson(first_mix, n)}, note)


def correct_family(comparisons):
    """Holm's correction over the comparisons in the family; sets corrected_p; returns m."""
    ps = [c.raw_p if c.in_family else None for c in comparisons]
    for c, q in zip(comparisons, holm(ps)):
        c.corrected_p = q
    return sum(1 for p in ps if p is not None)


class Verdict:
    """A planner's standing on one metric in one setting: 'best' (no planner is significantly better
    and it is significantly better than at least one), 'worse' (at least one planner is
    significantly better), or 'cannot tell' (neither); beats/beaten_by the comparisons that say so,
    tied_with the planners identical to it on every pair."""

    def __init__(self, planner):
        self.planner, self.beats, self.beaten_by, self.tied_with = planner, [], [], []

    @property
    def verdict(self):
        if self.beaten_by:
            return "worse"
        return "best" if self.beats else "cannot tell"


def verdicts(planners, comparisons, metric):
    """{planner: Verdict} for one setting and metric from its (corrected) comparisons."""
    v = {p: Verdict(p) for p in planners}
    for c in comparisons:
        if c.metric != metric:
            continue
        w = c.winner()
        if w is not None:
            loser = c.b if w == c.a else c.a
            v[w].beats.append((loser, c))
            v[loser].beaten_by.append((w, c))
        elif c.identical and c.n_pairs > 0:
            v[c.a].tied_with.append((c.b, c))
            v[c.b].tied_with.append((c.a, c))
    return v
