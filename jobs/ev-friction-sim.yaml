# Thesis §8.4.1, Tables 8.2–8.4: road friction level μp of a four-wheel EV estimated as an
# augmented state, on simulated data with a dry-to-wet friction change. Noise on the vehicle
# speed only (the wheel encoders are accurate), as in the thesis.
# The thesis's EKF/UKF tunings (eqs. 8-5 to 8-10) have Q/R = 0.1 on every channel; the
# noise-matched tunings set R from the simulated noise and a small random-walk Q on μp.
# SPEC notes: with noise-matched covariances both filters reach far lower μp ARMSE than the
# published MHE figure, so both tunings are reported side by side.
# Table 8.2 (one noise-free run) is compared with our noise-0 runs, whose x0 is unknown as in
# Table 8.3; its μp values are left out because Table 8.3 gives noise-0 values for them.
# MHE entries (Q = diag(0.1, 1, 1, 1, 1), N = 10) are added as further estimator entries.
job: ev-friction-sim
title: "EV friction level μp, simulated dry-to-wet road (thesis Tables 8.2–8.4)"
description: >-
  Plant: Table 8.1 constants with c = c_aer/m (SPEC check), {{spec=model.substeps}} RK4
  sub-steps per {{spec=model.Ts}} s sample in plant and filters, F_z = m g / 4. Inputs:
  synthetic rear-motor currents around 4 A (the Bucknell currents are not available here), the
  same for every realisation; start at 1 m/s rolling freely; true μp ramps from
  {{spec=dataset.options.mu_dry}} to {{spec=dataset.options.mu_wet}} over
  {{spec=dataset.options.ramp_time}} s at 40 % of the {{spec=dataset.options.duration}} s
  run. Noise on v only, as a fraction of its rms. Initial estimates drawn per realisation from
  the box in x0.

  **MHSE with the §8.4.1 weights.** Noise-free, §8.4.1 sets P = Q = I (row "MHSE §8.4.1
  P=Q=I"): μp ARMSE {{label=MHSE §8.4.1 P=Q=I; variable=mu_p; metric=armse_thesis; noise=0 | mean}} ({{label=MHSE §8.4.1 P=Q=I; variable=mu_p; metric=armse_thesis; noise=0 | ratio}}× the
  published {{label=MHSE §8.4.1 P=Q=I; variable=mu_p; metric=armse_thesis; noise=0 | published}}); with speed noise eq. 8-11's Q = diag(0.1, 1, 1, 1, 1)
  and P = I (row "MHSE §8.4.1 P=I Q=eq8-11"), e.g. at noise 0.01 {{label=MHSE §8.4.1 P=I Q=eq8-11; variable=mu_p; metric=armse_thesis; noise=0.01 | mean}}
  ({{label=MHSE §8.4.1 P=I Q=eq8-11; variable=mu_p; metric=armse_thesis; noise=0.01 | ratio}}×). The earlier "MHSE thesis weights" row keeps the F8.6
  arrival weight P = diag(1, 1, 1, 1, 1, 100) at every noise level: noise-free its μp ARMSE is
  {{label=MHSE thesis weights; variable=mu_p; metric=armse_thesis; noise=0 | mean}}.

  **Whole run and lag (Fig. 8.4).** The figure's curves are not in the thesis text we have;
  its prose says EKF and MHSE are adequate with different convergence times, the UKF
  converges slower, and MHSE is accurate and quick both at the start and after the road
  change. Measured noise-free (mean over realisations; `converge_90_s`: first time |e| ≤ 10 %
  of the initial |e|; `step_lag_s`: time from the truth passing 90 % of the friction change
  until the estimate does): start {{order: labels=EKF thesis, UKF thesis, EKF noise-matched, UKF noise-matched, MHSE thesis weights, MHSE §8.4.1 P=Q=I, MHSE wheel-weighted EKF arrival; variable=mu_p; metric=converge_90_s; noise=0}} s; after the change
  {{order: labels=EKF thesis, UKF thesis, EKF noise-matched, UKF noise-matched, MHSE thesis weights, MHSE §8.4.1 P=Q=I, MHSE wheel-weighted EKF arrival; variable=mu_p; metric=step_lag_s; noise=0}} s. Whole-run μp RMSE (sqrt(mean e²), the
  start included): {{order: labels=EKF thesis, UKF thesis, EKF noise-matched, UKF noise-matched, MHSE thesis weights, MHSE §8.4.1 P=Q=I, MHSE wheel-weighted EKF arrival; variable=mu_p; metric=rmse; noise=0}}.

  **Why the UKF is far from Table 8.3.** The published UKF μp ARMSE
  ({{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0 | published}} noise-free) has a
  std over initial estimates of only
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0 | published_std}}: a
  deterministic error, not a convergence failure. Ours with the same tuning has the same
  signature at a smaller size: noise-free μp ARMSE
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0 | pm}} over the realisations
  ({{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0 | ratio}}× the published),
  sqrt(mean e²) {{label=UKF thesis; variable=mu_p; metric=armse; noise=0}} against mean |e|
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0}} over the window (a nearly
  constant offset), where the EKF with its tuning is exact
  ({{label=EKF thesis; variable=mu_p; metric=armse_thesis; noise=0}}). It is not a start-up
  transient or a lag (start {{label=UKF thesis; variable=mu_p; metric=converge_90_s; noise=0}}
  s, lag after the change {{label=UKF thesis; variable=mu_p; metric=step_lag_s; noise=0}} s, as
  the EKF's {{label=EKF thesis; variable=mu_p; metric=step_lag_s; noise=0}} s), and no ARMSE
  window can reach the published value: the mean |e| over the whole run, start included, is
  {{label=UKF thesis; variable=mu_p; metric=rmse_thesis; noise=0}}. It is not the sigma-point
  spread against the curvature of the friction curve either: the scaled (Merwe) points with
  α = {{spec=estimators.8.config.alpha}} give
  {{label=UKF thesis Merwe α=0.1; variable=mu_p; metric=armse_thesis; noise=0}}, the same to the
  digits shown. Measured cause: the offset grows in proportion to the filter's covariance
  level. The row "UKF thesis Q,R ×400" multiplies the printed Q and R by the same factor (Q/R,
  and so the EKF-like gain, unchanged; Q = {{spec=estimators.9.config.Q.0}}, R =
  {{spec=estimators.9.config.R.0}}) and its noise-free μp ARMSE is
  {{label=UKF thesis Q,R ×400; variable=mu_p; metric=armse_thesis; noise=0}} against
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0}} for the printed tuning, in
  proportion to the factor. Every
  unscented transform (any α, β, κ) adds to the predicted mean the second-order term ½ tr(∇²F P)
  of the filter's own Gaussian belief; the truth has no process noise, so the P that Q keeps
  open (median posterior σ of μp
  {{label=UKF thesis; variable=mu_p; metric=posterior_std; noise=0}}, against the actual error
  above) turns that term into an offset proportional to P. The EKF propagates F(x̂) and has no
  such term; its gain depends only on the ratios of P0, Q and R, which is why the thesis's EKF
  tuning, with Q = {{spec=estimators.0.config.Q.0}} and R = {{spec=estimators.0.config.R.0}},
  is exact noise-free. The factor 400 is fitted to the
  one noise-free cell; the other cells test it: at noise {{spec=noise.1}}, {{spec=noise.2}}
  and {{spec=noise.3}} the scaled row
  gives {{label=UKF thesis Q,R ×400; variable=mu_p; metric=armse_thesis; noise=0.001}},
  {{label=UKF thesis Q,R ×400; variable=mu_p; metric=armse_thesis; noise=0.01}} and
  {{label=UKF thesis Q,R ×400; variable=mu_p; metric=armse_thesis; noise=0.05}} against the
  published {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0.001 | published}},
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0.01 | published}} and
  {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0.05 | published}} (the
  published value keeps growing with the noise, ours does not), and Table 8.2's noise-free v
  ARMSE {{label=UKF thesis Q,R ×400; variable=v; metric=armse_thesis; noise=0}} against
  {{label=UKF thesis; variable=v; metric=armse_thesis; noise=0 | published}}, but ω4
  {{label=UKF thesis Q,R ×400; variable=omega4; metric=armse_thesis; noise=0}} against
  {{label=UKF thesis; variable=omega4; metric=armse_thesis; noise=0 | published}}. A second
  reading gives the noise-free magnitude by another route: without a random walk on μp (row "UKF
  thesis Q_μ=0", Q on μp {{spec=estimators.10.config.Q.5}}) the estimate follows the friction
  change slowly (lag {{label=UKF thesis Q_μ=0; variable=mu_p; metric=step_lag_s; noise=0}} s)
  and its μp ARMSE is
  {{label=UKF thesis Q_μ=0; variable=mu_p; metric=armse_thesis; noise=0}} noise-free and
  {{label=UKF thesis Q_μ=0; variable=mu_p; metric=armse_thesis; noise=0.05}} at noise
  {{spec=noise.3}}; its
  v and ω4 ARMSE ({{label=UKF thesis Q_μ=0; variable=v; metric=armse_thesis; noise=0}},
  {{label=UKF thesis Q_μ=0; variable=omega4; metric=armse_thesis; noise=0}}) miss Table 8.2's in
  the other direction, and it depends on where our ramp sits in the record. Neither reading is
  printed in the thesis (eqs. 8-8 to 8-10 give Q = {{spec=estimators.1.config.Q.5}} on μp and
  R = {{spec=estimators.1.config.R.0}}); both show that the
  printed UKF algorithm reaches the published size with covariances other than the printed
  ones, and with either the UKF is the slowest after the friction change (lag
  {{label=UKF thesis Q,R ×400; variable=mu_p; metric=step_lag_s; noise=0}} s and
  {{label=UKF thesis Q_μ=0; variable=mu_p; metric=step_lag_s; noise=0}} s; the offset of the
  scaled row keeps it near the 90 % level), as Fig. 8.4's prose says; only the first also
  matches Table 8.2's noise-free v.
reproduces: [T8.2, T8.3, T8.4]
model:
  name: ev_longitudinal
  Ts: 0.002
  substeps: 10
dataset:
  simulate: ev-friction
  options:
    duration: 8.0
    substeps: 10
    mu_profile_kind: ramp
    mu_dry: 1.0
    mu_wet: 0.5
    ramp_time: 1.0
    noise_channels: [v]
noise: [0.0, 0.001, 0.01, 0.05]
realisations: 5
# unknown initial conditions: speed and wheel speeds within ±50 % of the truth, μp anywhere
# between wet and dry
x0:
  uniform:
    low: [0.5, 1.667, 1.667, 1.667, 1.667, 0.3]
    high: [1.5, 5.0, 5.0, 5.0, 5.0, 1.2]
estimators:
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+3]
      Q: [1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3]
      R: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4]
  - estimator: ukf
    label: UKF thesis
    config:
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  - estimator: ekf
    label: EKF noise-matched
    match_noise: true
    noise_floor: 1.0e-8
    config:
      P0: [0.25, 1.0, 1.0, 1.0, 1.0, 0.25]
      Q: [1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-6]
      R: [1.0, 1.0, 1.0, 1.0, 1.0]
  - estimator: ukf
    label: UKF noise-matched
    match_noise: true
    noise_floor: 1.0e-8
    config:
      P0: [0.25, 1.0, 1.0, 1.0, 1.0, 0.25]
      Q: [1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-8, 1.0e-6]
      R: [1.0, 1.0, 1.0, 1.0, 1.0]
  # MHE: "MHSE thesis weights" uses the thesis's N = 10, Q = diag(0.1, 1, 1, 1, 1) on
  # (v, ω1..ω4) and the arrival weight P = diag(1, 1, 1, 1, 1, 100) (the F8.6 value; the sim
  # tables print none). With those the arrival term dominates and μp follows the ramp slowly.
  # "MHSE wheel-weighted EKF arrival" weights the (noise-free) wheel speeds by 1e4 and updates
  # the arrival weight by the EKF covariance recursion (random-walk variance 1e-4 on μp).
  # Compiled Gauss–Newton, 3 iterations per sample (the 500 Hz warm start is close).
  - estimator: mhe
    label: MHSE thesis weights
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 100.0], Q: [0.1, 1.0, 1.0, 1.0, 1.0],
             solver: gn, max_iter: 3}
  # §8.4.1 as printed: noise-free, "P and Q ... defined as identity", N = 10; with speed noise
  # Q = diag(0.1, 1, 1, 1, 1) (eq. 8-11) and P still the identity
  - estimator: mhe
    label: MHSE §8.4.1 P=Q=I
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0], Q: [1.0, 1.0, 1.0, 1.0, 1.0],
             solver: gn, max_iter: 3}
  - estimator: mhe
    label: MHSE §8.4.1 P=I Q=eq8-11
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0], Q: [0.1, 1.0, 1.0, 1.0, 1.0],
             solver: gn, max_iter: 3}
  - estimator: mhe
    label: MHSE wheel-weighted EKF arrival
    config: {N: 10, P: [1.0, 1.0, 1.0, 1.0, 1.0, 100.0],
             Q: [0.1, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4], solver: gn, max_iter: 6,
             arrival: ekf, arrival_Q: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6, 1.0e-4]}
  # issue 18 #3, the UKF gap: the scaled sigma points (sigma-point spread against curvature),
  # the printed Q and R times one common factor (the covariance level), no random walk on μp
  - estimator: ukf
    label: UKF thesis Merwe α=0.1
    config:
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
      sigma_points: merwe
      alpha: 0.1
      beta: 2.0
      kappa: 0.0
  - estimator: ukf
    label: UKF thesis Q,R ×400
    config:
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [4.0e-3, 4.0e-3, 4.0e-3, 4.0e-3, 4.0e-3, 4.0e-3]
      R: [4.0e-2, 4.0e-2, 4.0e-2, 4.0e-2, 4.0e-2]
  - estimator: ukf
    label: UKF thesis Q_μ=0
    config:
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 0.0]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
metrics:
  variables: [mu_p, v, omega4]
  armse_last: 1000
  # Fig. 8.4: how fast μp follows the start and the friction change
  steps: [mu_p]
  post_step_s: 1.0
