# Thesis §9.4.2, Table 9.4: NNMHE trained on MHE estimates, neurons sweep 10…50, on a
# simulated random-walk cell of the thesis's length and split (32 667 samples at 10 s, first
# 20 114 train). The real-data version is jobs/battery-nnmhe-rw.yaml (NASA RW26); this one
# runs without the shared data and has a known truth. The teacher is the MHE with the strong
# SOC prior (jobs/battery-soc-sim.yaml), compiled Gauss–Newton.
job: battery-nnmhe
kind: nnmhe
title: "Battery NNMHE on a simulated cell: neurons sweep against the MHE teacher (thesis Table 9.4)"
description: >-
  Two hidden tanh layers plus a linear skip path map [x⁺_{k−N}, z_{k−N..k}, u_{k−N..k}]
  (N = 20) to the increment x̂_k − x⁺_{k−N} of all five states from the MHE; inputs and
  outputs are normalised by the training part; full-batch Adam with early stopping on the
  validation part (split by time); one training copy with priors perturbed by 0.1 training
  standard deviations. The last two rows retrain 10 neurons without the perturbation and
  with the earlier settings (state target, no skip, no perturbation): before/after.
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
  train: {max_epochs: 3000, patience: 100, lr: 3.0e-3, target: increment, skip: true,
          prior_noise: 0.1}
  variants:
    - {label: "10 neurons, increment + skip, no prior noise", neurons: 10,
       train: {prior_noise: 0.0}}
    - {label: "10 neurons, state target, no skip, no prior noise (before)", neurons: 10,
       train: {target: state, skip: false, prior_noise: 0.0}}
quick:
  options: {duration: 36000.0}
