# SPEC §5 T6 / thesis Tables 6.1–6.3: grey-box identification of the landing gear from a
# simulated drop test, batch least squares (LS) and recursive least squares (RLS, the thesis's
# "KF": P0 = 1e3 I, Θ0 = 0), noise 0, 0.1 % and 1 % of each signal's RMS.
job: landing-gear-id
title: "Landing-gear grey-box identification from a drop test (T6, Tables 6.1–6.3)"
kind: identification
reproduces: ["T6"]
description: >
  A 10.2 t gear is released 0.3 m above the ground with the wheel spun backwards at 60 rad/s
  (tread 24 m/s, so the tyre drags the strut at touchdown as in a spin-up drop test) and
  recorded at 500 Hz for 1.5 s (CVODES, tolerances 1e-10). Θ = [M1, M2, M3, k, b] is
  identified from the z and θ equations derived from the Lagrangian, with central-difference
  accelerations. "LS"/"RLS" use every sample and only central differences (the thesis's
  method as SPEC §1.6 states it). "-excl" variants leave out the samples within 10 ms of a
  step in a measured ground force (the end of the wheel spin-down, where central differences
  are wrong); "-acc-excl" also take z̈ from the sprung-mass accelerometer the rig carries
  (thesis §6.2) instead of differentiating ż.
model:
  name: landing_gear
dataset:
  simulate: landing-gear-drop
  options: {height: 0.3, spin: -60.0, duration: 1.5, dt: 0.002}
noise: [0.0, 0.001, 0.01]
realisations: 5
estimators:
  - {estimator: ls, label: LS}
  - {estimator: rls, label: RLS}
  - estimator: ls
    label: LS-excl
    config: {regressor: {exclude_force_steps_s: 0.01}}
  - estimator: ls
    label: LS-acc-excl
    config: {regressor: {acceleration: accelerometer, exclude_force_steps_s: 0.01}}
  - estimator: rls
    label: RLS-acc-excl
    config: {regressor: {acceleration: accelerometer, exclude_force_steps_s: 0.01}}
  # the same with a vague prior: P0 = 1e3 pulls Θ towards Θ0 = 0, which the weakly excited M3
  # absorbs; with P0 = 1e9 RLS is batch LS to round-off
  - estimator: rls
    label: RLS-acc-excl-P0=1e9
    config: {P0: 1.0e9, regressor: {acceleration: accelerometer, exclude_force_steps_s: 0.01}}
# Thesis Tables 6.1–6.3, LS columns (the KF columns agree to ±0.0005 %); error in %.
published:
  - {estimator: ls, variable: M1, metric: error_pct, noise: 0.0, value: 0.0002, source: "Table 6.1"}
  - {estimator: ls, variable: M2, metric: error_pct, noise: 0.0, value: -1.0925, source: "Table 6.1"}
  - {estimator: ls, variable: M3, metric: error_pct, noise: 0.0, value: 1.2300, source: "Table 6.1"}
  - {estimator: ls, variable: k, metric: error_pct, noise: 0.0, value: -0.7981, source: "Table 6.1"}
  - {estimator: ls, variable: b, metric: error_pct, noise: 0.0, value: -0.2157, source: "Table 6.1"}
  - {estimator: ls, variable: M1, metric: error_pct, noise: 0.001, value: 0.0002, source: "Table 6.2"}
  - {estimator: ls, variable: M2, metric: error_pct, noise: 0.001, value: -1.0841, source: "Table 6.2"}
  - {estimator: ls, variable: M3, metric: error_pct, noise: 0.001, value: 1.2786, source: "Table 6.2"}
  - {estimator: ls, variable: k, metric: error_pct, noise: 0.001, value: -0.8001, source: "Table 6.2"}
  - {estimator: ls, variable: b, metric: error_pct, noise: 0.001, value: -0.2164, source: "Table 6.2"}
  - {estimator: ls, variable: M1, metric: error_pct, noise: 0.01, value: 0.0008, source: "Table 6.3"}
  - {estimator: ls, variable: M2, metric: error_pct, noise: 0.01, value: -1.0478, source: "Table 6.3"}
  - {estimator: ls, variable: M3, metric: error_pct, noise: 0.01, value: 4.3121, source: "Table 6.3"}
  - {estimator: ls, variable: k, metric: error_pct, noise: 0.01, value: -0.9560, source: "Table 6.3"}
  - {estimator: ls, variable: b, metric: error_pct, noise: 0.01, value: -0.2810, source: "Table 6.3"}
  - {estimator: rls, variable: M1, metric: error_pct, noise: 0.0, value: 0.0005, source: "Table 6.1 (KF)"}
  - {estimator: rls, variable: M2, metric: error_pct, noise: 0.0, value: -1.0924, source: "Table 6.1 (KF)"}
  - {estimator: rls, variable: M3, metric: error_pct, noise: 0.0, value: 1.2304, source: "Table 6.1 (KF)"}
  - {estimator: rls, variable: k, metric: error_pct, noise: 0.0, value: -0.7982, source: "Table 6.1 (KF)"}
  - {estimator: rls, variable: b, metric: error_pct, noise: 0.0, value: -0.2157, source: "Table 6.1 (KF)"}
  - {estimator: rls, variable: M1, metric: error_pct, noise: 0.001, value: 0.0005, source: "Table 6.2 (KF)"}
  - {estimator: rls, variable: M2, metric: error_pct, noise: 0.001, value: -1.0841, source: "Table 6.2 (KF)"}
  - {estimator: rls, variable: M3, metric: error_pct, noise: 0.001, value: 1.2790, source: "Table 6.2 (KF)"}
  - {estimator: rls, variable: k, metric: error_pct, noise: 0.001, value: -0.8001, source: "Table 6.2 (KF)"}
  - {estimator: rls, variable: b, metric: error_pct, noise: 0.001, value: -0.2164, source: "Table 6.2 (KF)"}
  - {estimator: rls, variable: M1, metric: error_pct, noise: 0.01, value: 0.0011, source: "Table 6.3 (KF)"}
  - {estimator: rls, variable: M2, metric: error_pct, noise: 0.01, value: -1.0478, source: "Table 6.3 (KF)"}
  - {estimator: rls, variable: M3, metric: error_pct, noise: 0.01, value: 4.3125, source: "Table 6.3 (KF)"}
  - {estimator: rls, variable: k, metric: error_pct, noise: 0.01, value: -0.9560, source: "Table 6.3 (KF)"}
  - {estimator: rls, variable: b, metric: error_pct, noise: 0.01, value: -0.2810, source: "Table 6.3 (KF)"}
