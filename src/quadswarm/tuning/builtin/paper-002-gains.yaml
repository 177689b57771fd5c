# Paper 002's gains on the rotor model (mixer, motor lag, rpm limits): the fastest formation that keeps
# the motors out of saturation and the vehicles apart, against the printed gains (`paper`: they never
# form, and two vehicles pass 2.5 cm apart) and the ZJU so3_control gains (`hummingbird`).
# Scenario: paper-002-open (quadswarm tune paper-002-open --space paper-002-gains).
description: >
  Paper 002's distributed formation law (18) and SE(3) attitude law (13)-(17) on the rigid body with
  rotors: the gains kp, kv, kR, kw minimising the formation's settling time, with the motors saturated
  at most 5 % of the time and no two vehicles closer than 0.5 m (2.5 arm lengths).
set:                                    # three starts in one batch: the paper's, mirrored (followers 2 and 3
                                        # relabelled so that no two must cross: law (18) does not avoid
                                        # collisions), and wider
  batch:
    - axes:
        - name: start
          field: initial.positions
          values:
            - [[-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
            - [[-17.0, -3.0, 1.0], [-18.0, 4.0, 1.0], [-15.0, -1.0, 1.0]]
            - [[-20.0, 6.0, 1.0], [-15.0, 3.0, 1.0], [-21.0, -8.0, 1.0]]
          labels: [paper, mirrored, wide]
parameters:
  - {field: position_law.kp, low: 0.5, high: 10.0, log: true}
  - {field: position_law.kv, low: 0.5, high: 10.0, log: true}
  - {field: attitude_law.kR, low: 0.1, high: 10.0, log: true}
  - {field: attitude_law.kw, low: 0.01, high: 2.0, log: true}
objectives:
  - {name: formation settling time (s), metric: formation_time_s@0.05, stat: max}
constraints:
  - {name: diverged runs, metric: diverged, stat: count, max: 0}
  - {name: motor saturation fraction, metric: motor_saturation_fraction, stat: max, max: 0.05}
  - {name: min pairwise distance (m), metric: min_pairwise_distance_m, stat: min, min: 0.5}
  - {name: the formation settles (s), metric: formation_time_s@0.05, stat: max, max: 35.0}
report:
  - {name: max tilt (deg), metric: max_tilt_deg, stat: max}
  - {name: final formation error (m), metric: final_formation_error_m, stat: max}
  - {name: Theorem 1 holds (fraction of runs), metric: theorem1_ok, stat: fraction}
  - {name: Theorem 2 holds (fraction of runs), metric: theorem2_ok, stat: fraction}
sampler: {name: tpe, seed: 0, startup_trials: 12}
trials: 100
verify_set:                             # the re-simulation adds three starts the search never saw
  batch:
    - axes:
        - name: start
          field: initial.positions
          values:
            - [[-17.0, 3.0, 1.0], [-15.0, 1.0, 1.0], [-18.0, -4.0, 1.0]]
            - [[-17.0, -3.0, 1.0], [-18.0, 4.0, 1.0], [-15.0, -1.0, 1.0]]
            - [[-20.0, 6.0, 1.0], [-15.0, 3.0, 1.0], [-21.0, -8.0, 1.0]]
            - [[-13.0, 3.0, 1.0], [-12.0, -2.0, 1.0], [-16.0, 0.0, 1.0]]
            - [[-19.0, 0.0, 1.0], [-14.0, 4.0, 1.0], [-14.0, -4.0, 1.0]]
            - [[-16.0, 5.0, 1.5], [-18.0, 2.0, 0.5], [-17.0, -5.0, 1.2]]
          labels: [paper, mirrored, wide, ahead, spread, heights]
baselines:
  paper: {}                             # kp 2, kv 1.8, kR 1, kw 0.7 (Sec. 5 as printed)
  hummingbird: {attitude_law.kw: 0.07}  # ZJU so3_control
