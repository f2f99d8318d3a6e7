# A planner ablation on the paper's kidnap pose: NBM3P as m3p configures it against variants that
# change one rule each, and the random policy. Every variant is configuration (profiles/STUDIES.md,
# `m3p params`), run on the same seeds. The collision penalty c_fail enters only the paper's selection
# rule (m3p's chance-constrained rule bounds the collision risk instead, nbm3p.max_collision_risk), so it
# is ablated there: the paper's rules as printed with c_fail = 1e6 (theirs) and 1e3.
name: ablation
description: NBM3P rule ablation at the paper's kidnap pose (risk bound, collision penalty, rollout horizon, look-ahead, target radius)
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners:
  - nbm3p
  - {name: risk_10, preset: nbm3p, set: {nbm3p.max_collision_risk: 0.1}}
  - nbm3p_paper
  - {name: paper_cfail_1e3, preset: nbm3p_paper, set: {rollout.c_fail: 1e3}}
  - {name: horizon_200, preset: nbm3p, set: {rollout.max_steps: 200}}
  - {name: no_lookahead, preset: nbm3p, set: {execution.lookahead_steps: 0}}
  - {name: radius_10m, preset: nbm3p, set: {targets.neighbourhood_radius_m: 10}}
  - random
seeds: {first: 3001, count: 20}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 120
