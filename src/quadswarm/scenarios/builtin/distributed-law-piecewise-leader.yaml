# Paper 002's distributed formation law (18) with SE(3) attitude control on the rigid body with
# rotors, behind paper 000's piecewise-constant-acceleration leader (30)-(32), in paper 000's
# square formation and ring topology (leader -> follower 1).
name: distributed-law-piecewise-leader
category: method comparison
description: >
  Paper 002's distributed law on its rigid body, following paper 000's accelerating
  virtual leader in paper 000's square formation.
vehicle:
  model: rigid-body
  mass: 0.98
  g: 9.81
  inertia: [2.64e-3, 2.64e-3, 4.96e-3]
  arm_length: 0.2
actuation:
  model: rotors
topology:
  followers: 4
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
  leader_links: [[1, 1.0]]
leader:
  kind: piecewise-constant-acceleration
  mode: prescribed
  position: [0.0, 0.0, 0.0]
  velocity: [0.5, 0.5, 0.0]
  segments:
    - {start: 0.0, acceleration: [0.1, 0.1, 0.05]}
    - {start: 3.0, acceleration: [-0.1, 0.1, 0.0]}
    - {start: 12.0, acceleration: [0.0, -0.1, -0.05]}
formation:
  offsets: [[0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [-0.5, -0.5, 0.0], [0.5, -0.5, 0.0]]
  adjacent_pairs: [[1, 2], [2, 3], [3, 4], [4, 1]]
  adjacent_distance: 1.0
initial:
  positions: [[1.2, 0.8, 0.0], [-0.6, 1.5, 0.0], [-1.4, -0.9, 0.0], [0.7, -1.6, 0.0]]
coordination:
  protocol: none
position_law:
  law: distributed-formation
  kp: 2.0
  kv: 1.8
attitude_law:
  law: se3
  kR: 1.0
  kw: 0.07
simulation:
  dt: 0.001
  duration: 30.0                     # the slowest mode of this graph, lambda_min(H) = 0.19, decays slowly
  record_rate_hz: 100.0
  record: all
metrics:
  epsilons: [0.05, 0.02]
