# Paper 002, Sec. 5: the leader plans a MINCO trajectory (s = 3, quintic pieces) through a
# seeded random forest with a formation-aware inflated corridor; the followers form a
# triangle and track it with the distributed controller. Both gain presets, >= 35 s.
# Spec 002 Sec. 3, 8; every value is configurable.
name: paper-002-forest
paper: "002"
description: >
  Differential-flatness distributed formation control through a random cylinder forest:
  MINCO leader planning in a safe flight corridor, triangle formation, rotors on.
vehicle:
  model: rigid-body
  mass: 0.98
  g: 9.81
  inertia: [2.64e-3, 2.64e-3, 4.96e-3]
  arm_length: 0.2
  kF: 8.98e-9
  kM: 2.5e-9
  motor_time_constant: 0.033
  rpm_min: 1200.0
  rpm_max: 35000.0
  motors: true
  drag: false
  floor: false
topology:
  followers: 3
  edges: [[1, 2], [2, 3]]
  leader_links: [[1, 1.0], [2, 1.0], [3, 1.0]]
formation:
  offsets: [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
obstacles:                           # Swarm-Playground-like forest (spec 8.5)
  kind: random-forest
  count: 100
  x_range: [-13.0, 13.0]
  y_range: [-10.0, 10.0]
  min_distance: 0.8
  keep_out: 3.5                      # around the start and the goal
  width_range: [0.5, 0.7]            # w (diameter), m
  inflation_range: [0.5, 1.5]        # radius = w * inf / 2
  height: 3.0
  seed: 1
leader:
  kind: minco
  start: [-15.0, 0.0, 1.0]
  goal: [15.0, 0.0, 1.0]
  corridor:
    inflation: 1.75                  # r_inf = formation circumradius 1 + drone 0.25 + margin 0.5
    resolution: 0.1
    bounds: [-25.0, 25.0, -25.0, 25.0]
    z_range: [0.5, 2.5]
    progress: 7.0
    box_range: 3.0
  planner:
    v_max: 1.5                       # m/s
    omega_max: 2.1                   # rad/s (tilt rate)
    theta_max: 1.05                  # rad
    f_min: 2.0                       # N
    f_max: 20.0                      # N
    weight_T: 20.0
    chi: [1.0e4, 1.0e4, 1.0e4, 1.0e4, 1.0e5]
    mu: 0.01
    kappa: 16
    rel_cost_tol: 1.0e-5
    max_iter: 3000
    piece_length: 3.0
initial:
  positions: [[-15.0, 0.0, 1.0], [-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
controller:
  presets:
    paper: {kp: 2.0, kv: 1.8, kR: 1.0, kw: 0.7}
    hummingbird: {kp: 2.0, kv: 1.8, kR: 1.0, kw: 0.07}
  run_presets: [paper, hummingbird]
  leader_mode: tracked
  yaw_rate_mode: exact
  yaw: 0.0
simulation:
  dt: 0.001
  duration: 35.0                     # extended to plan duration + 2 s if longer
  extend_to_plan_s: 2.0
  record_rate_hz: 100.0
  record: all
certificates:
  Omega1: 1.0e-5
  D: null
metrics:
  epsilons: [0.05]
