# A thread sweep: the same recoveries with 1, 2, 4 and 8 threads inside each trial. Results are
# identical at every thread count (only compute changes); run it with --jobs 1 so that the timings
# are trustworthy, on a machine with at least as many cores as the largest count. Trials are traced:
# the report's parallelism section compares each count with 1 thread on the same seeds.
name: threads
description: thread sweep (1, 2, 4, 8 threads per trial) of the NBM3P recovery at the paper's kidnap pose
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [nbm3p]
seeds: {first: 8001, count: 5}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: [1, 2, 4, 8]
limits:
  recovery_steps: 6000
  trial_timeout_s: 120
trace: true
