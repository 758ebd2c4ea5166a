# Window observability of the quarter car (thesis §7: states v, ω; only ω measured).
# The vehicle speed is seen only through the tyre force, i.e. through the slip; the report
# shows the rank along the slip-estimation run for windows of 1 to 10 samples.
job: quarter-car-observability
kind: observability
title: "Quarter car: window observability of v from wheel speed"
model:
  name: quarter_car
dataset:
  simulate: quarter-car-slip
noise: [0.0]
options:
  L_max: 10
  rtol: 1.0e-6
  show_windows: [1, 2, 5, 10]
  segments_window: 2
quick:
  options: {duration: 2.0}
