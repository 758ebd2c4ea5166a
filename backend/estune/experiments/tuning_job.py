"""Job kind ``tuning``: tune one estimator automatically and compare it with hand tunings.

The job's dataset × first noise level × seeds are the tuning realisations; the comparison is
repeated on held-out realisations (fresh seeds) so a tuning that only fits its own noise
draws shows. The job's ``estimators`` are the hand tunings compared against. Options::

    options:
      tune:                      # estune.tuning.TuneConfig; 'base' may name a hand tuning
        estimator: ekf
        base: EKF thesis         # label of an estimators entry, or a config mapping
        spread: 1000
        overrides: {"Q[1]": {fixed: 1.0e-12}}
        n_trials: 200
        objective: {kind: armse} # variables / armse_last default to the job's metrics
      eval_realisations: 5       # held-out realisations (seeds after the tuning seeds)
      fresh: false               # delete a stored study of the same name first

Writes ``results.json`` (kind ``tuning``: the study, every trial, the comparison) and
``report.md``; returns one record per (tuning, realisation set) for the CLI summary.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from estune.tuning.study import TuneConfig

from .kinds import Progress, WholeJobKind, validate_options
from .results import SCHEMA_VERSION
from .spec import JobError, JobSpec


class TuningOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    tune: TuneConfig
    eval_realisations: int = Field(default=0, ge=0, le=1000)
    fresh: bool = False
    #: the command line that ran the job, for the report (set by ``estune tune``)
    command: str | None = None

    @field_validator("tune", mode="before")
    @classmethod
    def _job_defaults(cls, v: Any, info: ValidationInfo) -> Any:
        """``base`` may name a hand tuning (an ``estimators`` label of the job in the
        validation context); the objective's variables, ARMSE window and the study name
        default to the job's."""
        job = (info.context or {}).get("job")
        if not isinstance(v, dict) or job is None:
            return v
        raw = dict(v)
        base = raw.get("base")
        if isinstance(base, str):
            entry = next((e for e in job.estimators if e.label == base), None)
            if entry is None:
                raise ValueError(f"base: no estimators entry labelled {base!r}")
            raw["base"] = dict(entry.config)
            raw.setdefault("estimator", entry.estimator)
        obj = dict(raw.get("objective") or {})
        _check_objective(job, obj)
        if obj.get("kind", "armse") == "armse":
            obj.setdefault("variables", list(job.metrics.variables))
        obj.setdefault("armse_last", job.metrics.armse_last)
        raw["objective"] = obj
        raw.setdefault("study_name", job.job)
        return raw


def _check_objective(job: JobSpec, objective: dict[str, Any]) -> None:
    """A model-specific objective kind on a model that declares it (``objective.kind``)."""
    from estune.models import model_class, model_names
    from estune.tuning.catalogue import KINDS, check_kind

    kind = objective.get("kind", "armse")
    if isinstance(kind, str) and kind in KINDS and job.model.name in model_names():
        check_kind(model_class(job.model.name), kind)  # ValueError("objective.kind: ...")


class TuningKind(WholeJobKind):
    name = "tuning"
    Options = TuningOptions
    fans_out = True

    def server_limits(self, job: JobSpec, settings: Any) -> None:
        """A server chooses the study's storage; trials and held-out realisations are
        bounded as the runs and realisations of an estimation job."""
        tune = job.options.get("tune")
        if isinstance(tune, dict) and "storage" in tune:
            # the server opens the storage: a URL from a job would be any database or host
            raise JobError("options.tune.storage: the server chooses where studies are "
                           "stored; a job may name its study (options.tune.study_name), "
                           "never a storage URL")
        opts, cfg = _options(job)
        if cfg.n_trials > settings.max_runs_per_job:
            raise JobError(f"options.tune.n_trials: {cfg.n_trials} trials, over the "
                           f"server's limit of {settings.max_runs_per_job}")
        if opts.eval_realisations > settings.max_monte_carlo:
            raise JobError(f"options.eval_realisations: {opts.eval_realisations} "
                           f"realisations, over the server's limit of "
                           f"{settings.max_monte_carlo}")

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_tuning_job(job, out_dir, progress, executor)

    def fan_out(self, job: JobSpec, context: dict[str, Any]) -> list[Any]:
        return fan_out(job, context)

    def run_part(self, job: JobSpec, part: Any) -> Any:
        return run_part(job, part)

    def combine(self, job: JobSpec, out_dir: Path | None, results: list[Any]) -> list[Any]:
        return combine(job, out_dir, results)


