"""Run a job: validate it, expand it into independent runs, execute them, summarise.

``execute_run(run)`` is the unit of work the CLI, the local process pool and Dask all call: a
pure function of its picklable :class:`RunSpec` (no globals; the only I/O is loading the
dataset). A run never raises for numerical trouble: a run that fails entirely comes back with
``status = "failed"`` and the reason.

Job kinds (this one, ``estimation``, as :class:`EstimationKind`; observability, window sweeps,
identification, tuning, control) are registered in ``kinds.KINDS``; the CLI dispatches through
:func:`run_job`, the service through the same kind objects.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from estune.analysis import metrics as M  # noqa: N812
from estune.analysis.scoring import score
from estune.files import atomic_write_text

from .kinds import NoOptions, validate_options
from .results import SCHEMA_VERSION, read_record
from .spec import (
    DatasetSpec,
    EstimatorEntry,
    JobError,
    JobSpec,
    MetricsSpec,
    ModelSpec,
    X0Spec,
    format_validation_error,
)

Progress = Callable[[int, int, "RunResult"], None]


class Executor(Protocol):
    def map(self, fn: Callable[..., Any], *iterables: Iterable[Any]) -> Iterable[Any]: ...


# ---- loading and validation -------------------------------------------------------------------
def load_job(source: str | Path | dict[str, Any] | JobSpec) -> JobSpec:
    """A validated job from a YAML path, YAML text, a dict or a JobSpec.

    Raises :class:`JobError` with one line naming the field (``estimators[1].config.R: ...``).
    """
    if isinstance(source, JobSpec):
        job = source
    else:
        data = _read_source(source)
        try:
            job = JobSpec.model_validate(data)
        except ValidationError as exc:
            raise JobError(format_validation_error(exc)) from None
    validate_job(job)
    return job


def _read_source(source: str | Path | dict[str, Any]) -> dict[str, Any]:
    from estune import yamlio

    if isinstance(source, dict):
        try:
            yamlio.check_depth(source, "job file")
        except yamlio.YamlError as exc:
            raise JobError(str(exc)) from None
        return source
    text: str
    p = Path(source) if isinstance(source, Path) or "\n" not in str(source) else None
    if p is not None and (isinstance(source, Path) or p.suffix in (".yaml", ".yml", ".json")):
        if not p.is_file():
            raise JobError(f"job file: {p} " + ("is not a file" if p.exists()
                                                 else "does not exist"))
        text = p.read_text()
    else:
        text = str(source)
    try:  # bounded: depth, aliases, size; 1e-05 is a number (estune/yamlio.py)
        data = yamlio.load(text, "job file")
    except yamlio.YamlError as exc:
        raise JobError(str(exc)) from None
    if not isinstance(data, dict):
        raise JobError("job file: the top level must be a mapping (job:, model:, dataset:, ...)")
    return data


def validate_job(job: JobSpec) -> None:
    """Checks that need the registries: model, estimators and their configs, variables, limits."""
    from estune.estimators import parse_config
    from estune.models import get_model

    try:
        model = get_model(job.model.name, job.model.params, Ts=job.model.Ts,
                          substeps=job.model.substeps)
    except KeyError as exc:
        raise JobError(f"model.name: {exc.args[0]}") from None
    except ValidationError as exc:
        raise JobError(format_validation_error(exc, "model.params")) from None
    except ValueError as exc:
        raise JobError(f"model: {exc}") from None
    if job.dataset.simulate is not None:
        from estune.data.simulate import check_options, expected_samples

        try:
            check_options(job.dataset.simulate, job.dataset.options)
        except ValueError as exc:
            raise JobError(f"dataset.{exc}") from None
        _check_time_options(job.dataset.options)
        try:
            n = expected_samples(job.dataset.simulate, job.dataset.options)
        except OverflowError:  # duration / Ts beyond any integer
            raise JobError(f"limits.max_samples: the simulated dataset has more samples than "
                           f"{job.limits.max_samples}; shorten dataset.options.duration") \
                from None
        if n is not None and job.dataset.slice is not None:
            n = len(range(n)[job.dataset.slice.start:job.dataset.slice.stop])
        if n is not None and n > job.limits.max_samples:
            raise JobError(f"limits.max_samples: the simulated dataset has {n} samples, more "
                           f"than {job.limits.max_samples}; shorten dataset.options.duration")
    from .kinds import job_kind

    job_kind(job.kind).options(job)  # JobError naming the kind or the option
    if job.kind == "estimation" and not job.estimators:
        raise JobError("estimators: give at least one estimator")
    for i, entry in enumerate(job.estimators):
        where = f"estimators[{i}]"
        try:
            cfg = parse_config({**entry.config, "estimator": entry.estimator})
        except KeyError as exc:
            raise JobError(f"{where}.estimator: {exc.args[0]}") from None
        except ImportError as exc:
            raise JobError(f"{where}.estimator: {entry.estimator!r} is not available ({exc})") \
                from None
        except ValidationError as exc:
            raise JobError(format_validation_error(exc, f"{where}.config")) from None
        except ValueError as exc:
            raise JobError(f"{where}.{exc}") from None
        _check_sizes(cfg, model, f"{where}.config")
    if job.x0.fixed is not None and len(job.x0.fixed) != model.nx:
        raise JobError(f"x0.fixed: expected {model.nx} values ({model.state_names()}), "
                       f"got {len(job.x0.fixed)}")
    if job.x0.uniform is not None:
        for side in ("low", "high"):
            v = getattr(job.x0.uniform, side)
            if isinstance(v, list) and len(v) != model.nx:
                raise JobError(f"x0.uniform.{side}: expected {model.nx} values, got {len(v)}")
    known = set(model.state_names()) | set(model.derived_names) | set(model.output_names())
    for j, var in enumerate(job.metrics.variables):
        if var not in known:
            raise JobError(f"metrics.variables[{j}]: model {model.name!r} has no state, derived "
                           f"variable or output {var!r}; known: {sorted(known)}")
    n_runs = len(job.noise) * job.n_seeds * len(job.estimators)  # counted, not expanded
    if n_runs > job.limits.max_runs:
        raise JobError(f"limits.max_runs: the job expands to {n_runs} runs, more than "
                       f"{job.limits.max_runs}; reduce noise levels, seeds or estimators")
    # published values of estimators the job does not run (e.g. MHE before its entry is
    # added) are allowed: the report lists them for context
    for k, p in enumerate(job.published):
        if p.label is not None and not any(e.label == p.label for e in job.estimators):
            raise JobError(f"published[{k}].label: no estimator labelled {p.label!r} in the job")


#: simulator options that set the time grid: finite and > 0, or the run fails later
_TIME_OPTIONS = ("duration", "Ts", "dt")


def _check_time_options(options: dict[str, Any]) -> None:
    for key in _TIME_OPTIONS:
        v = options.get(key)
        if v is None or isinstance(v, bool) or not isinstance(v, int | float):
            continue
        if not (math.isfinite(v) and v > 0):
            raise JobError(f"dataset.options.{key}: must be a finite number > 0, got {v}")


def _check_sizes(cfg: Any, model: Any, where: str) -> None:
    """Check the config's vectors and matrices against the model: which dimension each runs
    over is its ``x-dim`` in the config class's schema (``estimators.fields``)."""
    from estune.estimators.base import as_matrix
    from estune.estimators.fields import dim_size, sized_fields

    values = cfg.model_dump()
    for name, (kind, dim) in sized_fields(type(cfg)).items():
        v, n = values.get(name), dim_size(model, dim)
        if v is None or n is None:  # unset, or a size the model does not declare
            continue
        if kind == "vector":
            if len(v) != n:
                raise JobError(f"{where}.{name}: expected {n} values ({dim}), got {len(v)}")
            continue
        try:
            as_matrix(v, n, name)
        except ValueError as exc:
            raise JobError(f"{where}.{exc} ({dim})") from None


