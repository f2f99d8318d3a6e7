# The 6-corridor warehouse world of Agarwal, Tamjidi and Chakravorty, "Motion Planning in
# Non-Gaussian Belief Spaces (M3P): The Case of a Kidnapped Robot" (section V). Landmarks, walls and
# parameters are those of the authors' Setup6CorridorWorld.xml and 6CorridorWorld.obj (the obstacle
# footprints are the mesh's top faces, merged here into rectangles); see profiles/SCENARIOS.md for
# every field and its unit.
#
# Six corridors C1-C6 (x 5-8, 13-16, 21-24 at the top; 6-9, 14-17, 22-25 at the bottom) look alike:
# the world is symmetric under a half turn about (15, 19), and only the landmarks 101-104 (L1, at the
# centre) and a small pillar beside them break the symmetry.
name: six_corridor
description: >-
  The paper's warehouse floor: six look-alike corridors opening into two look-alike halls, joined by
  a central passage with the unique landmarks L1 (IDs 101-104). Start in the top-middle corridor,
  goal in the bottom-left one; the robot is kidnapped into corridor C2.
world:
  bounds: {x_min: 0.0, x_max: 30.0, y_min: 0.0, y_max: 38.0}
  obstacles:
    - {name: outer_wall_south, polygon: [[0, -1.5], [30, -1.5], [30, 0], [0, 0]]}
    - {name: outer_wall_west, polygon: [[-1.5, 0], [0, 0], [0, 38], [-1.5, 38]]}
    - {name: outer_wall_east, polygon: [[30, 0], [31.5, 0], [31.5, 38], [30, 38]]}
    - {name: outer_wall_north, polygon: [[0, 38], [30, 38], [30, 39.5], [0, 39.5]]}
    - {name: south_block_1, polygon: [[0, 0], [6, 0], [6, 8], [0, 8]]}
    - {name: south_block_2, polygon: [[9, 0], [14, 0], [14, 8], [9, 8]]}
    - {name: south_block_3, polygon: [[17, 0], [22, 0], [22, 8], [17, 8]]}
    - {name: south_block_4, polygon: [[25, 0], [30, 0], [30, 8], [25, 8]]}
    - {name: north_block_1, polygon: [[0, 30], [5, 30], [5, 38], [0, 38]]}
    - {name: north_block_2, polygon: [[8, 30], [13, 30], [13, 38], [8, 38]]}
    - {name: north_block_3, polygon: [[16, 30], [21, 30], [21, 38], [16, 38]]}
    - {name: north_block_4, polygon: [[24, 30], [30, 30], [30, 38], [24, 38]]}
    - {name: middle_block_south, polygon: [[3, 10.5], [30, 10.5], [30, 17.25], [3, 17.25]]}
    - {name: middle_block_north, polygon: [[0, 20.75], [27, 20.75], [27, 27.5], [0, 27.5]]}
    - name: pillar_near_L1
      polygon: [[14.2715, 19.9088], [14.4325, 20.1877], [14.2715, 20.4666], [13.9495, 20.4666], [13.7885, 20.1877], [13.9495, 19.9088]]
robot:
  radius_m: 0.46          # iRobot.obj footprint: 0.92 m across
  bumper: true            # the authors' robot is an iRobot Create, whose front bumper senses contact
motion:                   # unicycle, eq. 10; noise std = eta * |u| + sigma
  dt_s: 0.1
  v_max_mps: 0.5
  omega_max_radps: 0.6
  sigma_v_mps: 0.006
  eta_v: 0.01
  sigma_omega_radps: 0.005
  eta_omega: 0.01
sensor:                   # range and bearing to ID'd landmarks, eq. 11
  range_m: 2.0
  half_fov_deg: 180.0
  sigma_range_m: 0.05
  sigma_bearing_deg: 1.0
  eta_range: 0.0
  eta_bearing: 0.0
start: {x: 14.0, y: 36.0, theta_rad: 0.0}
goal: {x: 7.0, y: 5.0, theta_rad: 0.0}
kidnap: {x: 14.5, y: 37.0, theta_rad: 1.57}
# The mission kidnaps the robot (once) when it first comes within 1 m of this point of the top hall,
# en route from S to G, as in the paper (fig. 3).
kidnap_trigger: {x: 21.0, y: 28.75, radius_m: 1.0}
roadmap:
  min_nodes: 80
