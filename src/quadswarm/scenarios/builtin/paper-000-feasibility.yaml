# Paper 000, Sec. 5.1 (feasibility): four followers form a 1 m square around a virtual
# leader that accelerates piecewise-constantly (switches at t = 3 s and t = 12 s).
# The paper's hierarchy as a composition: fixed-time consensus (8) -> PID (9)-(10) ->
# Euler-angle attitude PID (11)-(14) -> Euler-angle vehicle with drag (3)-(4).
name: paper-000-feasibility
category: paper reproduction
reproduces: "paper 000, Sec. 5.1 (Fig. 3)"
description: >
  Fixed-time hierarchical formation (protocol 8 + PID tracking), ring topology with the
  leader pinned to follower 1, square formation of side 1 m, 20 s.
vehicle:
  model: euler-drag
  mass: 2.0                              # kg (Table 1 "5.00, 49.0" is unresolved, docs/paper-000.md)
  g: 9.8                                 # m/s^2
  inertia: [1.25, 1.25, 2.5]             # I_x, I_y, I_z, kg m^2
  drag_translational: [0.01, 0.01, 0.01] # K1..K3, N s/m
  drag_rotational: [0.012, 0.012, 0.012] # K4..K6, N s/rad
  arm_length: 0.2                        # l, m
  yaw_torque_coefficient: 1.0            # c
actuation:
  model: ideal                           # thrust and torques act directly (the paper's model)
topology:                                # eq. (29): undirected ring, leader -> follower 1
  followers: 4
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
  leader_links: [[1, 1.0]]
leader:                                  # eqs. (30)-(32), reconstructed
  kind: piecewise-constant-acceleration
  mode: prescribed                       # the virtual leader follows its plan exactly
  position: [0.0, 0.0, 0.0]
  velocity: [0.5, 0.5, 0.0]
  segments:
    - {start: 0.0, acceleration: [0.1, 0.1, 0.05]}
    - {start: 3.0, acceleration: [-0.1, 0.1, 0.0]}
    - {start: 12.0, acceleration: [0.0, -0.1, -0.05]}
formation:                               # r_i: leader at the square's centre
  offsets: [[0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [-0.5, -0.5, 0.0], [0.5, -0.5, 0.0]]
  yaw: 0.0                               # psi_d, rad
  adjacent_pairs: [[1, 2], [2, 3], [3, 4], [4, 1]]
  adjacent_distance: 1.0                 # d*, m
initial:                                 # eq. (33), reconstructed
  positions: [[1.2, 0.8, 0.0], [-0.6, 1.5, 0.0], [-1.4, -0.9, 0.0], [0.7, -1.6, 0.0]]
coordination:                            # protocol (8); or finite-time (34) / linear / none
  protocol: fixed-time
  alpha1: 3.0
  beta1: 0.6
  alpha2: 3.5
  beta2: 0.7
  p: 4
  q: 5
  mapping: M1
  leader_accel_feedforward: false
position_law:
  law: pid
  preset: repro                          # (49, 0, 14) + feed-forward; "paper-literal" = (6, 5, 8)
attitude_law:
  law: euler-pid
  kp: 500.0
  ki: 300.0
  kd: 30.0
simulation:
  dt: 0.002                              # s, RK4
  duration: 20.0                         # s
  record_rate_hz: 100.0
  record: all
  attitude_limit_deg: 120.0              # |phi| or |theta| beyond this: the run is reported diverged
  controller: continuous                 # or sampled: a digital controller at control_rate_hz (default 1/dt)
metrics:
  epsilons: [0.05, 0.02]
  velocity_epsilon: 0.05
