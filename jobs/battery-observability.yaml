# Thesis §9.4 (O9): rank of the window observability Jacobian of the augmented battery model
# (states U_p, SOC, R_s, R_p, C_p; output U_t only). Published: rank 1 with a window of one
# sample (the EKF's view), rank 5 with a window of 20 samples over most of the run.
# The simulated random-walk load here holds each current for 240 s (24 samples), longer than
# the 20-sample window, so some windows see one constant current: those are the windows that
# lose rank (R_s and the RC-branch parameters cannot be told apart), listed in the report.
job: battery-observability
kind: observability
title: "Battery: window observability of the augmented Thevenin model (thesis O9)"
description: >
  Rank and singular values of the window Jacobian along a simulated 9 h random-walk record,
  for windows of 1 to 21 samples.
reproduces: [O9]
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 32400.0
    hold_s: 240.0
noise: [0.0]
options:
  L_max: 21
  rtol: 1.0e-6
  show_windows: [1, 2, 5, 10, 20]
  segments_window: 20
quick:
  options: {duration: 6000.0}
