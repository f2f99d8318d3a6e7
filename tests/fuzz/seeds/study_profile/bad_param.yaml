name: x
scenarios: [six_corridor]
planners: [{name: a, preset: nbm3p, set: {rollout.cfail: 1e3}}]