# ---- expansion ----------------------------------------------------------------------------------
class RunSpec(BaseModel):
    """One estimator on one dataset realisation: everything ``execute_run`` needs."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    run_id: str
    job: str
    model: ModelSpec
    dataset: DatasetSpec
    noise: float
    seed: int
    x0: X0Spec
    estimator: EstimatorEntry
    metrics: MetricsSpec
    max_samples: int

    @property
    def dataset_key(self) -> str:
        """Runs with equal keys use the very same data (so it can be built once)."""
        return json.dumps([self.dataset.model_dump(), self.noise, self.seed,
                           self.model.model_dump()], sort_keys=True, default=str)


def run_id_for(job: str, label: str, noise: float, seed: int, config: dict[str, Any],
               extra: dict[str, Any] | None = None) -> str:
    """Stable id: the same job/tuning/noise/seed/config gives the same id (idempotent re-runs)."""
    payload = json.dumps({"job": job, "label": label, "noise": noise, "seed": seed,
                          "config": config, "extra": extra or {}}, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def expand(job: JobSpec) -> list[RunSpec]:
    """All runs of a job, in a stable order: noise, then estimator, then seed."""
    runs = []
    for noise in job.noise:
        for entry in job.estimators:
            for seed in job.seed_list:
                extra = {"dataset": job.dataset.model_dump(), "model": job.model.model_dump(),
                         "x0": job.x0.model_dump(), "match_noise": entry.match_noise}
                rid = run_id_for(job.job, entry.label, noise, seed,
                                 {"estimator": entry.estimator, **entry.config}, extra)
                runs.append(RunSpec(run_id=rid, job=job.job, model=job.model,
                                    dataset=job.dataset, noise=float(noise), seed=int(seed),
                                    x0=job.x0, estimator=entry, metrics=job.metrics,
                                    max_samples=job.limits.max_samples))
    return runs


# ---- results -----------------------------------------------------------------------------------
@dataclass
class RunResult:
    run: RunSpec
    status: str  # "ok" or "failed"
    reason: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    failed_samples: int = 0
    samples: int = 0
    #: arrays for figures and recordings (not in results.json)
    t: np.ndarray | None = None
    variables: list[str] = field(default_factory=list)
    truth: np.ndarray | None = None  # (T, n_vars)
    estimate: np.ndarray | None = None  # (T, n_vars)
    std: np.ndarray | None = None  # (T, n_vars) where the estimator gives covariances
    innovations: np.ndarray | None = None
    output_names: list[str] = field(default_factory=list)
    #: doubtful model settings that still ran (Model.warnings(): a non-monotonic OCV)
    warnings: list[str] = field(default_factory=list)
    #: metrics.variables the dataset has no truth for: {variable: why}
    metrics_missing: dict[str, str] = field(default_factory=dict)

    @property
    def run_id(self) -> str:
        return self.run.run_id

    def record(self) -> dict[str, Any]:
        """The JSON entry of this run in results.json."""
        e = self.run.estimator
        return _clean({
            "run_id": self.run.run_id, "status": self.status, "reason": self.reason,
            "estimator": e.estimator, "label": e.label,
            "config": {"estimator": e.estimator, **e.config},
            "match_noise": e.match_noise, "seed": self.run.seed, "noise": self.run.noise,
            "samples": self.samples, "failed_samples": self.failed_samples,
            "metrics": self.metrics,
            **({"warnings": self.warnings} if self.warnings else {}),
            **({"metrics_missing": self.metrics_missing} if self.metrics_missing else {}),
            # the store keeps runs one by one: each says which metric names it uses
            "schema_version": SCHEMA_VERSION,
        })


def _clean(o: Any) -> Any:
    """JSON-safe: numpy scalars to Python, non-finite floats to None."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


