# EKF, UKF and MHE on the imported two-tank record (docs/own-system.md).
job: tanks-estimate
title: Two tanks with a clogging outlet
model: {name: two_tank}            # A1 = 0.04 comes with the dataset (mapping model_params)
dataset: {name: tanks}
x0: {fixed: [0.3, 0.2, 1.0e-4]}    # the outlet area starts at half its true value
estimators:
  - estimator: ekf
    label: EKF
    config: {P0: [1.0e-4, 1.0e-4, 1.0e-8], Q: [1.0e-8, 1.0e-8, 1.0e-13], R: [4.0e-6, 4.0e-6]}
  - estimator: ukf
    label: UKF
    config: {P0: [1.0e-4, 1.0e-4, 1.0e-8], Q: [1.0e-8, 1.0e-8, 1.0e-13], R: [4.0e-6, 4.0e-6]}
  - estimator: mhe
    label: MHE
    # Q weighs the measurements (R⁻¹); P the arrival cost, updated by an EKF recursion
    config: {solver: gn, N: 20, P: [1.0e4, 1.0e4, 1.0e8], Q: [2.5e5, 2.5e5],
             arrival: ekf_filtered, arrival_Q: [1.0e-8, 1.0e-8, 1.0e-13]}
metrics: {variables: [h1, h2, a2], armse_last: 500}
