# Auto-tune the UKF's P0, Q and R on the imported two-tank record (docs/own-system.md).
job: tanks-tune
kind: tuning
title: Auto-tuned UKF on two tanks
model: {name: two_tank}
dataset: {name: tanks}
x0: {fixed: [0.3, 0.2, 1.0e-4]}
estimators:
  - estimator: ukf
    label: UKF hand
    config: {P0: [1.0e-4, 1.0e-4, 1.0e-8], Q: [1.0e-8, 1.0e-8, 1.0e-13], R: [4.0e-6, 4.0e-6]}
metrics: {variables: [h1, h2, a2], armse_last: 500}
options:
  tune:
    estimator: ukf
    base: UKF hand
    spread: 1000.0
    n_trials: 40
    seed: 0
  eval_realisations: 1
