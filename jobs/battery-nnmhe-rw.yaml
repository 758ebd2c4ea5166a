# Thesis §9.4.2, Table 9.4 on real data: NNMHE trained on MHE estimates of a NASA
# random-walk cell, neurons sweep 10…50. The thesis used 32 667 samples (first 20 114 train);
# we cut the same length at 10 s from cell RW26 (the cell we have, sub-set 4, 40 °C), starting
# at the first random-walk rest after a full charge (preset nnmhe-32667). The extract is
# imported from the shared datasets folder on first use (options.source; the job fails with a
# clear message when the file is absent). The teacher is the real-cell MHE of
# jobs/battery-rw26.yaml (EKF arrival, compiled Gauss–Newton): the thesis's simulation tuning
# (rho form) flags most samples on this cell.
job: battery-nnmhe-rw
kind: nnmhe
title: "Battery NNMHE on the NASA RW26 cell: neurons sweep against the MHE teacher (thesis Table 9.4)"
description: >-
  Two hidden tanh layers plus a linear skip path map [x⁺_{k−N}, z_{k−N..k}, u_{k−N..k}]
  (N = 20) to the increment x̂_k − x⁺_{k−N} of all five states from the MHE; inputs and
  outputs are normalised by the training part; full-batch Adam with early stopping on the
  validation part (split by time). One training copy has its priors perturbed (0.1 training
  standard deviations per state) so that the network learns how little the MHE trusts the
  prior, which the closed loop needs. The last two rows retrain 10 neurons without the
  perturbation and with the earlier settings (state target, no skip path, no perturbation)
  on the same data: the before/after comparison.
reproduces: [T9.4]
model:
  name: battery
  Ts: 10.0
dataset:
  name: rw26-nn
x0:
  fixed: [0.0, 1.0, 0.05, 0.05, 500.0]
limits:
  max_samples: 40000
options:
  N: 20
  neurons: [10, 20, 30, 40, 50]
  train_fraction: 0.6157
  target: SOC
  source:
    file: nasa_randomized_battery_rw26/RW26.mat
    format: nasa-rw
    mapping: {preset: nnmhe-32667}
  mhe: {P: [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+3, 1.0e-6], Q: [1.0e+5], solver: gn, arrival: ekf,
        arrival_Q: [1.0e-8, 1.0e-10, 1.0e-9, 1.0e-9, 1.0e-2]}
  train: {max_epochs: 3000, patience: 100, lr: 3.0e-3, target: increment, skip: true,
          prior_noise: 0.1}
  variants:
    - {label: "10 neurons, increment + skip, no prior noise", neurons: 10,
       train: {prior_noise: 0.0}}
    - {label: "10 neurons, state target, no skip, no prior noise (before)", neurons: 10,
       train: {target: state, skip: false, prior_noise: 0.0}}
  notes: >-
    What changed against the first version (its settings are the "before" row): (1) the
    network predicts the increment x̂_k − x⁺_{k−N} and forward adds the prior back, so the
    identity from the prior is exact; (2) a bias-free linear path from the normalised
    information vector to the output runs beside the two tanh layers (SOC over a window is
    Coulomb counting, linear in the currents); together they cut the teacher-forced RMSE by
    about ten. (3) With the prior passed through exactly, the closed loop (the network's own
    estimates as priors) integrates its own errors and drifts to a bound (the "no prior noise"
    row); one training copy with priors perturbed by 0.1 training standard deviations per
    state teaches the network how weakly the MHE trusts the prior and keeps the closed loop
    near the teacher-forced R² (table, "R² val closed loop"). Tried and not kept (scratch runs on this extract, 10 neurons): float64
    instead of float32 gave the same RMSE to four digits; L-BFGS instead of Adam the same
    accuracy; patience 200 instead of 100 no change; two DAgger-style closed-loop training
    rounds (closed_loop_rounds: 2) a worse closed loop than the perturbed priors at three
    times the training time; perturbations of 0.05 (closed loop still drifts) or 0.2–0.3
    (teacher-forced R² drops; scratch runs, not stored). Inputs were already standardised per column (the
    current and voltage scales do not matter). What limits us now: the MHE's own window
    corrections against the propagated prior (scratch measurement, not stored), its EKF arrival weight, which
    the information vector does not contain, and the flagged samples that keep the model
    prediction: the MHE estimate is not a function of I_v alone.
