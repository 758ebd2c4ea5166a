# Issue 18 #2: could a coarse discretisation in the filters make the thesis's EKF fail? The
# filters predict with ONE RK4 step per 0.01 s sample (the plant keeps 50): outside RK4's
# stability region for the stiff wheel-spin mode at the speeds of this run (models/quarter_car.py).
# Initial estimates x0 ~ U[0, 1] as Table 7.2, 1 % (of rms ω) noise.
job: quarter-car-slip-coarse
title: "Quarter-car slip, filters with one RK4 step per sample, x0 ~ U[0, 1] (thesis Table 7.2 setting)"
description: >-
  {{defaults: noise=0.01}}The quarter-car-slip-armse setting, but the filters' model takes
  {{spec=model.substeps}} RK4 step per sample (the plant {{spec=dataset.options.substeps}}), a
  discretisation that is unstable for the wheel-spin mode at low speed. With our tunings neither
  filter fails: slip ARMSE {{label=EKF; variable=slip; metric=armse_thesis}} (EKF) and
  {{label=UKF; variable=slip; metric=armse_thesis}} (UKF), against the published
  {{label=EKF; variable=slip; metric=armse_thesis | published}} and
  {{label=UKF; variable=slip; metric=armse_thesis | published}}. With every covariance the
  identity the EKF does fail, at the published magnitude: slip ARMSE
  {{label=EKF P=Q=R=I; variable=slip; metric=armse_thesis}} (whole-run RMSE
  {{label=EKF P=Q=R=I; variable=slip; metric=rmse_thesis}}); but the UKF fails with it,
  {{label=UKF P=Q=R=I; variable=slip; metric=armse_thesis}}, where the thesis's UKF stays at its
  published value. So this reading gives the EKF failure without the thesis's UKF, and Table 7.2's
  EKF/UKF ordering is not reproduced by it. The coarse step breaks the linearisation for both
  filters alike: the tail linearisation error of the transition across their errors is
  {{label=EKF; variable=omega; metric=linearisation_error_tail}} (EKF) and
  {{label=UKF; variable=omega; metric=linearisation_error_tail}} (UKF), against far smaller values with
  the plant's sub-steps (quarter-car-slip).{{defaults:}}


  **Every noise level.** The coarse step puts a bias into the slip that does not depend on the
  noise: at noise {{spec=noise.0}} and {{spec=noise.1}} the EKF's slip ARMSE is
  {{label=EKF; variable=slip; metric=armse_thesis; noise=0}} and
  {{label=EKF; variable=slip; metric=armse_thesis; noise=0.001}}, near the published
  {{label=EKF; variable=slip; metric=armse_thesis; noise=0 | published}} and
  {{label=EKF; variable=slip; metric=armse_thesis; noise=0.001 | published}} (with chapter 8's
  EKF magnitudes {{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0}} and
  {{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.001}}); but the UKF gets
  the same bias ({{label=UKF; variable=slip; metric=armse_thesis; noise=0}} noise-free, with
  chapter 8's UKF magnitudes
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0}}), where the published
  UKF is at {{label=UKF; variable=slip; metric=armse_thesis; noise=0 | published}}. With the
  plant's sub-steps chapter 8's UKF magnitudes reproduce the published UKF cells at noise
  {{spec=noise.1}} to {{spec=noise.3}} (quarter-car-slip-armse), so the coarse step explains the
  thesis's noise-free EKF cells but not its UKF ones.
reproduces: [T7.2]
model:
  name: quarter_car
  Ts: 0.01
  substeps: 1
dataset:
  simulate: quarter-car-slip
  options: {duration: 10.0, Ts: 0.01, substeps: 50, v_ref: 20.0, k_p: 80.0}
noise: [0.0, 0.001, 0.01, 0.05, 0.1]
realisations: 10
x0:
  uniform: {low: 0.0, high: 1.0}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    noise_floor: 1.0e-6
    config: {P0: [1.0, 10.0], Q: [1.0e-8, 1.0e-2], R: [1.0]}
  - estimator: ukf
    label: UKF
    match_noise: true
    noise_floor: 1.0e-6
    config: {P0: [1.0, 10.0], Q: [1.0e-8, 1.0e-2], R: [1.0]}
  - estimator: ekf
    label: EKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
  - estimator: ukf
    label: UKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
  - estimator: ekf
    label: EKF ch8 tuning
    config: {P0: [1.0e+5, 1.0e+5], Q: [1.0e+3, 1.0e+3], R: [1.0e+4]}
  - estimator: ukf
    label: UKF ch8 tuning
    config: {P0: [0.5, 0.5], Q: [1.0e-5, 1.0e-5], R: [1.0e-4]}
metrics:
  variables: [slip, v]
  armse_last: 200
  linearisation: true
published:
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.0, value: 0.0137, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.0, value: 1.3726e-4, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.001, value: 0.0075, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.001, value: 2.2511e-4, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.01, value: 1.7319, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.01, value: 0.8505, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0143, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0024, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.9619, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0773, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.0, value: 4.8384e-7, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.0, value: 3.3247e-9, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.001, value: 6.0831e-5, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.001, value: 3.4296e-5, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.01, value: 6.0332e-4, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.01, value: 3.3201e-4, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0033, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0018, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0082, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0051, stat: std, source: Table 7.2}
quick:
  realisations: 2
  noise: [0.01]
  options: {duration: 3.0}
