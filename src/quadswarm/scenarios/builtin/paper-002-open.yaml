# Paper 002, Sec. 5 without obstacles: a leader and three followers form a triangle while the
# leader flies a straight minimum-jerk reference from (-15, 0, 1) to (15, 0, 1) in 30 s.
# Both gain presets run side by side. Spec 002 Sec. 8; every value is configurable.
name: paper-002-open
paper: "002"
description: >
  Differential-flatness distributed formation control (eqs. 17-18) with SE(3) attitude
  control, rotor model on, triangle formation, obstacle-free straight leader reference, 35 s.
vehicle:
  model: rigid-body
  mass: 0.98                         # kg
  g: 9.81                            # m/s^2
  inertia: [2.64e-3, 2.64e-3, 4.96e-3]   # kg m^2 (eq. 40 lost: so3-simulator default)
  arm_length: 0.2                    # d, m
  kF: 8.98e-9                        # N / rpm^2
  kM: 2.5e-9                         # N m / rpm^2
  motor_time_constant: 0.033         # s
  rpm_min: 1200.0
  rpm_max: 35000.0
  motors: true
  drag: false
  floor: false
topology:                            # eq. (39) lost: every follower hears the leader, chain 1-2-3
  followers: 3
  edges: [[1, 2], [2, 3]]
  leader_links: [[1, 1.0], [2, 1.0], [3, 1.0]]
formation:                           # h_i*: equilateral triangle, circumradius 1 m
  offsets: [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
leader:
  kind: min-jerk-line
  start: [-15.0, 0.0, 1.0]
  goal: [15.0, 0.0, 1.0]
  duration: 30.0                     # s
initial:                             # leader first; at rest, level, rotors at hover
  positions: [[-15.0, 0.0, 1.0], [-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
controller:
  presets:
    paper: {kp: 2.0, kv: 1.8, kR: 1.0, kw: 0.7}          # as printed in Sec. 5
    hummingbird: {kp: 2.0, kv: 1.8, kR: 1.0, kw: 0.07}   # ZJU so3_control gains (likely intended)
  run_presets: [paper, hummingbird]
  leader_mode: tracked               # or ideal (p_0 = p_0*, as the proof assumes)
  yaw_rate_mode: exact               # or mellinger
  yaw: 0.0
simulation:
  dt: 0.001                          # s, RK4 at 1 kHz
  duration: 35.0
  record_rate_hz: 100.0
  record: all
certificates:
  Omega1: 1.0e-5                     # Theorem 2 needs Omega1 < 2.6e-4 for this topology
  D: null                            # D_i = 1.05 max ||c_i*|| from the plan
metrics:
  epsilons: [0.05]
