name: tiny
description: A 10 m square with one block in the middle.
world:
  bounds: {x_min: 0, x_max: 10, y_min: 0, y_max: 10}
  obstacles:
    - {name: block, polygon: [[4, 4], [4, 6], [6, 6], [6, 4]]}
robot:
  radius_m: 0.5
motion:
  dt_s: 0.1
  v_max_mps: 0.5
  omega_max_radps: 0.6
  sigma_v_mps: 0.006
  eta_v: 0.01
  sigma_omega_radps: 0.005
  eta_omega: 0.01
sensor:
  range_m: 2.0
  half_fov_deg: 90
  sigma_range_m: 0.05
  sigma_bearing_deg: 1.0
  eta_range: 0.0
  eta_bearing: 0.0
landmarks:
  - {id: 1, x: 1, y: 1}
  - {id: 2, x: nine, y: 9}
start: {x: 1.5, y: 5, theta_rad: 0}
goal: {x: 8.5, y: 5, theta_rad: 0}
kidnap: {x: 5, y: 8, theta_rad: 1.57}
roadmap: {min_nodes: 20}
