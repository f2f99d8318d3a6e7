# Recovering from anywhere (profiles/ALGORITHMS.md, "Recovering from a kidnapping anywhere"): NBM3P as
# m3p configures it, the paper's rules as printed, the random policy with m3p's rules, and NBM3P with a
# higher collision-risk bound, on six_corridor's robot, which has a bumper (a bump is a measurement,
# not the end), and NBM3P and the random policy with the bumper ignored (execution.bumper = false: a
# collision ends the recovery, the paper's reading), kidnapped anywhere in six_corridor's free space
# (blind poses included) on the same seeds. `correct` is the success: a wrong localization is a
# failure (wrong_localization).
name: robust
description: random and paper kidnap poses in six_corridor; nbm3p, the paper's rules, random, a risk-taking nbm3p, and nbm3p and random without the bumper
scenarios: [six_corridor]
missions: [recover]
kidnaps: [random, paper]
planners:
  - nbm3p
  - nbm3p_paper
  - random
  - {name: nbm3p_risk30, preset: nbm3p, set: {exploration.max_collision_risk: 0.3, nbm3p.max_collision_risk: 0.3}}
  - {name: nbm3p_no_bumper, preset: nbm3p, set: {execution.bumper: false}}
  - {name: random_no_bumper, preset: random, set: {execution.bumper: false}}
seeds: {first: 2001, count: 50}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 120            # the paper's rules spend minutes on single-landmark poses: a timeout row
pictures: false
