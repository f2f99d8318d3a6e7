name: small
description: a small study for the tests
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [nbm3p, random]
seeds: {first: 1, count: 3}
limits: {recovery_steps: 3000, trial_timeout_s: 300}
