# Issue 8: automatic tuning of the EV friction EKF on the thesis's Table 8.3 experiment (same
# plant, dry-to-wet ramp, unknown initial estimates and 1 % speed noise as
# jobs/ev-friction-sim.yaml), compared with the thesis's hand tunings ("EKF thesis",
# "UKF thesis", eqs. 8-5 to 8-10) and the noise-matched tunings. The study searches P0, Q and
# R log-uniformly within 10^±4 of the thesis EKF tuning on 5 realisations; the comparison is
# repeated on 5 held-out realisations (seeds 5-9).
job: tune-ev-friction
title: "Auto-tuned EV friction EKF vs the thesis hand tunings (T8.3 setting, 1 % noise)"
description: >-
  Plant: Table 8.1 constants, 10 RK4 sub-steps per 0.002 s sample, synthetic rear-motor
  currents, true μp ramps from 1.0 to 0.5 over 1 s at 40 % of the 8 s run, 1 % noise on v
  only; initial estimates drawn per realisation from the box in x0. Objective: Monte Carlo
  ARMSE of μp over the last 1001 samples (Table 8.3's metric), relative to the thesis EKF's.
kind: tuning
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
noise: [0.01]
realisations: 5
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
metrics:
  variables: [mu_p]
  armse_last: 1000
options:
  tune:
    estimator: ekf
    base: EKF thesis
    spread: 1.0e+4
    # scaling P0, Q and R together leaves a Kalman filter's estimate unchanged: R is searched
    # over a wide range, P0 and Q within 10^±4 of the thesis's.
    # The best trial ends at the edges R[0] ≈ 1e5 and Q[5] ≈ 0.1; widening those two ranges
    # (R up to 1e8, Q[5] from 1e-12) gave a worse best score in 200 trials (4.8e-4 against
    # 1.6e-6): a larger space needs more trials.
    overrides:
      R: {low: 1.0e-10, high: 1.0e+5}
    n_trials: 200
    sampler: tpe
    seed: 0
  eval_realisations: 5
quick:
  realisations: 2
  options: {duration: 2.0}
