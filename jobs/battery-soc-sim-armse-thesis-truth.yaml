# Thesis §9.4.1, Table 9.3 under the thesis-consistent truth of
# jobs/battery-soc-sim-thesis-truth.yaml: robustness of the battery estimators to the initial estimate.
# Same cell, current and tunings as jobs/battery-soc-sim.yaml (noise-free truth, ≈ 1.1 mV
# voltage noise); each realisation draws its initial estimate uniformly from the box below
# (the thesis does not print its range). MHE is added as a further estimator entry.
job: battery-soc-sim-armse-thesis-truth
title: "Battery SOC ARMSE over random initial estimates, thesis-consistent truth (thesis Table 9.3)"
description: >-
  The table of jobs/battery-soc-sim-armse.yaml under the truth that Table 9.2's RMSE/R² pairs
  imply (inferred, with its arithmetic, in docs/results/battery-soc-sim-thesis-truth/report.md):
  R_s {{spec=dataset.options.R_s}} Ω, R_p {{spec=dataset.options.R_p}} Ω, C_p
  {{spec=dataset.options.C_p}} F, the random-walk current scaled by
  {{spec=dataset.options.current_scale}}. Noise-free SOC ARMSE: EKF thesis
  {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0 | mean}} ({{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0 | ratio}}× the published), MHSE thesis
  {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0 | mean}} ({{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0 | ratio}}×), MHSE strong SOC prior
  {{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0 | mean}}, MHSE EKF-filtered arrival {{label=MHSE EKF-filtered arrival; variable=SOC; metric=armse_thesis; noise=0 | mean}}; U_t:
  EKF thesis {{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0 | mean}} ({{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0 | ratio}}×), MHSE thesis
  {{label=MHSE thesis; variable=U_t; metric=armse_thesis; noise=0 | mean}} ({{label=MHSE thesis; variable=U_t; metric=armse_thesis; noise=0 | ratio}}×). At noise {{spec=noise.1}}:
  SOC EKF thesis {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0.0003 | mean}}, MHSE thesis
  {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0.0003 | mean}}, MHSE strong SOC prior {{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0.0003 | pm}}
  (initial SOC errors {{label=MHSE strong SOC prior; variable=SOC; metric=initial_abs_error; noise=0.0003 | range}}). Noise-free, the row closest to the published SOC values is the MHSE EKF-filtered arrival
  ({{label=MHSE EKF-filtered arrival; variable=SOC; metric=armse_thesis; noise=0 | ratio}}× the
  published MHSE value); no row reaches the round-off level the thesis prints, under this truth
  or ours.
reproduces: [T9.3]
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 32400.0
    soc0: 0.9
    R_s: [0.05, 0.05073]
    R_p: [0.05, 0.04941]
    C_p: [500.0, 507.43]
    current_scale: 0.01337
noise: [0.0, 0.0003]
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
  # "MHSE EKF-filtered arrival" carries the prior mean through that EKF too (the arrival that
  # makes MHE the Kalman filter on a linear model, estimators/arrival.py), with the random-walk
  # variances sized to the parameter drift (its ±2σ bands cover the truth ≈ 95 % of the time,
  # tests/backend/test_mhe_uncertainty.py).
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
  - estimator: mhe
    label: MHSE EKF-filtered arrival
    config: {N: 20, P: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e-6], Q: [7.5e+5], solver: gn,
             arrival: ekf_filtered, arrival_Q: [1.0e-8, 1.0e-11, 1.0e-8, 1.0e-8, 1.0]}
metrics:
  variables: [SOC, U_t, U_p, R_s, R_p, C_p]
  armse_last: 100
  ranges: [armse_thesis, initial_abs_error]
published:
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: armse_thesis, value: 7.7879e-11, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: armse_thesis, value: 1.8564e-10, stat: std, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: armse_thesis, value: 9.5049e-4, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: armse_thesis, value: 0.0093, stat: std, source: Table 9.3}
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, value: 9.1322e-5, source: Table 9.3}
  - {estimator: mhe, variable: SOC, metric: armse_thesis, value: 3.1294e-17, source: Table 9.3}
  - {estimator: mhe, variable: SOC, metric: armse_thesis, value: 6.9975e-16, stat: std, source: Table 9.3}
  - {estimator: mhe, variable: U_t, metric: armse_thesis, value: 1.1355e-10, source: Table 9.3}
  - {estimator: mhe, variable: U_t, metric: armse_thesis, value: 6.2754e-10, stat: std, source: Table 9.3}
  - {estimator: mhe, metric: time_per_sample_s, value: 0.0385, source: Table 9.3}
quick:
  realisations: 2
  options: {duration: 7200.0}
