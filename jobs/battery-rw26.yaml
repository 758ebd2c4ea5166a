# SOC of a real cell: the NASA random-walk cell RW26, a 9 h extract at 10 s (the thesis's
# §9.4.2 setting on the cell we have), EKF beside MHE. The truth is the Coulomb-counting SOC
# anchored at full charge (docs/datasets.md); the model takes the OCV fit and capacity stored
# with the extract. Import the extract first (the data file is not part of the repository):
#   estune datasets fetch nasa-rw --cells RW26    (or use a local RW26.mat)
#   echo '{"preset": "thesis-9h"}' > sel.json
#   estune datasets import RW26.mat --name rw26-9h --format nasa-rw --mapping sel.json
# Tunings are ours (the thesis gives none for the real cell): the cell at 40 °C has about twice
# the resistance of the simulated one, so the parameter priors are wide.
job: battery-rw26
title: "Battery SOC on the NASA RW26 cell (9 h extract), EKF and MHE"
description: >-
  Real cell, no simulated truth: SOC is scored against the Coulomb-counting reference.
  MHE windows were flagged (not converged) at the time of issue 3. Causes, found on this record:
  (1) the gn convergence test used the step before the projection onto the bounds; the record
  starts at full charge (SOC = 1, its upper bound), where the projected window is stationary but
  the unprojected step never shrinks (fixed in the code); (2) the growing first windows hold too
  few samples to fix all five states (O9: rank deficient at small N; C_p prior weight
  {{spec=estimators.1.config.P.4}}), so GN takes near-singular steps of order one; (3)
  high-current samples make the OCV/RC response more nonlinear and GN needs more iterations than
  the limit. Measured here, flagged samples (row failed_samples) and SOC mean |e|: with
  {{spec=estimators.2.config.max_iter}} iterations and no damping (row MHSE max_iter 6)
  {{label=MHSE max_iter 6; variable=; metric=failed_samples | mean}} flagged, mean |e|
  {{label=MHSE max_iter 6; variable=SOC; metric=rmse_thesis}}; with max_iter
  {{spec=estimators.1.config.max_iter}} and Levenberg–Marquardt damping
  {{spec=estimators.1.config.gn_damping}} (row MHSE EKF arrival)
  {{label=MHSE EKF arrival; variable=; metric=failed_samples | mean}} flagged, all in the
  growing window of N = {{spec=estimators.1.config.N}} (they fall back to the model prediction),
  mean |e| {{label=MHSE EKF arrival; variable=SOC; metric=rmse_thesis}}. Converging those windows
  does not lower the SOC error against the reference: a fallback is the model prediction, i.e.
  Coulomb counting, the reference itself, while a converged window follows the OCV fit stored
  with the extract, whose error on this cell limits SOC. The Kalman-consistent 'ekf_filtered'
  arrival (same weights, {{spec=estimators.3.config.max_iter}} iterations) gives mean |e|
  {{label=MHSE ekf_filtered; variable=SOC; metric=rmse_thesis}} with
  {{label=MHSE ekf_filtered; variable=; metric=failed_samples | mean}} flagged windows; the EKF
  {{label=EKF; variable=SOC; metric=rmse_thesis}}.
model:
  name: battery
  Ts: 10.0
dataset:
  name: rw26-9h
x0:
  fixed: [0.0, 1.0, 0.05, 0.05, 500.0]
estimators:
  - estimator: ekf
    label: EKF
    config:
      P0: [1.0e-3, 1.0e-4, 1.0e-3, 1.0e-3, 1.0e+6]
      Q: [1.0e-5, 1.0e-9, 1.0e-8, 1.0e-8, 10.0]
      R: [1.0e-3]
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 20, P: [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+3, 1.0e-6], Q: [1.0e+5], solver: gn,
             max_iter: 10, gn_damping: 1.0e-6,
             arrival: ekf, arrival_Q: [1.0e-8, 1.0e-10, 1.0e-9, 1.0e-9, 1.0e-2]}
  # the settings before the fix of issue 3's flagged windows (iteration limit, no damping) and
  # the Kalman-consistent arrival: rows the description cites
  - estimator: mhe
    label: MHSE max_iter 6
    config: {N: 20, P: [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+3, 1.0e-6], Q: [1.0e+5], solver: gn,
             max_iter: 6,
             arrival: ekf, arrival_Q: [1.0e-8, 1.0e-10, 1.0e-9, 1.0e-9, 1.0e-2]}
  - estimator: mhe
    label: MHSE ekf_filtered
    config: {N: 20, P: [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+3, 1.0e-6], Q: [1.0e+5], solver: gn,
             max_iter: 20, gn_damping: 1.0e-6,
             arrival: ekf_filtered, arrival_Q: [1.0e-8, 1.0e-10, 1.0e-9, 1.0e-9, 1.0e-2]}
metrics:
  variables: [SOC]
  consistency: true