# ---- execution ---------------------------------------------------------------------------------
@dataclass
class _Prepared:
    model: Any
    dataset: Any
    config: Any
    x0: np.ndarray


def build_dataset(spec: DatasetSpec, noise: float, seed: int, max_samples: int) -> Any:
    """The dataset of a run: simulated (seeded) or loaded from the registry, then sliced."""
    if spec.simulate is not None:
        from estune.data.simulate import simulate

        ds = simulate(spec.simulate, seed=seed, noise=noise, **spec.options)
    else:
        from estune.data.registry import load_dataset

        assert spec.name is not None  # DatasetSpec guarantees one source
        ds = load_dataset(spec.name)
    if spec.slice is not None:
        ds = ds.slice(spec.slice.start, spec.slice.stop)
    if max_samples < ds.T:
        raise ValueError(f"limits.max_samples: dataset has {ds.T} samples, more than "
                         f"{max_samples}")
    return ds


def build_model(spec: ModelSpec, dataset: Any) -> Any:
    """The model, with the dataset's fitted params (meta.model_params[model]) under the job's."""
    from estune.models import get_model

    fitted = (dataset.meta or {}).get("model_params", {}).get(spec.name, {})
    return get_model(spec.name, {**fitted, **spec.params}, Ts=spec.Ts or dataset.dt,
                     substeps=spec.substeps)


