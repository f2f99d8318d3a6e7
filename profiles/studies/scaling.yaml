# Scaling against the number of modes (issue 9): recoveries in the generated look-alike worlds
# rooms:K (profiles/SCENARIOS.md), where a kidnapping inside one room leaves K modes, for
# K = 2, 4, ..., 256, at 1 and 2 threads per trial. Every replan row of the database holds its
# modes_before and the compute of each phase (targets_s, candidates_s, rollouts_s, compute_s):
# profiles/ALGORITHMS.md ("Scaling to hundreds of modes") fits the exponent of replan compute
# against modes from them. The planner is NBM3P with m3p's default rules and the scaling
# configuration: the fast rollout model (modes^2 per matrix instead of modes^3), the native RRT*,
# delta_w = 1e-4 (K equal modes weigh 1/K) and NBM3P planning at any mode count (no exploration
# first). Beside it, NBM3P with no --set at all (issue 18: the defaults that scale, exact rollouts up to
# exploration.max_planning_modes = 64 modes and the fast model beyond), so the study measures what a
# user gets. Trials are traced: the report's parallelism section has each planner's work, span and
# achieved speed-up, and a replan's timeline. Run it with --jobs 1 on a quiet machine with at least 2
# cores for timings you cite.
name: scaling
description: replan compute against the number of modes, rooms:2 .. rooms:256 at 1 and 2 threads (the scaling configuration and the defaults; traced)
scenarios: [rooms:2, rooms:4, rooms:8, rooms:16, rooms:32, rooms:64, rooms:128, rooms:256]
missions: [recover]
kidnaps: [paper]
planners:
  - name: nbm3p_scaling
    preset: nbm3p
    set:
      rollout.model: fast
      rrt.backend: native
      gmm.delta_w: 1e-4
      exploration.max_planning_modes: 1000000
  - nbm3p
seeds: {first: 7001, count: 3}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: [1, 2]
limits:
  recovery_steps: 6000
  trial_timeout_s: 300
pictures: false
trace: true
