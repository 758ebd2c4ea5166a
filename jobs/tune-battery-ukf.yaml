# Issue 8: automatic tuning of a battery UKF on the thesis's Table 9.2 experiment (the setting
# of jobs/tune-battery.yaml). The thesis gives no UKF for the battery (Table 9.2 is EKF vs MHE),
# so the hand tunings compared against are the thesis EKF ("EKF thesis", eqs. 9-3 to 9-5), the
# same covariances in a UKF ("UKF with EKF thesis covariances", our port, also the study's
# base) and the noise-matched EKF. The study searches P0, Q and R log-uniformly within 10^±3 of
# the thesis covariances on 5 realisations; the comparison is repeated on 5 held-out ones.
job: tune-battery-ukf
title: "Auto-tuned battery UKF vs the thesis hand tuning (T9.2 setting)"
description: >-
  Plant: Thevenin cell with the OCV fitted to NASA RW26, truth R_s 0.055 → 0.060 Ω, R_p
  0.045 → 0.040 Ω, C_p 1500 → 1700 F, random-walk current for 9 h at Ts = 10 s, voltage noise
  ≈ 1.1 mV; x0 = [0, 0.9, 0.05, 0.05, 500]. Objective: ARMSE of U_p, SOC, R_s, R_p, C_p, U_t
  (last 101 samples, over the realisations), as ratios to the UKF with the thesis EKF's
  covariances.
kind: tuning
reproduces: []
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 32400.0
    soc0: 0.9
    R_s: [0.055, 0.060]
    R_p: [0.045, 0.040]
    C_p: [1500.0, 1700.0]
noise: [0.0003]
realisations: 5
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
estimators:
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4]
      Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2]
      R: [1.0e-3]
  - estimator: ukf
    label: UKF with EKF thesis covariances
    config:
      P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4]
      Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2]
      R: [1.0e-3]
  - estimator: ekf
    label: EKF noise-matched
    match_noise: true
    config:
      P0: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e+6]
      Q: [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2]
      R: [1.0]
metrics:
  variables: [U_p, SOC, R_s, R_p, C_p, U_t]
  armse_last: 100
options:
  tune:
    estimator: ukf
    base: UKF with EKF thesis covariances
    spread: 1000.0
    # SOC is integrated exactly by the model: its process noise stays below 1e-8
    overrides:
      "Q[1]": {low: 1.0e-16, high: 1.0e-8}
    n_trials: 150
    sampler: tpe
    seed: 0
  eval_realisations: 5
quick:
  realisations: 2
  options: {duration: 7200.0}
