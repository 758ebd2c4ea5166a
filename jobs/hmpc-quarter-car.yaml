# Thesis §10.3.1 (F10.5–F10.9): NMPC on the full quarter car vs the hierarchical MPC, both at
# 100 Hz with Q = 1e4, R = 0, S = 1e-3 and a stepped speed reference (steps at 10 s and 15 s).
# Plant and controllers use the Magic Formula of Table 10.1; its computed stable branch is
# λ ∈ [−0.1370, 0.1302] (the thesis prints λmax = 0.1481, see docs/models.md).
# The horizon (N = 10 samples = 0.1 s) and the PID gains are our choices (the thesis gives
# neither). The `dataset` entry is required by the job schema; the control kind simulates
# its own closed loop and does not read it.
job: hmpc-quarter-car
kind: control
title: "Quarter car: NMPC vs hierarchical MPC (thesis F10.5–F10.9)"
description: >
  Speed tracking of a quarter car with the Magic Formula tyre (Table 10.1): NMPC on the full
  model (torque input, slip bounded to the stable branch, IPOPT) against the HMPC (chassis
  NMPC for the force, static relation to a wheel-speed reference on the stable branch, PID
  on the wheel speed with the steady-state torque feedforward, and with the PID alone as in
  the thesis).
reproduces: [F10.5-F10.9]
model:
  name: quarter_car
  params: {tyre: magic_formula}
  Ts: 0.01
  substeps: 20
dataset:
  simulate: quarter-car-slip
options:
  scenario: quarter_car
  duration: 20.0
  reference:
    steps: [[0.0, 20.0], [10.0, 25.0], [15.0, 15.0]]
  controllers:
    - label: NMPC (ipopt)
      kind: nmpc
      slip_constraint: true
      mpc: {N: 10, Q: 1.0e4, R: 0.0, S: 1.0e-3, solver: ipopt, tol: 1.0e-8}
    - label: HMPC
      kind: hmpc
      feedforward: true
      mpc: {N: 10, Q: 1.0e4, R: 0.0, S: 1.0e-3, solver: sqpmethod, tol: 1.0e-8}
      pid: {kp: 50.0, ki: 100.0, u_min: -3000.0, u_max: 3000.0, anti_windup: back_calculation}
    # the thesis's low level: the PID alone gives the torque (no feedforward), so it needs
    # far higher gains (the integrator carries the whole steady torque)
    - label: HMPC, PID only
      kind: hmpc
      feedforward: false
      mpc: {N: 10, Q: 1.0e4, R: 0.0, S: 1.0e-3, solver: sqpmethod, tol: 1.0e-8}
      pid: {kp: 200.0, ki: 5000.0, u_min: -3000.0, u_max: 3000.0, anti_windup: back_calculation}
quick:
  options: {duration: 1.0}
