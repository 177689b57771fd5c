# Paper 000's headline claim (Sec. 5.2, Table 2): the real formation settles in about the same time,
# ~2.5 s, from every initial range (0,2) ... (10,20) m, and the fixed-time protocol (8) is faster than
# the finite-time protocol (34) in every range.  quadswarm's calibrated setting does not show it (the
# settling time grows with the range): is there a setting within Table 1's ranges that does?
# Scenario: paper-000-comparison (quadswarm tune paper-000-comparison --space paper-000-headline).
description: >
  Paper 000's claim that the real formation's settling time does not depend on the initial range,
  searched over the protocol's gains and exponents and the position PID, within Table 1's ranges.
only: {preset: [repro], protocol: [fixed-time, finite-time]}
draws: 4                                # per protocol and range, besides the deterministic set of Table 2
parameters:
  # protocol (8): Remark 1 keeps the gains in (0, 5] (actuator saturation)
  - {field: coordination.alpha1, low: 0.05, high: 5.0, log: true, where: {protocol: fixed-time}}
  - {field: coordination.beta1, low: 0.05, high: 5.0, log: true, where: {protocol: fixed-time}}
  - {field: coordination.alpha2, low: 0.05, high: 5.0, log: true, where: {protocol: fixed-time}}
  - {field: coordination.beta2, low: 0.05, high: 5.0, log: true, where: {protocol: fixed-time}}
  # exponents 1 -/+ p/q: p even, q odd, p < q (Table 1 prints p = 4, q = 5)
  - name: p/q
    fields: [coordination.p, coordination.q]
    choices: [[2, 3], [2, 5], [4, 5], [2, 7], [4, 7], [6, 7], [2, 9], [4, 9], [6, 9], [8, 9]]
    where: {protocol: fixed-time}
  # which gain multiplies the sub-linear power (the symbols of Table 1 are lost: M1 default, M3 the alternative)
  - {field: coordination.mapping, choices: [M1, M3], where: {protocol: fixed-time}}
  # position PID (9)-(10), both protocols: Table 1 prints (6, 5, 8); the calibrated preset is (49, 0, 14)
  - {field: position_law.kp, low: 4.0, high: 100.0, log: true}
  - {field: position_law.ki, low: 0.0, high: 10.0}
  - {field: position_law.kd, low: 2.0, high: 30.0, log: true}
objectives:
  - name: spread                        # max over ranges / min over ranges - 1 of the median settling time
    metric: convergence_time_s@0.05
    stat: spread
    over: range
    where: {protocol: fixed-time}
  - name: worst settling time (s)
    metric: convergence_time_s@0.05
    stat: max
    where: {protocol: fixed-time}
constraints:
  - {name: diverged runs, metric: diverged, stat: count, max: 0}
  - name: every fixed-time run settles (s)   # a run that never settles counts as 30 s
    metric: convergence_time_s@0.05
    stat: max
    where: {protocol: fixed-time}
    max: 15.0
  - name: fixed-time minus finite-time, worst range (s)
    metric: convergence_time_s@0.05
    stat: median
    over: range
    where: {protocol: fixed-time}
    less_than: {protocol: finite-time}
    margin: 0.01                        # faster by at least one record sample (100 Hz)
report:                                 # the flatness itself: the median settling time in each range
  - {name: "fixed-time (0,2) (s)", metric: convergence_time_s@0.05, stat: median, where: {protocol: fixed-time, range: "(0,2)"}}
  - {name: "fixed-time (3,5) (s)", metric: convergence_time_s@0.05, stat: median, where: {protocol: fixed-time, range: "(3,5)"}}
  - {name: "fixed-time (5,10) (s)", metric: convergence_time_s@0.05, stat: median, where: {protocol: fixed-time, range: "(5,10)"}}
  - {name: "fixed-time (10,20) (s)", metric: convergence_time_s@0.05, stat: median, where: {protocol: fixed-time, range: "(10,20)"}}
  - {name: "finite-time worst range (s)", metric: convergence_time_s@0.05, stat: median, over: range, where: {protocol: finite-time}}
  - {name: max tilt (deg), metric: max_tilt_deg, stat: max}
sampler: {name: tpe, seed: 0, startup_trials: 24}
trials: 240                             # the constraints bind: most random settings are infeasible
verify_draws: 20
baselines:
  calibrated (repro): {}
  Table 1 literal (6, 5, 8) + ff: {position_law.preset: paper-literal-ff, simulation.dt: 0.00025}