quick:
  realisations: 1
  noise: [0.0, 0.01]
options:
  # the sampling-rate trade-off behind dt = 2 ms: the same realisations at other rates
  sweep:
    option: dt
    values: [0.0005, 0.001, 0.002, 0.005]
    labels: [LS, LS-acc-excl]
  published_ranges:
    M1: "0.0002 to 0.0011 % (≤ 0.001 %)"
    M2: "−1.09 to −1.05 % (≈ −1.1 %)"
    M3: "+1.23 to +4.31 %"
    k: "−0.80 to −0.96 %"
    b: "−0.22 to −0.28 %"
  discussion: |
    **Equations.** The regressor comes from the same Lagrangian as the simulator, so it is exact:
    with the model's own accelerations its residual is round-off (tests/backend/
    test_landing_gear.py). Derived, the z row is `M1 (z̈ + g) + (M3/2)(θ̈ sin θ + θ̇² cos θ) = F_z`
    and the θ row `M2 θ̈ + (M3/2)(z̈ + g) sin θ + k (θ − θ0) + b θ̇ = F_z L sin θ + F_b L cos θ`;
    the thesis prints −θ̈ sin θ, no ½ on M3, and −M3 g cos θ in the potential (SPEC erratum).

    **Noise-free.** Every sample with central differences (LS, RLS): M1, k and b are within
    0.13 %, but M2 is +24 % and M3 +10 %. The cause is the end of the wheel spin-down: when the
    tread reaches ground speed the tyre drag collapses within microseconds, a step of tens of kN
    in F_b; θ̈ jumps and then decays with M2/b = 1.4 ms, which central differences at 500 Hz
    cannot follow, and those few samples hold most of the θ̈ information. Leaving out 10 ms
    around the detected step (LS-excl) gives M2 0.008 %, and adding the accelerometer z̈
    (LS-acc-excl) every error is below 0.02 %. So with a consistent regressor the noise-free
    errors are only those of the central differences; the thesis's −1.1 % (M2), +1.2 % (M3) and
    −0.8 % (k) at zero noise are larger than ours, which fits its sign/factor errors in the
    printed equations (we cannot check its code or its sampling rate).

    **With noise** the errors are errors-in-variables: the accelerations in Φ are differences of
    noisy velocities, with noise std σ_q̇ / (√2 Δt), and least squares shrinks the coefficients of
    noisy columns towards zero. At 1 % noise the differentiated ż has about 3 m/s² of noise
    against an RMS of 11 m/s² for z̈ + g, so M1 comes out 7 % low; with the rig's accelerometer
    z̈ (also 1 % noise) M1 is within 0.01 %, the thesis's level, which suggests the thesis's
    accelerations were not this noisy. M2 is the hard one: the strut is overdamped
    (ζ = b / (2 √(k M2)) ≈ 6), so outside the impact θ̈ is a few rad/s², about the size of the
    differentiated θ̇ noise (≈ 1.9 rad/s² at 1 %, 500 Hz); M2 comes out about 19 % low with a
    7 % spread. M3 contributes under 1 % of either equation's forces and scatters by ±12 %.
    With the accelerometer z̈, k and b stay within 0.1 % on average at every noise level
    (spread ≤ 0.14 %); with a differentiated ż their spread at 1 % is about ±1.2 %. Sampling faster lowers the central-difference
    error but raises the differentiated noise, and sampling slower does the opposite; 500 Hz is
    the compromise we chose (sweep table: with LS-acc-excl at 1 % noise M2 is −37 % at
    1 kHz and −4 ± 14 % at 200 Hz, where M3 scatters by ±50 %). We do not reproduce the
    thesis's M2 ≈ −1.05 % and M3 4.3 % at 1 % noise under SPEC's noise model (1 % of every
    signal's RMS, accelerations differentiated).

    **LS vs RLS.** RLS from Θ0 = 0 with P0 = 1e3 I is exactly least squares plus the prior
    ‖Θ‖²/1e3 (tested), and the prior's pull on the large M1 and k is absorbed by the weakly
    excited M3: M1, M2, k and b agree with LS to 0.13 % or better, while M3 differs by up to
    3.5 %. With P0 = 1e9 (RLS-acc-excl-P0=1e9) RLS matches LS to round-off.

    **Issue-2 targets** (|error| < 2 % for M1, M2, k, b and < 5 % for M3): met at 0 and 0.1 %
    noise by LS-acc-excl and both RLS-acc-excl variants; at 1 % noise met for M1, k and b, not
    for M2 (−19 %) or M3 (±12 %). The plain thesis-style LS/RLS misses M2 at every noise level
    because of the spin-down step.
