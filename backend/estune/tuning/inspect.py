"""Read-only views of stored tuning studies (for the API and the dashboard): the trials, the
objective history with its running best, parameter importances, the Pareto front of a
two-objective study and the best config as a full estimator config.

Everything here reads the Optuna RDB storage while a study may still be running in another
process (a pool worker or a Dask worker); nothing is ever written.
"""

from __future__ import annotations

import math
import re
import threading
from collections import OrderedDict
from typing import Any

#: fewest complete trials before parameter importances mean anything (PED-ANOVA compares the
#: best 10 % of the trials with all of them: below ~10 that is a single trial)
MIN_TRIALS_FOR_IMPORTANCE = 10

_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")
_lock = threading.Lock()
_storages: dict[str, Any] = {}
_importance_cache: OrderedDict[tuple[Any, ...], dict[str, Any]] = OrderedDict()


def open_storage(url: str) -> Any:
    """One Optuna storage object per URL, kept for the process (each new RDBStorage checks
    the schema version, which would cost a round trip on every poll); opened as the workers
    open it (study.open_storage: SQLite in WAL mode with a long busy timeout, so a poll
    waits for a writing worker instead of failing)."""
    import optuna

    from .study import open_storage as open_rdb

    with _lock:
        st = _storages.get(url)
        if st is None:
            optuna.logging.set_verbosity(optuna.logging.WARNING)
            st = open_rdb(url)
            _storages[url] = st
        return st


def list_studies(url: str) -> list[dict[str, Any]]:
    """Name, directions, trial count and start time of every study in the storage."""
    import optuna

    out = []
    for s in optuna.get_all_study_summaries(open_storage(url), include_best_trial=False):
        out.append({"study": s.study_name, "directions": [d.name.lower() for d in s.directions],
                    "n_trials": s.n_trials,
                    "started_at": s.datetime_start.isoformat() if s.datetime_start else None})
    return sorted(out, key=lambda r: r["started_at"] or "", reverse=True)


def _finite(x: Any) -> float | None:
    return float(x) if isinstance(x, int | float) and math.isfinite(x) else None


def trial_view(t: Any) -> dict[str, Any]:
    """One trial as JSON: number, state, objective value, time per sample, params."""
    values = list(t.values) if t.values is not None else []
    tps = t.user_attrs.get("time_per_sample_s")
    if tps is None and len(values) > 1:
        tps = values[1]
    return {"number": t.number, "state": t.state.name,
            "value": _finite(values[0]) if values else None,
            "time_per_sample_s": _finite(tps), "params": dict(t.params),
            "raw": t.user_attrs.get("raw"), "error": t.user_attrs.get("error"),
            # an enqueued trial is the base config (the reference of the scores)
            # the base config's trial is queued with its values (other slots with none)
            "base": bool(t.system_attrs.get("fixed_params")),
            "duration_s": t.duration.total_seconds() if t.duration is not None else None}


def running_best(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``[{number, value, best}]`` of the complete trials with a finite value, in trial
    order; ``best`` is the lowest value up to and including that trial."""
    out = []
    best = math.inf
    for t in sorted(trials, key=lambda r: r["number"]):
        v = t.get("value")
        if t.get("state") != "COMPLETE" or v is None or not math.isfinite(v):
            continue
        best = min(best, v)
        out.append({"number": t["number"], "value": v, "best": best})
    return out


def apply_params(base: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    """The full config: ``base`` with each sampled entry (``"Q[2]"``, ``"N"``) put in."""
    from .space import Param, SearchSpace

    ps = []
    for name in params:
        m = _KEY.match(name)
        if m is None:
            raise ValueError(f"params: {name!r} is not a config entry")
        ps.append(Param(name=name, field=m.group(1),
                        index=int(m.group(2)) if m.group(2) is not None else None,
                        kind="float"))
    return SearchSpace(estimator=str(base.get("estimator", "")), base=base,
                       params=ps).config_from(params)


def importances(study: Any, complete: int, where: str = "") -> dict[str, Any]:
    """PED-ANOVA importances of the first objective (Optuna's evaluator that needs no
    scikit-learn: how much each parameter matters for reaching the best 10 % of the
    trials), normalised to sum 1, largest first; or ``available: false`` and the reason.
    Cached per number of complete trials (a poll must stay cheap)."""
    if complete < MIN_TRIALS_FOR_IMPORTANCE:
        return {"available": False, "values": [],
                "reason": f"needs at least {MIN_TRIALS_FOR_IMPORTANCE} complete trials "
                          f"({complete} so far)"}
    key = (where, study.study_name, complete)
    with _lock:
        hit = _importance_cache.get(key)
    if hit is not None:
        return hit
    import warnings

    import optuna

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "low target values": we minimise
            raw = optuna.importance.get_param_importances(
                study, evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                target=lambda t: t.values[0])
        ranked = sorted(raw.items(), key=lambda kv: (-float(kv[1]), kv[0]))
        values = [{"param": k, "importance": float(v)} for k, v in ranked]
        out: dict[str, Any] = {"available": bool(values), "values": values,
                               "reason": None if values else "no parameter varies",
                               "target": "objective" if len(study.directions) == 1
                               else "first objective (accuracy)"}
    except (ValueError, RuntimeError, ImportError) as exc:  # e.g. differing search spaces
        out = {"available": False, "values": [], "reason": f"not computable: {exc}"}
    with _lock:
        _importance_cache[key] = out
        while len(_importance_cache) > 64:
            _importance_cache.popitem(last=False)
    return out


def study_view(url: str, name: str, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything the dashboard shows of a study, read live from storage. ``base`` is the
    study's base config (from its job); without it the best config cannot be rebuilt and
    ``best.config`` is None with a reason. Raises KeyError for an unknown study."""
    import optuna

    storage = open_storage(url)
    try:
        study = optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise KeyError(name) from None
    frozen = study.get_trials(deepcopy=False)
    trials = [trial_view(t) for t in frozen]
    counts: dict[str, int] = {}
    for t in trials:
        counts[t["state"]] = counts.get(t["state"], 0) + 1
    history = running_best(trials)
    multi = len(study.directions) > 1
    best_t = min(history, key=lambda r: (r["value"], r["number"])) if history else None
    best: dict[str, Any] | None = None
    if best_t is not None:
        row = next(t for t in trials if t["number"] == best_t["number"])
        cfg = None
        reason = None
        if base is None:
            base = study.user_attrs.get("base")
        if base is not None:
            cfg = apply_params(dict(base), row["params"])
        else:
            reason = "the study's base config is unknown (no job names this study)"
        best = {"number": row["number"], "value": row["value"],
                "time_per_sample_s": row["time_per_sample_s"], "params": row["params"],
                "raw": row["raw"], "config": cfg, "config_reason": reason}
    pareto = None
    if multi:
        pareto = sorted((trial_view(t) for t in study.best_trials),
                        key=lambda r: (r["time_per_sample_s"] or 0.0, r["value"] or 0.0))
    return {"study": name, "directions": [d.name.lower() for d in study.directions],
            "counts": counts, "finished": sum(1 for t in frozen if t.state.is_finished()),
            "trials": trials, "history": history, "best": best, "pareto": pareto,
            "importances": importances(study, len(history), url),
            "reference": study.user_attrs.get("reference"),
            "space": study.user_attrs.get("space")}
