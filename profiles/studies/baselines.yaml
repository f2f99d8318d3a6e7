# NBM3P against the methods of active localization (issue 21; profiles/ALGORITHMS.md, "The baselines"),
# on the same robot, sensors, step limits and kidnap poses, every planner on the same seeds:
#   random        the paper's Remark 1: NBM3P's candidates, one drawn at random
#   random_walk   the naive random policy: random exploratory motions within the risk bound
#   mlh           the most-likely-hypothesis heuristic (Cassandra, Kaelbling and Kurien 1996)
#   nearest_informative  greedy localization (Mudgal, Tovey and Koenig 2004)
#   entropy_greedy       active Markov localization (Burgard, Fox and Thrun 1997)
#   pomcp         POMCP (Silver and Veness 2010) over the hypotheses, with macro-actions
# and every trial's distance against the optimal verification tour computed with the truth known
# (oracle_distance_m, competitive_ratio), and that tour's witness:
#   oracle        CHEATS, told the true pose: drives the tour (planning/oracle_planner.hpp); it checks that
#                 the bound and the sensor model agree and is no baseline to beat.
# Seeds 5001-5050: no default was tuned on them
# (profiles/ALGORITHMS.md, "Tuning and evaluation seeds"). Run it with --jobs 2 (or on Slurm).
name: baselines
description: NBM3P vs the field's active-localization baselines (random, random walk, MLH, nearest informative, entropy greedy, POMCP) and the optimal bound with its witness (oracle); six_corridor paper and random poses, rooms:8, rooms:32; seeds 5001-5050
scenarios:
  - six_corridor
  - {name: "rooms:8", kidnaps: [paper]}
  - {name: "rooms:32", kidnaps: [paper]}
missions: [recover]
kidnaps: [paper, random]
planners:
  - nbm3p
  - random
  - random_walk
  - mlh
  - nearest_informative
  - entropy_greedy
  - pomcp
  - oracle
seeds: {first: 5001, count: 50}
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 300
pictures: false
