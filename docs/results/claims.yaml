# The thesis's qualitative claims and whether the reproductions show them (issue 18 #6).
# Rendered at the top of docs/results/README.md by `estune.experiments.reproduce` (write_index);
# every number is a placeholder filled from docs/results/<job>/results.json
# (estune.experiments.prose: {{filters | field}}, {{order: labels=...; ...}}).
- claim: Batch LS and the recursive (KF) estimator give the same parameters
  source: "§6, Tables 6.1–6.3"
  job: landing-gear-id
  thesis: >-
    Yes at the thesis's P0 = 1e3 I except M3: at 1 % noise M3
    {{label=LS-acc-excl; variable=M3; metric=error_pct; noise=0.01}} % (LS-acc-excl) vs
    {{label=RLS-acc-excl; variable=M3; metric=error_pct; noise=0.01}} % (RLS-acc-excl).
  ours: >-
    Yes with P0 = 1e9: RLS-acc-excl-P0=1e9 M3
    {{label=RLS-acc-excl-P0=1e9; variable=M3; metric=error_pct; noise=0.01}} %.
  reason: The prior ‖Θ‖²/P0 of RLS from Θ0 = 0 is absorbed by the weakly excited M3 (report, "LS vs RLS").
- claim: The identified parameters stay accurate at 1 % noise (M2 ≈ −1.1 %, M3 ≤ 4.3 %)
  source: "§6, Table 6.3"
  job: landing-gear-id
  thesis: >-
    No: row LS at 1 % noise M2 {{label=LS; variable=M2; metric=error_pct; noise=0.01}} %,
    M3 {{label=LS; variable=M3; metric=error_pct; noise=0.01 | pm}} %.
  ours: >-
    On average, only with accelerometer, Savitzky–Golay, IV and 20 kHz: M3
    {{option=dt; value=5e-05; label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01 | pm}} %.
  reason: >-
    The spin-down step in F_b and errors in variables (noisy θ in Φ and F; differenced noisy
    velocities): noise-free LS M2 {{label=LS; variable=M2; metric=error_pct; noise=0}} %.
- claim: MHSE estimates slip best; the UKF beats the EKF, whose slip RMSE fails (1.10)
  source: "§7, Tables 7.1–7.2"
  job: quarter-car-slip
  thesis: >-
    MHSE best, yes: slip RMSE MHSE {{label=MHSE; variable=slip; metric=rmse_thesis}},
    EKF {{label=EKF; variable=slip; metric=rmse_thesis}}, UKF
    {{label=UKF; variable=slip; metric=rmse_thesis}}; EKF failure and UKF > EKF: no.
  ours: >-
    Same tunings (the thesis prints no covariances for this chapter); with the covariance
    patterns it prints elsewhere the failure is the UKF's: every covariance the identity, slip
    RMSE UKF {{label=UKF P=Q=R=I; variable=slip; metric=rmse_thesis}} vs EKF
    {{label=EKF P=Q=R=I; variable=slip; metric=rmse_thesis}}.
  reason: >-
    Measured along the run (‖F(x) − F(x̂) − J δ‖ / ‖F(x) − F(x̂)‖, ω): over the ARMSE window the
    transition is linear across the errors to {{label=EKF; variable=omega;
    metric=linearisation_error_tail}}, so EKF and UKF tie ({{label=EKF; variable=slip;
    metric=armse_thesis}} vs {{label=UKF; variable=slip; metric=armse_thesis}}); a UKF with a
    posterior σ_v of {{label=UKF P=Q=R=I; variable=v; metric=posterior_std}} m/s spreads its sigma
    points to the low speeds where λ = ωr/v − 1 is singular (linearisation error
    {{label=UKF P=Q=R=I; variable=omega; metric=linearisation_error}}). The EKF fails only with one
    RK4 step per sample and identity covariances, and the UKF with it (quarter-car-slip-coarse);
    absolute noise changes nothing (quarter-car-slip-abs-noise). Table 7.2's UKF cells need one
    tuning kept at every noise level: with chapter 8's UKF magnitudes fixed, the median
    realisation meets them at noise 0.001 to 0.05, but EKF and UKF then share one gain and tie,
    and both diverge in some realisations (quarter-car-slip-armse).
