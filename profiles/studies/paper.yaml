# The default study (`m3p study`): does NBM3P localize the kidnapped robot of the paper's world, and with
# less travel than the simpler ways to do it? six_corridor, kidnapped at the paper's pose and at poses
# drawn anywhere in the free space, the recovery (Algorithm 3) from the kidnapping to a single mode;
# NBM3P against the paper's own baseline (the random policy of Remark 1) and three of the field's
# (issue 21; profiles/ALGORITHMS.md, "The baselines"): the most-likely-hypothesis heuristic, greedy
# localization to the nearest informative place, and the naive random walk. Every planner on the same
# seeds, robot (with six_corridor's bumper), sensors and step limits. 40 evaluation seeds per setting
# (no default was tuned on seeds 1001-; ALGORITHMS.md, "Tuning and evaluation seeds"): 400 trials, about
# a minute on 2 cores with the default --jobs (60 s measured). The whole mission (FIRM, kidnapping, recovery, FIRM to
# the goal) is `m3p run`; the other planners and variants (Ceres, the particle filter, the shadow filter,
# the paper's rules as printed, entropy_greedy) have studies of their own: `m3p studies`. Scale it up
# with `m3p study paper --trials 100`. Format: profiles/STUDIES.md.
name: paper
description: six_corridor, paper and random kidnap poses, the recovery; NBM3P vs random (Remark 1), MLH, nearest informative and random walk on the same seeds
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper, random]
planners:
  - nbm3p
  - random
  - mlh
  - nearest_informative
  - random_walk
seeds: {first: 1001, count: 40}
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 120
