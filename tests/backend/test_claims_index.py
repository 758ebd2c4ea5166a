"""The results index's claims (docs/results/claims.yaml, issue 18 #6): every placeholder fills
from the stored results, including job kinds without summary rows (reproduce.claim_rows)."""

from pathlib import Path

from estune.experiments.prose import fill
from estune.experiments.reproduce import claim_rows, claims_section

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"


def test_rows_from_runs_and_the_nnmhe_table() -> None:
    doc = {"runs": [
        {"label": "L = 1", "estimator": "observability", "noise": 0.0, "status": "ok",
         "metrics": {"rank_median": 1.0, "compute_s": {"p50": 0.002}, "ok": True}},
        {"label": "bad", "status": "failed", "metrics": {"rank_median": 9}}],
        "table": [{"label": "NNMHE 10 neurons", "r2_val": 0.99, "variant": False,
                   "published": {"r2": 0.98466, "rmse": 3.4e-4, "time_per_sample_s": 4.3e-3}}]}
    rows = claim_rows(doc)
    assert fill("{{label=L = 1; metric=rank_median}}", rows) == "1"
    assert fill("{{label=L = 1; variable=p50; metric=compute_s}}", rows) == "0.002"
    assert fill("{{label=NNMHE 10 neurons; metric=r2_val | published}}", rows) == "0.9847"
    problems: list[str] = []
    fill("{{label=bad; metric=rank_median}} {{label=L = 1; metric=ok}}", rows, problems)
    assert len(problems) == 2  # failed runs and booleans give no rows
    stored = {"summary": [{"label": "x", "metric": "m", "mean": 2.0}]}
    assert claim_rows(stored) is stored


def test_every_claim_fills_from_the_stored_results() -> None:
    text = claims_section(RESULTS)
    assert text.startswith("## The thesis's qualitative claims")
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(rows) > 10
    assert "Unfilled" not in text, text[text.find("Unfilled"):][:2000]
    assert not [r for r in rows if "‹?›" in r]


def test_far_cells_lists_published_cells_off_by_more_than_the_factor() -> None:
    from estune.experiments.reproduce import far_cells

    def row(label: str, mean: float | None, pub: float | None) -> dict:
        return {"label": label, "variable": "x", "metric": "m", "noise": 0.0, "mean": mean,
                "published": pub}

    doc = {"summary": [row("high", 20.0, 1.0), row("low", 0.05, 1.0), row("near", 2.0, 1.0),
                       row("zero", 0.0, 1e-15), row("unpublished", 5e3, None),
                       row("no value", None, 1.0), row("negative", -30.0, 1.0),
                       row("edge", 10.0, 1.0)]}
    far = far_cells(doc)
    assert [r["label"] for r in far] == ["high", "low", "zero", "negative"]
    assert far[0]["ratio"] == 20.0 and far[3]["ratio"] == -30.0
    assert [r["label"] for r in far_cells(doc, factor=1.5)] == [
        "high", "low", "near", "zero", "negative", "edge"]