- claim: Noise-free the EKF has the best μp; with speed noise MHSE is best
  source: "§8.4.1, Table 8.3"
  job: ev-friction-sim
  thesis: >-
    Noise-free μp ARMSE {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1 P=Q=I;
    variable=mu_p; metric=armse_thesis; noise=0}}; at noise 0.01
    {{order: labels=EKF thesis, UKF thesis, MHSE §8.4.1 P=I Q=eq8-11; variable=mu_p;
    metric=armse_thesis; noise=0.01}}.
  ours: >-
    Noise-matched, at noise 0.01: {{order: labels=EKF noise-matched, UKF noise-matched,
    MHSE wheel-weighted EKF arrival; variable=mu_p; metric=armse_thesis; noise=0.01}}.
  reason: >-
    Reproduced under the thesis's tunings (noise-free EKF and MHSE both at round-off). The UKF's
    noise-free error is a deterministic offset that grows with the filter's covariance level (the
    unscented transform's second-order mean term; the sigma-point set does not matter: Merwe
    {{label=UKF thesis Merwe α=0.1; variable=mu_p; metric=armse_thesis; noise=0}}); the printed
    Q and R scaled together to the published size give
    {{label=UKF thesis Q,R ×400; variable=mu_p; metric=armse_thesis; noise=0}} (report, "Why the
    UKF").
- claim: MHSE follows the start and the friction change fastest, the UKF slowest (Fig. 8.4)
  source: "§8.4.1, Fig. 8.4"
  job: ev-friction-sim
  thesis: >-
    Lag after the change, noise-free: {{order: labels=EKF thesis, UKF thesis,
    MHSE §8.4.1 P=Q=I, MHSE thesis weights; variable=mu_p; metric=step_lag_s; noise=0}} s.
  ours: >-
    {{order: labels=EKF noise-matched, UKF noise-matched, MHSE wheel-weighted EKF arrival;
    variable=mu_p; metric=step_lag_s; noise=0}} s.
  reason: >-
    After the change MHSE (P = Q = I) is fastest, as claimed, but the UKF with the printed
    tuning ties with the EKF instead of being slowest; with the covariances that give Table 8.3's
    UKF size it is the slowest (printed Q and R scaled together
    {{label=UKF thesis Q,R ×400; variable=mu_p; metric=step_lag_s; noise=0}} s, no random walk
    on μp {{label=UKF thesis Q_μ=0; variable=mu_p; metric=step_lag_s; noise=0}} s); at the start {{order: labels=EKF thesis, UKF thesis,
    MHSE §8.4.1 P=Q=I; variable=mu_p; metric=converge_90_s; noise=0}} s (time to 10 % of the
    initial error). The F8.6 arrival weight P = 100 on μp (row MHSE thesis weights) makes MHSE the
    slowest. The figure's curves are not in the text we have.
- claim: MHSE is superior to the EKF in every state and parameter of the battery
  source: "§9.4.1, Table 9.2"
  job: battery-soc-sim-thesis-truth
  thesis: >-
    Under the thesis-consistent truth, noise-free: C_p mean |e| EKF
    {{label=EKF thesis; variable=C_p; metric=rmse_thesis; noise=0}}, MHSE
    {{label=MHSE thesis; variable=C_p; metric=rmse_thesis; noise=0}}; R_s EKF
    {{label=EKF thesis; variable=R_s; metric=rmse_thesis; noise=0}}, MHSE
    {{label=MHSE thesis; variable=R_s; metric=rmse_thesis; noise=0}}.
  ours: >-
    Kalman-consistent MHE vs noise-matched EKF at noise 3e-4: C_p
    {{label=MHSE EKF-filtered arrival; variable=C_p; metric=rmse_thesis; noise=0.0003}} vs
    {{label=EKF noise-matched; variable=C_p; metric=rmse_thesis; noise=0.0003}}; SOC
    {{label=MHSE EKF-filtered arrival; variable=SOC; metric=rmse_thesis; noise=0.0003}} vs
    {{label=EKF noise-matched; variable=SOC; metric=rmse_thesis; noise=0.0003}}.
  reason: >-
    With ρ = 1e-8 on the parameters the thesis MHSE refits them in every window; the
    thesis-consistent record carries little parameter information (report of the job).
- claim: MHSE has the best ARMSE over random initial estimates (robustness)
  source: "§9.4.1, Table 9.3"
  job: battery-soc-sim-armse
  thesis: >-
    Noise-free SOC ARMSE EKF thesis {{label=EKF thesis; variable=SOC; metric=armse_thesis; noise=0}},
    MHSE thesis {{label=MHSE thesis; variable=SOC; metric=armse_thesis; noise=0}}.
  ours: >-
    MHSE EKF-filtered arrival {{label=MHSE EKF-filtered arrival; variable=SOC;
    metric=armse_thesis; noise=0}}; the strong SOC prior is worst
    ({{label=MHSE strong SOC prior; variable=SOC; metric=armse_thesis; noise=0}}).
  reason: A strong SOC arrival weight holds a wrong initial SOC (report of the job).
- claim: The augmented battery model is observable only over long windows (rank 1 for N = 1, rank 5 for N = 20 over most of the run)
  source: "§9, observability (O9)"
  job: battery-observability
  thesis: >-
    Yes: median rank {{label=L = 1; metric=rank_median}} for a one-sample window (L = 1),
    {{label=L = 21; metric=rank_median}} for L = 21 (N = 20), full rank in
    {{label=L = 21; metric=full_rank_fraction | mean*100}} % of the windows.
  ours: "No tuning involved: a property of the model along the simulated record."
  reason: >-
    Counting: with N = 1 as two samples (L = 2) our rank is {{label=L = 2; metric=rank_median}},
    the thesis's rank 1 is our L = 1. Rank stays at {{label=L = 21; metric=rank_min}} in
    constant-current stretches (report, deficient segments).
- claim: NNMHE with 10 neurons emulates the MHE (R² 0.98466 against it) at a fraction of its time
  source: "§9.4.2, Table 9.4"
  job: battery-nnmhe-rw
  thesis: >-
    Yes on RW26: 10 neurons R² {{label=NNMHE 10 neurons; metric=r2_val}} (published
    {{label=NNMHE 10 neurons; metric=r2_val | published}}), RMSE
    {{label=NNMHE 10 neurons; metric=rmse_val}} (published
    {{label=NNMHE 10 neurons; metric=rmse_val | published}}); batched
    {{label=NNMHE 10 neurons; metric=time_batched_s}} s/sample against the MHE teacher's
    {{label=MHSE; metric=time_per_sample_s}} s.
  ours: >-
    In closed loop (its own estimates as priors) R²
    {{label=NNMHE 10 neurons; metric=r2_val_closed_loop}} at
    {{label=NNMHE 10 neurons; metric=time_closed_loop_s}} s/sample.
  reason: >-
    Widths order differently (RMSE val {{order: labels=NNMHE 10 neurons, NNMHE 20 neurons,
    NNMHE 30 neurons, NNMHE 40 neurons, NNMHE 50 neurons; metric=rmse_val}}): our cell and
    teacher are not the thesis's (report, "Published RMSE against R²").
- claim: NMPC and HMPC track alike, slip stays in the stable branch (λmax = 0.1481), HMPC computes within the 0.01 s sample and NMPC does not
  source: "§10, Figs. 10.5–10.9"
  job: hmpc-quarter-car
  thesis: >-
    Yes: v tracking RMSE NMPC
    {{label=NMPC (ipopt); variable=v; metric=tracking_rmse}}, HMPC
    {{label=HMPC; variable=v; metric=tracking_rmse}} m/s; slip {{label=HMPC; metric=slip_min}}
    to {{label=HMPC; metric=slip_max}} (HMPC); compute/step p50 NMPC
    {{label=NMPC (ipopt); variable=p50; metric=compute_s}} s (over the sample in
    {{label=NMPC (ipopt); metric=steps_over_sample_time | mean*100}} % of steps), HMPC
    {{label=HMPC; variable=p50; metric=compute_s}} s ({{label=HMPC; metric=steps_over_sample_time
    | mean*100}} %).
  ours: "The job's controllers only (report of the job)."
  reason: >-
    Our NMPC's median step ({{label=NMPC (ipopt); variable=p50; metric=compute_s}} s) is of the
    order of the sample, so its share over the sample follows the machine's load (wall clock on the shared
    machine; CPU p50 {{label=NMPC (ipopt); variable=p50; metric=compute_cpu_s}} s); the HMPC stays
    far below. The PID-only HMPC leaves the stable branch
    (slip {{label=HMPC, PID only; metric=slip_min}}).
- claim: The hierarchical controller follows the double lane change with a small path error; the NMPC layer costs far more than the PID but runs every 50 plant samples
  source: "§10, Figs. 10.10–10.14"
  job: hmpc-double-lane-change
  thesis: >-
    Yes: path error RMS {{label=HMPC; metric=path_error_rms_m}} m, max
    {{label=HMPC; metric=path_error_max_m}} m, smallest cone-lane margin
    {{label=HMPC; variable=min_margin_m; metric=lane_margin_m}} m; MPC solve / low-level step
    (p50) {{label=HMPC; metric=mpc_over_low_level_p50}}, the MPC every
    {{label=HMPC; metric=mpc_every_samples}} samples.
  ours: "The job's controller only (report of the job)."
  reason: "Reproduced."
