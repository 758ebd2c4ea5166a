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


  **Why our Kalman cells fall with the noise and the thesis's grow with it.** Our EKF and UKF
  rows are noise-matched (R = σ², Q on v {{spec=estimators.0.config.Q.0}}): the larger the
  noise, the more they trust the exact model, so their slip ARMSE falls from
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.001}} at noise {{spec=noise.1}} to
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.1}} at {{spec=noise.4}}. The
  published UKF cells grow in proportion to the noise instead, the mark of one tuning kept at
  every noise level, which is what the thesis prints for chapter 8. With chapter 8's UKF
  magnitudes kept fixed (row "UKF ch8 tuning": P0 = {{spec=estimators.6.config.P0.0}}, Q =
  {{spec=estimators.6.config.Q.0}}, R = {{spec=estimators.6.config.R.0}}) the typical
  realisation reproduces Table 7.2 at noise {{spec=noise.1}} to {{spec=noise.3}}: median slip
  ARMSE {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.001 | median}},
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.01 | median}} and
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.05 | median}} against the
  published {{label=UKF; variable=slip; metric=armse_thesis; noise=0.001 | published}},
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.01 | published}} and
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.05 | published}}. At noise
  {{spec=noise.4}} the median is
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.1 | median}} (published
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0.1 | published}}), and single
  realisations diverge from their drawn x0 (largest at noise {{spec=noise.2}}:
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.01 | max}}), which the
  published means do not show and which pulls our means to
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.01}} and
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.1}} at noise
  {{spec=noise.2}} and {{spec=noise.4}}. Noise-free it is
  {{label=UKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0 | pm}} against
  {{label=UKF; variable=slip; metric=armse_thesis; noise=0 | published}}, the same in every
  realisation, as the published std says of the thesis's. Scaling Q and R by the factor that
  ev-friction-sim fits to Table 8.3's noise-free UKF cell (row "UKF ch8 Q,R ×400", not refitted
  here; Q/R unchanged) keeps the medians at noise {{spec=noise.1}} to {{spec=noise.3}}
  ({{label=UKF ch8 Q,R ×400; variable=slip; metric=armse_thesis; noise=0.01 | median}} at
  {{spec=noise.2}}), brings noise {{spec=noise.4}} to
  {{label=UKF ch8 Q,R ×400; variable=slip; metric=armse_thesis; noise=0.1 | median}} and raises
  the noise-free offset to
  {{label=UKF ch8 Q,R ×400; variable=slip; metric=armse_thesis; noise=0}} (the unscented
  transform's offset grows with the covariance level, as measured there, though less than in
  proportion on this model): with one factor carried over from chapter 8, the median realisation
  is of the published order of magnitude in all five UKF cells of Table 7.2 (means still pulled
  up by diverging realisations at noise {{spec=noise.3}} and {{spec=noise.4}}:
  {{label=UKF ch8 Q,R ×400; variable=slip; metric=armse_thesis; noise=0.05}},
  {{label=UKF ch8 Q,R ×400; variable=slip; metric=armse_thesis; noise=0.1}}). Chapter 8's EKF
  magnitudes have the same Q/R, hence the same gain:
  the median EKF realisation ties with that UKF
  ({{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.001 | median}} at
  {{spec=noise.1}}, {{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.1 |
  median}} at {{spec=noise.4}}), it is exact noise-free
  ({{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0}}), and it diverges in
  some realisations at noise {{spec=noise.3}} and {{spec=noise.4}} (means
  {{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.05}} and
  {{label=EKF ch8 tuning; variable=slip; metric=armse_thesis; noise=0.1}}), where the thesis's
  EKF means fail at {{spec=noise.2}} and {{spec=noise.4}}. The thesis's noise-free and
  noise-{{spec=noise.1}} EKF cells ({{label=EKF; variable=slip; metric=armse_thesis; noise=0 |
  published}}, {{label=EKF; variable=slip; metric=armse_thesis; noise=0.001 | published}}) match
  instead the bias of a filter with one RK4 step per sample (quarter-car-slip-coarse), which
  gives the UKF the same bias: no one setting we tried reproduces both columns.


  **Why our MHSE slip cells are far below the published.** In the ARMSE window the stiff wheel
  mode holds the slip where the known torque puts it, so the slip hardly depends on the
  measurements: a prediction from the drawn x0 with no measurement update at all (row "model
  only") has slip ARMSE {{label=model only; variable=slip; metric=armse_thesis; noise=0.01}}
  while its v is off by {{label=model only; variable=v; metric=armse_thesis; noise=0.01}} m/s.
  MHSE fits that model exactly over each window, so only the window's fit to the noisy ω moves
  the slip, in proportion to the noise
  ({{label=MHSE; variable=slip; metric=armse_thesis; noise=0.001}} to
  {{label=MHSE; variable=slip; metric=armse_thesis; noise=0.1}}); the UKF with chapter 8's
  magnitudes is larger because its Q = R/10 lets each noisy sample move ω. The published MHSE
  cells ({{label=MHSE; variable=slip; metric=armse_thesis; noise=0.001 | published}} at noise
  {{spec=noise.1}}) are above even the model-only value; on our plant that needs an estimator far
  from the model, and what would make the thesis's differ (its car constants, hence where on
  μ(λ) its slip settles, and its MHSE weights) is not printed: this gap stays open.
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
  # issue 18 #2, what the thesis's Table 7.2 Kalman cells need: chapter 8's printed magnitudes
  # kept at every noise level (the thesis prints one tuning per filter, not noise-matched), the
  # same with Q and R times the factor fitted in ev-friction-sim (not refitted here), and a
  # model-only prediction (R so large that no measurement moves the estimate)
  - estimator: ekf
    label: EKF ch8 tuning
    config: {P0: [1.0e+5, 1.0e+5], Q: [1.0e+3, 1.0e+3], R: [1.0e+4]}
  - estimator: ukf
    label: UKF ch8 tuning
    config: {P0: [0.5, 0.5], Q: [1.0e-5, 1.0e-5], R: [1.0e-4]}
  - estimator: ukf
    label: UKF ch8 Q,R ×400
    config: {P0: [0.5, 0.5], Q: [4.0e-3, 4.0e-3], R: [4.0e-2]}
  - estimator: ekf
    label: model only
    config: {P0: [1.0, 10.0], Q: [1.0e-8, 1.0e-2], R: [1.0e+12]}
metrics:
  variables: [slip, v]
  armse_last: 200
  # per-realisation min / median / max: a diverging realisation dominates a mean
  ranges: [armse_thesis]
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
