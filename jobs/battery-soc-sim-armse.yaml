# Thesis §9.4.1, Table 9.3: robustness of the battery estimators to the initial estimate.
# Same cell, current and tunings as jobs/battery-soc-sim.yaml (noise-free truth, ≈ 1.1 mV
# voltage noise); each realisation draws its initial estimate uniformly from the box below
# (the thesis does not print its range). MHE is added as a further estimator entry.
job: battery-soc-sim-armse
title: "Battery SOC ARMSE over random initial estimates (thesis Table 9.3)"
description: >-
  Plant and tunings of jobs/battery-soc-sim.yaml (T9.2): our truth R_s
  {{spec=dataset.options.R_s}} Ω, R_p {{spec=dataset.options.R_p}} Ω, C_p
  {{spec=dataset.options.C_p}} F under a 0.5–4 A random walk
  (jobs/battery-soc-sim-armse-thesis-truth.yaml repeats this table under the truth the
  thesis's Table 9.2 implies). Each of {{spec=realisations}} realisations draws the initial
  estimate from the box in x0 (the thesis does not print its range), and ARMSE is the
  thesis's: mean |e| over the last {{spec=metrics.armse_last}} + 1 samples, then mean and std
  over the realisations. **The published values point to noise-free runs:** an SOC ARMSE of
  {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0 | published}} (EKF) and {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0 | published}} (MHSE, below the
  double-precision spacing of SOC near 1) cannot come from a record with measurement noise,
  so this job runs noise 0 beside our 1.1 mV (noise {{spec=noise.1}} of the rms voltage).
  Noise-free, SOC ARMSE: EKF thesis {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0 | mean}}, EKF noise-matched
  {{label=EKF noise-matched; variable=SOC; metric=armse_thesis; noise=0 | mean}}, MHSE thesis {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0 | mean}}, MHSE strong SOC prior
  {{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0 | mean}}, MHSE EKF arrival {{label=MHSE EKF arrival; variable=SOC; metric=armse_thesis; noise=0 | mean}}, MHSE EKF-filtered
  arrival {{label=MHSE EKF-filtered arrival; variable=SOC; metric=armse_thesis; noise=0 | mean}}; U_t: EKF thesis {{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0 | mean}}
  (published {{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0 | published}}), MHSE thesis {{label=MHSE thesis; variable=U_t; metric=armse_thesis; noise=0 | mean}}
  (published {{label=MHSE thesis; variable=U_t; metric=armse_thesis; noise=0 | published}}). With noise: SOC ARMSE EKF thesis {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0.0003 | mean}} (noise-free
  the same: it is limited by the parameters it does not learn under our truth, not by the
  noise), MHSE thesis {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0.0003 | mean}}, MHSE EKF-filtered arrival
  {{label=MHSE EKF-filtered arrival; variable=SOC; metric=armse_thesis; noise=0.0003 | mean}}. Noise-free, no row here comes near the published
  values; under the thesis-consistent truth see that job's report.
  **The strong SOC prior that matches T9.2 is the worst row here:** with ρ_SOC = 1e4 and a
  wrong initial SOC, each window's arrival cost holds the wrong SOC, which then moves only by
  Coulomb counting. Its SOC ARMSE is {{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0.0003 | pm}} (per realisation
  {{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0.0003 | range}}), the size of the initial SOC errors drawn (mean |e| of the first
  estimate {{label=MHSE strong SOC prior; variable=SOC; metric=initial_abs_error; noise=0.0003 | mean}}, per realisation {{label=MHSE strong SOC prior; variable=SOC; metric=initial_abs_error; noise=0.0003 | range}}),
  while the EKF-filtered arrival, which carries the prior through the EKF covariance, forgets
  the initial error (SOC ARMSE {{label=MHSE EKF-filtered arrival; variable=SOC; metric=armse_thesis; noise=0.0003 | pm}}). In T9.2 the initial SOC
  equals the truth, so the strong prior only helps there. The published U_t ARMSE of the EKF has a std
  ({{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0 | published_std}}) about ten times its mean, a heavy tail (a few diverging
  initial estimates) that our box does not produce: EKF thesis U_t ARMSE per realisation
  {{label=EKF thesis; variable=U_t; metric=armse_thesis; noise=0.0003 | range}}.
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
