"""Report prose is filled from the results (issue 18 #4): placeholders, per-seed ranges,
posterior std/coverage rows and the timing disclosure."""

from pathlib import Path

import pytest
from estune.experiments.prose import MISSING, check, fill, typed_numbers
from estune.experiments.runner import load_job, summarise

JOBS = Path(__file__).resolve().parents[2] / "jobs"

DOC = {
    "spec": {"dataset": {"options": {"C_p": [500.0, 502.0], "height": 0.3}}},
    "summary": [
        {"label": "EKF", "variable": "C_p", "metric": "rmse", "noise": 0.0003, "mean": 9.46,
         "std": 0.5, "n": 5, "published": 3.713, "ratio": 2.55},
        {"label": "EKF", "variable": "C_p", "metric": "rmse_min", "noise": 0.0003, "mean": 8.0,
         "std": None, "n": 5},
        {"label": "EKF", "variable": "C_p", "metric": "rmse_max", "noise": 0.0003,
         "mean": 10.5, "std": None, "n": 5},
        {"label": "EKF", "variable": "SOC", "metric": "rmse", "noise": 0.0003, "mean": -2e-4,
         "std": 0.0, "n": 5},
    ],
    "sweep": [{"option": "noise_channels", "value": ["theta"], "fixed": {}, "label": "LS",
               "variable": "M3", "metric": "error_pct", "noise": 0.01, "mean": 24.0,
               "std": 2.0, "n": 5},
              {"option": "noise_model", "value": "relative_rms", "fixed": {"dt": 5e-05},
               "label": "LS", "variable": "M3", "metric": "error_pct", "noise": 0.01,
               "mean": -1.6, "std": 3.5, "n": 5}],
}


def test_fill_fields_and_numbers_compare_as_numbers():
    problems: list[str] = []
    t = fill("C_p {{label=EKF; variable=C_p; metric=rmse; noise=3e-4}}, "
             "{{label=EKF; variable=C_p; metric=rmse | pm}}, ratio "
             "{{label=EKF; variable=C_p; metric=rmse|ratio}}, seeds "
             "{{label=EKF; variable=C_p; metric=rmse | range}}, "
             "{{label=EKF; metric=rmse | maxabs}}, {{spec=dataset.options.C_p}}, "
             "{{spec=dataset.options.height}}", DOC, problems)
    assert problems == []
    assert t == ("C_p 9.46, 9.46 ± 0.5, ratio 2.55, seeds 8 to 10.5, 9.46, 500 → 502, 0.3")


def test_sweep_rows_nested_and_list_filters():
    assert fill("{{option=noise_channels; value=theta; label=LS; variable=M3; "
                "metric=error_pct}}", DOC) == "24"
    assert fill("{{option=noise_model; value=relative_rms; fixed.dt=5e-5; label=LS; "
                "variable=M3; metric=error_pct | pm}}", DOC) == "-1.6 ± 3.5"


def test_unfilled_placeholders_are_visible_and_reported():
    problems: list[str] = []
    assert fill("x {{label=UKF; metric=rmse}} y {{label=EKF; metric=rmse}}", DOC,
                problems) == f"x {MISSING} y {MISSING}"
    assert "no stored row" in problems[0] and "2 stored rows" in problems[1]
    assert fill("{{label=EKF; metric=rmse | median}}", DOC, problems) == MISSING


def test_typed_numbers_ignore_placeholders():
    assert typed_numbers("mean 8.8 and {{label=EKF; noise=0.01}} and N = 20, 1e-3") == \
        ["8.8", "1e-3"]


@pytest.mark.parametrize("name", ["landing-gear-id", "battery-soc-sim",
                                  "battery-soc-sim-armse", "ev-friction-sim"])
def test_reproduction_prose_placeholders_name_the_jobs_own_rows(name):
    job = load_job(JOBS / f"{name}.yaml")
    text = job.description + "".join(str(v) for k, v in job.options.items()
                                     if k in ("differences", "discussion"))
    assert check(text, job) == []


