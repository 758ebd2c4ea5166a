"""/api/comparisons: RMSE/ARMSE (or any stored metric) across stored runs, grouped by
dataset, model, estimator, tuning (label + config) and noise level, with the best tuning per
dataset, estimator and variable. Metric names are those of results schema 2 (``rmse``,
``armse`` conventional; ``rmse_thesis``, ``armse_thesis`` the thesis's); runs stored before
it are read through ``read_record`` (they have no conventional ARMSE)."""

from __future__ import annotations

import json
import math
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query
from sqlalchemy import select

from ..deps import Service, service
from ..schemas import Comparison, errors

router = APIRouter(prefix="/comparisons", tags=["comparisons"])

MAX_RUNS = 50_000
#: shown when the caller names no metrics
DEFAULT_METRICS = ("rmse", "armse", "rmse_thesis", "armse_thesis")


def _key_config(cfg: Any) -> str:
    return json.dumps(cfg or {}, sort_keys=True, default=str)


@router.get("", response_model=Comparison, responses=errors(422))
def compare(svc: Service = Depends(service),
            dataset: Annotated[str | None, Query(max_length=200)] = None,
            model: Annotated[str | None, Query(max_length=80)] = None,
            estimator: Annotated[str | None, Query(max_length=40)] = None,
            noise: Annotated[float | None, Query(ge=0)] = None,
            job_id: Annotated[str | None, Query(max_length=32)] = None,
            variable: Annotated[str | None, Query(max_length=80)] = None,
            metrics: Annotated[list[str] | None, Query(max_length=20)] = None,
            best_by: Annotated[str, Query(pattern=r"^[a-z_0-9]{1,40}$")] = "armse"
            ) -> dict[str, Any]:
    """Mean, std and count of each metric per (dataset, model, estimator, label, config,
    noise, variable) over the successful stored runs, and the best tuning (lowest mean of
    ``best_by``) per dataset, estimator and variable."""
    from estune.analysis.metrics import mean_std
    from estune.experiments.results import read_record
    from estune.store.tables import Run

    wanted = set(metrics or DEFAULT_METRICS) | {best_by}
    q = select(Run.dataset, Run.model, Run.estimator, Run.label, Run.noise, Run.config,
               Run.record, Run.job_id).where(Run.status == "succeeded")
    for col, val in ((Run.dataset, dataset), (Run.model, model), (Run.estimator, estimator),
                     (Run.job_id, job_id)):
        if val is not None:
            q = q.where(col == val)
    if noise is not None:
        q = q.where(Run.noise == f"{noise:g}")
    cells: dict[tuple[Any, ...], list[float]] = {}
    meta: dict[tuple[Any, ...], dict[str, Any]] = {}
    with svc.db.session() as s:
        rows = s.execute(q.limit(MAX_RUNS)).all()
    for ds, mdl, est, label, nz, cfg, stored, jid in rows:
        record = read_record(stored)
        for metric, per_var in ((record or {}).get("metrics") or {}).items():
            if metric not in wanted or not isinstance(per_var, dict):
                continue
            for var, x in per_var.items():
                if variable is not None and var != variable:
                    continue
                key = (ds, mdl, est, label, _key_config(cfg), nz, var, metric)
                cells.setdefault(key, []).append(math.nan if x is None else float(x))
                meta.setdefault(key, {"config": cfg, "jobs": set()})["jobs"].add(jid)
    table = []
    for key, values in cells.items():
        ds, mdl, est, label, _c, nz, var, metric = key
        mean, std, n = mean_std(values)
        table.append({"dataset": ds, "model": mdl, "estimator": est, "label": label,
                      "config": meta[key]["config"], "noise": nz, "variable": var,
                      "metric": metric, "mean": mean, "std": std, "n": n,
                      "jobs": sorted(j for j in meta[key]["jobs"] if j)})
    table.sort(key=lambda r: (r["dataset"], r["model"], r["variable"], r["metric"],
                              r["noise"], r["estimator"], r["label"]))
    return {"rows": table, "best": best_tunings(table, best_by), "runs": len(rows)}


def best_tunings(table: list[dict[str, Any]], metric: str) -> list[dict[str, Any]]:
    """Per (dataset, estimator, variable, noise): the row with the lowest finite mean."""
    best: dict[tuple[Any, ...], dict[str, Any]] = {}
    for r in table:
        if r["metric"] != metric or r["mean"] is None or not math.isfinite(r["mean"]):
            continue
        key = (r["dataset"], r["estimator"], r["variable"], r["noise"])
        if key not in best or r["mean"] < best[key]["mean"]:
            best[key] = r
    return sorted(best.values(), key=lambda r: (r["dataset"], r["estimator"], r["variable"],
                                                r["noise"]))
