# The default study (`m3p study`): the paper's world and mission, every planner m3p has on the same
# seeds, kidnapped at the paper's pose and at poses drawn anywhere in the free space; the recovery
# alone and the full mission. Sized to finish in about 2 minutes on a 2-core machine; scale it up
# with `m3p study paper --trials 100 --jobs N`. Format: profiles/STUDIES.md.
name: paper
description: six_corridor, paper and random kidnap poses, recovery and full mission, every planner on the same seeds
scenarios: [six_corridor]
missions: [recover, full]
kidnaps: [paper, random]
planners:
  - nbm3p
  - random
  - nbm3p_ceres
seeds: {first: 1, count: 4}
threads: 1
limits:
  recovery_steps: 6000
  mission_steps: 20000
  trial_timeout_s: 120
