"""Live per-sample traces of slow runs: the estimator's progress sink, the worker's JSON-lines
channel, the job WebSocket's "trace" events and snapshot history, and the growing Rerun
recording at /api/runs/{id}/live.rrd. The service tests run a real IPOPT MHE on the local
process pool (test_live_traces_dask.py repeats them on a Dask cluster)."""

from __future__ import annotations

import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import make_settings

MHE_CFG = {"N": 10, "rho": [1e-8, 10.0, 1e-8, 1e-8, 1e-8], "x0": [0.0, 0.9, 0.05, 0.05, 500.0],
           "solver": "ipopt"}
SAMPLES = 1000

LIVE_JOB = f"""
job: live-mhe-test
model: {{name: battery}}
dataset:
  simulate: battery-soc
  options: {{duration: {10.0 * (SAMPLES - 1)}}}
noise: [0.0003]
realisations: 1
estimators:
  - estimator: mhe
    label: MHE ipopt
    config: {{N: 10, rho: [1.0e-8, 10.0, 1.0e-8, 1.0e-8, 1.0e-8], solver: ipopt,
             x0: [0.0, 0.9, 0.05, 0.05, 500.0]}}
  - estimator: ekf
    label: EKF
    config: {{P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}}
metrics: {{variables: [SOC, U_p], armse_last: 20}}
"""


# ---- the sink ----------------------------------------------------------------------------------
class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _indices(chunks: list[dict[str, Any]]) -> np.ndarray:
    return np.concatenate([np.arange(c["start"], c["done"], c["stride"]) for c in chunks])


def test_report_without_a_sink_does_nothing() -> None:
    from estune.estimators import live

    assert not live.active()
    live.report(1, 10, np.zeros((10, 2)))  # no sink: nothing to call, nothing raised
    live.progress(1, 10, "epoch 1")


def test_chunker_strides_rate_limits_and_sends_the_end() -> None:
    from estune.estimators import live

    clock, out = Clock(), []
    T = 10_000
    ch = live.TraceChunker(out.append, t=np.arange(T) * 0.5, max_points=2000,
                           min_interval_s=0.25, clock=clock)
    X = np.full((T, 2), np.nan)
    with live.using(ch):
        for k in range(T):
            X[k] = [k, -k]
            clock.now += 0.001  # 1 ms per sample: 10 s in all
            live.report(k + 1, T, X, None, ["a", "b"])
    assert out[-1]["done"] == T
    assert len(out) <= 10.0 / 0.25 + 2  # at most ~4 chunks per second (+ first and last)
    idx = _indices(out)
    stride = out[0]["stride"]
    assert stride == 5 and len(idx) <= 2000
    np.testing.assert_array_equal(idx, np.arange(0, T, stride))  # no gap, no repeat
    a = np.concatenate([c["x_hat"][0] for c in out])
    t = np.concatenate([c["t"] for c in out])
    np.testing.assert_array_equal(a, idx)
    np.testing.assert_array_equal(t, idx * 0.5)
    assert all(c["flags"] == [0] * len(c["t"]) for c in out)


def test_chunker_nan_is_null_truth_per_state_and_restart_starts_at_zero() -> None:
    from estune.estimators import live

    out: list[dict[str, Any]] = []
    ch = live.TraceChunker(out.append, truth={"a": np.arange(4.0)}, min_interval_s=0.0)
    X = np.array([[np.nan, 1.0], [2.0, np.inf], [3.0, 3.0], [4.0, 4.0]])
    ch.trace(2, 4, X, np.array([1, 0, 0, 0]), ["a", "b"])
    assert out[0]["x_hat"] == [[None, 2.0], [1.0, None]]
    assert out[0]["x_true"] == [[0.0, 1.0], [None, None]]  # "b" has no truth
    assert out[0]["flags"] == [1, 0] and out[0]["t"] == [0.0, 1.0]  # index when t unknown
    ch.trace(4, 4, X, None, ["a", "b"])
    assert out[1]["start"] == 2
    ch.trace(1, 4, X, None, ["a", "b"])  # a second run in the same context
    assert out[2]["start"] == 0 and out[2]["done"] == 1


def test_mhe_streams_its_samples_and_is_unchanged_by_the_sink() -> None:
    from estune.data.simulate import simulate
    from estune.estimators import live, mhe
    from estune.models import get_model

    d = simulate("battery-soc", seed=0, noise=0.0003, duration=10.0 * 149)
    m = get_model("battery")
    cfg = mhe.Config(**MHE_CFG)
    plain = mhe.run(m, d, cfg)
    out: list[dict[str, Any]] = []
    with live.using(live.TraceChunker(out.append, t=d.t, min_interval_s=0.0)):
        streamed = mhe.run(m, d, cfg)
    np.testing.assert_array_equal(plain.x_hat, streamed.x_hat)
    idx = _indices(out)
    np.testing.assert_array_equal(idx, np.arange(d.T))
    X = np.concatenate([np.array(c["x_hat"], dtype=float).T for c in out])
    np.testing.assert_array_equal(X, streamed.x_hat)
    assert out[0]["state_names"] == m.state_names()