def _options(job: JobSpec) -> tuple[TuningOptions, TuneConfig]:
    opts = validate_options(TuningOptions, job)
    return opts, opts.tune


def build_problem(job: JobSpec, estimator: str, seeds: list[int]) -> Any:
    """Model, realisations and initial estimates of ``seeds`` (first noise level)."""
    from estune.estimators.base import EstimatorConfig, initial_state
    from estune.tuning import Problem

    from .runner import build_dataset, build_model, draw_x0

    noise = job.noise[0]
    datasets = [build_dataset(job.dataset, noise, s, job.limits.max_samples) for s in seeds]
    model = build_model(job.model, datasets[0])
    x0s: list[Any] = []
    default = EstimatorConfig(estimator=estimator)  # config.x0 None: truth, else nominal
    for ds, s in zip(datasets, seeds, strict=True):
        x0 = draw_x0(job.x0, model, ds, s)
        x0s.append(x0 if x0 is not None else initial_state(model, ds, default))
    return Problem(model=model, datasets=datasets, x0s=x0s, estimator=estimator)


def _hand_config(entry: Any, problem: Any) -> dict[str, Any]:
    """A hand tuning's config; ``match_noise`` sets R from the simulated noise (mean std of
    the realisations: one config serves the whole batch)."""
    from .runner import noise_std_of

    cfg = dict(entry.config)
    if entry.match_noise:
        stds = [noise_std_of(ds, problem.model) for ds in problem.datasets]
        cfg["R"] = [max(float(sum(c) / len(c)) ** 2, entry.noise_floor)
                    for c in zip(*stds, strict=True)]
    return cfg


def fan_out(job: JobSpec, context: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The study's parts, one per worker: create the study and queue its trial slots (database
    only), then ``context["workers"]`` payloads for :func:`run_part`. ``context`` (from the job
    manager or the CLI): ``workers``, ``database_url``, ``data_dir`` (where the default
    storage lives) and ``resume`` (the job ran before: ``fresh`` must not delete its study)."""
    from estune.tuning.study import delete_study, prepare_study, storage_url

    ctx = context or {}
    opts, tune = _options(job)
    url = storage_url(tune.storage, database_url=ctx.get("database_url"),
                      data_dir=ctx.get("data_dir"))
    if opts.fresh and not ctx.get("resume"):
        delete_study(tune, url)
    prepare_study(tune, url)
    k = max(1, min(int(ctx.get("workers") or 1), tune.n_trials))
    return [{"storage": url, "part": i, "parts": k} for i in range(k)]


def run_part(job: JobSpec, part: dict[str, Any], progress: Any = None) -> dict[str, Any]:
    """One worker's share of the study (:func:`estune.tuning.study.run_trials`)."""
    import time

    from estune.tuning.study import run_trials

    _opts, tune = _options(job)
    problem = build_problem(job, tune.estimator, job.seed_list)
    name = worker_name()

    def on_trial(number: int, ev: Any) -> None:
        if progress is not None:
            progress(number + 1, tune.n_trials, {"status": "ok", "trial": number,
                                                 "value": ev.value})

    t0 = time.perf_counter()
    try:
        n = run_trials(problem, tune, part["storage"], part=int(part["part"]), worker=name,
                       progress=on_trial)
    except ValueError as exc:
        raise JobError(f"options.tune.{exc}" if ":" in str(exc) else f"options.tune: {exc}") \
            from None
    return {"part": part["part"], "storage": part["storage"], "trials": n, "worker": name,
            "wall_s": time.perf_counter() - t0}


def _run_part_task(args: tuple[dict[str, Any], dict[str, Any]]) -> dict[str, Any]:
    # module level: executors pickle it by name
    from .runner import load_job

    spec, part = args
    return run_part(load_job(spec), part)