def test_ranges_rows_from_per_seed_values():
    job = load_job({"job": "t", "model": {"name": "battery"},
                    "dataset": {"simulate": "battery-soc", "options": {"duration": 600.0}},
                    "estimators": [{"estimator": "ekf", "config": {
                        "P0": [1.0] * 5, "Q": [1.0] * 5, "R": [1.0]}}],
                    "metrics": {"variables": ["SOC"], "ranges": ["rmse"]}})
    recs = [{"status": "ok", "estimator": "ekf", "label": "EKF", "noise": 0.0,
             "schema_version": 2, "metrics": {"rmse": {"SOC": x}}} for x in (1.0, 3.0, 2.0)]
    rows = {r["metric"]: r for r in summarise(job, recs)}
    assert rows["rmse_min"]["mean"] == 1.0 and rows["rmse_max"]["mean"] == 3.0
    assert rows["rmse_median"]["mean"] == 2.0
    assert rows["rmse"]["n"] == 3
    doc = {"summary": summarise(job, recs)}
    assert fill("{{label=EKF; variable=SOC; metric=rmse | median}} of "
                "{{label=EKF; variable=SOC; metric=rmse | range}}", doc) == "2 of 1 to 3"


def test_defaults_apply_to_the_placeholders_that_follow():
    doc = {"summary": [{"label": "A", "metric": "m", "noise": n, "mean": n * 10} for n in (0, 1)]}
    assert fill("{{label=A; metric=m}}", doc) == "‹?›"
    assert fill("{{defaults: noise=1}}{{label=A; metric=m}} {{label=A; metric=m; noise=0}}"
                "{{defaults:}}", doc) == "10 0"


def test_step_metrics_lag_and_settling():
    import numpy as np
    from estune.analysis.scoring import step_metrics

    t = np.arange(0, 10, 0.01)
    truth = np.where(t < 4, 1.0, 0.5)
    est = truth.copy()
    est[:100] = np.linspace(0.0, 1.0, 100)  # converges from 0 within the first second
    est[(t >= 4) & (t < 4.5)] = 1.0  # follows the step 0.5 s late
    m = step_metrics(t, truth, est, post_s=1.0)
    assert m["step_lag_s"] == pytest.approx(0.5, abs=0.011)
    assert 0.85 <= m["converge_90_s"] <= 1.0
    assert m["post_step_abs_e"] == pytest.approx(0.25, abs=0.01)


def test_order_sorts_labels_by_their_values():
    doc = {"summary": [{"label": lab, "metric": "lag", "noise": 0, "mean": v}
                       for lab, v in (("A", 2.0), ("B", 0.5), ("C", 1.0))]}
    assert fill("{{order: labels=A, B, C; metric=lag}}", doc) == "B (0.5) < C (1) < A (2)"


def test_claims_file_placeholders_parse_and_render(tmp_path):
    import json
    import shutil

    from estune import yamlio
    from estune.experiments.prose import PLACEHOLDER, parse
    from estune.experiments.reproduce import claims_section

    src = JOBS.parent / "docs" / "results" / "claims.yaml"
    claims = yamlio.load(src.read_text(), "claims.yaml")
    assert claims and all({"claim", "job", "thesis", "ours", "reason"} <= set(c) for c in claims)
    for c in claims:
        for key in ("claim", "thesis", "ours", "reason"):
            for m in PLACEHOLDER.finditer(str(c[key])):
                body = " ".join(m.group(1).split())
                parse(body.split(":", 1)[1] if body.startswith("order:") else body)
    # rendered against a results document: filled cells, pipes escaped
    shutil.copy(src, tmp_path / "claims.yaml")
    (tmp_path / "landing-gear-id").mkdir()
    (tmp_path / "landing-gear-id" / "results.json").write_text(json.dumps({
        "schema_version": 2, "job": "landing-gear-id", "runs": [], "summary": [
            {"label": "LS", "variable": "M2", "metric": "error_pct", "noise": 0.01,
             "mean": 20.5, "std": 1.0, "n": 5}]}))
    text = claims_section(tmp_path)
    assert "M2 20.5 %" in text and "## The thesis's qualitative claims" in text
