"""The quick run behind the sliders: one pass of a quick estimator (EKF/UKF/LS/RLS, or one
whose declared cost fits the record, e.g. the Gauss–Newton MHE: ``quick_estimate``) over a
dataset, answered synchronously with metrics and traces downsampled to the plot's width."""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationError

from estune.downsample import lttb, minmax
from estune.serialize import finite_list

from .deps import Service
from .errors import ApiError, invalid
from .modelcache import model_for, model_lock


class QuickRunRequest(BaseModel):
    """A quick run: ``config`` is an estimator config (``estimator`` selects the class)."""

    model_config = ConfigDict(extra="forbid")

    model: str = Field(max_length=80, examples=["battery"])
    dataset: str = Field(pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$", examples=["battery-sample"])
    config: dict[str, Any] = Field(examples=[{"estimator": "ekf", "P0": [1e-3] * 5,
                                              "Q": [1e-8] * 5, "R": [1e-4]}])
    model_params: dict[str, Any] = Field(default_factory=dict)
    Ts: float | None = Field(default=None, gt=0)
    substeps: int | None = Field(default=None, ge=1, le=1000)
    start: int = Field(default=0, ge=0)
    stop: int | None = Field(default=None, ge=1)
    #: number of points per trace sent back (the plot's width in pixels)
    width: int = Field(default=1000, ge=2)
    downsample: Literal["minmax", "lttb"] = "minmax"
    #: only these states/outputs in the traces (default: all)
    variables: list[str] | None = None
    #: ARMSE over the last S + 1 samples
    armse_last: int = Field(default=100, ge=0)
    #: store the run (metrics, config, trace) so it can be compared and recorded later
    save: StrictBool = False


#: a quick run is answered in the request; estimators not always quick qualify when their
#: declared cost per sample times the record's samples stays under this
QUICK_BUDGET_S = 1.0


def may_be_quick(name: str) -> bool:
    """Quick always (EKF/UKF/LS/RLS) or for small enough records (a declared cost, e.g. the
    Gauss–Newton MHE): the estimator's ``CAPABILITIES`` decide (estimators/capabilities.py)."""
    from estune import estimators

    caps = estimators.capabilities_of(name)
    return caps.quick or callable(caps.cost_per_sample_s) or caps.cost_per_sample_s is not None


def quick_estimate(name: str, model: Any, cfg: Any, samples: int) -> tuple[bool, float]:
    """The one quick-run rule: ``(eligible, estimated seconds)``. Declared quick estimators
    always are; others when ``cost_per_sample_s(model, config) × samples < QUICK_BUDGET_S``."""
    from estune import estimators

    caps = estimators.capabilities_of(name)
    cost = caps.cost(model, cfg)
    estimate = float(cost * samples) if cost is not None else float("inf")
    if caps.quick:
        return True, estimate if cost is not None else 0.0
    return estimate < QUICK_BUDGET_S, estimate


def score(model: Any, ds: Any, trace: Any, S: int) -> dict[str, Any]:
    """The job records' error metrics (``analysis.scoring``: rmse, armse, rmse_thesis,
    armse_thesis, r2 floored at 0, r2_raw) of every state that has truth, and the residual
    RMSE of every output (ARCHITECTURE "Metrics names")."""
    from estune.analysis import scoring
    from estune.data.binding import bind

    sc = scoring.score(model, ds, trace, bind(model, ds).truth_states, S)
    out: dict[str, Any] = {k: sc.metrics.get(k, {}) for k in scoring.ERROR_METRICS}
    out.update(residual_rmse=scoring.residual_rmse(model, trace),
               time_per_sample_s=trace.time_per_sample_s, setup_s=trace.setup_s,
               failed_samples=trace.failed_samples)
    return out


def trace_channels(ds: Any, trace: Any) -> list[tuple[str, str, str, np.ndarray,
                                                       np.ndarray | None]]:
    """(name, role, variable, values, sigma) of every series worth plotting."""
    chans: list[tuple[str, str, str, np.ndarray, np.ndarray | None]] = []
    truth = ({n: ds.X[:, j] for j, n in enumerate(ds.state_names)}
             if ds.X is not None else {})
    for i, n in enumerate(trace.state_names):
        sd = trace.x_std[:, i] if trace.x_std is not None else None
        chans.append((f"estimate:{n}", "estimate", n, trace.x_hat[:, i], sd))
        if n in truth:
            chans.append((f"truth:{n}", "truth", n, truth[n], None))
    for j, n in enumerate(ds.output_names):
        if ds.Z is not None and j < ds.Z.shape[1]:
            chans.append((f"measurement:{n}", "measurement", n, ds.Z[:, j], None))
        if trace.residuals is not None and j < trace.residuals.shape[1]:
            chans.append((f"residual:{n}", "residual", n, trace.residuals[:, j], None))
        if trace.innovations is not None and j < trace.innovations.shape[1]:
            chans.append((f"innovation:{n}", "innovation", n, trace.innovations[:, j], None))
    if trace.nis is not None:
        chans.append(("nis", "nis", "", np.asarray(trace.nis, dtype=float), None))
    return chans


def _visible_envelope(lo: np.ndarray, hi: np.ndarray, resolution: float = 1e-3) -> bool:
    """Whether a bucket's min/max spread is ever wider than ``resolution`` of the channel's
    range (about a pixel of a 1000-pixel plot); a narrower envelope draws as the line itself
    and is not sent."""
    ok = np.isfinite(lo) & np.isfinite(hi)
    if not ok.any():
        return False
    span = float(np.max(hi[ok]) - np.min(lo[ok]))
    return bool(span > 0 and np.max(hi[ok] - lo[ok]) > resolution * span)


def downsampled(ds: Any, trace: Any, width: int, method: str,
                variables: list[str] | None) -> dict[str, Any]:
    chans = trace_channels(ds, trace)
    if variables is not None:
        chans = [c for c in chans if c[2] in variables or c[1] == "nis"]
    units = ds.units
    t = ds.t
    out: dict[str, Any] = {"method": method, "samples": int(len(t)), "channels": []}
    if method == "minmax" or len(t) <= width:
        cols = [c[3] for c in chans]
        bands = [(c[3] - 2 * c[4], c[3] + 2 * c[4]) for c in chans if c[4] is not None]
        stack = np.column_stack(cols + [b for pair in bands for b in pair]) if cols else \
            np.zeros((len(t), 0))
        tb, mean, lo, hi = minmax(t, stack, width)
        merged = len(tb) < len(t)
        out["t"] = finite_list(tb, 10)
        k = len(cols)
        for j, (name, role, var, _y, sd) in enumerate(chans):
            ch: dict[str, Any] = {"name": name, "role": role, "variable": var,
                                  "unit": units.get(var, ""), "y": finite_list(mean[:, j])}
            if merged and _visible_envelope(lo[:, j], hi[:, j]):
                ch["lo"], ch["hi"] = finite_list(lo[:, j]), finite_list(hi[:, j])
            if sd is not None:
                ch["band_lo"] = finite_list(lo[:, k])
                ch["band_hi"] = finite_list(hi[:, k + 1])
                k += 2
            out["channels"].append(ch)
        if trace.status is not None and np.any(trace.status):
            starts = np.linspace(0, len(t), len(tb) + 1).round().astype(np.int64)[:-1]
            flags = np.bitwise_or.reduceat(np.asarray(trace.status, dtype=np.int64), starts) \
                if merged else np.asarray(trace.status, dtype=np.int64)
            out["status"] = [int(f) for f in flags]
        return out
    out["t"] = None  # every channel carries its own chosen samples
    for name, role, var, y, sd in chans:
        idx = lttb(t, y, width)
        ch = {"name": name, "role": role, "variable": var, "unit": units.get(var, ""),
              "t": finite_list(t[idx], 10), "y": finite_list(y[idx])}
        if sd is not None:
            ch["band_lo"] = finite_list((y - 2 * sd)[idx])
            ch["band_hi"] = finite_list((y + 2 * sd)[idx])
        out["channels"].append(ch)
    return out


def _prefetch_windows(svc: Service, name: str, model: Any, cfg: Any, n: int,
                      lock: Any) -> None:
    """After a live MHE (Gauss–Newton) run: compile the neighbouring window lengths in the
    background, so the N slider's next move is answered by compiled code, not the VM
    (``mhe_gn.prefetch_neighbours``; only lengths that are quick runs here)."""
    if name != "mhe" or getattr(cfg, "solver", None) != "gn":
        return
    from estune.estimators.mhe import Weights
    from estune.estimators.mhe_gn import prefetch_neighbours

    def allowed(length: int) -> bool:
        return length <= svc.settings.max_horizon and quick_estimate(
            name, model, cfg.model_copy(update={"N": length}), n)[0]

    prefetch_neighbours(model, cfg, Weights.resolve(model, cfg), lock=lock, allowed=allowed)


def quick_run(svc: Service, req: QuickRunRequest, keep_trace: bool = False) -> dict[str, Any]:
    """Run, score and downsample; errors name the request field."""
    from estune import estimators
    from estune.api.routes.datasets import cached_dataset
    from estune.data.binding import in_model_order

    t0 = time.perf_counter()
    cfg_data = dict(req.config)
    name = str(cfg_data.get("estimator", ""))
    if name not in estimators.estimator_names() or not may_be_quick(name):
        quick = sorted(n for n in estimators.estimator_names() if may_be_quick(n))
        raise ApiError(422, f"config.estimator: {name or 'missing'!s} is not a quick estimator "
                       f"(quick: {quick}); submit a job for the others", field="config.estimator")
    try:
        cfg = estimators.parse_config(cfg_data)
    except ValidationError as exc:
        raise invalid(exc, "config") from None
    ds = cached_dataset(svc, req.dataset)
    if req.start or req.stop is not None:
        if req.stop is not None and req.stop <= req.start:
            raise ApiError(422, "stop: must be greater than start", field="stop")
        if req.start >= ds.T - 1:
            raise ApiError(422, f"start: the dataset has {ds.T} samples", field="start")
        ds = ds.slice(req.start, req.stop)
    n = int(ds.T)
    if n > svc.settings.max_quick_samples:
        raise ApiError(422, f"stop: {n} samples is over the quick-run limit of "
                       f"{svc.settings.max_quick_samples}; slice the data or submit a job",
                       field="stop")
    width = min(req.width, svc.settings.max_trace_width)
    model, key = model_for(svc, req.model, ds, req.model_params, req.Ts, req.substeps)
    ok, estimate = quick_estimate(name, model, cfg, n)
    if not ok:
        raise ApiError(422, f"config.estimator: {name} with these settings is not a quick run "
                       f"here: about {estimate:.1f} s for {n} samples (quick runs stay under "
                       f"{QUICK_BUDGET_S:g} s); run it as a job or slice the data",
                       field="config.estimator")
    from estune.estimators import compiled

    # a new model variant (parameter, Ts, substeps) is answered by the CasADi VM while gcc runs
    # on the one background worker: no request waits for a compiler (compiled.py)
    with model_lock((key, name)), compiled.background(True):
        trace = estimators.run(model, ds, cfg)
    _prefetch_windows(svc, name, model, cfg, n, model_lock((key, name)))
    metrics = score(model, ds, trace, req.armse_last)
    # the model's channels first, so residual/innovation j is labelled with its output
    view = in_model_order(model, ds)
    result = {"model": req.model, "dataset": req.dataset, "estimator": name,
              "config": cfg.model_dump(mode="json"), "samples": ds.T,
              "dataset_checksum": ds.checksum(), "metrics": metrics,
              "status_counts": trace.to_dict()["status_counts"],
              "traces": downsampled(view, trace, width, req.downsample, req.variables)}
    # settings that run but deserve a look (a non-monotonic OCV): the UI shows them
    result["warnings"] = model.warnings()
    result["elapsed_s"] = time.perf_counter() - t0
    if keep_trace:
        result["_trace"] = (view, trace)
    return result
