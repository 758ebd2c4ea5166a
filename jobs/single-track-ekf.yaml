# A small single-track run for the 3-D view (issue 14 #10): the generic simulator drives the
# car at 20 m/s with constant traction torques on both axles and steering-torque pulses on the
# front axle (a left curve that straightens out), 6 s at 100 Hz with two RK4 sub-steps per
# sample (h = 5 ms keeps the wheel-spin eigenvalue, about -6400/v 1/s, inside RK4's stability
# region at these speeds). The tyres' self-aligning moment is switched off (lateral.a_y = 0), so
# each steering axle is a pure inertia driven by its torque (with it, the open-loop steering
# swings far with any torque large enough to steer). Every state starts explicitly (the
# simulator's default start is each state's nominal *scale*, e.g. a steering rate of 0.5 rad/s)
# and is measured with 1 % noise; one EKF, started at the truth, noise-matched R. Its stored
# trace is what the 3-D page replays (#/scene, "a stored run"). Settings are ours; nothing here
# reproduces the thesis.
job: single-track-ekf
title: "Single-track car: EKF on a simulated curve (a run for the 3-D view)"
description: >-
  Simulated single-track car ({{spec=dataset.options.duration}} s at {{spec=model.Ts}} s,
  {{spec=model.substeps}} RK4 sub-steps, no tyre aligning moment), constant traction, front
  steering-torque pulses; all twelve states measured with 1 % noise; one EKF started at the truth.
model:
  name: single_track
  Ts: 0.01
  substeps: 2
  params: {lateral: {a_y: 0.0}}
dataset:
  simulate: model
  options:
    duration: 6.0
    x0: {vx: 20.0, vy: 0.0, omega_z: 0.0, omega1: 66.6667, delta1: 0.0, delta1_dot: 0.0,
         omega2: 66.6667, delta2: 0.0, delta2_dot: 0.0, X: 0.0, Y: 0.0, psi: 0.0}
    inputs:
      T_t1: 30.0
      T_t2: 30.0
      T_s1: {kind: steps, times: [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 5.5],
             values: [0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.0]}
    input_seed: 0
noise: [0.01]
realisations: 1
x0: {truth: true}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    config:
      P0: [0.01, 0.01, 0.01, 0.01, 1.0e-4, 1.0e-3, 0.01, 1.0e-4, 1.0e-3, 0.01, 0.01, 1.0e-4]
      Q: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-3, 1.0e-6, 1.0e-3, 1.0e-3, 1.0e-6, 1.0e-3, 1.0e-4, 1.0e-4, 1.0e-6]
      # replaced by the simulated noise (match_noise)
      R: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
metrics:
  # every state: the stored trace then holds what the 3-D view needs (pose, wheels, steering)
  variables: [vx, vy, omega_z, omega1, delta1, delta1_dot, omega2, delta2, delta2_dot, X, Y, psi]
  armse_last: 100
