# Two trials, for the Python tests (m3p.study, m3p.load) and .ci/install-check's installed `m3p study`:
# one random-policy recovery and one NBM3P recovery (risk bound 0.1) at the paper's kidnap pose, one seed.
name: tiny
description: two recoveries (random and nbm3p with a 0.1 risk bound, one seed) for the install and Python checks
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [random, {name: risk_10, preset: nbm3p, set: {nbm3p.max_collision_risk: 0.1}}]
seeds: {first: 8001, count: 1}
threads: [1]
limits:
  recovery_steps: 6000
  trial_timeout_s: 120