def test_nnmhe_training_reports_its_epochs() -> None:
    pytest.importorskip("torch")
    from estune.estimators import live, nnmhe
    from mhe_toys import tank_data

    m, d = tank_data(120, noise=0.01, seed=5)
    x0 = np.array([1.0, 0.8])
    out: list[dict[str, Any]] = []
    cfg = nnmhe.TrainConfig(N=3, hidden=4, max_epochs=30, patience=100, train_fraction=0.6)
    with live.using(live.TraceChunker(out.append, min_interval_s=0.0)):
        nnmhe.train(m, d.U, d.Z, d.X, x0, cfg)
    assert [o["done"] for o in out] == list(range(1, 31))
    assert all(o["kind"] == "progress" and o["total"] == 30 and "loss" in o["message"]
               for o in out)


def test_streams_only_the_slow_paths() -> None:
    from estune.estimators.live import streams

    assert streams("mhe", {"solver": "ipopt"}) and streams("mhe", {})
    assert streams("mhe", {"solver": "sqp"}) and streams("nnmhe", {"model_dir": "x"})
    assert not streams("mhe", {"solver": "gn"}) and not streams("ekf", {})


# ---- the service -------------------------------------------------------------------------------
def _events_until_final(ws: Any, limit_s: float = 240) -> list[dict[str, Any]]:
    events = []
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        ev = ws.receive_json()
        events.append(ev)
        if ev["type"] == "status" and ev["status"] in ("succeeded", "failed", "cancelled"):
            return events
    raise AssertionError("the job did not finish")


def _stored_estimate(client: Any, job_id: str, run_id: str) -> dict[str, np.ndarray]:
    from estune.store.traces import read_trace

    svc = client.app.state.service
    cols, _ = read_trace(Path(svc.artifacts.path(f"jobs/{job_id}/runs/{run_id}.parquet")))
    return cols


def _check_against_stored(chunks: list[dict[str, Any]], cols: dict[str, np.ndarray],
                          T: int) -> None:
    idx = _indices(chunks)
    assert len(np.unique(idx)) == len(idx) and idx[0] == 0
    assert chunks[-1]["done"] == T and idx[-1] >= T - chunks[-1]["stride"]
    names = chunks[0]["state_names"]
    for var in ("SOC", "U_p"):
        j = names.index(var)
        got = np.concatenate([np.array(c["x_hat"][j], dtype=float) for c in chunks])
        np.testing.assert_allclose(got, cols[f"xhat:{var}"][idx], rtol=0, atol=1e-12)
        truth = np.concatenate([np.array(c["x_true"][j], dtype=float) for c in chunks])
        np.testing.assert_allclose(truth, cols[f"x:{var}"][idx], rtol=0, atol=1e-12)
    t = np.concatenate([c["t"] for c in chunks])
    np.testing.assert_allclose(t, cols["t"][idx], rtol=0, atol=1e-9)


def live_job_scenario(tmp_path: Path, **settings: Any) -> None:
    """Submit the job; one client from the start, one joining mid-run; a viewer asking for
    live.rrd mid-run; check everything against the stored results."""
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, **settings)
    with TestClient(create_app(s)) as c:
        job_id = c.post("/api/jobs", json={"yaml": LIVE_JOB}).json()["id"]
        runs = c.get("/api/runs", params={"job_id": job_id}).json()
        runs = runs.get("runs", runs) if isinstance(runs, dict) else runs
        mhe_run = next(r for r in runs if r["estimator"] == "mhe")
        rid = mhe_run["run_id"]
        first: list[dict[str, Any]] = []
        late: list[dict[str, Any]] = []
        rrd: dict[str, Any] = {}
        with c.websocket_connect(f"/api/jobs/{job_id}/events") as ws:
            snap = ws.receive_json()
            assert snap["type"] == "snapshot" and "traces" in snap
            first.extend(e for e in snap["traces"].values())
            while sum(e["type"] == "trace" for e in first) < 2:
                ev = ws.receive_json()
                assert not (ev["type"] == "run" and ev["run_id"] == rid), \
                    "the MHE run finished before two trace events arrived"
                first.append(ev)
            # a viewer opens the live recording while the run executes
            viewer = threading.Thread(target=lambda: rrd.update(
                r=c.get(f"/api/runs/{job_id}:{rid}/live.rrd")))
            viewer.start()
            with c.websocket_connect(f"/api/jobs/{job_id}/events") as ws2:
                snap2 = ws2.receive_json()
                assert snap2["type"] == "snapshot"
                hist = snap2["traces"][rid]
                assert hist["start"] == 0 and 0 < hist["done"] < SAMPLES
                late.append(hist)
                late.extend(_events_until_final(ws2))
            first.extend(_events_until_final(ws))
            viewer.join(timeout=120)
        mine = [e for e in first if e.get("run_id") == rid]
        kinds = [e["type"] for e in mine]
        run_at = kinds.index("run")
        assert kinds[:run_at].count("trace") >= 2 and "trace" not in kinds[run_at:]
        assert all(e["label"] == "MHE ipopt" for e in mine if e["type"] == "trace")
        assert any(e["type"] == "run_progress" for e in mine)
        # the EKF run is fast and batched: it does not stream
        assert not [e for e in first if e["type"] == "trace" and e["run_id"] != rid]
        cols = _stored_estimate(c, job_id, rid)
        _check_against_stored([e for e in mine if e["type"] == "trace"], cols, SAMPLES)
        # the late client: history in its snapshot, then only new chunks (no repeats)
        _check_against_stored([e for e in late if e.get("run_id") == rid and
                               e["type"] == "trace"], cols, SAMPLES)
        r = rrd["r"]
        assert r.status_code == 200 and r.headers["content-type"] == "application/x-rerun"
        _check_recording(r.content, tmp_path / "live.rrd", mine, cols)
        # once final, live.rrd answers the finished recording
        done = c.get(f"/api/runs/{job_id}:{rid}/live.rrd")
        assert done.content == c.get(f"/api/runs/{job_id}:{rid}/recording.rrd").content
        assert c.get(f"/api/runs/{job_id}:nothere/live.rrd").status_code == 404
        assert not (s.data_dir / "live" / job_id).exists()  # live files go with the job