def worker_name() -> str:
    """The Dask worker's name when running on one, else ``<host>-<pid>``."""
    import os
    import socket
    import sys

    dist = sys.modules.get("distributed")  # never imported here: only looked up
    if dist is not None:
        try:
            return str(dist.get_worker().name)
        except ValueError:
            pass
    return f"{socket.gethostname()}-{os.getpid()}"


def _executor_workers(executor: Any) -> int:
    if executor is None:
        return 1
    # estune's executors say capacity; concurrent.futures pools keep it in _max_workers
    return int(getattr(executor, "capacity", None) or getattr(executor, "_max_workers", 1) or 1)


def run_tuning_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                   executor: Any = None) -> list[dict[str, Any]]:
    """The whole job in one call: fan out over ``executor`` (``map``; one part per worker) or
    run the study here, then :func:`combine`."""
    parts = fan_out(job, {"workers": _executor_workers(executor)})
    if executor is None or len(parts) == 1:
        results = [run_part(job, p, progress) for p in parts]
    else:
        spec = job.model_dump(mode="json")
        results = list(executor.map(_run_part_task, [(spec, p) for p in parts]))
    return combine(job, out_dir, results)


def combine(job: JobSpec, out_dir: Path | None, results: list[dict[str, Any]]
            ) -> list[dict[str, Any]]:
    """After every part returned: the best config against the hand tunings (tuning and
    held-out realisations), results.json and report.md. Returns the comparison records."""
    from estune.tuning import evaluate
    from estune.tuning.study import storage_url, study_result, with_definition

    from .runner import _clean, atomic_write_text

    opts, tune = _options(job)
    seeds = job.seed_list
    held = [seeds[-1] + 1 + k for k in range(opts.eval_realisations)]
    url = results[0]["storage"] if results else storage_url(tune.storage)
    try:
        study = study_result(tune, url, new_trials=sum(int(r["trials"]) for r in results),
                             wall_s=max((float(r["wall_s"]) for r in results), default=0.0))
    except RuntimeError as exc:
        raise JobError(f"options.tune: {exc}") from None
    tune = with_definition(tune, study.armse_definition)  # the study's scale, also if resumed
    workers = sorted({str(r["worker"]) for r in results})
    problem = build_problem(job, tune.estimator, seeds)
    sets = {"tuning": problem}
    if held:
        sets["held-out"] = build_problem(job, tune.estimator, held)
    candidates: list[tuple[str, str, Any]] = [
        (f"{tune.estimator.upper()} auto-tuned", tune.estimator, study.best_config)]
    windows = by_window(study.trials)
    small = smallest_window(windows, study.best_config)
    if small is not None:  # the best trial of the smallest N that is as good as the base
        candidates.append((f"{tune.estimator.upper()} auto-tuned, N = {small['N']}",
                           tune.estimator, tune.space().config_from(small["params"])))
    candidates += [(e.label, e.estimator, e) for e in job.estimators]
    records, comparison = [], []
    for set_name, prob in sets.items():
        for label, est, cfg in candidates:
            p = prob if est == tune.estimator else _with_estimator(prob, est)
            config = cfg if isinstance(cfg, dict) else _hand_config(cfg, p)
            ev = evaluate(p, tune.objective, config, study.reference)
            row = {"label": label, "estimator": est, "set": set_name,
                   "realisations": len(p.datasets), "score": ev.value,
                   "raw": ev.details.get("raw"), "error": ev.details.get("error"),
                   "time_per_sample_s": ev.time_per_sample_s, "config": config}
            comparison.append(row)
            records.append({"run_id": f"{job.job}-{set_name}-{label}",
                            "status": "ok" if ev.finite else "failed",
                            "reason": ev.details.get("error", ""), "estimator": est,
                            # one label per (tuning, set): summaries must not pool the sets
                            "label": f"{label} [{set_name}]", "noise": job.noise[0],
                            "seed": seeds[0],
                            "metrics": {_metric_name(tune.objective): ev.details.get("raw"),
                                        "score": ev.value,
                                        "time_per_sample_s": ev.time_per_sample_s},
                            "schema_version": SCHEMA_VERSION})
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"schema_version": SCHEMA_VERSION, "job": job.job, "title": job.title,
               "kind": job.kind, "reproduces": job.reproduces,
               "spec": job.model_dump(mode="json"), "tune": tune.model_dump(mode="json"),
               "study": {"name": study.study_name, "storage": _storage_label(tune),
                         "n_trials": len(study.trials), "new_trials": study.new_trials,
                         "wall_s": study.wall_s, "workers": workers, "parts": len(results),
                         "space": study.space,
                         "reference": study.reference, "best_value": study.best_value,
                         "best": study.best_details, "best_config": study.best_config,
                         "pareto": study.pareto, "by_window": windows},
               "tuning_seeds": seeds, "held_out_seeds": held,
               "comparison": comparison, "trials": study.trials, "runs": records}
        atomic_write_text(out / "results.json",
                          json.dumps(_clean(doc), indent=1, allow_nan=False))
        figs = _figure(study, out)
        (out / "report.md").write_text(_report(job, tune, study, comparison, seeds, held, figs,
                                               len(results), opts.command))
    return records


