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
  ours: "Same tunings (the thesis prints no covariances for this chapter)."
  reason: >-
    Not yet measured (issue 18 #2 left open): our EKF and UKF tie in ARMSE
    ({{label=EKF; variable=slip; metric=armse_thesis}} vs
    {{label=UKF; variable=slip; metric=armse_thesis}}).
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
    distance from Table 8.3 is not a lag on our record and stays unexplained (report, "Why the UKF").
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
    After the change MHSE (P = Q = I) is fastest, as claimed, but the UKF ties with the EKF
    instead of being slowest; at the start {{order: labels=EKF thesis, UKF thesis,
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
