# Robustness of the coordination methods (docs/robustness.md): the methods-on-rigid-body set-up (every method
# on paper 002's rigid body with rotors and SE(3) control, the same leader, formation and start) with each
# neighbour link delayed (0-200 ms, + 0-5 ms jitter) or lossy (10-50 % Bernoulli), in wind with Dryden gusts,
# or with sensor noise; three seeds per cell (the Monte-Carlo draws of the packets, gusts or noise); and with one
# rotor of follower 1 losing efficiency in flight.  The methods-on-rigid-body notes:
#
# The coordination methods of both papers on one vehicle, the same leader, formation and start:
# paper 002's rigid body with rotors (mixer, motor lag, rpm limits) and geometric SE(3) attitude
# control, the leader flying paper 002's obstacle-free reference (prescribed: every method sees the
# same leader motion).  Batch axis "method":
#   fixed-time / finite-time / linear -- paper 000's coordinating layer (8) / (34) / linear consensus
#     on virtual states, each vehicle tracking its virtual state with the single-agent SE(3) law;
#   distributed                       -- paper 002's distributed formation law (18).
# All methods use the same position and attitude gains (the hummingbird set of paper 002).
name: robustness
category: robustness
description: >
  The four coordination methods of methods-on-rigid-body under a delayed (0-200 ms) or lossy
  (0-50 %) network between neighbours, in wind with Dryden gusts (0-10 m/s), and with sensor
  noise, three seeds per cell; and with one rotor losing 20-60 % of its thrust in flight.
vehicle:
  model: rigid-body
  mass: 0.98
  g: 9.81
  inertia: [2.64e-3, 2.64e-3, 4.96e-3]
  arm_length: 0.2
actuation:
  model: rotors
  kF: 8.98e-9
  kM: 2.5e-9
  motor_time_constant: 0.033
  rpm_min: 1200.0
  rpm_max: 35000.0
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
network:                             # ideal: each batch cell sets delay or loss
  own_state: current
  seed: 0
simulation:
  dt: 0.001
  duration: 35.0
  record_rate_hz: 100.0
  record: [position, velocity, reference_position]
batch:
  - axes:
      - &methods
        name: method
        values:
          fixed-time:
            coordination: {protocol: fixed-time, alpha1: 3.0, beta1: 0.6, alpha2: 3.5, beta2: 0.7, p: 4, q: 5}
            position_law: {law: se3-tracking, kp: 2.0, kv: 1.8}
          finite-time:
            coordination: {protocol: finite-time, variant: "34", k1: 3.0, k2: 3.0, gamma1: 0.5}
            position_law: {law: se3-tracking, kp: 2.0, kv: 1.8}
          linear:
            coordination: {protocol: linear, kv: 3.6, kp: 4.2}
            position_law: {law: se3-tracking, kp: 2.0, kv: 1.8}
          distributed:
            coordination: {protocol: none}
            position_law: {law: distributed-formation, kp: 2.0, kv: 1.8}
      - name: delay
        values:
          "0 ms": {network.delay_s: 0.0}
          "25 ms": {network.delay_s: 0.025, network.jitter_s: 0.005}
          "50 ms": {network.delay_s: 0.05, network.jitter_s: 0.005}
          "100 ms": {network.delay_s: 0.1, network.jitter_s: 0.005}
          "200 ms": {network.delay_s: 0.2, network.jitter_s: 0.005}
      - &seeds {name: seed, field: network.seed, values: [0, 1, 2]}
    set: {network.loss: 0.0}
  - axes:
      - *methods
      - name: loss
        values:
          "10 %": {network.loss: 0.1}
          "30 %": {network.loss: 0.3}
          "50 %": {network.loss: 0.5}
      - *seeds
  - axes:                            # wind along x with Dryden gusts (MIL-F-8785C, W20 = the wind speed, 10 m);
      - *methods                     # the rigid body's parasitic drag is RotorPy's AscTec Hummingbird's
      - name: wind
        values:
          "0 m/s": {wind: {velocity: [0.0, 0.0, 0.0], turbulence: {w20_m_s: 0.0, altitude_m: 10.0, airspeed_m_s: 1.0}}}
          "2 m/s": {wind: {velocity: [2.0, 0.0, 0.0], turbulence: {w20_m_s: 2.0, altitude_m: 10.0}}}
          "5 m/s": {wind: {velocity: [5.0, 0.0, 0.0], turbulence: {w20_m_s: 5.0, altitude_m: 10.0}}}
          "10 m/s": {wind: {velocity: [10.0, 0.0, 0.0], turbulence: {w20_m_s: 10.0, altitude_m: 10.0}}}
      - {name: seed, field: wind.turbulence.seed, values: [0, 1, 2]}
    set: {vehicle.parasitic_drag: [0.005, 0.005, 0.01], network.loss: 0.0}
  - axes:                            # sensor noise (white, per step) on position and velocity, and attitude
      - *methods
      - name: noise
        values:
          "1 cm": {sensors: {position_noise_m: 0.01, velocity_noise_m_s: 0.02, attitude_noise_rad: 0.002}}
          "5 cm": {sensors: {position_noise_m: 0.05, velocity_noise_m_s: 0.1, attitude_noise_rad: 0.01}}
          "10 cm": {sensors: {position_noise_m: 0.1, velocity_noise_m_s: 0.2, attitude_noise_rad: 0.02}}
      - {name: seed, field: sensors.seed, values: [0, 1, 2]}
    set: {network.loss: 0.0}
  - axes:                            # follower 1's rotor 0 keeps a fraction of its thrust from 10 s on (deterministic)
      - *methods
      - name: rotor
        values:
          "80 %": {faults: {rotors: [{agent: 1, rotor: 0, at_s: 10.0, efficiency: 0.8}]}}
          "60 %": {faults: {rotors: [{agent: 1, rotor: 0, at_s: 10.0, efficiency: 0.6}]}}
          "40 %": {faults: {rotors: [{agent: 1, rotor: 0, at_s: 10.0, efficiency: 0.4}]}}
    set: {network.loss: 0.0}
metrics:
  epsilons: [0.05]
