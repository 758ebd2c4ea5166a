# Thesis §10.3.2 (F10.10–F10.14): hierarchical MPC of the single-track car with independent
# front/rear traction and steering through the ISO 3888-1 double lane change in 10 s.
# Plant and PIDs at 1 kHz, the chassis NMPC at 20 Hz (every 50 plant samples). The plant's
# tyres are the lookup table of the de-identified FSAE TTC test data (83 kPa, camber 0;
# docs/results/tyre-fit), the controller's are the fits of the same data copied below from
# docs/results/tyre-fit/params.json: the particle-swarm Magic Formula and the lateral fit,
# converted from the rig's SAE axes to the model's (S_Hy, S_Vy and a_y change sign).
# The data never reach the force peak (λ ≤ 0.146), so the slip reference is capped at 0.14.
# Vehicle width 1.8 m (a 1724 kg passenger car); the NMPC weights, horizon and the PID gains
# are our choices (the thesis gives none). `dataset` is required by the job schema but not
# used: the closed loop simulates its own record.
job: hmpc-double-lane-change
kind: control
title: "Single-track car: HMPC through the ISO 3888-1 double lane change (thesis F10.10–F10.14)"
description: >
  Path, speed and yaw tracking of the hierarchical MPC (chassis NMPC → static relation per
  axle → wheel-speed and steering PIDs) with lookup-table plant tyres and fitted controller
  tyres, and the compute time of each layer.
reproduces: [F10.10-F10.14]
model:
  name: single_track
  Ts: 0.001
  substeps: 2
dataset:
  simulate: quarter-car-slip
options:
  scenario: double_lane_change
  duration: 10.0
  dlc:
    vehicle_width: 1.8
    vehicle_length: 4.5
    plant_tyre: lookup_table
    pressure_kpa: 83.0
    manoeuvre_s: 10.0
  controller_params:
    magic_formula: {A: 1.456257748538732, B: 1.4448514454110015, C: 12.483641138607988,
                    D: 0.9997829714941789, S_H: 0.002091571527982822, S_V: -0.0439343358587006}
    lateral: {C_alpha: 17.624090428994876, S_Hy: 0.00039275093535940406,
              S_Vy: -0.027270835307708338, a_y: 0.038539103758506395}
  controllers:
    - label: HMPC
      kind: hmpc
      hmpc:
        mpc: {N: 20, Ts: 0.05, Q: [10.0, 1.0, 10.0, 1.0, 100.0, 100.0], R: 1.0e-8, S: 1.0e-7,
              solver: sqpmethod}
        wheel_pid: {kp: 200.0, ki: 2000.0, u_min: -3000.0, u_max: 3000.0}
        steer_pid: {kp: 3000.0, ki: 3000.0, kd: 60.0, u_min: -500.0, u_max: 500.0}
        feedforward: true
        mu_x_limit: 0.8
        mu_y_limit: 0.6
        slip_limit: 0.14
quick:
  options: {duration: 1.0}
