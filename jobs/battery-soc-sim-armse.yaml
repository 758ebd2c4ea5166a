# Thesis §9.4.1, Table 9.3: robustness of the battery estimators to the initial estimate.
# Same cell, current and tunings as jobs/battery-soc-sim.yaml (noise-free truth, ≈ 1.1 mV
# voltage noise); each realisation draws its initial estimate uniformly from the box below
# (the thesis does not print its range). MHE is added as a further estimator entry.
job: battery-soc-sim-armse
title: "Battery SOC ARMSE over random initial estimates (thesis Table 9.3)"
description: >-
  Plant: Thevenin cell with the OCV fitted to NASA RW26 (docs/models.md), C_n = 2.1002 Ah,
  truth R_s 0.055 → 0.060 Ω, R_p 0.045 → 0.040 Ω, C_p 1500 → 1700 F (linear drift; our choice,
  the thesis does not print its truth), random-walk current (new setpoint every minute, SOC
  swept between ≈ 0.15 and 0.9). Noise 0.03 % of the rms voltage ≈ 1.1 mV.
reproduces: [T9.3]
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
realisations: 10
x0:
  uniform:
    low: [-0.05, 0.8, 0.03, 0.03, 300.0]
    high: [0.05, 1.0, 0.08, 0.08, 2000.0]
estimators:
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4]
      Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2]
      R: [1.0e-3]
  - estimator: ekf
    label: EKF noise-matched
    match_noise: true
    config:
      P0: [1.0e-3, 1.0e-2, 1.0e-3, 1.0e-3, 1.0e+6]
      Q: [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2]
      R: [1.0]
  # MHE: "MHSE thesis" is the published tuning (N = 20, ρ = [1e-8, 10, 1e-8, 1e-8, 1e-8]);
  # "MHSE strong SOC prior" raises ρ_SOC to 1e4 (SPEC: the published SOC RMSE needs it);
  # "MHSE EKF arrival" weights the voltage by 1/σ² (σ ≈ 1.16 mV) and updates the arrival weight
  # with the EKF covariance recursion (Q as the noise-matched EKF's). Compiled Gauss–Newton.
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
metrics:
  variables: [SOC, U_t, U_p, R_s, R_p, C_p]
  armse_last: 100
published:
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: armse, value: 7.7879e-11, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: armse, value: 1.8564e-10, stat: std, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: armse, value: 9.5049e-4, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: armse, value: 0.0093, stat: std, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, value: 9.1322e-5, source: Table 9.3}
  - {estimator: mhe, variable: SOC, metric: armse, value: 3.1294e-17, source: Table 9.3}
  - {estimator: mhe, variable: SOC, metric: armse, value: 6.9975e-16, stat: std, source: Table 9.3}
  - {estimator: mhe, variable: U_t, metric: armse, value: 1.1355e-10, source: Table 9.3}
  - {estimator: mhe, variable: U_t, metric: armse, value: 6.2754e-10, stat: std, source: Table 9.3}
  - {estimator: mhe, metric: time_per_sample_s, value: 0.0385, source: Table 9.3}
quick:
  realisations: 2
  options: {duration: 7200.0}
