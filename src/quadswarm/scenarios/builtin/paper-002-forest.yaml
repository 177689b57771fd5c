# Paper 002, Sec. 5: the leader plans a MINCO trajectory (s = 3, quintic pieces) through a
# seeded random forest with a formation-aware inflated corridor; the followers form a
# triangle and track it with the distributed controller. Both gain presets, >= 35 s.
name: paper-002-forest
category: paper reproduction
reproduces: "paper 002, Sec. 5 (flight through the forest)"
description: >
  Differential-flatness distributed formation control through a random cylinder forest:
  MINCO leader planning in a safe flight corridor, triangle formation, rotors on.
vehicle:
  model: rigid-body
  mass: 0.98                         # kg
  g: 9.81                            # m/s^2
  inertia: [2.64e-3, 2.64e-3, 4.96e-3]   # kg m^2 (eq. 40 lost: so3-simulator default)
  arm_length: 0.2                    # d, m
  drag: false
  floor: false
actuation:
  model: rotors
  kF: 8.98e-9                        # N / rpm^2
  kM: 2.5e-9                         # N m / rpm^2
  motor_time_constant: 0.033         # s
  rpm_min: 1200.0
  rpm_max: 35000.0
topology:                            # eq. (39) lost: every follower hears the leader, chain 1-2-3
  followers: 3
  edges: [[1, 2], [2, 3]]
  leader_links: [[1, 1.0], [2, 1.0], [3, 1.0]]
obstacles:                           # Swarm-Playground-like forest (docs/paper-002.md)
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
  mode: tracked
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
formation:                           # h_i*: equilateral triangle, circumradius 1 m
  offsets: [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
  yaw: 0.0                           # psi_i*, rad
initial:                             # at rest, level, rotors at hover
  leader_position: [-15.0, 0.0, 1.0]
  positions: [[-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
coordination:
  protocol: none                     # the followers track p0* + h_i* through their neighbours (18)
position_law:
  law: distributed-formation
  kp: 2.0
  kv: 1.8
attitude_law:
  law: se3
  kR: 1.0
  kw: 0.7
  yaw_rate_mode: exact               # or mellinger
simulation:
  dt: 0.001                          # s, RK4 at 1 kHz
  duration: 35.0                     # extended to plan duration + 2 s if longer
  extend_to_plan_s: 2.0
  record_rate_hz: 100.0
  record: all
batch:
  - axes:
      - name: preset
        values:
          paper: {position_law.kp: 2.0, position_law.kv: 1.8, attitude_law.kR: 1.0, attitude_law.kw: 0.7}  # Sec. 5 as printed
          hummingbird: {position_law.kp: 2.0, position_law.kv: 1.8, attitude_law.kR: 1.0, attitude_law.kw: 0.07}  # ZJU so3_control
certificates:
  Omega1: 1.0e-5                     # Theorem 2 needs Omega1 < 2.6e-4 for this topology
  D: null                            # D_i = 1.05 max ||c_i*|| from the plan
metrics:
  epsilons: [0.05]
