# Issue 18 #2: the thesis's Table 7.1 with its noise read literally: "standard deviation of 1 %"
# as an absolute std of 0.01 rad/s on ω (our other quarter-car jobs use 1 % of the rms of ω).
# Same plant and x0 (known) as jobs/quarter-car-slip.yaml.
job: quarter-car-slip-abs-noise
title: "Quarter-car slip, known initial state, noise std 0.01 rad/s (thesis Table 7.1, absolute noise)"
description: >-
  The quarter-car-slip job with the measurement noise read as an absolute std of
  {{spec=noise.0}} rad/s on ω instead of 1 % of its rms; known x0; R noise-matched for the rows
  labelled EKF and UKF, every covariance the identity for the others.
  The EKF still does not fail: slip RMSE
  {{order: labels=EKF, EKF P=Q=R=I; variable=slip; metric=rmse_thesis}} against the published
  {{label=EKF; variable=slip; metric=rmse_thesis | published}}; the UKF's is
  {{order: labels=UKF, UKF P=Q=R=I; variable=slip; metric=rmse_thesis}} (published
  {{label=UKF; variable=slip; metric=rmse_thesis | published}}). With the smaller noise v RMSE is
  {{label=EKF; variable=v; metric=rmse_thesis}} (EKF) and {{label=UKF; variable=v;
  metric=rmse_thesis}} (UKF), published {{label=EKF; variable=v; metric=rmse_thesis | published}}
  and {{label=UKF; variable=v; metric=rmse_thesis | published}}. Over the ARMSE window the
  transition is linear across the errors to {{label=EKF; variable=omega;
  metric=linearisation_error_tail}} (EKF) and {{label=UKF; variable=omega;
  metric=linearisation_error_tail}} (UKF), so the two tie in slip ARMSE
  ({{label=EKF; variable=slip; metric=armse_thesis}} vs
  {{label=UKF; variable=slip; metric=armse_thesis}}).
reproduces: [T7.1]
model:
  name: quarter_car
  Ts: 0.01
  substeps: 50
dataset:
  simulate: quarter-car-slip
  options: {duration: 10.0, Ts: 0.01, substeps: 50, v_ref: 20.0, k_p: 80.0, noise_scale: absolute}
noise: [0.01]
realisations: 10
x0: {truth: true}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    config: {P0: [0.01, 0.01], Q: [1.0e-8, 1.0e-2], R: [1.0]}
  - estimator: ukf
    label: UKF
    match_noise: true
    config: {P0: [0.01, 0.01], Q: [1.0e-8, 1.0e-2], R: [1.0]}
  - estimator: ekf
    label: EKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
  - estimator: ukf
    label: UKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
metrics:
  variables: [slip, v, omega]
  armse_last: 200
  linearisation: true
published:
  - {estimator: ekf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 1.1005, source: Table 7.1}
  - {estimator: ukf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 0.8487, source: Table 7.1}
  - {estimator: ekf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0233, source: Table 7.1}
  - {estimator: ukf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0012, source: Table 7.1}
quick:
  realisations: 2
  options: {duration: 3.0}
