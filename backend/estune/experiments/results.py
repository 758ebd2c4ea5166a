"""Reading results documents of any schema version (ARCHITECTURE "Metrics names").

Version 2 (``schema_version: 2``) names per-run metrics as users read them: ``rmse`` =
sqrt(mean e²) over the record, ``armse`` = sqrt(mean e²) over the last S+1 samples; the
thesis's time mean of RMSE(t) is ``rmse_thesis`` and its ARMSE ``armse_thesis``. Version 1
(no ``schema_version``) called the thesis's values ``rmse``/``armse`` and the conventional
RMSE ``rmse_total``; it had no conventional ARMSE. Everything that reads stored results goes
through :func:`read_results` (a whole document) or :func:`read_record` (one stored run), so
old results keep their meaning under the new names.
"""

from __future__ import annotations

import copy
from typing import Any

SCHEMA_VERSION = 2

#: v1 metric name -> v2 name of the same number
V1_RENAMES = {"rmse": "rmse_thesis", "armse": "armse_thesis", "rmse_total": "rmse"}

#: one line for reports: which definition is which
DEFINITIONS = (
    "`rmse` = sqrt(mean e²) over the record and `armse` = sqrt(mean e²) over the last S+1 "
    "samples (conventional); `rmse_thesis` = the thesis's time mean of RMSE(t) (eq. 4-46; "
    "for one run the mean of |e|) and `armse_thesis` its mean over the last S+1 samples "
    "(eq. 4-47); `rmse_mc`/`armse_mc` take RMSE(t) over all realisations.")


def _rename_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    # one pass so rmse -> rmse_thesis and rmse_total -> rmse do not collide
    return {V1_RENAMES.get(k, k): v for k, v in metrics.items()}


def is_v1_record(record: dict[str, Any]) -> bool:
    """A stored run record written before schema 2: no ``schema_version`` of its own and no
    metric under a thesis name (schema 2 writes those beside ``rmse``/``armse``)."""
    if not isinstance(record, dict) or record.get("schema_version") is not None:
        return False
    metrics = record.get("metrics")
    return not (isinstance(metrics, dict) and metrics.keys() & {"rmse_thesis", "armse_thesis"})


def read_record(record: dict[str, Any] | None) -> dict[str, Any] | None:
    """One stored run record under the v2 names (a copy; v2 records are returned as they are).

    The service keeps runs one by one, so each record carries its own ``schema_version``; a
    handler-run job's record ``{"results": [...]}`` has its records upgraded inside."""
    if not isinstance(record, dict):
        return record
    if not is_v1_record(record):
        return record
    out = dict(record)
    if isinstance(out.get("metrics"), dict):
        out["metrics"] = _rename_metrics(out["metrics"])
    if isinstance(out.get("results"), list):
        out["results"] = [read_record(r) if isinstance(r, dict) else r
                          for r in out["results"]]
    return out


def read_summary(rows: list[dict[str, Any]], v1: bool) -> list[dict[str, Any]]:
    """Summary rows under the v2 names (``v1``: rows of a version-1 document). The MC rows
    (``rmse_mc``/``armse_mc``) kept their names and meaning."""
    if not v1:
        return rows
    return [{**r, "metric": V1_RENAMES.get(r.get("metric", ""), r.get("metric"))}
            if isinstance(r, dict) else r for r in rows]


def read_stored_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A summary the service stored without a version of its own: version 1 when it has
    RMSE/ARMSE rows but none under a thesis name (schema 2 always writes both together)."""
    metrics = {r.get("metric") for r in rows if isinstance(r, dict)}
    v1 = bool(metrics & set(V1_RENAMES)) and not metrics & {"rmse_thesis", "armse_thesis"}
    return read_summary(rows, v1)


def read_results(doc: dict[str, Any]) -> dict[str, Any]:
    """A results document under schema 2. A v1 document (no ``schema_version``) is upgraded
    in a copy: its ``rmse``/``armse`` become ``rmse_thesis``/``armse_thesis``, ``rmse_total``
    becomes ``rmse``, the conventional ``armse`` stays absent (it was never computed), and
    ``upgraded_from: 1`` says so. A newer version than this estune knows is refused."""
    version = doc.get("schema_version")
    if version is not None:
        if not isinstance(version, int) or version > SCHEMA_VERSION:
            raise ValueError(f"schema_version: {version!r} is newer than this estune reads "
                             f"(up to {SCHEMA_VERSION}); update estune")
        return doc
    out = copy.deepcopy(doc)
    out["runs"] = [read_record(r) if isinstance(r, dict) else r for r in doc.get("runs", [])]
    if isinstance(doc.get("summary"), list):
        out["summary"] = read_summary(out["summary"], v1=True)
    out["schema_version"] = SCHEMA_VERSION
    out["upgraded_from"] = 1
    return out
