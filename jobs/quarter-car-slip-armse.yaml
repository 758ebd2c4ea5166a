# Thesis §7.2, Tables 7.2 and 7.3: ARMSE of the quarter-car slip over runs whose initial
# estimate is drawn from U[0, 1] (both v and ω), for five noise levels on ω.
# Same plant and tunings as jobs/quarter-car-slip.yaml; P0 covers the x0 spread.
job: quarter-car-slip-armse
title: "Quarter-car slip ARMSE, x0 ~ U[0, 1], five noise levels (thesis Tables 7.2, 7.3)"
description: >-
  Same plant as quarter-car-slip. Each realisation draws the initial estimate of v and ω from
  U[0, 1] (the truth starts at the simulator's default, v = 1 m/s rolling freely) and its own
  noise. The truth has no process noise, so a filter that trusts the model more (large R)
  converges closer; R is noise-matched with a floor of {{spec=estimators.0.noise_floor}}.


  **EKF and UKF tie** in slip ARMSE at every noise level (at noise {{spec=noise.2}}:
  {{label=EKF; variable=slip; metric=armse_thesis; noise=0.01}} vs
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.01}}): over the ARMSE window the
  transition is linear across the filters' errors to a tiny fraction of each step's change (measured in
  quarter-car-slip, row linearisation_error_tail), so the unscented transform and the Jacobian
  propagate the same moments. The Table 7.2 EKF failure does not appear here; with one RK4 step
  per sample and identity covariances it does, together with a UKF failure (quarter-car-slip-coarse).


  **Why MHSE's v ARMSE is worse than the EKF's** (noise {{spec=noise.2}}:
  {{label=MHSE; variable=v; metric=armse_thesis; noise=0.01}} vs
  {{label=EKF; variable=v; metric=armse_thesis; noise=0.01}}; noise {{spec=noise.4}}:
  {{label=MHSE; variable=v; metric=armse_thesis; noise=0.1}} vs
  {{label=EKF; variable=v; metric=armse_thesis; noise=0.1}}): v is not measured, and once the slip
  settles v ≈ ωr/(1 + λ) with λ almost constant, so each window's v is an average of its
  N + 1 = {{spec=estimators.2.config.N}} + 1 noisy ω samples; the fixed, weak arrival weight carries
  almost nothing from earlier windows, whereas the EKF (Q on v {{spec=estimators.0.config.Q.0}})
  accumulates the whole record. Measured: the error grows in proportion to the noise
  ({{label=MHSE; variable=v; metric=armse_thesis; noise=0.001}} at {{spec=noise.1}},
  {{label=MHSE; variable=v; metric=armse_thesis; noise=0.01}} at {{spec=noise.2}}); a window of
  N = {{spec=estimators.4.config.N}} cuts it to
  {{label=MHSE N=40; variable=v; metric=armse_thesis; noise=0.01}} (averaging alone predicts a factor
  √(41/11)); and an arrival cost updated by the EKF recursion, which carries the earlier windows,
  to {{label=MHSE EKF arrival; variable=v; metric=armse_thesis; noise=0.01}}. MHSE's own posterior
  std of v (its Q ≈ 1/σ² at noise {{spec=noise.2}}) is
  {{label=MHSE; variable=v; metric=posterior_std; noise=0.01}}, against the EKF's
  {{label=EKF; variable=v; metric=posterior_std; noise=0.01}}: a Gaussian error of that std
  has a mean |e| of √(2/π) of it, which is MHSE's v ARMSE. The slip, which the window does
  determine, is unaffected: the MHSE rows have the lowest slip ARMSE at every noise level
  ({{label=MHSE; variable=slip; metric=armse_thesis; noise=0.01}} and
  {{label=MHSE EKF arrival; variable=slip; metric=armse_thesis; noise=0.01}} at
  {{spec=noise.2}}).
reproduces: [T7.2, T7.3]
model:
  name: quarter_car
  Ts: 0.01
  substeps: 50
dataset:
  simulate: quarter-car-slip
  options: {duration: 10.0, Ts: 0.01, substeps: 50, v_ref: 20.0, k_p: 80.0}
noise: [0.0, 0.001, 0.01, 0.05, 0.1]
realisations: 10
x0:
  uniform: {low: 0.0, high: 1.0}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    noise_floor: 1.0e-6
    config:
      P0: [1.0, 10.0]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  - estimator: ukf
    label: UKF
    match_noise: true
    noise_floor: 1.0e-6
    config:
      P0: [1.0, 10.0]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  # MHE (ours): N = 10, Q = 0.5 for every noise level, a weak arrival weight matching the
  # x0 spread (as P0 above), fixed or updated by the EKF covariance recursion.
  - estimator: mhe
    label: MHSE
    config: {N: 10, rho: [1.0, 0.1], Q: [0.5], solver: gn}
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 10, rho: [1.0, 0.1], Q: [0.5], solver: gn, arrival: ekf,
             arrival_Q: [1.0e-8, 1.0e-4]}
  # issue 18 #2: the window length against MHSE's v error (averaging over N + 1 samples)
  - estimator: mhe
    label: MHSE N=40
    config: {N: 40, rho: [1.0, 0.1], Q: [0.5], solver: gn}
metrics:
  variables: [slip, v]
  armse_last: 200
published:
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.0, value: 0.0137, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.0, value: 1.3726e-4, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.001, value: 0.0075, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.001, value: 2.2511e-4, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.01, value: 1.7319, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.01, value: 0.8505, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0143, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0024, stat: std, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.9619, source: Table 7.2}
  - {estimator: ekf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0773, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.0, value: 4.8384e-7, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.0, value: 3.3247e-9, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.001, value: 6.0831e-5, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.001, value: 3.4296e-5, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.01, value: 6.0332e-4, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.01, value: 3.3201e-4, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0033, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0018, stat: std, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0082, source: Table 7.2}
  - {estimator: ukf, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0051, stat: std, source: Table 7.2}
  - {estimator: ekf, metric: run_s, noise: 0.0, value: 0.1892, source: Table 7.3}
  - {estimator: ekf, metric: run_s, noise: 0.001, value: 0.1828, source: Table 7.3}
  - {estimator: ekf, metric: run_s, noise: 0.01, value: 0.1825, source: Table 7.3}
  - {estimator: ekf, metric: run_s, noise: 0.05, value: 0.1820, source: Table 7.3}
  - {estimator: ekf, metric: run_s, noise: 0.1, value: 0.1839, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.0, value: 0.6080, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.001, value: 0.5888, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.01, value: 0.5875, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.05, value: 0.5874, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.1, value: 0.5910, source: Table 7.3}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.0, value: 6.9993e-16, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.0, value: 2.8315e-18, stat: std, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.001, value: 3.3039e-05, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.001, value: 1.8912e-05, stat: std, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.01, value: 0.00032287, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.01, value: 0.0001926, stat: std, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.0016, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.05, value: 0.00091652, stat: std, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0041, source: Table 7.2}
  - {estimator: mhe, variable: slip, metric: armse_thesis, noise: 0.1, value: 0.0027, stat: std, source: Table 7.2}
  - {estimator: mhe, metric: run_s, noise: 0.0, value: 12.2751, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.001, value: 24.2039, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.01, value: 25.9196, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.05, value: 28.5576, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.1, value: 30.3289, source: Table 7.3}
quick:
  realisations: 2
  noise: [0.01]
  options: {duration: 3.0}
