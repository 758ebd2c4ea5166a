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
  MHE flagged windows (issue 3 note: 222 of 3241 not converged with 6 Gauss–Newton
  iterations). Causes, measured on this record: (1) the gn convergence test used the step
  before the projection onto the bounds; the record starts at full charge (SOC = 1, its upper
  bound), where the projected window is stationary but the unprojected step never shrinks
  (fixed in the code: 222 → 167); (2) the growing first windows hold too few samples to fix
  all five states (O9: rank deficient at small N; C_p prior weight 1e-6), so GN takes
  near-singular steps of order one; (3) high-current samples (mean |i| of the flagged ones
  2.9 A against 0.6 A overall) make the OCV/RC response more nonlinear and GN needs more
  than 6 iterations (iteration limit). With max_iter 10 and Levenberg–Marquardt damping 1e-6
  only the first 20 samples (the growing window) stay flagged (they fall back to the model
  prediction). Converging those windows does not lower the SOC error against the reference
  (mean |e| 0.0063 with 167 fallbacks, 0.0090 with 20): a fallback is the model prediction,
  i.e. Coulomb counting, the reference itself, while a converged window follows the OCV fit
  stored with the extract, whose error on this cell limits SOC. The Kalman-consistent
  'ekf_filtered' arrival (same weights, 20 iterations) gives mean |e| 0.0051 with 35 flagged
  windows.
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
metrics:
  variables: [SOC]
  consistency: true
