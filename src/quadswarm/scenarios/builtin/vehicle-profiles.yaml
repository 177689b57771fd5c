# Paper 002's obstacle-free formation flown by three published vehicles (vehicle.profile, see
# docs/architecture.md "Vehicle profiles"): the Crazyflie 2.x (27 g), the AscTec Hummingbird as
# RotorS models it (0.68 kg) and paper 002's own quadrotor (0.98 kg).  Same leader (prescribed),
# formation, start and position gains; the SE(3) attitude gains are scaled to each vehicle's inertia
# (the law's torque is not multiplied by J): kR / J_xx gives a natural frequency of ~8-20 rad/s.
name: vehicle-profiles
category: method comparison
description: >
  Paper 002's distributed formation law (18) with SE(3) attitude control on the Crazyflie 2.x,
  the AscTec Hummingbird and paper 002's quadrotor (published parameter sets): one batch.
vehicle:
  profile: paper-002
topology:                            # every follower hears the leader, chain 1-2-3 (paper 002)
  followers: 3
  edges: [[1, 2], [2, 3]]
  leader_links: [[1, 1.0], [2, 1.0], [3, 1.0]]
leader:
  kind: min-jerk-line
  mode: prescribed
  start: [-15.0, 0.0, 1.0]
  goal: [15.0, 0.0, 1.0]
  duration: 30.0
formation:
  offsets: [[-1.0, 0.0, 0.0], [0.5, 0.866, 0.0], [0.5, -0.866, 0.0]]
  yaw: 0.0
initial:
  positions: [[-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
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
  duration: 12.0
  record_rate_hz: 100.0
  record: all
batch:
  - axes:
      - name: vehicle
        values:
          crazyflie-2.x: {vehicle.profile: crazyflie-2.x, attitude_law.kR: 9.0e-4, attitude_law.kw: 1.8e-4}
          asctec-hummingbird: {vehicle.profile: asctec-hummingbird, attitude_law.kR: 1.0, attitude_law.kw: 0.15}
          paper-002: {vehicle.profile: paper-002, attitude_law.kR: 1.0, attitude_law.kw: 0.07}
metrics:
  epsilons: [0.05]
