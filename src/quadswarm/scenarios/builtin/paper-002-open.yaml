# Paper 002, Sec. 5 without obstacles: a leader and three followers form a triangle while the
# leader flies a straight minimum-jerk reference from (-15, 0, 1) to (15, 0, 1) in 30 s.
# The paper's controller as a composition: plan reference -> distributed formation law (18)
# -> geometric SE(3) attitude law (13)-(17) -> rotors (mixer, lag, limits) -> rigid body (3).
# Both gain presets run side by side (batch axis "preset").
name: paper-002-open
category: paper reproduction
reproduces: "paper 002, Sec. 5 (obstacle-free flight)"
description: >
  Differential-flatness distributed formation control (eqs. 17-18) with SE(3) attitude
  control, rotor model on, triangle formation, obstacle-free straight leader reference, 35 s.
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
leader:
  kind: min-jerk-line
  mode: tracked                      # the leader is a vehicle tracking its plan; or prescribed (as the proof assumes)
  start: [-15.0, 0.0, 1.0]
  goal: [15.0, 0.0, 1.0]
  duration: 30.0                     # s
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
  duration: 35.0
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