landmarks:
  - {id: 1, x: 7.0, y: 0.5}
  - {id: 2, x: 7.5, y: 0.5}
  - {id: 3, x: 8.0, y: 0.5}
  - {id: 1, x: 15.0, y: 0.5}
  - {id: 2, x: 15.5, y: 0.5}
  - {id: 3, x: 16.0, y: 0.5}
  - {id: 1, x: 23.0, y: 0.5}
  - {id: 2, x: 23.5, y: 0.5}
  - {id: 3, x: 24.0, y: 0.5}
  - {id: 1, x: 23.0, y: 37.5}
  - {id: 2, x: 22.5, y: 37.5}
  - {id: 3, x: 22.0, y: 37.5}
  - {id: 1, x: 15.0, y: 37.5}
  - {id: 2, x: 14.5, y: 37.5}
  - {id: 3, x: 14.0, y: 37.5}
  - {id: 1, x: 7.0, y: 37.5}
  - {id: 2, x: 6.5, y: 37.5}
  - {id: 3, x: 6.0, y: 37.5}
  - {id: 10, x: 7.5, y: 1.5}
  - {id: 11, x: 7.5, y: 2.5}
  - {id: 12, x: 7.5, y: 3.5}
  - {id: 13, x: 7.5, y: 4.5}
  - {id: 14, x: 7.5, y: 5.5}
  - {id: 15, x: 7.5, y: 6.5}
  - {id: 16, x: 7.5, y: 7.5}
  - {id: 10, x: 15.5, y: 1.5}
  - {id: 11, x: 15.5, y: 2.5}
  - {id: 12, x: 15.5, y: 3.5}
  - {id: 13, x: 15.5, y: 4.5}
  - {id: 14, x: 15.5, y: 5.5}
  - {id: 15, x: 15.5, y: 6.5}
  - {id: 16, x: 15.5, y: 7.5}
  - {id: 10, x: 23.5, y: 1.5}
  - {id: 11, x: 23.5, y: 2.5}
  - {id: 12, x: 23.5, y: 3.5}
  - {id: 13, x: 23.5, y: 4.5}
  - {id: 14, x: 23.5, y: 5.5}
  - {id: 15, x: 23.5, y: 6.5}
  - {id: 16, x: 23.5, y: 7.5}
  - {id: 10, x: 22.5, y: 36.5}
  - {id: 11, x: 22.5, y: 35.5}
  - {id: 12, x: 22.5, y: 34.5}
  - {id: 13, x: 22.5, y: 33.5}
  - {id: 14, x: 22.5, y: 32.5}
  - {id: 15, x: 22.5, y: 31.5}
  - {id: 16, x: 22.5, y: 30.5}
  - {id: 10, x: 14.5, y: 36.5}
  - {id: 11, x: 14.5, y: 35.5}
  - {id: 12, x: 14.5, y: 34.5}
  - {id: 13, x: 14.5, y: 33.5}
  - {id: 14, x: 14.5, y: 32.5}
  - {id: 15, x: 14.5, y: 31.5}
  - {id: 16, x: 14.5, y: 30.5}
  - {id: 10, x: 6.5, y: 36.5}
  - {id: 11, x: 6.5, y: 35.5}
  - {id: 12, x: 6.5, y: 34.5}
  - {id: 13, x: 6.5, y: 33.5}
  - {id: 14, x: 6.5, y: 32.5}
  - {id: 15, x: 6.5, y: 31.5}
  - {id: 16, x: 6.5, y: 30.5}
  - {id: 31, x: 27.3, y: 8.5}
  - {id: 32, x: 27.3, y: 9.0}
  - {id: 33, x: 27.3, y: 9.5}
  - {id: 31, x: 2.7, y: 29.5}
  - {id: 32, x: 2.7, y: 29.0}
  - {id: 33, x: 2.7, y: 28.5}
  - {id: 41, x: 0.5, y: 8.5}
  - {id: 42, x: 0.5, y: 9.0}
  - {id: 43, x: 0.5, y: 9.5}
  - {id: 41, x: 29.5, y: 29.5}
  - {id: 42, x: 29.5, y: 29.0}
  - {id: 43, x: 29.5, y: 28.5}
  - {id: 51, x: 0.5, y: 18.5}
  - {id: 52, x: 0.5, y: 19.0}
  - {id: 53, x: 0.5, y: 19.5}
  - {id: 51, x: 29.5, y: 19.5}
  - {id: 52, x: 29.5, y: 19.0}
  - {id: 53, x: 29.5, y: 18.5}
  - {id: 61, x: 0.5, y: 13.5}
  - {id: 62, x: 0.5, y: 14.0}
  - {id: 63, x: 0.5, y: 14.5}
  - {id: 61, x: 29.5, y: 24.5}
  - {id: 62, x: 29.5, y: 24.0}
  - {id: 63, x: 29.5, y: 23.5}
  - {id: 101, x: 15.0, y: 19.5}
  - {id: 102, x: 14.0, y: 19.0}
  - {id: 103, x: 16.0, y: 19.0}
  - {id: 104, x: 15.0, y: 18.5}
  - {id: 21, x: 7.5, y: 9.5}
  - {id: 21, x: 15.5, y: 9.5}
  - {id: 21, x: 23.5, y: 9.5}
  - {id: 21, x: 6.5, y: 28.5}
  - {id: 21, x: 14.5, y: 28.5}
  - {id: 21, x: 22.5, y: 28.5}
  - {id: 22, x: 11.5, y: 9.5}
  - {id: 22, x: 19.5, y: 9.5}
  - {id: 22, x: 10.5, y: 28.5}
  - {id: 22, x: 18.5, y: 28.5}
  - {id: 201, x: 2.0, y: 19.0}
  - {id: 202, x: 3.0, y: 19.0}
  - {id: 203, x: 4.0, y: 19.0}
  - {id: 204, x: 5.0, y: 19.0}
  - {id: 205, x: 6.0, y: 19.0}
  - {id: 206, x: 7.0, y: 19.0}
  - {id: 207, x: 8.0, y: 19.0}
  - {id: 208, x: 9.0, y: 19.0}
  - {id: 209, x: 10.0, y: 19.0}
  - {id: 210, x: 11.0, y: 19.0}
  - {id: 211, x: 12.0, y: 19.0}
  - {id: 201, x: 28.0, y: 19.0}
  - {id: 202, x: 27.0, y: 19.0}
  - {id: 203, x: 26.0, y: 19.0}
  - {id: 204, x: 25.0, y: 19.0}
  - {id: 205, x: 24.0, y: 19.0}
  - {id: 206, x: 23.0, y: 19.0}
  - {id: 207, x: 22.0, y: 19.0}
  - {id: 208, x: 21.0, y: 19.0}
  - {id: 209, x: 20.0, y: 19.0}
  - {id: 210, x: 19.0, y: 19.0}
  - {id: 211, x: 18.0, y: 19.0}
