# Issue 8: automatic tuning of the battery MHE (compiled Gauss-Newton) on the thesis's
# Table 9.2 experiment (the setting of jobs/tune-battery.yaml): the window N is an integer of
# the search space, bounded by the thesis's N = 20, so the question is whether a tuned MHE
# reaches the hand-tuned MHE's ARMSE with a smaller or equal window. The base is the thesis
# tuning ("MHSE thesis": N = 20, rho = [1e-8, 10, 1e-8, 1e-8, 1e-8], Q = I); the arrival
# weights rho are searched log-uniformly within 10^±3 (rho_SOC up to 1e6: SPEC notes the
# published SOC RMSE needs a strong SOC prior). Measurement weight fixed at Q = I: scaling all
# weights together leaves the MHE's minimiser unchanged. 3 tuning realisations (an MHE trial
# costs ~20 EKF trials), the comparison repeated on 5 held-out ones.
job: tune-battery-mhe
title: "Auto-tuned battery MHE (window N tuned, N <= 20) vs the thesis hand tunings (T9.2)"
description: >-
  Plant: Thevenin cell with the OCV fitted to NASA RW26, truth R_s 0.055 → 0.060 Ω, R_p
  0.045 → 0.040 Ω, C_p 1500 → 1700 F, random-walk current for 9 h at Ts = 10 s, voltage noise
  ≈ 1.1 mV; x0 = [0, 0.9, 0.05, 0.05, 500]. Objective: ARMSE of U_p, SOC, R_s, R_p, C_p, U_t
  (last 101 samples, over the realisations), as ratios to the thesis MHE tuning's.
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
realisations: 3
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
estimators:
  - estimator: mhe
    label: MHSE thesis
    config: {N: 20, rho: [1.0e-8, 10.0, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
  - estimator: mhe
    label: MHSE strong SOC prior
    config: {N: 20, rho: [1.0e-8, 1.0e+4, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 20, P: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e-6], Q: [7.5e+5], solver: gn,
             arrival: ekf, arrival_Q: [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2]}
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4]
      Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2]
      R: [1.0e-3]
metrics:
  variables: [U_p, SOC, R_s, R_p, C_p, U_t]
  armse_last: 100
options:
  tune:
    estimator: mhe
    base: MHSE thesis
    spread: 1000.0
    overrides:
      N: {low: 2, high: 20}
      "rho[1]": {low: 1.0e-2, high: 1.0e+6}
    n_trials: 60
    sampler: tpe
    seed: 0
  eval_realisations: 5
quick:
  realisations: 2
  options: {duration: 7200.0}