def draw_x0(spec: X0Spec, model: Any, dataset: Any, seed: int) -> np.ndarray | None:
    """None = the estimator's default (config.x0, else the dataset truth)."""
    if spec.truth:
        return None
    if spec.fixed is not None:
        return np.asarray(spec.fixed, dtype=float)
    assert spec.uniform is not None
    # an independent stream from the measurement noise of the same seed
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    lo = np.broadcast_to(np.asarray(spec.uniform.low, dtype=float), (model.nx,))
    hi = np.broadcast_to(np.asarray(spec.uniform.high, dtype=float), (model.nx,))
    return rng.uniform(lo, hi)


def _prepare(run: RunSpec, dataset: Any | None = None) -> _Prepared:
    from estune.estimators import parse_config

    ds = dataset if dataset is not None else build_dataset(run.dataset, run.noise, run.seed,
                                                            run.max_samples)
    model = build_model(run.model, ds)
    cfg = dict(run.estimator.config)
    if run.estimator.match_noise:
        std = noise_std_of(ds, model)
        cfg["R"] = [max(s * s, run.estimator.noise_floor) for s in std]
    config = parse_config({**cfg, "estimator": run.estimator.estimator})
    x0 = draw_x0(run.x0, model, ds, run.seed)
    if x0 is None:
        from estune.estimators.base import initial_state

        x0 = initial_state(model, ds, config)
    return _Prepared(model, ds, config, x0)


def noise_std_of(dataset: Any, model: Any) -> list[float]:
    """Measurement noise std of each model output, as recorded by the simulator."""
    stds = (dataset.provenance or {}).get("noise_std")
    if not isinstance(stds, dict):
        raise ValueError("match_noise: the dataset does not record its noise "
                         "(provenance.noise_std); only simulated data can be noise-matched")
    return [float(stds.get(n, 0.0)) for n in model.output_names()]


def execute_run(run: RunSpec) -> RunResult:
    """Execute one run. Never raises (except KeyboardInterrupt): failures become status."""
    try:
        prep = _prepare(run)
    except Exception as exc:  # a run must not take the job down with it
        return RunResult(run=run, status="failed", reason=f"setup: {_why(exc)}")
    return _run_prepared(run, prep)


def _run_prepared(run: RunSpec, prep: _Prepared) -> RunResult:
    from estune import estimators

    try:
        t0 = time.perf_counter()
        trace = estimators.run(prep.model, prep.dataset, prep.config, x0=prep.x0,
                               seed=run.seed)
        wall = time.perf_counter() - t0
    except Exception as exc:
        return RunResult(run=run, status="failed", reason=f"estimator: {_why(exc)}",
                         warnings=prep.model.warnings())
    return finish_run(run, prep.model, prep.dataset, trace, wall)


