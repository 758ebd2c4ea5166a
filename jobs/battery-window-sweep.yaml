# MHE window sweep on the simulated battery (the T9.2 set-up): ARMSE of SOC and the
# parameters and the time per sample against the window N, for the thesis arrival weight and
# ×100 / ×0.01 of it, over 3 noise realisations. The accuracy/compute curve to tune N on.
job: battery-window-sweep
kind: window_sweep
title: "Battery MHE: ARMSE and time per sample against the window N"
description: >-
  MHE (compiled Gauss–Newton) with ρ = [1e-8, 1e4, 1e-8, 1e-8, 1e-8] scaled by each factor;
  random-walk cell of jobs/battery-soc-sim.yaml, 9 h at 10 s, ≈ 1.1 mV voltage noise.
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 32400.0
    soc0: 0.9
noise: [0.0003]
realisations: 3
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
metrics:
  variables: [SOC, R_s, C_p]
  armse_last: 100
options:
  windows: [2, 5, 10, 20, 40]
  arrival_scales: [0.01, 1.0, 100.0]
  mhe: {rho: [1.0e-8, 1.0e+4, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
quick:
  realisations: 2
  options: {duration: 3600.0}