def by_window(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """For studies with an integer window ``N`` in their space: the best finished trial per N
    (``N``, ``trials``, ``value``, ``number``, ``params``), by N; empty otherwise."""
    best: dict[int, dict[str, Any]] = {}
    count: dict[int, int] = {}
    for t in trials:
        n = (t.get("params") or {}).get("N")
        if not isinstance(n, int):
            continue
        count[n] = count.get(n, 0) + 1
        v = t.get("value")
        if t["state"] != "COMPLETE" or v is None or not math.isfinite(v):
            continue
        if n not in best or v < best[n]["value"]:
            best[n] = {"N": n, "value": v, "number": t["number"], "params": t["params"]}
    return [{**best.get(n, {"N": n, "value": None, "number": None, "params": None}),
             "trials": count[n]} for n in sorted(count)]


def smallest_window(windows: list[dict[str, Any]], best_config: dict[str, Any]
                    ) -> dict[str, Any] | None:
    """The smallest N whose best trial scores <= 1 (as good as the base), if it is smaller
    than the best config's N."""
    ok = [w for w in windows if w["value"] is not None and w["value"] <= 1.0]
    if not ok or not isinstance(best_config.get("N"), int) or ok[0]["N"] >= best_config["N"]:
        return None
    return ok[0]


def _with_estimator(problem: Any, estimator: str) -> Any:
    from dataclasses import replace

    return replace(problem, estimator=estimator, cache={})


def _figure(study: Any, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = [(t["number"], t["value"]) for t in study.trials
            if t["state"] == "COMPLETE" and t["value"] is not None
            and math.isfinite(t["value"])]
    if not vals:
        return []
    fig, ax = plt.subplots(figsize=(7, 3.5))
    n, v = zip(*vals, strict=True)
    ax.semilogy(n, v, ".", alpha=0.5, label="trial")
    best, run = [], math.inf
    for x in v:
        run = min(run, x)
        best.append(run)
    ax.semilogy(n, best, "-", label="best so far")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="base config")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (relative to base)")
    ax.legend()
    fig.tight_layout()
    path = out / "tuning_history.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path.name]


def _span(trials: list[dict[str, Any]]) -> str:
    """First trial start to last trial end (over every call that ran trials of the study)."""
    from datetime import datetime

    starts = [t["start"] for t in trials if t.get("start")]
    ends = [t["complete"] for t in trials if t.get("complete")]
    if not starts or not ends:
        return ""
    span = datetime.fromisoformat(max(ends)) - datetime.fromisoformat(min(starts))
    return f"; the trials span {span.total_seconds():.1f} s from the first start to the last end"


def _storage_label(tune: Any) -> str:
    """The storage as given; the default is named, not spelled as this machine's path."""
    return f"`{tune.storage}`" if tune.storage else "`tuning.db` in ESTUNE_DATA_DIR"


def _fmt(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def _metric_name(objective: Any) -> str:
    """Results-schema-2 name of the objective's per-variable scores."""
    if objective.kind == "armse" and objective.armse_definition == "thesis":
        return "armse_thesis"
    return str(objective.kind)


def _armse_title(objective: Any) -> str:
    return "thesis ARMSE" if objective.armse_definition == "thesis" else "ARMSE"


def _armse_words(objective: Any) -> str:
    if objective.armse_definition == "thesis":
        return "the thesis's ARMSE (eq. 4-47: mean of RMSE(t))"
    return "ARMSE = sqrt(mean e²)"


def _report(job: JobSpec, tune: Any, study: Any, comparison: list[dict[str, Any]],
            seeds: list[int], held: list[int], figs: list[str], parts: int = 1,
            command: str | None = None) -> str:
    states: dict[str, int] = {}
    for t in study.trials:
        states[t["state"]] = states.get(t["state"], 0) + 1
    variables = list(tune.objective.variables)
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Study `{study.study_name}`: {len(study.trials)} trials "
             f"({', '.join(f'{v} {k.lower()}' for k, v in sorted(states.items()))}), "
             f"{study.new_trials} run in this call in {study.wall_s:.1f} s wall on "
             f"{parts} worker{'s' if parts != 1 else ''} "
             f"(sampler {tune.sampler}, seed {tune.seed}; storage {_storage_label(tune)})"
             + _span(study.trials) + "."
             + (" With several workers the order in which trials see each other's results "
                "depends on timing, so a rerun gives another study; one worker with the same "
                "seed repeats it exactly." if parts > 1 else ""),
             f"Objective `{tune.objective.kind}`"
             + (f" of {', '.join(variables)} ({_armse_words(tune.objective)} over the "
                f"realisations and the last {tune.objective.armse_last + 1} samples, "
                f"geometric mean of the ratios to the base config's)"
                if tune.objective.kind == "armse" else "")
             + f"; tuning realisations: seeds {seeds}"
             + (f"; held-out realisations: seeds {held}." if held else "."), "",
             *([f"Command: `{command}`", ""] if command else []),
             "## Auto-tuned vs hand tunings", "",
             "| set | tuning | score (lower is better) | "
             + " | ".join(f"{_armse_title(tune.objective)} {v}" for v in variables)
             + " | time/sample [s] |",
             "|---|---|---|" + "---|" * len(variables) + "---|"]
    for r in comparison:
        raw = r.get("raw") or {}
        lines.append(f"| {r['set']} | {r['label']} | {_fmt(r['score'])} | "
                     + " | ".join(_fmt(raw.get(v)) for v in variables)
                     + f" | {_fmt(r['time_per_sample_s'])} |")
    lines += ["", "Score 1 = the base config's error on the tuning realisations.", "",
              "Timing: time/sample is the wall-clock time (`time.perf_counter`, setup excluded) "
              "of one batched `run_batch` call over the set's realisations divided by "
              "realisations × samples (compiled EKF/UKF map on 2 threads: can flatter one run's "
              "latency by up to 2×), on the shared 2-core machine while other jobs ran.", ""]
    windows = by_window(study.trials)
    if windows:
        lines += ["## Best score by window N", "",
                  "The best finished trial of each window length the study tried (tuning "
                  "realisations; score 1 = the base config). A row with a score <= 1 and a "
                  "smaller N than the base reaches the base tuning's error with a shorter "
                  "window.", "", "| N | trials | best score | trial |", "|---|---|---|---|"]
        lines += [f"| {w['N']} | {w['trials']} | {_fmt(w['value'])} | {w['number']} |"
                  for w in windows]
        lines.append("")
    lines += [
              "## Best config", "", "```json",
              json.dumps(study.best_config, indent=1), "```", "",
              "## Search space", "", "| parameter | kind | low | high | log |",
              "|---|---|---|---|---|"]
    for p in study.space:
        lines.append(f"| {p['name']} | {p['kind']} | {_fmt(p.get('low'))} | "
                     f"{_fmt(p.get('high'))} | {p.get('log', '')} |")
    lines += ["", "## Trial history (best so far)", "", "| after trial | best score |",
              "|---|---|"]
    run = math.inf
    marks = {1, 5, 10, 20, 50, 100, 200, 500, 1000, len(study.trials)}
    for k, t in enumerate(study.trials, start=1):
        if t["state"] == "COMPLETE" and t["value"] is not None:
            run = min(run, t["value"])
        if k in marks:
            lines.append(f"| {k} | {_fmt(run)} |")
    lines += ["", *[f"![tuning history]({f})" for f in figs], ""]
    return "\n".join(lines)
