# Thesis §9.4.2, Table 9.4: NNMHE trained on MHE estimates, neurons sweep 10…50.
# The thesis trains on the NASA random-walk record (32 667 samples at 10 s, first 20 114
# train); until the NASA loader lands in the dataset registry this job uses a simulated
# random-walk cell of the same length and the same split. The teacher is the MHE with the
# strong SOC prior (jobs/battery-soc-sim.yaml), compiled Gauss–Newton.
job: battery-nnmhe
kind: nnmhe
title: "Battery NNMHE: neurons sweep against the MHE teacher (thesis Table 9.4)"
description: >-
  Two hidden tanh layers map [x⁺_{k−N}, z_{k−N..k}, u_{k−N..k}] (N = 20) to the MHE estimate
  of all five states; inputs and outputs are normalised by the training part; Adam with early
  stopping on the validation part.
reproduces: [T9.4]
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 326660.0
    soc0: 0.9
noise: [0.0003]
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
limits:
  max_samples: 40000
options:
  N: 20
  neurons: [10, 20, 30, 40, 50]
  train_fraction: 0.6157
  target: SOC
  mhe: {rho: [1.0e-8, 1.0e+4, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
  train: {max_epochs: 3000, patience: 200, lr: 3.0e-3}
quick:
  options: {duration: 36000.0}