published:
  # Table 8.2, no noise (ARMSE; one run per estimator)
  - {estimator: ekf, label: EKF thesis, variable: v, metric: armse_thesis, noise: 0.0, value: 2.9837e-17, source: Table 8.2}
  - {estimator: ekf, label: EKF thesis, variable: omega4, metric: armse_thesis, noise: 0.0, value: 7.3171e-17, source: Table 8.2}
  - {estimator: ukf, label: UKF thesis, variable: v, metric: armse_thesis, noise: 0.0, value: 1.4320e-4, source: Table 8.2}
  - {estimator: ukf, label: UKF thesis, variable: omega4, metric: armse_thesis, noise: 0.0, value: 0.0021, source: Table 8.2}
  # Table 8.3, ARMSE of μp over runs with unknown x0 and speed noise (mean and std)
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.3112e-15, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.6324e-15, stat: std, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 2.0421e-4, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 1.1845e-4, stat: std, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0046, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0020, stat: std, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.1019, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.0239, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 0.0360, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.6373e-4, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 0.0331, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 2.3971e-4, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0585, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0128, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.2331, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.0861, stat: std, source: Table 8.3}
  # Table 8.4, mean time per sample [s] (MATLAB, 2.6 GHz i7)
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, noise: 0.0, value: 3.9275e-4, source: Table 8.4}
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, noise: 0.001, value: 4.8989e-4, source: Table 8.4}
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, noise: 0.01, value: 4.3793e-4, source: Table 8.4}
  - {estimator: ekf, label: EKF thesis, metric: time_per_sample_s, noise: 0.05, value: 3.8692e-4, source: Table 8.4}
  - {estimator: ukf, label: UKF thesis, metric: time_per_sample_s, noise: 0.0, value: 9.3092e-4, source: Table 8.4}
  - {estimator: ukf, label: UKF thesis, metric: time_per_sample_s, noise: 0.001, value: 9.8426e-4, source: Table 8.4}
  - {estimator: ukf, label: UKF thesis, metric: time_per_sample_s, noise: 0.01, value: 0.0011, source: Table 8.4}
  - {estimator: ukf, label: UKF thesis, metric: time_per_sample_s, noise: 0.05, value: 8.4768e-4, source: Table 8.4}
  - {estimator: mhe, variable: v, metric: armse_thesis, noise: 0.0, value: 1.3433e-05, source: Table 8.2}
  - {estimator: mhe, variable: omega4, metric: armse_thesis, noise: 0.0, value: 2.8622e-04, source: Table 8.2}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 5.6082e-05, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 9.7575e-06, stat: std, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 6.1443e-05, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.001, value: 3.2034e-05, stat: std, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.00036487, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.00017865, stat: std, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.0019, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.05, value: 0.001, stat: std, source: Table 8.3}
  - {estimator: mhe, metric: time_per_sample_s, noise: 0.0, value: 0.0127, source: Table 8.4}
  - {estimator: mhe, metric: time_per_sample_s, noise: 0.001, value: 0.0126, source: Table 8.4}
  - {estimator: mhe, metric: time_per_sample_s, noise: 0.01, value: 0.0131, source: Table 8.4}
  - {estimator: mhe, metric: time_per_sample_s, noise: 0.05, value: 0.0136, source: Table 8.4}
quick:
  realisations: 2
  noise: [0.01]
  options: {duration: 2.0}
