name: x
scenarios: [six_corridor]
planners: [{name: a, preset: nbm3p, set: {rrt.iterations: -5}}]