def _scalars(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """entity -> (time in s, values) of the Scalars in an .rrd, decoded as a stream."""
    import pyarrow as pa
    from rerun.experimental import RrdReader

    out: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for chunk in RrdReader(path).stream():
            if chunk.is_static:
                continue
            rb = chunk.to_record_batch()
            names = rb.schema.names
            vcol = next((n for n in names if n.endswith("Scalars:scalars")), None)
            if vcol is None or "time" not in names:
                continue
            tcol = rb.column("time")
            t = tcol.cast(pa.int64()).to_numpy() / 1e9
            v = np.array([x[0] for x in rb.column(vcol).to_pylist()], dtype=float)
            out.setdefault(str(chunk.entity_path), []).append((t, v))
    return {k: (np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts]))
            for k, parts in out.items()}


def _check_recording(data: bytes, path: Path, events: list[dict[str, Any]],
                     cols: dict[str, np.ndarray]) -> None:
    path.write_bytes(data)
    series = _scalars(path)
    assert "/states/SOC/estimate" in series and "/states/SOC/truth" in series
    assert "/errors/SOC" not in series  # the live recording, not the finished one
    t, v = series["/states/SOC/estimate"]
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    idx = _indices([e for e in events if e["type"] == "trace"])
    np.testing.assert_allclose(t, cols["t"][idx], atol=1e-6)
    np.testing.assert_allclose(v, cols["xhat:SOC"][idx], rtol=0, atol=1e-12)


@pytest.mark.timeout(300)
def test_live_traces_of_a_slow_mhe_run_on_the_local_pool(tmp_path: Path) -> None:
    live_job_scenario(tmp_path, workers=1)


@pytest.mark.timeout(300)
def test_live_rrd_arrives_and_decodes_while_the_run_executes(tmp_path: Path) -> None:
    """Through a real HTTP server: the first bytes of live.rrd come while the run is still
    running, and that prefix already decodes to the samples streamed so far."""
    import socket

    import httpx
    import uvicorn
    from estune.api.app import create_app

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(make_settings(tmp_path, workers=1)),
                                           host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{port}/api"
    try:
        deadline = time.monotonic() + 30
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        job_id = httpx.post(f"{base}/jobs", json={"yaml": LIVE_JOB}, timeout=30).json()["id"]
        runs = httpx.get(f"{base}/runs", params={"job_id": job_id}, timeout=30).json()
        rid = next(r["id"] for r in runs if r["estimator"] == "mhe")
        received = bytearray()
        status_at_first = None
        with httpx.stream("GET", f"{base}/runs/{rid}/live.rrd", timeout=120) as r:
            assert r.status_code == 200
            assert r.headers["content-type"] == "application/x-rerun"
            for part in r.iter_bytes():
                if status_at_first is None and part:
                    status_at_first = httpx.get(f"{base}/runs/{rid}", timeout=30).json()["status"]
                    prefix = tmp_path / "prefix.rrd"
                    prefix.write_bytes(received + part)
                    n_prefix = len(_scalars(prefix)["/states/SOC/estimate"][0])
                received += part
        assert status_at_first == "running"
        full = tmp_path / "full.rrd"
        full.write_bytes(bytes(received))
        n_full = len(_scalars(full)["/states/SOC/estimate"][0])
        assert 0 < n_prefix < n_full == SAMPLES  # 1000 samples: stride 1, every sample
    finally:
        server.should_exit = True
        thread.join(timeout=30)
