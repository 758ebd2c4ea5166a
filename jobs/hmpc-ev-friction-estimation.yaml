# Issue 7, item 5 (the thesis's future work): closed loop with estimation. The rear-driven
# four-wheel EV (Table 8.1) tracks a stepped speed while the road friction drops from dry
# (μp = 1.0) to wet (0.3) at 2.5 s. Both controllers are the EV HMPC (chassis NMPC at 50 Hz,
# stable-branch slip reference of p(λ), wheel-speed PIDs at 500 Hz with torque feedforward);
# one assumes dry asphalt (μ = 1), the other is fed every sample by the moving-horizon
# estimator of jobs/ev-friction-sim.yaml ("MHSE wheel-weighted EKF arrival": N = 10, compiled
# Gauss–Newton, 3 iterations) run online on noise-free v, ω1..ω4. PID gains and the NMPC
# horizon are our choices. `dataset` is required by the job schema and not used.
job: hmpc-ev-friction-estimation
kind: control
title: "EV: HMPC with the friction MHE in the loop vs a dry-asphalt controller (friction drop)"
description: >
  Closed loop with estimation: speed tracking and rear-wheel slip of the EV HMPC after a
  friction drop from 1.0 to 0.3, with μp from the online MHE or fixed at 1.0.
model:
  name: ev_longitudinal
  Ts: 0.002
  substeps: 10
dataset:
  simulate: ev-friction
options:
  scenario: friction_change
  duration: 6.0
  reference:
    steps: [[0.0, 10.0], [1.0, 14.0], [3.0, 18.0], [5.0, 12.0]]
  friction:
    profile: [[0.0, 1.0], [2.5, 0.3]]
    mu_assumed: 1.0
  controllers:
    - label: HMPC, fixed μ = 1
      kind: hmpc_fixed_mu
      hmpc: &hmpc
        mpc: {N: 10, Ts: 0.02, Q: 1.0e4, R: 0.0, S: 1.0e-3, solver: sqpmethod}
        pid: {kp: 100.0, ki: 200.0, u_min: -1.0e4, u_max: 1.0e4}
        feedforward: true
    - label: HMPC + online MHE
      kind: hmpc_mhe
      hmpc: *hmpc
      mhe: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 100.0], Q: [0.1, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4],
            solver: gn, max_iter: 3, arrival: ekf,
            arrival_Q: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-4]}
quick:
  options: {duration: 0.5}
