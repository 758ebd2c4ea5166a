# Issue 16 #8: the bootstrap particle filter (estimators/pf.py) on the EV friction reproduction
# (thesis §8.4.1, Table 8.3), beside EKF, UKF and MHE. A companion of ev-friction-sim, which
# takes ~12 min: the same plant, simulated data, seeds (base seed 0) and initial-estimate box,
# so its runs are that job's first two realisations at noise 0 and 0.01; the EKF, UKF and MHSE
# entries are copied from it unchanged.
# The thesis has no PF and prints no PF tuning: the PF uses the thesis's UKF covariances
# (eqs. 8-8 to 8-10), 500 particles, systematic resampling at ESS < N/2 and roughening
# (Gordon et al.) on μp, the one zero-dynamics state, seeded by the run seed.
# Why the first PF row fails, probed before the run (estimators.pf.run on seed 0, noise 0,
# its extra["ess"]): the effective sample size is ~1 from the first sample on and the filter
# resamples at every sample; with Q_μ ten times larger it resamples at about half of them.
job: ev-friction-pf
title: "EV friction level μp: particle filter beside EKF, UKF and MHSE (thesis Table 8.3)"
description: >-
  Same plant, simulated dry-to-wet road, noise on v only and initial estimates drawn from the
  same box as ev-friction-sim, whose first {{spec=realisations}} realisations at noise
  {{spec=noise.0}} and {{spec=noise.1}} these runs are (same seeds). The EKF, UKF and MHSE rows
  are that job's entries unchanged. The bootstrap particle filter has no thesis counterpart and
  no printed tuning, so row "PF UKF-thesis covariances" takes the thesis's UKF covariances
  (eqs. 8-8 to 8-10: P0 = {{spec=estimators.4.config.P0.5}}, Q =
  {{spec=estimators.4.config.Q.5}}, R = {{spec=estimators.4.config.R.0}} on every channel),
  {{spec=estimators.4.config.particles}} particles, systematic resampling when the effective
  sample size falls below half the particles, and roughening K =
  {{spec=estimators.4.config.roughening}} on μp after each resampling (the one state with zero
  dynamics). Row "PF UKF-thesis Q_μ×10" is the same with the random-walk variance on μp raised
  to {{spec=estimators.5.config.Q.5}}, the μp random-walk variance of ev-friction-sim's
  wheel-weighted MHSE arrival update; it was added after the first PF row failed.


  **μp ARMSE (Table 8.3).** Noise-free: {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1
  P=Q=I, MHSE §8.4.1 P=I Q=eq8-11, PF UKF-thesis covariances, PF UKF-thesis Q_μ×10;
  variable=mu_p; metric=armse_thesis; noise=0}}. At noise {{spec=noise.1}}: {{order:
  labels=EKF thesis, UKF thesis, MHSE §8.4.1 P=Q=I, MHSE §8.4.1 P=I Q=eq8-11, PF UKF-thesis
  covariances, PF UKF-thesis Q_μ×10; variable=mu_p; metric=armse_thesis; noise=0.01}}, against
  the published {{label=EKF thesis; variable=mu_p; metric=armse_thesis; noise=0.01 |
  published}} (EKF), {{label=UKF thesis; variable=mu_p; metric=armse_thesis; noise=0.01 |
  published}} (UKF) and {{label=MHSE §8.4.1 P=I Q=eq8-11; variable=mu_p; metric=armse_thesis;
  noise=0.01 | published}} (MHSE). Lag after the friction change (noise-free, `step_lag_s`):
  {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1 P=Q=I, MHSE §8.4.1 P=I Q=eq8-11;
  variable=mu_p; metric=step_lag_s; noise=0}} s; for the PF rows it is the per-realisation
  range {{label=PF UKF-thesis covariances; variable=mu_p; metric=step_lag_s; noise=0 | range}}
  s and {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=step_lag_s; noise=0 | range}} s
  (a negative lag: an estimate that never follows the change).


  **Why the PF with the UKF's covariances fails.** Its particle cloud collapses: the
  posterior std of μp it reports is {{label=PF UKF-thesis covariances; variable=mu_p;
  metric=posterior_std; noise=0}} noise-free against an actual μp error of
  {{label=PF UKF-thesis covariances; variable=mu_p; metric=rmse; noise=0}} (sqrt(mean e²) over
  the run), the truth is inside its ±2σ band for a fraction
  {{label=PF UKF-thesis covariances; variable=mu_p; metric=coverage_2sigma; noise=0}} of the
  samples and its mean NIS is {{label=PF UKF-thesis covariances; metric=nis_mean; noise=0}}
  (the UKF with the same covariances: {{label=UKF thesis; metric=nis_mean; noise=0}}). It
  goes wrong at the first sample: after the first update its μp error is
  {{label=PF UKF-thesis covariances; variable=mu_p; metric=initial_abs_error; noise=0}},
  where the EKF's (its first update leaves μp at the drawn x0) is
  {{label=EKF thesis; variable=mu_p; metric=initial_abs_error; noise=0}}. The first
  measurement does not depend on μp, and with R this small against the spread of the initial
  wheel speeds it leaves nearly all weight on one particle, whatever its μp; after that the μp
  particles differ only by the random walk of Q, which here did not bring them to the truth
  within the run, and roughening, scaled by the spread of the resampled particles, has almost
  none to scale. The UKF's Gaussian update instead corrects μp through the covariance between
  μp and the wheel speeds. The wider random walk rescues some realisations, not all: the μp
  ARMSE of row "PF UKF-thesis Q_μ×10" over the realisations spans
  {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=armse_thesis; noise=0 | range}}
  noise-free (posterior std of μp
  {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=posterior_std; noise=0 | range}}: the
  worse realisation has collapsed as the first row did) and
  {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=armse_thesis; noise=0.01 | range}} at
  noise {{spec=noise.1}}, where its whole-run μp RMSE
  {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=rmse; noise=0.01}} against
  {{label=EKF thesis; variable=mu_p; metric=rmse; noise=0.01}} (EKF) shows its slow start
  (`converge_90_s` {{label=PF UKF-thesis Q_μ×10; variable=mu_p; metric=converge_90_s;
  noise=0.01 | range}} s).


  **Time per sample** (s, setup excluded, this shared machine; the thesis's Table 8.4 is
  MATLAB): noise-free {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1 P=Q=I, MHSE §8.4.1
  P=I Q=eq8-11, PF UKF-thesis covariances, PF UKF-thesis Q_μ×10; metric=time_per_sample_s;
  noise=0}}; at noise {{spec=noise.1}} {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1
  P=Q=I, MHSE §8.4.1 P=I Q=eq8-11, PF UKF-thesis covariances, PF UKF-thesis Q_μ×10;
  metric=time_per_sample_s; noise=0.01}}.
