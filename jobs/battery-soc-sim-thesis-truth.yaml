# Thesis §9.4.1, Table 9.2 under a truth consistent with the thesis's own numbers (issue 18 #1).
# The thesis does not print its truth; jobs/battery-soc-sim.yaml uses ours (C_p 1500 → 1700 F,
# 5e-3 Ω drifts, a 0.5–4 A random walk). Here the truth is the one Table 9.2's RMSE/R² pairs
# imply (the inference is written out in the report from the published values).
job: battery-soc-sim-thesis-truth
title: "Battery SOC and parameters under the thesis-consistent truth (thesis Table 9.2)"
description: >-
  {{defaults: noise=0.0003}}**The truth the thesis's numbers imply.** R² = 1 − Σe²/Σ(x − x̄)², so a published pair
  (RMSE, R²) fixes the spread of the truth: std(x) = RMSE/√(1 − R²) (the thesis's RMSE is a
  mean |e|, which for Gaussian errors is 0.8 of sqrt(mean e²), so these stds are low by up to
  a quarter). EKF thesis and MHSE give two independent estimates per variable: U_p
  {{label=EKF thesis; variable=U_p; metric=rmse_thesis | published}}/√(1 − {{label=EKF thesis; variable=U_p; metric=r2 | published}}) = {{label=EKF thesis; variable=U_p; metric=rmse_thesis | implied_std}} and {{label=MHSE thesis; variable=U_p; metric=rmse_thesis | published}}/√(1 − {{label=MHSE thesis; variable=U_p; metric=r2 | published}}) = {{label=MHSE thesis; variable=U_p; metric=rmse_thesis | implied_std}} V; R_s {{label=EKF thesis; variable=R_s; metric=rmse_thesis | published}}/√(1 − {{label=EKF thesis; variable=R_s; metric=r2 | published}}) = {{label=EKF thesis; variable=R_s; metric=rmse_thesis | implied_std}} and
  {{label=MHSE thesis; variable=R_s; metric=rmse_thesis | published}}/√(1 − {{label=MHSE thesis; variable=R_s; metric=r2 | published}}) = {{label=MHSE thesis; variable=R_s; metric=rmse_thesis | implied_std}} Ω; R_p {{label=EKF thesis; variable=R_p; metric=rmse_thesis | published}}/√(1 − {{label=EKF thesis; variable=R_p; metric=r2 | published}}) = {{label=EKF thesis; variable=R_p; metric=rmse_thesis | implied_std}} and {{label=MHSE thesis; variable=R_p; metric=rmse_thesis | published}}/√(1 − {{label=MHSE thesis; variable=R_p; metric=r2 | published}}) = {{label=MHSE thesis; variable=R_p; metric=rmse_thesis | implied_std}} Ω;
  SOC {{label=EKF thesis; variable=SOC; metric=rmse_thesis | published}}/√(1 − {{label=EKF thesis; variable=SOC; metric=r2 | published}}) = {{label=EKF thesis; variable=SOC; metric=rmse_thesis | implied_std}}; U_t {{label=EKF thesis; variable=U_t; metric=rmse_thesis | published}}/√(1 − {{label=EKF thesis; variable=U_t; metric=r2 | published}}) = {{label=EKF thesis; variable=U_t; metric=rmse_thesis | implied_std}} and {{label=MHSE thesis; variable=U_t; metric=rmse_thesis | published}}/√(1 − {{label=MHSE thesis; variable=U_t; metric=r2 | published}}) = {{label=MHSE thesis; variable=U_t; metric=rmse_thesis | implied_std}} V;
  C_p {{label=MHSE thesis; variable=C_p; metric=rmse_thesis | published}}/√(1 − {{label=MHSE thesis; variable=C_p; metric=r2 | published}}) = {{label=MHSE thesis; variable=C_p; metric=rmse_thesis | implied_std}} F (the EKF's C_p R² is floored at 0, so its
  {{label=EKF thesis; variable=C_p; metric=rmse_thesis | published}} F is only an upper bound of the spread). The two
  estimators agree on every variable, so the pairs are a real constraint. C_p: the thesis
  EKF starts at 500 F and does not learn C_p (R² 0); if it stays at 500 F its mean |e|,
  {{label=EKF thesis; variable=C_p; metric=rmse_thesis | published}} F, is the truth's mean offset from 500 F, and a linear ramp of span s
  from 500 F has mean offset s/2 and std s/√12, so s = 2 × {{label=EKF thesis; variable=C_p; metric=rmse_thesis | published}} from
  the EKF and s = √12 × {{label=MHSE thesis; variable=C_p; metric=rmse_thesis | implied_std}} from the MHSE, which agree: the truth
  is C_p {{spec=dataset.options.C_p}} F, not our 1500 → 1700 F. Likewise R_s
  {{spec=dataset.options.R_s}} Ω and R_p {{spec=dataset.options.R_p}} Ω (spans √12 × the implied
  std, starting at the thesis's x0; the direction of the drift is not implied, ours is kept).
  A spread of U_p near a millivolt means a small current (U_p ≈ i R_p): our random walk is
  scaled by {{spec=dataset.options.current_scale}} (dataset option current_scale), chosen
  so that the truth's U_p std, {{label=EKF thesis; variable=U_p; metric=truth_std | mean}} V (`truth_std`), meets the implied one. The other
  spreads are then checks, not fits: SOC {{label=EKF thesis; variable=SOC; metric=truth_std | mean}} (implied
  {{label=EKF thesis; variable=SOC; metric=rmse_thesis | implied_std}}), U_t {{label=EKF thesis; variable=U_t; metric=truth_std | mean}} V (implied
  {{label=EKF thesis; variable=U_t; metric=rmse_thesis | implied_std}}), R_s {{label=EKF thesis; variable=R_s; metric=truth_std | mean}}, R_p {{label=EKF thesis; variable=R_p; metric=truth_std | mean}}, C_p
  {{label=EKF thesis; variable=C_p; metric=truth_std | mean}}; our OCV slope and current shape differ from the thesis's, so SOC and U_t
  spreads within a factor of about two are as close as a scale factor can get. Voltage noise
  {{spec=noise.0}} of the rms voltage, as in jobs/battery-soc-sim.yaml (the thesis does not print
  its noise). Estimators and tunings are those of jobs/battery-soc-sim.yaml.
  **Under this truth:** EKF thesis C_p mean |e| {{label=EKF thesis; variable=C_p; metric=rmse_thesis | mean}} F ({{label=EKF thesis; variable=C_p; metric=rmse_thesis | ratio}}×
  the published), SOC {{label=EKF thesis; variable=SOC; metric=rmse_thesis | ratio}}×, R_s {{label=EKF thesis; variable=R_s; metric=rmse_thesis | ratio}}×,
  U_t {{label=EKF thesis; variable=U_t; metric=rmse_thesis | ratio}}×; MHSE thesis SOC {{label=MHSE thesis; variable=SOC; metric=rmse_thesis | ratio}}×, C_p
  {{label=MHSE thesis; variable=C_p; metric=rmse_thesis | ratio}}×, R_s {{label=MHSE thesis; variable=R_s; metric=rmse_thesis | ratio}}×, U_t
  {{label=MHSE thesis; variable=U_t; metric=rmse_thesis | ratio}}×. With this little current the parameters barely reach the voltage: U_p moves by
  less than the noise std, so at our noise the thesis-tuned filters do not learn R_s, R_p and
  U_p (R² {{label=EKF thesis; variable=R_s; metric=r2 | mean}}, {{label=EKF thesis; variable=R_p; metric=r2 | mean}}, {{label=EKF thesis; variable=U_p; metric=r2 | mean}} for the EKF), and the
  MHSE thesis tuning (ρ = 1e-8 on the parameters) refits them freely in every window. The
  noise-free rows (noise 0) say how much of that is the noise: EKF thesis R_s
  {{label=EKF thesis; variable=R_s; metric=rmse_thesis; noise=0 | ratio}}×, U_p {{label=EKF thesis; variable=U_p; metric=rmse_thesis; noise=0 | ratio}}×, C_p
  {{label=EKF thesis; variable=C_p; metric=rmse_thesis; noise=0 | ratio}}×, SOC {{label=EKF thesis; variable=SOC; metric=rmse_thesis; noise=0 | ratio}}× the published;
  MHSE thesis R_s {{label=MHSE thesis; variable=R_s; metric=rmse_thesis; noise=0 | ratio}}×, SOC {{label=MHSE thesis; variable=SOC; metric=rmse_thesis; noise=0 | ratio}}×;
  MHSE strong SOC prior SOC {{label=MHSE strong SOC prior; variable=SOC; metric=rmse_thesis; noise=0 | ratio}}×, R_s
  {{label=MHSE strong SOC prior; variable=R_s; metric=rmse_thesis; noise=0 | ratio}}×. The thesis prints neither its noise nor its current, so a cell
  within a few × of the published under one of the two noise levels is consistent with this
  scenario; the full comparison is the table "Ours against published".
reproduces: [T9.2]
model:
  name: battery
  Ts: 10.0
dataset:
  simulate: battery-soc
  options:
    duration: 32400.0
    soc0: 0.9
    R_s: [0.05, 0.05073]
    R_p: [0.05, 0.04941]
    C_p: [500.0, 507.43]
    current_scale: 0.01337
noise: [0.0, 0.0003]
realisations: 5
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
estimators:
  - estimator: ekf
    label: EKF thesis
    config:
      P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4]
      Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2]
      R: [1.0e-3]
  - estimator: ekf
    label: EKF noise-matched
    match_noise: true
    config:
      P0: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e+6]
      Q: [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2]
      R: [1.0]
  # MHE: "MHSE thesis" is the published tuning (N = 20, ρ = [1e-8, 10, 1e-8, 1e-8, 1e-8]);
  # "MHSE strong SOC prior" raises ρ_SOC to 1e4 (SPEC: the published SOC RMSE needs it);
  # "MHSE EKF arrival" weights the voltage by 1/σ² (σ ≈ 1.16 mV) and updates the arrival weight
  # with the EKF covariance recursion (Q as the noise-matched EKF's). Compiled Gauss–Newton.
  # "MHSE EKF-filtered arrival" carries the prior mean through that EKF too (the arrival that
  # makes MHE the Kalman filter on a linear model, estimators/arrival.py), with the random-walk
  # variances sized to the parameter drift (its ±2σ bands cover the truth ≈ 95 % of the time,
  # tests/backend/test_mhe_uncertainty.py).
  - estimator: mhe
    label: MHSE thesis
    config: {N: 20, rho: [1.0e-8, 10.0, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
  - estimator: mhe
    label: MHSE strong SOC prior
    config: {N: 20, rho: [1.0e-8, 1.0e+4, 1.0e-8, 1.0e-8, 1.0e-8], solver: gn}
  - estimator: mhe
    label: MHSE EKF arrival
    config: {N: 20, P: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e-6], Q: [7.5e+5], solver: gn,
             arrival: ekf, arrival_Q: [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2]}
  - estimator: mhe
    label: MHSE EKF-filtered arrival
    config: {N: 20, P: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e-6], Q: [7.5e+5], solver: gn,
             arrival: ekf_filtered, arrival_Q: [1.0e-8, 1.0e-11, 1.0e-8, 1.0e-8, 1.0]}
