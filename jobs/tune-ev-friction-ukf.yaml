# Issue 8: automatic tuning of the EV friction UKF on the thesis's Table 8.3 experiment (the
# setting of jobs/tune-ev-friction.yaml: dry-to-wet ramp, unknown initial estimates, 1 % speed
# noise), compared with the thesis's hand tunings ("UKF thesis" and "EKF thesis", eqs. 8-5 to
# 8-10) and the noise-matched UKF. The study searches the UKF's P0 and Q within 10^±4 of the
# thesis UKF tuning and R over a wide range, on 3 realisations (a UKF trial costs ~7 EKF
# trials); the comparison is repeated on 5 held-out realisations.
job: tune-ev-friction-ukf
title: "Auto-tuned EV friction UKF vs the thesis hand tunings (T8.3 setting, 1 % noise)"
description: >-
  Plant: Table 8.1 constants, 10 RK4 sub-steps per 0.002 s sample, synthetic rear-motor
  currents, true μp ramps from 1.0 to 0.5 over 1 s at 40 % of the 8 s run, 1 % noise on v
  only; initial estimates drawn per realisation from the box in x0. Objective: Monte Carlo
  ARMSE of μp over the last 1001 samples (Table 8.3's metric), relative to the thesis UKF's.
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
  - estimator: ukf
    label: UKF thesis
    config:
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+3]
      Q: [1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3]
      R: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4]
  - estimator: ukf
    label: UKF noise-matched
    match_noise: true
    noise_floor: 1.0e-8
    config:
      P0: [0.25, 1.0, 1.0, 1.0, 1.0, 0.25]
      Q: [1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-6]
      R: [1.0, 1.0, 1.0, 1.0, 1.0]
metrics:
  variables: [mu_p]
  armse_last: 1000
options:
  tune:
    estimator: ukf
    base: UKF thesis
    spread: 1.0e+4
    # scaling P0, Q and R together leaves the estimate unchanged: R is searched widely
    overrides:
      R: {low: 1.0e-12, high: 1.0e+2}
    n_trials: 60
    sampler: tpe
    seed: 0
  eval_realisations: 5
quick:
  realisations: 2
  options: {duration: 2.0}
