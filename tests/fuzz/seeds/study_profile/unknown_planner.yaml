name: x
scenarios: [six_corridor]
planners: [nbm3p, rrt_magic]
