# The default study (`m3p study`): the paper's world and mission, every planner m3p has (NBM3P, the
# random policy, NBM3P with Ceres-refined paths, NBM3P on the particle filter, NBM3P with the
# particle filter as a shadow of its episodes, and NBM3P with the robot's bumper ignored) on the same seeds, kidnapped at the paper's pose and
# at poses drawn anywhere in the free space; the recovery alone and the full mission. Other
# configurations have studies of their own: the paper's rules as printed (`nbm3p_paper`) in
# `robust`, the random policy on particles (`pf-random`) and particle budgets in `pf`. Sized to
# finish in about 2-3 minutes on a 2-core machine; scale it up with `m3p study paper --trials 100
# --jobs N`. Format: profiles/STUDIES.md.
name: paper
description: six_corridor, paper and random kidnap poses, recovery and full mission, every planner on the same seeds
scenarios: [six_corridor]
missions: [recover, full]
kidnaps: [paper, random]
planners:
  - nbm3p
  # The shadow particle filter rides along NBM3P's episodes (the same episodes: tests/study_test.cpp).
  # A planner of its own, so that nbm3p's compute figures stay clean: the shadow's global
  # initialisation runs inside the episode's Algorithm 1 time.
  - {name: nbm3p_shadow, preset: nbm3p, set: {shadow_pf.enabled: true}}
  - random
  - nbm3p_ceres
  - pf
  - {name: nbm3p_no_bumper, preset: nbm3p, set: {execution.bumper: false}}
seeds: {first: 1, count: 4}
threads: 1
limits:
  recovery_steps: 6000
  mission_steps: 20000
  trial_timeout_s: 120
