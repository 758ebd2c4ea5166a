# SPEC §5 T6 / thesis Tables 6.1–6.3: grey-box identification of the landing gear from a
# simulated drop test, batch least squares (LS) and recursive least squares (RLS, the thesis's
# "KF": P0 = 1e3 I, Θ0 = 0), noise 0, 0.1 % and 1 % of each sample (the thesis's "standard
# deviation of 1 %"; the sweep repeats the key rows with noise of 1 % of each signal's RMS).
job: landing-gear-id
title: "Landing-gear grey-box identification from a drop test (T6, Tables 6.1–6.3)"
kind: identification
reproduces: ["T6"]
description: >
  Setup: a 10.2 t gear is released 0.3 m above the ground with the wheel spun backwards at
  60 rad/s (tread 24 m/s, so the tyre drags the strut at touchdown as in a spin-up drop test)
  and recorded at 500 Hz for 1.5 s (CVODES, tolerances 1e-10). Every measured output (z, θ, φ,
  ż, θ̇, φ̇, the accelerometer z̈, F_z, F_b) gets Gaussian noise of 0, 0.1 % or 1 % of each
  sample (noise_model relative_sample). Θ = [M1, M2, M3, k, b] is identified from the z and θ
  equations derived from the Lagrangian. Rows: "LS"/"RLS" use every sample and
  central-difference accelerations of the noisy velocities (the thesis's method, Eq. 6-1, as
  SPEC §1.6 states it); "-excl" leave out the samples within 10 ms of a step in a measured
  ground force (the end of the wheel spin-down, where differences are wrong); "-acc" take z̈
  from the sprung-mass accelerometer, which the thesis lists among the drop test's
  measurements (§6.2), instead of differentiating ż; "-sg" differentiate θ̇ with a
  Savitzky–Golay slope (cubic over 10 ms) instead of central differences; "-iv" solve the
  instrumental-variable equations (instruments: the regressor rows 2h + 1 samples before and
  after, which share no noise with the row) instead of least squares.
model:
  name: landing_gear
