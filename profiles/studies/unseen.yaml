# NBM3P on worlds no default was tuned on (issue 23; profiles/SCENARIOS.md, "Generated worlds:
# offices"): 30 generated office worlds, office:10001-10030 (corridors with rows of rooms of random
# sizes, doors of random widths and places, landmark templates sharing a small ID pool, corridor
# landmarks at random intervals, a random sensor range), each kidnapped at its own kidnap pose and at
# poses drawn anywhere in its free space, the recovery, on evaluation seeds. The question is the one of
# issue 23: does m3p ever localize confidently to the wrong place on a world it has not seen? The
# default robot (a bumper, as six_corridor's) and the default planner. Office seeds below 10000 are
# development worlds (tests/office_test.cpp opens 1-60); none of these 30 was opened while tuning.
# Scale it up with --trials N (N seeds per world and kidnap) or a list of more worlds.
name: unseen
description: NBM3P on 30 generated office worlds nobody tuned on (office:10001-10030), own and random kidnap poses, the recovery; counts wrong localizations
scenarios: ["office:10001", "office:10002", "office:10003", "office:10004", "office:10005", "office:10006", "office:10007", "office:10008", "office:10009", "office:10010", "office:10011", "office:10012", "office:10013", "office:10014", "office:10015", "office:10016", "office:10017", "office:10018", "office:10019", "office:10020", "office:10021", "office:10022", "office:10023", "office:10024", "office:10025", "office:10026", "office:10027", "office:10028", "office:10029", "office:10030"]
missions: [recover]
kidnaps: [paper, random]
planners:
  - nbm3p
seeds: {first: 9001, count: 5}
threads: 1
limits:
  recovery_steps: 6000
  trial_timeout_s: 120
pictures: false
