# The Ceres refinement against the greedy shortcut (profiles/ALGORITHMS.md, "Ceres refinement"): the
# same NBM3P with its shortcut paths and turn-and-drive controls (nbm3p), with every candidate path
# refined by Ceres and followed by tracking controls (nbm3p_ceres), and with the refined paths driven
# turn-and-drive (what the controls alone buy), at the paper's kidnap pose and at random poses, on the
# same seeds. A normal recovery takes under a second; some random poses (dozens of modes, every policy
# foreseeing a mode collision, so the robot replans every few dozen steps) run for minutes in every
# variant, hence the short trial timeout (a timed-out trial is a failed row, not a crash). About
# 10 minutes on a 2-core machine with --jobs 1.
name: ceres
description: shortcut + turn-and-drive vs Ceres refinement + tracking controls, paper and random kidnap poses
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper, random]
planners:
  - nbm3p
  - nbm3p_ceres
  - {name: ceres_turn_and_drive, preset: nbm3p_ceres, set: {controls: turn_and_drive}}
seeds: {first: 4001, count: 10}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 30
