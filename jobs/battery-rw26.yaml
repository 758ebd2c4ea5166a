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
             arrival: ekf, arrival_Q: [1.0e-8, 1.0e-10, 1.0e-9, 1.0e-9, 1.0e-2]}
metrics:
  variables: [SOC]
  consistency: true
