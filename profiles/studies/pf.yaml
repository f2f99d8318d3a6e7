# The paper's claim about particles (issue 7): "the particle filter alternative ... is slower in
# convergence and less robust compared to the approach presented here. Our method also incurs less
# computational cost." Two tests on the same seeds, at three particle budgets (pf.particles_min, the
# lower clamp of KLD-sampling: the particles that survive once the hypotheses are tight;
# profiles/ALGORITHMS.md, "The particle-filter baseline"):
#   - as beliefs on identical data: NBM3P on the mixture with the shadow particle filter beside it
#     (nbm3p_shadow_*: the episode is nbm3p's own, the filter sees its controls and observations);
#   - as planner beliefs: NBM3P and the random policy on the particle filter (pf_*, pf-random)
#     against NBM3P and the random policy on the mixture (the nbm3p_shadow_* rows and random).
# The report's section "Gaussian mixture vs particle filter" reads both. Format: profiles/STUDIES.md.
name: pf
description: the mixture vs the particle filter on six_corridor, as beliefs on the same data (shadow) and as planner beliefs, at 1k/3k/10k particles
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper, random]
planners:
  - {name: nbm3p_shadow_1k, preset: nbm3p, set: {shadow_pf.enabled: true, pf.particles_min: 1000}}
  - {name: nbm3p_shadow_3k, preset: nbm3p, set: {shadow_pf.enabled: true, pf.particles_min: 3000}}
  - {name: nbm3p_shadow_10k, preset: nbm3p, set: {shadow_pf.enabled: true, pf.particles_min: 10000}}
  - {name: pf_1k, preset: pf, set: {pf.particles_min: 1000}}
  - {name: pf_3k, preset: pf, set: {pf.particles_min: 3000}}
  - {name: pf_10k, preset: pf, set: {pf.particles_min: 10000}}
  - pf-random
  - random
seeds: {first: 6001, count: 20}  # evaluation seeds: no default was tuned on them (ALGORITHMS.md, "Tuning and evaluation seeds")
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 300
pictures: false
