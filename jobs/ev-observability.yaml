# Window observability of the four-wheel EV model with the friction level μp as an augmented
# state (thesis §8.3; the thesis suggests this analysis as future work). Outputs: v and the four
# wheel speeds. μp enters only through the driven (rear) wheels' slip; the report shows how
# many samples a window needs before μp is locally observable along the simulated run.
job: ev-observability
kind: observability
title: "EV longitudinal: window observability with μp as an augmented state"
model:
  name: ev_longitudinal
  Ts: 0.002
  substeps: 10
dataset:
  simulate: ev-friction
  options:
    duration: 10.0
    substeps: 10
    mu_profile_kind: ramp
    mu_dry: 1.0
    mu_wet: 0.5
    ramp_time: 1.0
noise: [0.0]
options:
  L_max: 10
  stride: 5
  rtol: 1.0e-6
  show_windows: [1, 2, 5, 10]
  segments_window: 10
quick:
  options: {duration: 2.0}