reproduces: [T8.3]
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
noise: [0.0, 0.01]
realisations: 2
# unknown initial conditions: speed and wheel speeds within ±50 % of the truth, μp anywhere
# between wet and dry (as ev-friction-sim)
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
  - estimator: pf
    label: PF UKF-thesis covariances
    config:
      particles: 500
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
      resampling: systematic
      ess_threshold: 0.5
      roughening: 0.2
      roughen: [mu_p]
  # added after the row above failed (its μp particles collapse; see the description): the
  # same with the μp random-walk variance of ev-friction-sim's wheel-weighted MHSE arrival
  - estimator: pf
    label: PF UKF-thesis Q_μ×10
    config:
      particles: 500
      P0: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      Q: [1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-5, 1.0e-4]
      R: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
      resampling: systematic
      ess_threshold: 0.5
      roughening: 0.2
      roughen: [mu_p]
metrics:
  variables: [mu_p, v, omega4]
  armse_last: 1000
  steps: [mu_p]
  post_step_s: 1.0
  # per-realisation ranges the prose cites (two realisations: a mean hides a failed one)
  ranges: [armse_thesis, step_lag_s, posterior_std, converge_90_s]
published:
  # Table 8.3, ARMSE of μp over runs with unknown x0 and speed noise (mean and std), the
  # noise 0 and 0.01 cells as in ev-friction-sim
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.3112e-15, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.6324e-15, stat: std, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0046, source: Table 8.3}
  - {estimator: ekf, label: EKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0020, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 0.0360, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 1.6373e-4, stat: std, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0585, source: Table 8.3}
  - {estimator: ukf, label: UKF thesis, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.0128, stat: std, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 5.6082e-05, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.0, value: 9.7575e-06, stat: std, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.00036487, source: Table 8.3}
  - {estimator: mhe, variable: mu_p, metric: armse_thesis, noise: 0.01, value: 0.00017865, stat: std, source: Table 8.3}
quick:
  realisations: 1
  noise: [0.01]
  options: {duration: 2.0}
