# Thesis §7.2, Table 7.1 (and the whole-run times of Table 7.3): slip of a quarter car driven
# by a P speed controller T = k_p (v_ref - v), v_ref = 20 m/s, measuring the wheel speed ω only
# with 1 % Gaussian noise; the initial state is known.
# The thesis does not print its EKF/UKF covariances for this chapter: R is noise-matched
# (diag of the simulated noise variance) and Q, P0 are our choices, stated here.
# MHE entries are added as further estimators (label "MHSE").
job: quarter-car-slip
title: "Quarter-car slip, known initial state, 1 % noise (thesis Table 7.1)"
description: >-
  Plant: quarter of a 1500 kg car on dry asphalt (Burckhardt; m, r and J are our choices,
  docs/models.md), {{spec=model.substeps}} RK4 sub-steps per {{spec=model.Ts}} s sample in the
  plant and in the filters. Start at the simulator's default speed rolling freely; the P
  controller (k_p = {{spec=dataset.options.k_p}}) first spins the wheel (slip ≫ 1), then slip
  settles. Noise: 1 % of the rms of ω. The thesis gives neither its car constants nor its EKF/UKF
  covariances for this chapter, so the comparison is of magnitude, not digit for digit.


  **The EKF failure of Table 7.1 is not reproduced from what the thesis prints.** With the known
  x0 and each covariance pattern the thesis prints anywhere (ours; every covariance the identity,
  as its §8.4.1 MHSE weights; chapter 8's EKF magnitudes) our EKF's slip RMSE is
  {{order: labels=EKF, EKF P=Q=R=I, EKF ch8 tuning; variable=slip; metric=rmse_thesis}}, against
  the published {{label=EKF; variable=slip; metric=rmse_thesis | published}}. A failure of that size
  appears in the UKF instead: slip RMSE {{label=UKF P=Q=R=I; variable=slip; metric=rmse_thesis}}
  with the identity covariances and {{label=UKF ch8 tuning; variable=slip; metric=rmse_thesis}}
  with chapter 8's UKF magnitudes. Measured cause: with a posterior std of v of
  {{label=UKF P=Q=R=I; variable=v; metric=posterior_std}} m/s its sigma points reach the low
  speeds where λ = ωr/v − 1 is singular; the linearisation error of the transition across its
  actual errors (‖F(x) − F(x̂) − J(x̂)(x − x̂)‖ / ‖F(x) − F(x̂)‖, ω row) is
  {{label=UKF P=Q=R=I; variable=omega; metric=linearisation_error}} over the run and
  {{label=UKF P=Q=R=I; variable=omega; metric=linearisation_error_tail}} over the ARMSE window,
  where the EKF with the same covariances sees
  {{label=EKF P=Q=R=I; variable=omega; metric=linearisation_error_tail}}. The other readings of the
  thesis's setup are their own jobs: the noise as an absolute std in rad/s
  (quarter-car-slip-abs-noise) and filters with one RK4 step per sample from x0 ~ U[0, 1]
  (quarter-car-slip-coarse). The absolute noise does not make our EKF fail; the coarse step with
  identity covariances does, but makes the UKF fail as well (its report).


  **Why our EKF and UKF tie.** Over the ARMSE window the transition is linear across the filters'
  errors to {{label=EKF; variable=omega; metric=linearisation_error_tail}} (ω) and
  {{label=EKF; variable=v; metric=linearisation_error_tail}} (v) for the EKF,
  {{label=UKF; variable=omega; metric=linearisation_error_tail}} and
  {{label=UKF; variable=v; metric=linearisation_error_tail}} for the UKF: at that scale the unscented
  transform propagates what the Jacobian propagates, and the slip ARMSE is the same,
  {{label=EKF; variable=slip; metric=armse_thesis}} (EKF) vs
  {{label=UKF; variable=slip; metric=armse_thesis}} (UKF). Over the whole run, which includes the
  spin-up, the error is {{label=EKF; variable=omega; metric=linearisation_error}} (EKF) and
  {{label=UKF; variable=omega; metric=linearisation_error}} (UKF), and there the two differ: slip
  RMSE {{label=EKF; variable=slip; metric=rmse_thesis}} (EKF) vs
  {{label=UKF; variable=slip; metric=rmse_thesis}} (UKF).


  **MHSE** has the lowest slip RMSE, {{label=MHSE; variable=slip; metric=rmse_thesis}}
  (published {{label=MHSE; variable=slip; metric=rmse_thesis | published}}), as the thesis claims.


  **Particle filter** (row "PF noise-matched", issue 16): the bootstrap PF with the EKF's P0,
  Q and R (R noise-matched), {{spec=estimators.8.config.particles}} particles and no
  roughening (neither v nor ω has zero dynamics). Slip RMSE (mean |e|):
  {{order: labels=MHSE, EKF, UKF, PF noise-matched; variable=slip; metric=rmse_thesis}};
  over the ARMSE window {{order: labels=MHSE, EKF, UKF, PF noise-matched; variable=slip;
  metric=armse_thesis}}; v RMSE {{order: labels=MHSE, EKF, UKF, PF noise-matched; variable=v;
  metric=rmse_thesis}}. Time per sample (s, setup excluded): {{order: labels=EKF, UKF, MHSE,
  PF noise-matched; metric=time_per_sample_s}}.
reproduces: [T7.1, T7.3]
model:
  name: quarter_car
  Ts: 0.01
  substeps: 50
dataset:
  simulate: quarter-car-slip
  options: {duration: 10.0, Ts: 0.01, substeps: 50, v_ref: 20.0, k_p: 80.0}
noise: [0.01]
realisations: 10
x0: {truth: true}
estimators:
  - estimator: ekf
    label: EKF
    match_noise: true
    config:
      P0: [0.01, 0.01]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  - estimator: ukf
    label: UKF
    match_noise: true
    config:
      P0: [0.01, 0.01]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
  # Issue 18 #2: could the thesis's EKF failure (slip RMSE 1.10) come from its tunings? Chapter 7
  # prints none, so these are the patterns it prints elsewhere: every covariance the identity
  # (as its §8.4.1 MHSE weights), and the chapter 8 EKF (P0 = 1e5, Q = 1e3, R = 1e4, eqs. 8-5..7)
  # and UKF (P0 = 0.5, Q = 1e-5, R = 1e-4, eqs. 8-8..10) magnitudes on every channel.
  - estimator: ekf
    label: EKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
  - estimator: ukf
    label: UKF P=Q=R=I
    config: {P0: [1.0, 1.0], Q: [1.0, 1.0], R: [1.0]}
  - estimator: ekf
    label: EKF ch8 tuning
    config: {P0: [1.0e+5, 1.0e+5], Q: [1.0e+3, 1.0e+3], R: [1.0e+4]}
  - estimator: ukf
    label: UKF ch8 tuning
    config: {P0: [0.5, 0.5], Q: [1.0e-5, 1.0e-5], R: [1.0e-4]}
  # MHE (ours; the thesis prints no MHSE weights for this chapter): window N = 10, measurement
  # weight Q ≈ 1/σ² at 1 % noise (σ ≈ 1.4 rad/s), arrival weight from a known x0, fixed or
  # updated by the EKF covariance recursion; compiled Gauss–Newton solver.
  - estimator: mhe
    label: MHSE
    config: {N: 10, rho: [1.0e+4, 1.0e+4], Q: [0.5], solver: gn}
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 10, rho: [1.0e+4, 1.0e+4], Q: [0.5], solver: gn, arrival: ekf,
             arrival_Q: [1.0e-8, 1.0e-4]}
  # Bootstrap particle filter (issue 16 #8) with the noise-matched EKF's P0, Q and R (R from
  # the simulated noise), 500 particles, seeded by the run seed. Roughening acts only on states
  # with zero dynamics; the quarter car has none (v, ω), so K = 0.
  - estimator: pf
    label: PF noise-matched
    match_noise: true
    config:
      particles: 500
      P0: [0.01, 0.01]
      Q: [1.0e-8, 1.0e-2]
      R: [1.0]
      roughening: 0.0
metrics:
  variables: [slip, v, omega]
  armse_last: 200
  # per state, ‖F(x) − F(x̂) − J(x̂)(x − x̂)‖ / ‖F(x) − F(x̂)‖ along the run (why EKF ≈ UKF)
  linearisation: true
published:
  - {estimator: ekf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 1.1005, source: Table 7.1}
  - {estimator: ukf, variable: slip, metric: rmse_thesis, noise: 0.01, value: 0.8487, source: Table 7.1}
  - {estimator: ekf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0233, source: Table 7.1}
  - {estimator: ukf, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0012, source: Table 7.1}
  - {estimator: mhe, variable: slip, metric: rmse_thesis, noise: 0.01, value: 1.9675e-4, source: Table 7.1}
  - {estimator: mhe, variable: v, metric: rmse_thesis, noise: 0.01, value: 0.0022, source: Table 7.1}
  - {estimator: ekf, metric: run_s, noise: 0.01, value: 0.1825, source: Table 7.3}
  - {estimator: ukf, metric: run_s, noise: 0.01, value: 0.5875, source: Table 7.3}
  - {estimator: mhe, metric: run_s, noise: 0.01, value: 25.9196, source: Table 7.3}
quick:
  realisations: 2
  options: {duration: 3.0}
