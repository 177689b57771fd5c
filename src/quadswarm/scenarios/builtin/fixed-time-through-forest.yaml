# Paper 000's hierarchy (fixed-time consensus (8) + PID (9)-(14) on the Euler-angle vehicle with
# drag) following paper 002's MINCO leader through the random forest.  The planner's thrust
# bounds are scaled to this 2 kg vehicle (hover 19.6 N); the corridor is inflated for the
# triangle formation of circumradius 1 m as in paper 002.
name: fixed-time-through-forest
category: method comparison
description: >
  Fixed-time hierarchical formation control (paper 000) behind a leader planned by MINCO
  through paper 002's forest, with obstacle clearance metrics.
vehicle:
  model: euler-drag
  mass: 2.0
  g: 9.8
  inertia: [1.25, 1.25, 2.5]
  drag_translational: [0.01, 0.01, 0.01]
  drag_rotational: [0.012, 0.012, 0.012]
  arm_length: 0.2
  yaw_torque_coefficient: 1.0
actuation:
  model: ideal
topology:
  followers: 3
  edges: [[1, 2], [2, 3]]
  leader_links: [[1, 1.0], [2, 1.0], [3, 1.0]]
obstacles:
  kind: random-forest
  count: 100
  x_range: [-13.0, 13.0]
  y_range: [-10.0, 10.0]
  min_distance: 0.8
  keep_out: 3.5
  width_range: [0.5, 0.7]
  inflation_range: [0.5, 1.5]
  height: 3.0
  seed: 1
leader:
  kind: minco
  mode: prescribed                  # paper 000's virtual leader flies the plan exactly
  start: [-15.0, 0.0, 1.0]
  goal: [15.0, 0.0, 1.0]
  corridor:
    inflation: 1.75
    resolution: 0.1
    bounds: [-25.0, 25.0, -25.0, 25.0]
    z_range: [0.5, 2.5]
    progress: 7.0
    box_range: 3.0
  planner:
    v_max: 1.5
    omega_max: 2.1
    theta_max: 1.05
    f_min: 4.0                      # N: paper 002's 2 N scaled by the mass ratio 2 / 0.98
    f_max: 40.0                     # N: paper 002's 20 N scaled likewise
    weight_T: 20.0
    chi: [1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e5]
    mu: 0.01
    kappa: 16
    rel_cost_tol: 1.0e-5
    max_iter: 3000
    piece_length: 3.0
formation:
  offsets: [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
initial:
  positions: [[-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
coordination:
  protocol: fixed-time
  alpha1: 3.0
  beta1: 0.6
  alpha2: 3.5
  beta2: 0.7
  p: 4
  q: 5
position_law:
  law: pid
  preset: repro
attitude_law:
  law: euler-pid
simulation:
  dt: 0.002
  duration: 35.0
  extend_to_plan_s: 2.0
  record_rate_hz: 100.0
  record: all
metrics:
  epsilons: [0.05]
