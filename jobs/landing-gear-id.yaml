# SPEC §5 T6 / thesis Tables 6.1–6.3: grey-box identification of the landing gear from a
# simulated drop test, batch least squares (LS) and recursive least squares (RLS, the thesis's
# "KF": P0 = 1e3 I, Θ0 = 0), noise 0, 0.1 % and 1 % of each sample (the thesis's "standard
# deviation of 1 %"; the sweep repeats the key rows with noise of 1 % of each signal's RMS).
job: landing-gear-id
title: "Landing-gear grey-box identification from a drop test (T6, Tables 6.1–6.3)"
kind: identification
reproduces: ["T6"]
description: >
  Setup: a 10.2 t gear is released {{spec=dataset.options.height}} m above the ground with
  the wheel spun at {{spec=dataset.options.spin}} rad/s (backwards, so the tyre drags the
  strut at touchdown as in a spin-up drop test) and recorded every
  {{spec=dataset.options.dt}} s for {{spec=dataset.options.duration}} s (CVODES, tolerances
  1e-10). Every measured output (z, θ, φ,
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
  after, which share no noise with the row) instead of least squares. Every number of a
  result in this report's prose is filled from results.json when the report is written
  (estune.experiments.prose).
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
# per-seed extremes of the errors as summary rows error_pct_min / error_pct_max (prose ranges)
metrics:
  ranges: [error_pct]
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
    found no setup in which it does: at 1 % noise (row LS) M1 is {{label=LS; variable=M1; metric=error_pct; noise=0.01 | mean}} %,
    M2 {{label=LS; variable=M2; metric=error_pct; noise=0.01 | mean}} % and M3 scatters with std {{label=LS; variable=M3; metric=error_pct; noise=0.01 | std}} %, against
    the thesis's {{label=LS; variable=M1; metric=error_pct; noise=0.01 | published}} %, {{label=LS; variable=M2; metric=error_pct; noise=0.01 | published}} % and
    {{label=LS; variable=M3; metric=error_pct; noise=0.01 | published}} %. Two causes, both measured below: (1) the end of the
    wheel spin-down is a step in F_b that central differences cannot follow (M2
    {{label=LS; variable=M2; metric=error_pct; noise=0 | mean}} % even without noise); (2) errors in variables: accelerations
    differenced from noisy velocities, and the noisy θ that enters both Φ and F, bias least
    squares. The issue-2 targets (|error| < 2 % for M1, M2, k, b, < 5 % for M3 at 1 % noise)
    are met only by departing from the thesis, all four changes together: z̈ from the rig's
    accelerometer, a Savitzky–Golay differentiator, instrumental variables instead of least
    squares, and sampling at 20 kHz (row LS-acc-sg-iv of the `dt` sweep: M1
    {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M1; metric=error_pct; noise=0.01 | pm}}, M2 {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.01 | pm}},
    M3 {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}}, k {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=k; metric=error_pct; noise=0.01 | pm}},
    b {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=b; metric=error_pct; noise=0.01 | pm}} %). That is a mean over
    {{spec=realisations}} realisations; single realisations of M3 range from
    {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | range}} % (the `error_pct_min`/`_max` rows of
    the sweep), so one run can miss the M3 target. The thesis gives no sampling rate, record
    length, drop height or wheel spin, so ours are choices; its noise-free errors (M2
    {{label=LS; variable=M2; metric=error_pct; noise=0 | published}} %, M3 {{label=LS; variable=M3; metric=error_pct; noise=0 | published}} %, k
    {{label=LS; variable=k; metric=error_pct; noise=0 | published}} %) are larger than ours with the departures (largest |error|
    of LS-acc-sg-iv without noise {{label=LS-acc-sg-iv; metric=error_pct; noise=0 | maxabs}} %),
    which fits the sign and factor-½ errors of its printed equations (SPEC erratum). Its errors
    barely change between 0 and 1 % noise, which suggests its noise hardly entered its
    regressor; we cannot check that without its code.
  discussion: |
    **Equations.** The regressor comes from the same Lagrangian as the simulator, so it is exact:
    with the model's own accelerations its residual is round-off (tests/backend/
    test_landing_gear.py). Derived, the z row is `M1 (z̈ + g) + (M3/2)(θ̈ sin θ + θ̇² cos θ) = F_z`
    and the θ row `M2 θ̈ + (M3/2)(z̈ + g) sin θ + k (θ − θ0) + b θ̇ = F_z L sin θ + F_b L cos θ`;
    the thesis prints −θ̈ sin θ, no ½ on M3, and −M3 g cos θ in the potential (SPEC erratum).

    **Noise-free.** Every sample with central differences (LS): M1 {{label=LS; variable=M1; metric=error_pct; noise=0 | mean}} %, k
    {{label=LS; variable=k; metric=error_pct; noise=0 | mean}} % and b {{label=LS; variable=b; metric=error_pct; noise=0 | mean}} %, but M2 {{label=LS; variable=M2; metric=error_pct; noise=0 | mean}} % and M3
    {{label=LS; variable=M3; metric=error_pct; noise=0 | mean}} %: when the tread reaches ground speed the tyre drag collapses within
    microseconds, a step of tens of kN in F_b; θ̈ jumps and decays with the time constant
    M2/b of the true parameters (about a millisecond), which central differences at 500 Hz
    cannot follow. Leaving out 10 ms around the detected step (LS-excl) gives M2
    {{label=LS-excl; variable=M2; metric=error_pct; noise=0 | mean}} %; with the accelerometer z̈ (LS-acc-excl) the largest |error| is
    {{label=LS-acc-excl; metric=error_pct; noise=0 | maxabs}} %, and with the
    Savitzky–Golay slope and IV {{label=LS-acc-sg-iv; metric=error_pct; noise=0 | maxabs}} %.

    **Noise model.** "1 % of each sample" (relative_sample, the main tables) and "1 % of each
    signal's RMS" (relative_rms, sweep tables) give the same record-average noise std; the
    first has no noise where a signal is zero. At 500 Hz they differ little (LS-acc-excl at
    1 %: M2 {{label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | pm}} % vs {{option=noise_model; value=relative_rms; fixed=; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | pm}} %,
    M3 {{label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | pm}} % vs {{option=noise_model; value=relative_rms; fixed=; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | pm}} %),
    and at 20 kHz the IV row meets the targets on average under both (relative_rms: M2
    {{option=noise_model; value=relative_rms; fixed.dt=5e-05; label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.01 | pm}}, M3
    {{option=noise_model; value=relative_rms; fixed.dt=5e-05; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %).

    **Which signal's noise matters** (`noise_channels` sweep, 1 % on one output, 500 Hz,
    LS-acc-excl): noise on θ biases M3 by {{option=noise_channels; value=theta; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | mean}} %
    (θ enters both Φ, through k (θ − θ0), and F, through F_z L sin θ); on θ̇ it biases M2 by
    {{option=noise_channels; value=thetadot; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | mean}} % and M3 by
    {{option=noise_channels; value=thetadot; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | mean}} % (the differenced θ̈);
    on F_z and z̈ it mostly scatters M3 (std {{option=noise_channels; value=Fz; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | std}} %
    and {{option=noise_channels; value=zddot; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | std}} %); F_b noise leaves M3 at
    {{option=noise_channels; value=Fb; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | pm}} %. IV removes the M3 biases (θ:
    {{option=noise_channels; value=theta; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %, θ̇:
    {{option=noise_channels; value=thetadot; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %) but not the F_z scatter
    ({{option=noise_channels; value=Fz; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %), which is plain equation error
    and falls only with more samples.

    **Differentiator and sampling rate** (`dt` sweep). Central differences need a slow rate
    (their truncation error) and a fast one (their noise gain, σ_q̇/(√2 Δt)): with them no rate
    works at 1 % noise (LS-acc-excl M2: {{option=dt; value=5e-05; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | mean}} % at
    20 kHz, {{option=dt; value=0.001; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | mean}} % at 1 kHz,
    {{option=dt; value=0.002; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | mean}} % at 500 Hz,
    {{option=dt; value=0.005; label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.01 | pm}} % at 200 Hz with M3
    {{option=dt; value=0.005; label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | pm}} %). A Savitzky–Golay slope over a fixed 10 ms
    window has a noise gain that falls as the rate rises, and without noise its largest
    |error| (LS-acc-sg, 500 Hz) is {{label=LS-acc-sg; metric=error_pct; noise=0 | maxabs}} %.
    With least squares it still leaves the θ-noise bias (LS-acc-sg at 20 kHz: M2
    {{option=dt; value=5e-05; label=LS-acc-sg; variable=M2; metric=error_pct; noise=0.01 | pm}} %, M3 {{option=dt; value=5e-05; label=LS-acc-sg; variable=M3; metric=error_pct; noise=0.01 | pm}} %);
    with IV (LS-acc-sg-iv) M2 is {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.01 | pm}} % and M3
    {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} % at 20 kHz,
    {{option=dt; value=0.0001; label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.01 | pm}} % and
    {{option=dt; value=0.0001; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} % at 10 kHz, and at 500 Hz (main table)
    {{label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.01 | pm}} % and {{label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %: too few
    samples for the weakly excited M2 and M3.

    **0.1 % noise.** At 500 Hz compare LS-acc-excl (M2 {{label=LS-acc-excl; variable=M2; metric=error_pct; noise=0.001 | pm}} %,
    M3 {{label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.001 | pm}} %), RLS-acc-excl (M2
    {{label=RLS-acc-excl; variable=M2; metric=error_pct; noise=0.001 | pm}} %, M3 {{label=RLS-acc-excl; variable=M3; metric=error_pct; noise=0.001 | pm}} %) and
    LS-acc-sg-iv (M2 {{label=LS-acc-sg-iv; variable=M2; metric=error_pct; noise=0.001 | pm}} %, M3
    {{label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.001 | pm}} %) with the targets; the plain LS/RLS rows keep the
    spin-down step (LS M2 {{label=LS; variable=M2; metric=error_pct; noise=0.001 | mean}} %).

    **LS vs RLS.** RLS from Θ0 = 0 with P0 = 1e3 I is exactly least squares plus the prior
    ‖Θ‖²/1e3 (tested), and the prior's pull on the large M1 and k is absorbed by the weakly
    excited M3: at 1 % noise M3 is {{label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | mean}} % with LS-acc-excl and
    {{label=RLS-acc-excl; variable=M3; metric=error_pct; noise=0.01 | mean}} % with RLS-acc-excl (M1 {{label=LS-acc-excl; variable=M1; metric=error_pct; noise=0.01 | mean}} against
    {{label=RLS-acc-excl; variable=M1; metric=error_pct; noise=0.01 | mean}} %). With P0 = 1e9 (RLS-acc-excl-P0=1e9) RLS matches LS to
    round-off (M3 {{label=RLS-acc-excl-P0=1e9; variable=M3; metric=error_pct; noise=0.01 | mean}} %). Instrumental variables are
    implemented for batch LS only (no recursive IV).
