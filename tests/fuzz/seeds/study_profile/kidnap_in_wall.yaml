name: x
scenarios: [six_corridor]
planners: [nbm3p]
kidnaps: [[15, 14, 0]]
