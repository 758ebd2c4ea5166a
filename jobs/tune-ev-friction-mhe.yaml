# Issue 8: automatic tuning of the EV friction MHE (compiled Gauss-Newton, 3 iterations per
# sample) on the thesis's Table 8.3 experiment (the setting of jobs/tune-ev-friction.yaml).
# The window N is an integer of the search space, bounded by the thesis's N = 10, so the
# question is whether a tuned MHE reaches the hand-tuned MHE's ARMSE with a smaller or equal
# window. Base: "MHSE thesis weights" (N = 10, Q = diag(0.1, 1, 1, 1, 1) on (v, ω1..ω4), arrival
# weight P = diag(1, 1, 1, 1, 1, 100)); P and the wheel-speed weights Q[1..4] are searched
# within 10^±4, the speed weight Q[0] stays 0.1 (only the weights' ratios matter). 3 tuning
# realisations, the comparison repeated on 5 held-out ones.
job: tune-ev-friction-mhe
title: "Auto-tuned EV friction MHE (window N tuned, N <= 10) vs the thesis hand tunings (T8.3)"
description: >-
  Plant: Table 8.1 constants, 10 RK4 sub-steps per 0.002 s sample, synthetic rear-motor
  currents, true μp ramps from 1.0 to 0.5 over 1 s at 40 % of the 8 s run, 1 % noise on v
  only; initial estimates drawn per realisation from the box in x0. Objective: Monte Carlo
  ARMSE of μp over the last 1001 samples (Table 8.3's metric), relative to the thesis MHE's.
kind: tuning
model:
  name: ev_longitudinal
  Ts: 0.002
  substeps: 10
dataset:
  simulate: ev-friction
  options:
    duration: 8.0
    substeps: 10
    mu_profile_kind: ramp
    mu_dry: 1.0
    mu_wet: 0.5
    ramp_time: 1.0
    noise_channels: [v]
noise: [0.01]
realisations: 3
x0:
  uniform:
    low: [0.5, 1.667, 1.667, 1.667, 1.667, 0.3]
    high: [1.5, 5.0, 5.0, 5.0, 5.0, 1.2]
estimators:
  - estimator: mhe
    label: MHSE thesis weights
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 100.0], Q: [0.1, 1.0, 1.0, 1.0, 1.0],
             solver: gn, max_iter: 3}
  - estimator: mhe
    label: MHSE wheel-weighted EKF arrival
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 100.0],
             Q: [0.1, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4], solver: gn, max_iter: 6,
             arrival: ekf, arrival_Q: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-4]}
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+3]
      Q: [1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3]
      R: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4]
metrics:
  variables: [mu_p]
  armse_last: 1000
options:
  tune:
    estimator: mhe
    base: MHSE thesis weights
    spread: 1.0e+4
    overrides:
      N: {low: 2, high: 10}
      "Q[0]": {fixed: 0.1}
      max_iter: {fixed: 3}
    n_trials: 40
    sampler: tpe
    seed: 0
  eval_realisations: 5
quick:
  realisations: 2
  options: {duration: 2.0}