def _why(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {msg[0] if msg else ''}"


def finish_run(run: RunSpec, model: Any, dataset: Any, trace: Any, wall_s: float) -> RunResult:
    """Metrics of one estimator trace against the dataset's truth."""
    try:
        res = _finish(run, model, dataset, trace, wall_s)
    except Exception as exc:
        res = RunResult(run=run, status="failed", reason=f"metrics: {_why(exc)}",
                        samples=int(trace.T), failed_samples=int(trace.failed_samples))
    res.warnings = model.warnings()
    return res


def _finish(run: RunSpec, model: Any, dataset: Any, trace: Any, wall_s: float) -> RunResult:
    X_hat = np.asarray(trace.x_hat, dtype=float)
    T = X_hat.shape[0]
    metrics: dict[str, Any] = {
        "time_per_sample_s": float(trace.time_per_sample_s),
        "setup_s": float(trace.setup_s),
        # the whole run without one-time setup (compilation), as the thesis's Table 7.3 times
        "run_s": float(trace.time_per_sample_s) * T,
        # measured around the estimator call (a batch's share), setup included
        "wall_s": float(wall_s),
        # samples the estimator flagged (kept the prediction): a summary row prose can cite
        "failed_samples": int(trace.failed_samples),
    }
    extra = getattr(trace, "extra", None) or {}
    # how time_per_sample_s was measured: realisations in the call (1 = a single run; > 1 =
    # the call's wall time over realisations × samples, threads in parallel) and CPU time
    metrics["timing_batch"] = int(extra.get("batch", 1) or 1)
    if extra.get("cpu_per_sample_s") is not None:
        metrics["cpu_per_sample_s"] = float(extra["cpu_per_sample_s"])
    if metrics["timing_batch"] == 1:
        metrics["time_per_sample_single_s"] = metrics["time_per_sample_s"]
    if not np.any(np.isfinite(X_hat)):
        return RunResult(run=run, status="failed", reason="estimator: no finite estimate",
                         metrics=metrics, samples=T, failed_samples=int(trace.failed_samples))
    sc = score(model, dataset, trace, run.metrics.variables, run.metrics.armse_last,
               steps=run.metrics.steps, post_step_s=run.metrics.post_step_s,
               consistency=run.metrics.consistency, linearisation=run.metrics.linearisation)
    metrics.update(sc.metrics)
    return RunResult(
        run=run, status="ok", metrics=metrics, failed_samples=int(trace.failed_samples),
        samples=T, t=np.asarray(dataset.t), variables=sc.variables,
        metrics_missing=sc.missing, truth=sc.truth, estimate=sc.estimate, std=sc.std,
        innovations=None if trace.innovations is None else np.asarray(trace.innovations),
        output_names=model.output_names())


def execute_group(runs: list[RunSpec]) -> list[RunResult]:
    """Execute runs that share noise level and data source: each realisation's data is built
    once for all estimators, and each estimator gets one ``run_batch`` call over all seeds
    (CasADi ``map`` for the compiled filters). Falls back to single runs on any trouble."""
    from estune import estimators

    prepared: dict[str, _Prepared | RunResult] = {}
    datasets: dict[str, Any] = {}
    for run in runs:
        try:
            key = run.dataset_key
            if key not in datasets:
                datasets[key] = build_dataset(run.dataset, run.noise, run.seed, run.max_samples)
            prepared[run.run_id] = _prepare(run, datasets[key])
        except Exception as exc:
            prepared[run.run_id] = RunResult(run=run, status="failed",
                                             reason=f"setup: {_why(exc)}")
    out: dict[str, RunResult] = {}
    by_label: dict[str, list[RunSpec]] = {}
    for run in runs:
        done = prepared[run.run_id]
        if isinstance(done, RunResult):
            out[run.run_id] = done
        else:
            by_label.setdefault(run.estimator.label, []).append(run)
    for members in by_label.values():
        preps = [p for r in members if isinstance(p := prepared[r.run_id], _Prepared)]
        batch_ok = False
        if len(members) > 1 and _same_model(preps):
            try:
                t0 = time.perf_counter()
                traces = estimators.run_batch(preps[0].model, [p.dataset for p in preps],
                                              preps[0].config, [p.x0 for p in preps],
                                              seeds=[r.seed for r in members])
                wall = (time.perf_counter() - t0) / len(members)
                for r, p, tr in zip(members, preps, traces, strict=True):
                    out[r.run_id] = finish_run(r, p.model, p.dataset, tr, wall)
                batch_ok = True
            except Exception:
                batch_ok = False  # fall back to one run at a time, which reports per run
            if batch_ok and members[0].metrics.single_timing:
                _time_single(out[members[0].run_id], preps[0])
        if not batch_ok:
            for r, p in zip(members, preps, strict=True):
                out[r.run_id] = _run_prepared(r, p)
    return [out[r.run_id] for r in runs]


def _time_single(res: RunResult, prep: _Prepared) -> None:
    """Time the first realisation of a batched tuning alone (issue 18 #5): the batched
    ``time_per_sample_s`` is a share of a multi-threaded call and can flatter per-sample
    latency. Stored on that run as ``time_per_sample_single_s`` (one value per tuning)."""
    from estune import estimators

    if res.status != "ok":
        return
    try:
        tr = estimators.run(prep.model, prep.dataset, prep.config, x0=prep.x0,
                            seed=res.run.seed)
    except Exception:  # the batched result stands; the single timing is only missing
        return
    res.metrics["time_per_sample_single_s"] = float(tr.time_per_sample_s)
    cpu = (getattr(tr, "extra", None) or {}).get("cpu_per_sample_s")
    if cpu is not None:
        res.metrics["cpu_per_sample_single_s"] = float(cpu)


def _same_model(preps: list[Any]) -> bool:
    first = preps[0]
    return all(p.model.describe()["params"] == first.model.describe()["params"]
               and p.config == first.config for p in preps)


def group_runs(runs: list[RunSpec]) -> list[list[RunSpec]]:
    """Groups for :func:`execute_group`: one per noise level and data source."""
    groups: dict[str, list[RunSpec]] = {}
    for r in runs:
        key = json.dumps([r.dataset.model_dump(), r.model.model_dump(), r.noise],
                         sort_keys=True, default=str)
        groups.setdefault(key, []).append(r)
    return list(groups.values())


# ---- summary -----------------------------------------------------------------------------------
def summarise(job: JobSpec,
              results: list[RunResult] | list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Summary rows: mean, std and n over the successful runs of each (estimator, label,
    variable, metric, noise), with the job's published value and the ratio ours/published.

    With RunResult objects (arrays kept) the Monte Carlo curves give two more metrics:
    ``rmse_mc`` (time mean of RMSE(t) over realisations) and ``armse_mc`` (eq. 4-47)."""
    records = [r.record() if isinstance(r, RunResult) else read_record(r) or {}
               for r in results]
    cells: dict[tuple[str, str, str, str, float], list[float]] = {}
    order: list[tuple[str, str, str, str, float]] = []
    for rec in records:
        if rec.get("status") != "ok":
            continue
        for metric, val in rec.get("metrics", {}).items():
            items = val.items() if isinstance(val, dict) else [("", val)]
            for var, x in items:
                key = (rec["estimator"], rec["label"], var, metric, float(rec["noise"]))
                if key not in cells:
                    cells[key] = []
                    order.append(key)
                cells[key].append(math.nan if x is None else float(x))
    rows = []
    ranged = set(job.metrics.ranges)
    for key in order:
        mean, std, n = M.mean_std(cells[key])
        rows.append(_row(job, key, mean, std, n))
        vals = [x for x in cells[key] if math.isfinite(x)]
        if key[3] in ranged and vals:  # per-realisation extremes and median as their own rows
            est, label, var, metric, noise = key
            for suffix, x in (("_min", min(vals)), ("_median", float(np.median(vals))),
                              ("_max", max(vals))):
                rows.append(_row(job, (est, label, var, metric + suffix, noise), x, math.nan,
                                 len(vals)))
    rows.extend(_monte_carlo_rows(job, [r for r in results if isinstance(r, RunResult)]))
    return rows


def _monte_carlo_rows(job: JobSpec, results: list[RunResult]) -> list[dict[str, Any]]:
    groups: dict[tuple[str, str, float], list[RunResult]] = {}
    for r in results:
        if r.status == "ok" and r.truth is not None and r.estimate is not None:
            groups.setdefault((r.run.estimator.estimator, r.run.estimator.label, r.run.noise),
                              []).append(r)
    rows = []
    for (est, label, noise), rs in groups.items():
        if len({x.truth.shape for x in rs if x.truth is not None}) != 1:
            continue
        for j, var in enumerate(rs[0].variables):
            E = np.stack([x.estimate[:, j] - x.truth[:, j] for x in rs  # type: ignore[index]
                          ])
            curve = M.rmse_t(E)
            rows.append(_row(job, (est, label, var, "rmse_mc", noise),
                             M.rmse_time_mean(curve), math.nan, len(rs)))
            rows.append(_row(job, (est, label, var, "armse_mc", noise),
                             M.armse_thesis(curve, job.metrics.armse_last), math.nan,
                             len(rs)))
    return rows


def _row(job: JobSpec, key: tuple[str, str, str, str, float], mean: float, std: float,
         n: int) -> dict[str, Any]:
    est, label, var, metric, noise = key
    pub, pub_std, source = _published(job, est, label, var, metric, noise)
    ratio = mean / pub if pub not in (None, 0.0) and math.isfinite(mean) else None
    return _clean({"estimator": est, "label": label, "variable": var, "metric": metric,
                   "noise": noise, "mean": mean, "std": std, "n": n, "published": pub,
                   "published_std": pub_std, "source": source, "ratio": ratio})


def _published(job: JobSpec, est: str, label: str, var: str, metric: str,
               noise: float) -> tuple[float | None, float | None, str]:
    mean = std = None
    source = ""
    for p in job.published:
        if p.estimator != est or p.variable != var or p.metric != metric:
            continue
        if p.label is not None and p.label != label:
            continue
        if p.noise is not None and not math.isclose(p.noise, noise, rel_tol=1e-9,
                                                    abs_tol=1e-15):
            continue
        if p.stat == "mean":
            mean, source = p.value, p.source
        else:
            std = p.value
            source = source or p.source
    return mean, std, source


# ---- whole jobs --------------------------------------------------------------------------------
class EstimationKind:
    """Job kind ``estimation``: expanded into runs (:func:`expand`) that the service schedules
    in units of a Monte Carlo group, stores one by one and summarises (:func:`summarise`)."""

    name = "estimation"
    Options: type[BaseModel] = NoOptions
    fans_out = False

    def options(self, job: JobSpec) -> BaseModel:
        return validate_options(NoOptions, job)

    def server_limits(self, job: JobSpec, settings: Any) -> None:
        n_runs = len(job.noise) * job.n_seeds * len(job.estimators)  # counted, not expanded
        if n_runs > settings.max_runs_per_job:
            raise JobError(f"limits.max_runs: the job expands to {n_runs} runs, over the "
                           f"server's limit of {settings.max_runs_per_job}")

    def expand(self, job: JobSpec) -> list[Any]:
        return expand(job)

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Executor | None = None) -> list[Any]:
        return run_estimation_job(job, out_dir, progress, executor)

    def write_outputs(self, job: JobSpec, results: list[Any], out_dir: Path,
                      command: str = "") -> None:
        write_outputs(job, results, out_dir, command=command)

    def fan_out(self, job: JobSpec, context: dict[str, Any]) -> list[Any]:
        raise NotImplementedError("estimation jobs are expanded into runs")

    def run_part(self, job: JobSpec, part: Any) -> Any:
        raise NotImplementedError("estimation jobs are expanded into runs")

    def combine(self, job: JobSpec, out_dir: Path | None, results: list[Any]) -> list[Any]:
        raise NotImplementedError("estimation jobs are expanded into runs")

    def summarise(self, job: JobSpec, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return summarise(job, records)

    def extra_runs(self, records: list[dict[str, Any]], stored: set[str]) -> list[dict[str, Any]]:
        return []


def run_estimation_job(job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
                       executor: Executor | None = None) -> list[RunResult]:
    """Expand, execute (grouped for Monte Carlo batching), in the order of ``expand``."""
    runs = expand(job)
    groups = group_runs(runs)
    results: dict[str, RunResult] = {}
    done = 0
    mapper = executor.map if executor is not None else map
    for group_results in mapper(execute_group, groups):
        for res in group_results:
            results[res.run_id] = res
            done += 1
            if progress is not None:
                progress(done, len(runs), res)
    return [results[r.run_id] for r in runs]


def run_job(job: JobSpec | str | Path | dict[str, Any], out_dir: str | Path | None = None,
            progress: Progress | None = None, executor: Executor | None = None,
            quick: bool = False, command: str = "") -> list[Any]:
    """Run a whole job and (with ``out_dir``) write results.json, report.md and figures.

    ``executor`` is any object with ``map(fn, iterable)`` (a process pool, a Dask client
    wrapper); default serial in this process."""
    from .kinds import job_kind

    spec = load_job(job)
    if quick:
        spec = spec.quick_version()
    out = Path(out_dir) if out_dir is not None else None
    kind = job_kind(spec.kind)
    results: list[Any] = kind.run(spec, out, progress, executor)
    if out is not None:
        kind.write_outputs(spec, results, out, command=command)
    return results


def results_document(job: JobSpec, results: list[RunResult],
                     summary: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    import estune

    return {
        "schema_version": SCHEMA_VERSION,
        "job": job.job, "title": job.title, "kind": job.kind, "reproduces": job.reproduces,
        "estune_version": estune.__version__, "spec": job.model_dump(mode="json"),
        "runs": [r.record() for r in results],
        "summary": summary if summary is not None else summarise(job, results),
    }


def write_outputs(job: JobSpec, results: list[RunResult], out_dir: str | Path,
                  command: str = "", figures: bool = True) -> dict[str, Any]:
    """Write ``results.json`` (atomically), ``report.md`` and PNG figures into ``out_dir``."""
    from .report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = results_document(job, results)
    atomic_write_text(out / "results.json", json.dumps(doc, indent=1, allow_nan=False))
    figs: list[str] = []
    if figures:
        from .figures import write_figures

        figs = write_figures(job, results, out)
    write_report(job, doc, out, figures=figs, command=command)
    return doc
