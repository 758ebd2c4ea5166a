# Thesis §9.4.1, Table 9.2: joint estimation of the state of charge and the drifting Thevenin
# parameters (R_s, R_p, C_p as augmented states) of an 18650 cell, simulated at Ts = 10 s under
# a random-walk current for 9 h, terminal voltage measured with ≈ 1.1 mV noise.
# Initial estimate as in the thesis: x0 = [0, 0.9, 0.05, 0.05, 500].
# "EKF thesis" is eqs. 9-3 to 9-5. SPEC notes: R = 1e-3 V² against millivolt noise and a C_p
# prior ten standard deviations off never learn C_p, so a noise-matched EKF (R from the
# simulated noise, P0 covering the true parameter offsets, random-walk Q sized to the drift)
# is reported beside it. MHE (N = 20, ρ = [1e-8, 10, 1e-8, 1e-8, 1e-8]) is added as a further
# estimator entry.
job: battery-soc-sim
title: "Battery SOC and parameters, simulated random-walk cell (thesis Table 9.2)"
description: >-
  Plant: Thevenin cell with the OCV fitted to NASA RW26 (docs/models.md), C_n = 2.1002 Ah,
  truth R_s {{spec=dataset.options.R_s}} Ω, R_p {{spec=dataset.options.R_p}} Ω, C_p
  {{spec=dataset.options.C_p}} F (linear drift; our choice, the thesis does not print its
  truth; jobs/battery-soc-sim-thesis-truth.yaml runs the truth its own RMSE/R² pairs imply),
  random-walk current (new setpoint every minute, SOC swept over most of its range: truth std
  of SOC {{label=EKF thesis; variable=SOC; metric=truth_std | mean}}, against the {{label=EKF thesis; variable=SOC; metric=rmse_thesis | implied_std}}
  the thesis's SOC RMSE/R² pair implies). Voltage noise {{spec=noise.0}} of the rms voltage.
  Why our MHE numbers are above Table 9.2 (measured, not guessed): "MHSE thesis" uses
  ρ_SOC = 10, so each window nearly refits SOC and it wanders (SOC
  {{label=MHSE thesis; variable=SOC; metric=rmse_thesis | ratio}}× the published); with ρ_SOC = 1e4 ("strong SOC prior") SOC
  is {{label=MHSE strong SOC prior; variable=SOC; metric=rmse_thesis | ratio}}× the published. For U_p, R_s, R_p and C_p the limit is the
  information in this record: the Kalman-consistent MHE ("MHSE EKF-filtered arrival") holds the
  truth inside its ±2σ band for a fraction {{label=MHSE EKF-filtered arrival; variable=U_p; metric=coverage_2sigma | mean}}, {{label=MHSE EKF-filtered arrival; variable=R_s; metric=coverage_2sigma | mean}},
  {{label=MHSE EKF-filtered arrival; variable=R_p; metric=coverage_2sigma | mean}} and {{label=MHSE EKF-filtered arrival; variable=C_p; metric=coverage_2sigma | mean}} of the samples (U_p, R_s, R_p, C_p;
  `coverage_2sigma`) and reports a median posterior std of {{label=MHSE EKF-filtered arrival; variable=U_p; metric=posterior_std | mean}} V,
  {{label=MHSE EKF-filtered arrival; variable=R_s; metric=posterior_std | mean}} Ω, {{label=MHSE EKF-filtered arrival; variable=R_p; metric=posterior_std | mean}} Ω and {{label=MHSE EKF-filtered arrival; variable=C_p; metric=posterior_std | mean}} F
  (`posterior_std`), against published MHSE RMSEs of {{label=MHSE EKF-filtered arrival; variable=U_p; metric=rmse_thesis | published}},
  {{label=MHSE EKF-filtered arrival; variable=R_s; metric=rmse_thesis | published}}, {{label=MHSE EKF-filtered arrival; variable=R_p; metric=rmse_thesis | published}} and {{label=MHSE EKF-filtered arrival; variable=C_p; metric=rmse_thesis | published}};
  its errors (mean |e| {{label=MHSE EKF-filtered arrival; variable=U_p; metric=rmse_thesis | mean}}, {{label=MHSE EKF-filtered arrival; variable=R_s; metric=rmse_thesis | mean}}, {{label=MHSE EKF-filtered arrival; variable=R_p; metric=rmse_thesis | mean}},
  {{label=MHSE EKF-filtered arrival; variable=C_p; metric=rmse_thesis | mean}}) match those stds. An estimator consistent with these data cannot be
  expected to do much better; the thesis's record carries more information per parameter
  (its RMSE/R² pairs imply a C_p that moves by only {{label=MHSE EKF-filtered arrival; variable=C_p; metric=rmse_thesis | implied_std}} F (std),
  against our {{label=EKF thesis; variable=C_p; metric=truth_std | mean}} F), so the ratios measure the data, not the estimator. (The
  std is for random-walk parameters sized to the drift, a slightly looser model than the
  true linear ramp.)
reproduces: [T9.2]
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
  - estimator: ekf
    label: EKF noise-matched
    match_noise: true
    config:
      P0: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e+6]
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
  variables: [U_p, SOC, R_s, R_p, C_p, U_t]
  armse_last: 100
published:
  - {estimator: ekf, label: EKF thesis, variable: U_p, metric: rmse_thesis, value: 2.9412e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: rmse_thesis, value: 1.0555e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_s, metric: rmse_thesis, value: 9.7159e-5, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_p, metric: rmse_thesis, value: 1.3664e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: C_p, metric: rmse_thesis, value: 3.7130, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: rmse_thesis, value: 1.5036e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_p, metric: r2, value: 0.9015, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: r2, value: 0.9993, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_s, metric: r2, value: 0.7867, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_p, metric: r2, value: 0.3464, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: C_p, metric: r2, value: 0.0, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: r2, value: 0.9994, source: Table 9.2}
  - {estimator: mhe, variable: U_p, metric: rmse_thesis, value: 1.3099e-4, source: Table 9.2}
  - {estimator: mhe, variable: SOC, metric: rmse_thesis, value: 6.8222e-6, source: Table 9.2}
  - {estimator: mhe, variable: R_s, metric: rmse_thesis, value: 4.9125e-5, source: Table 9.2}
  - {estimator: mhe, variable: R_p, metric: rmse_thesis, value: 5.4835e-5, source: Table 9.2}
  - {estimator: mhe, variable: C_p, metric: rmse_thesis, value: 1.2851, source: Table 9.2}
  - {estimator: mhe, variable: U_t, metric: rmse_thesis, value: 6.2428e-5, source: Table 9.2}
  - {estimator: mhe, variable: U_p, metric: r2, value: 0.9805, source: Table 9.2}
  - {estimator: mhe, variable: SOC, metric: r2, value: 1.0, source: Table 9.2}
  - {estimator: mhe, variable: R_s, metric: r2, value: 0.9455, source: Table 9.2}
  - {estimator: mhe, variable: R_p, metric: r2, value: 0.8947, source: Table 9.2}
  - {estimator: mhe, variable: C_p, metric: r2, value: 0.6400, source: Table 9.2}
  - {estimator: mhe, variable: U_t, metric: r2, value: 0.9999, source: Table 9.2}
quick:
  realisations: 2
  options: {duration: 7200.0}
