# Paper 000, Sec. 5.2 (superiority, Table 2): the fixed-time protocol (8) against the
# finite-time protocol (34) and a linear baseline, from four initial ranges, 15 s horizon.
# Deterministic sets for both tracking presets, plus Monte-Carlo draws: one batch.
name: paper-000-comparison
category: paper reproduction
reproduces: "paper 000, Sec. 5.2 (Table 2, Figs. 4-6)"
description: >
  Table 2: convergence time of the real formation from initial ranges (0,2), (3,5), (5,10)
  and (10,20) m, for the fixed-time, finite-time and linear protocols; all runs batched.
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
  followers: 4
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
  leader_links: [[1, 1.0]]
leader:                                  # "the initial position of the leader remains unchanged"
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
initial:                                 # follower i at (x, y) = a + (b - a) u_i, z = z0, per range [a, b]
  range: [0, 2]
  unit_offsets: [[0.2, 0.8], [0.7, 0.5], [0.1, 0.1], [0.9, 0.3]]
  special_sets:                          # eq. (36)
    "(10,20)": [[12, 18], [17, 15], [11, 11], [19, 13]]
  z0: 0.0                                # followers start on the ground
coordination:
  protocol: fixed-time
  alpha1: 3.0
  beta1: 0.6
  alpha2: 3.5
  beta2: 0.7
  p: 4
  q: 5
  mapping: M1
position_law:
  law: pid
  preset: repro
attitude_law:
  law: euler-pid
simulation:
  dt: 0.002                              # s; each preset sets its own step below (converged to 0.02 s)
  duration: 15.0                         # Table 2's ">15" is the 15 s plot window
  record_rate_hz: 100.0
  record: [position, velocity, attitude, virtual_position, virtual_velocity, reference_position]
  record_dtype: float32
  attitude_limit_deg: 120.0              # |phi| or |theta| beyond this: the run is reported diverged
  controller: continuous                 # or sampled: a digital controller at control_rate_hz (default 1/dt)
batch:
  - axes:                                # the deterministic sets: preset x protocol x range
      - &presets
        name: preset                     # the step of each preset: its Table-2 cells change by <= 0.02 s at dt/2
        values:                          # (the report's step-size study; paper-literal-ff does not converge)
          repro: {position_law.preset: repro, simulation.dt: 0.0005}
          paper-literal: {position_law.preset: paper-literal, simulation.dt: 0.002}
          paper-literal-ff: {position_law.preset: paper-literal-ff, simulation.dt: 0.00025}
      - &protocols
        name: protocol
        values:
          fixed-time: {coordination: {protocol: fixed-time, alpha1: 3.0, beta1: 0.6, alpha2: 3.5, beta2: 0.7,
                                      p: 4, q: 5, mapping: M1}}
          finite-time: {coordination: {protocol: finite-time, variant: "34", k1: 3.0, k2: 3.0, gamma1: 0.5}}
          linear: {coordination: {protocol: linear, kv: 3.6, kp: 4.2}}
      - &ranges {name: range, field: initial.range, values: [[0, 2], [3, 5], [5, 10], [10, 20]]}
  - axes:                                # Monte-Carlo: rng(seed + d).uniform(a, b, (N, 2)), paired across protocols
      - name: preset
        values:
          repro: {position_law.preset: repro, simulation.dt: 0.0005}
      - *protocols
      - *ranges
    draws: {count: 100, seed: 0}
metrics:
  epsilons: [0.05, 0.02]
  velocity_epsilon: 0.05