dataset:
  simulate: landing-gear-drop
  options: {height: 0.3, spin: -60.0, duration: 1.5, dt: 0.002, noise_model: relative_sample}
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
  - estimator: ls
    label: LS-acc-sg
    config:
      regressor: {acceleration: accelerometer, exclude_force_steps_s: 0.01,
                  differentiator: savitzky_golay, savgol_window_s: 0.01}
  - estimator: ls
    label: LS-acc-sg-iv
    config:
      instrument: lagged_regressor
      regressor: {acceleration: accelerometer, exclude_force_steps_s: 0.01,
                  differentiator: savitzky_golay, savgol_window_s: 0.01}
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
  sweep:
    # the sampling-rate trade-off: the same seeds at other rates (20 kHz: the IV rows meet
    # the issue-2 targets on average)
    - option: dt
      values: [0.00005, 0.0001, 0.0005, 0.001, 0.002, 0.005]
      labels: [LS, LS-acc-excl, LS-acc-sg, LS-acc-sg-iv]
    # the other reading of "1 % noise": additive, 1 % of each signal's RMS
    - option: noise_model
      values: [relative_rms]
      labels: [LS, RLS, LS-acc-excl, LS-acc-sg, LS-acc-sg-iv]
    # which signal's noise spoils which parameter: 1 % on one output at a time
    - option: noise_channels
      values: [[theta], [thetadot], [zddot], [Fz], [Fb]]
      labels: [LS-acc-excl, LS-acc-sg-iv]
    # both readings at 20 kHz, where the IV rows meet the targets
    - option: noise_model
      values: [relative_rms, relative_sample]
      fixed: {dt: 0.00005}
      labels: [LS-acc-sg, LS-acc-sg-iv]
  published_ranges:
    M1: "0.0002 to 0.0011 % (≤ 0.001 %)"
    M2: "−1.09 to −1.05 % (≈ −1.1 %)"
    M3: "+1.23 to +4.31 %"
    k: "−0.80 to −0.96 %"
    b: "−0.22 to −0.28 %"
  differences: |
    The thesis's method as it describes it (rows LS and RLS: least squares on every sample,
    central-difference accelerations, noise "with a standard deviation of 1 %", read here as
    1 % of each sample) does **not** reproduce Table 6.3 on our simulated drop test, and we
    found no setup in which it does: at 1 % noise M1 is −7.5 %, M2 +20 % and M3 scatters by
    ± 900 %, against the thesis's 0.0008 %, −1.05 % and +4.3 %. Two causes, both
    measured below: (1) the end of the wheel spin-down is a step in F_b that central
    differences cannot follow (M2 +24 % even without noise); (2) errors in variables:
    accelerations differenced from noisy velocities, and the noisy θ that enters both Φ and
    F, bias least squares. The issue-2 targets (|error| < 2 % for M1, M2, k, b, < 5 % for M3
    at 1 % noise) are met only by departing from the thesis, all four changes together: z̈
    from the rig's accelerometer, a Savitzky–Golay differentiator, instrumental variables
    instead of least squares, and sampling at 20 kHz (row LS-acc-sg-iv of the `dt` sweep:
    M1 −0.004 ± 0.01, M2 −0.45 ± 1.5, M3 −3.5 ± 5.2, k 0.008 ± 0.03, b 0.002 ± 0.05 %).
    That is a mean over 5 realisations; single realisations of M3 range from −8.3 to +5.2 %
    (seeds 0–4), so one run can miss the M3 target. The thesis gives no sampling rate, record
    length, drop height or wheel spin, so ours are choices; its noise-free errors (M2 −1.1 %,
    M3 +1.2 %, k −0.8 %) are larger than ours (≤ 2e-5 % with the departures), which fits
    the sign and factor-½ errors of its printed equations (SPEC erratum). Its errors barely
    change between 0 and 1 % noise, which suggests its noise hardly entered its regressor;
    we cannot check that without its code.
  discussion: |
    **Equations.** The regressor comes from the same Lagrangian as the simulator, so it is exact:
    with the model's own accelerations its residual is round-off (tests/backend/
    test_landing_gear.py). Derived, the z row is `M1 (z̈ + g) + (M3/2)(θ̈ sin θ + θ̇² cos θ) = F_z`
    and the θ row `M2 θ̈ + (M3/2)(z̈ + g) sin θ + k (θ − θ0) + b θ̇ = F_z L sin θ + F_b L cos θ`;
    the thesis prints −θ̈ sin θ, no ½ on M3, and −M3 g cos θ in the potential (SPEC erratum).

    **Noise-free.** Every sample with central differences (LS, RLS): M1, k and b are within
    0.13 %, but M2 is +24 % and M3 +10 %: when the tread reaches ground speed the tyre drag
    collapses within microseconds, a step of tens of kN in F_b; θ̈ jumps and decays with
    M2/b = 1.4 ms, which central differences at 500 Hz cannot follow. Leaving out 10 ms around
    the detected step (LS-excl) gives M2 0.008 %; with the accelerometer z̈ (LS-acc-excl) all
    errors are below 0.02 %, and with the Savitzky–Golay slope and IV below 2e-5 %.

    **Noise model.** "1 % of each sample" (relative_sample, the main tables) and "1 % of each
    signal's RMS" (relative_rms, sweep tables) give the same record-average noise std; the
    first has no noise where a signal is zero. At 500 Hz they differ little (LS-acc-excl at
    1 %: M2 −23 ± 9 % vs −19 ± 7 %, M3 −14 ± 30 % vs 0 ± 12 %), and at 20 kHz the IV row
    meets the targets on average under both (relative_rms: M2 −0.11 ± 0.53, M3 −1.6 ± 3.5 %).

    **Which signal's noise matters** (`noise_channels` sweep, 1 % on one output, 500 Hz,
    LS-acc-excl): noise on θ biases M3 by +24 % (θ enters both Φ, through k (θ − θ0), and F,
    through F_z L sin θ); on θ̇ it biases M2 by −15 % and M3 by −9 % (the differenced θ̈); on
    F_z and z̈ it only scatters M3 (± 35 % and ± 26 %); F_b noise does nothing. IV removes the
    M3 biases (θ: −0.3 ± 0.5 %, θ̇: −1.2 ± 1.7 %) but not the F_z scatter, which is plain
    equation error and falls only with more samples.

    **Differentiator and sampling rate** (`dt` sweep). Central differences need a slow rate
    (their truncation error) and a fast one (their noise gain, σ_q̇/(√2 Δt)): with them no rate
    works at 1 % noise (LS-acc-excl M2: −99 % at 20 kHz, −36 % at 1 kHz, −23 % at 500 Hz,
    −6 ± 28 % at 200 Hz with M3 +71 ± 119 %). A Savitzky–Golay slope over a fixed 10 ms window
    has a noise gain that falls as the rate rises, and is exact to 0.003 % without noise. With
    least squares it still leaves the θ-noise bias (LS-acc-sg at 20 kHz: M2 −1.9 ± 1.2 %, M3
    +24 ± 5 %); with IV (LS-acc-sg-iv) M2 is −0.45 ± 1.5 % and M3 −3.5 ± 5.2 % at 20 kHz,
    −0.04 ± 2.6 % and −3.6 ± 9.8 % at 10 kHz, and at 500 Hz (main table) −11 ± 14 % and
    −16 ± 31 %: too few samples for the weakly excited M2 and M3.

    **0.1 % noise.** At 500 Hz LS-acc-excl, RLS-acc-excl and LS-acc-sg-iv meet the targets
    on average (e.g. LS-acc-excl M2 −1.09 ± 0.82 %, M3 −1.8 ± 1.9 %); the plain LS/RLS rows do not (M2
    +24 %, the spin-down step).

    **LS vs RLS.** RLS from Θ0 = 0 with P0 = 1e3 I is exactly least squares plus the prior
    ‖Θ‖²/1e3 (tested), and the prior's pull on the large M1 and k is absorbed by the weakly
    excited M3: M1, M2, k and b agree with LS to 0.13 % or better, while M3 differs by up to
    3.5 %. With P0 = 1e9 (RLS-acc-excl-P0=1e9) RLS matches LS to round-off. Instrumental
    variables are implemented for batch LS only (no recursive IV).
