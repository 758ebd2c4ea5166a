# Thesis §7.2, Table 7.1 (and the whole-run times of Table 7.3): slip of a quarter car driven
# by a P speed controller T = k_p (v_ref - v), v_ref = 20 m/s, measuring the wheel speed ω only
# with 1 % Gaussian noise; the initial state is known.
# The thesis does not print its EKF/UKF covariances for this chapter: R is noise-matched
# (diag of the simulated noise variance) and Q, P0 are our choices, stated here.
# MHE entries are added as further estimators (label "MHSE").
job: quarter-car-slip
title: "Quarter-car slip, known initial state, 1 % noise (thesis Table 7.1)"
description: >-
  Plant: quarter of a 1500 kg car on dry asphalt (Burckhardt), m = 375 kg, r = 0.3 m,
  J = 1 kg m² (our choices, docs/models.md), 50 RK4 sub-steps per 0.01 s sample in the plant
  and in the filters. Start at v = 1 m/s rolling freely; the P controller (k_p = 80) first
  spins the wheel (slip up to ≈ 15), then slip settles near 4e-4. Noise: 1 % of the rms of ω
  (≈ 1.4 rad/s). The thesis gives neither its car constants nor its EKF/UKF covariances for this
  chapter, so the comparison is of magnitude, not digit for digit.
reproduces: [T7.1, T7.3]
model:
  name: quarter_car
  Ts: 0.01
  substeps: 50
dataset:
  simulate: quarter-car-slip
  options: {duration: 10.0, Ts: 0.01, substeps: 50, v_ref: 20.0, k_p: 80.0}
noise: [0.01]
realisations: 10
x0: {truth: true}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    config:
      P0: [0.01, 0.01]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  - estimator: ukf
    label: UKF
    match_noise: true
    config:
      P0: [0.01, 0.01]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  # MHE (ours; the thesis prints no MHSE weights for this chapter): window N = 10, measurement
  # weight Q ≈ 1/σ² at 1 % noise (σ ≈ 1.4 rad/s), arrival weight from a known x0, fixed or
  # updated by the EKF covariance recursion; compiled Gauss–Newton solver.
  - estimator: mhe
    label: MHSE
    config: {N: 10, rho: [1.0e+4, 1.0e+4], Q: [0.5], solver: gn}
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 10, rho: [1.0e+4, 1.0e+4], Q: [0.5], solver: gn, arrival: ekf,
             arrival_Q: [1.0e-8, 1.0e-4]}
metrics:
  variables: [slip, v, omega]
  armse_last: 200
published:
  - {estimator: ekf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 1.1005, source: Table 7.1}
  - {estimator: ukf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 0.8487, source: Table 7.1}
  - {estimator: ekf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0233, source: Table 7.1}
  - {estimator: ukf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0012, source: Table 7.1}
  - {estimator: mhe, variable: slip, metric: rmse_thesis, noise: 0.01, value: 1.9675e-4, source: Table 7.1}
  - {estimator: mhe, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0022, source: Table 7.1}
  - {estimator: ekf, metric: run_s, noise: 0.01, value: 0.1825, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.01, value: 0.5875, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.01, value: 25.9196, source: Table 7.3}
quick:
  realisations: 2
  options: {duration: 3.0}