metrics:
  variables: [U_p, SOC, R_s, R_p, C_p, U_t]
  armse_last: 100
published:
  - {estimator: ekf, label: EKF thesis, variable: U_p, metric: rmse_thesis, value: 2.9412e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: rmse_thesis, value: 1.0555e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_s, metric: rmse_thesis, value: 9.7159e-5, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_p, metric: rmse_thesis, value: 1.3664e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: C_p, metric: rmse_thesis, value: 3.7130, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: rmse_thesis, value: 1.5036e-4, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_p, metric: r2, value: 0.9015, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: SOC, metric: r2, value: 0.9993, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_s, metric: r2, value: 0.7867, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: R_p, metric: r2, value: 0.3464, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: C_p, metric: r2, value: 0.0, source: Table 9.2}
  - {estimator: ekf, label: EKF thesis, variable: U_t, metric: r2, value: 0.9994, source: Table 9.2}
  - {estimator: mhe, variable: U_p, metric: rmse_thesis, value: 1.3099e-4, source: Table 9.2}
  - {estimator: mhe, variable: SOC, metric: rmse_thesis, value: 6.8222e-6, source: Table 9.2}
  - {estimator: mhe, variable: R_s, metric: rmse_thesis, value: 4.9125e-5, source: Table 9.2}
  - {estimator: mhe, variable: R_p, metric: rmse_thesis, value: 5.4835e-5, source: Table 9.2}
  - {estimator: mhe, variable: C_p, metric: rmse_thesis, value: 1.2851, source: Table 9.2}
  - {estimator: mhe, variable: U_t, metric: rmse_thesis, value: 6.2428e-5, source: Table 9.2}
  - {estimator: mhe, variable: U_p, metric: r2, value: 0.9805, source: Table 9.2}
  - {estimator: mhe, variable: SOC, metric: r2, value: 1.0, source: Table 9.2}
  - {estimator: mhe, variable: R_s, metric: r2, value: 0.9455, source: Table 9.2}
  - {estimator: mhe, variable: R_p, metric: r2, value: 0.8947, source: Table 9.2}
  - {estimator: mhe, variable: C_p, metric: r2, value: 0.6400, source: Table 9.2}
  - {estimator: mhe, variable: U_t, metric: r2, value: 0.9999, source: Table 9.2}
quick:
  realisations: 2
  options: {duration: 7200.0}
