name: x
scenarios: [six_corridor, no_such_world]
planners: [nbm3p]
