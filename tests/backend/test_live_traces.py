"""Live per-sample traces of slow runs: the estimator's progress sink, the worker's JSON-lines
channel, the job WebSocket's "trace" events and snapshot history, and the growing Rerun
recording at /api/runs/{id}/live.rrd. The service tests run a real IPOPT MHE on the local
process pool (test_live_traces_dask.py repeats them on a Dask cluster)."""

from __future__ import annotations

import json
import threading
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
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

    d = simulate("battery-soc", seed=0, noise=0.0003, duration=10.0 * 59)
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
    assert streams("mhe", {"solver": "sqp"}) and streams("mhe", {"solver": "fatrop"})
    assert not streams("mhe", {"solver": "gn"}) and not streams("ekf", {})
    assert not streams("nnmhe", {"model_dir": "x"})  # inference: one pass per block


def test_tail_publishes_whole_lines_in_order_and_a_retry_starts_over(tmp_path: Path) -> None:
    from estune.estimators import live
    from estune.execution.live_tail import LiveTail
    from estune.execution.live_worker import JsonLines

    got: list[tuple[str, dict[str, Any]]] = []
    tail = LiveTail(tmp_path, lambda job, ev: got.append((job, ev)))
    tail.watch("j1", [("r1", "MHE")])
    tail.poll()  # no file yet: nothing
    path = tail.job_dir("j1") / "r1.jsonl"
    lines: list[dict[str, Any]] = []
    ch = live.TraceChunker(lines.append, min_interval_s=0.0)
    X = np.arange(20.0).reshape(10, 2)
    ch.trace(4, 10, X, None, ["a", "b"])
    ch.trace(10, 10, X, None, ["a", "b"])
    path.parent.mkdir(parents=True)
    text = "".join(json.dumps(x) + "\n" for x in lines)
    cut = len(json.dumps(lines[0])) + 10  # the first line and part of the second
    path.write_text(text[:cut])
    tail.poll()
    traces = [ev for _, ev in got if ev["type"] == "trace"]
    assert [(e["start"], e["done"], e["seq"]) for e in traces] == [(0, 4, 1)]
    with open(path, "a") as f:
        f.write(text[cut:])
    tail.poll()
    traces = [ev for _, ev in got if ev["type"] == "trace"]
    assert [(e["start"], e["done"], e["seq"]) for e in traces] == [(0, 4, 1), (4, 10, 2)]
    snap = tail.snapshot("j1")["r1"]
    assert snap["x_hat"] == [X[:, 0].tolist(), X[:, 1].tolist()] and snap["seq"] == 2
    # a retry writes a fresh file (a new inode): the run starts over at sample 0
    retry = JsonLines(path)
    retry({"kind": "trace", **{k: v for k, v in lines[0].items() if k != "kind"}})
    tail.poll()
    assert got[-2][1]["start"] == 0 and got[-2][1]["seq"] == 3
    assert tail.snapshot("j1")["r1"]["done"] == 4
    retry.close()
    tail.finish("j1", ["r1"])
    assert tail.recording("j1", "r1") == (None, True)  # nobody asked while it ran
    tail.forget_job("j1")
    assert tail.snapshot("j1") == {} and not tail.job_dir("j1").exists()


def test_a_whole_job_kind_streams_as_run_job(tmp_path: Path) -> None:
    """A window sweep with IPOPT runs as one unit: each of its MHE runs streams under the
    run id "job" and starts over at sample 0."""
    from estune.execution.tasks import run_whole_job

    spec = {"job": "live-sweep", "kind": "window_sweep", "model": {"name": "battery"},
            "dataset": {"simulate": "battery-soc", "options": {"duration": 10.0 * 49}},
            "noise": [0.0003], "realisations": 1, "metrics": {"variables": ["SOC"]},
            "options": {"windows": [2, 3], "mhe": {**MHE_CFG, "N": 2}}}
    out = run_whole_job(spec, data_dir=str(tmp_path / "data"), live_dir=str(tmp_path / "live"))
    assert len(out["records"]) == 2
    lines = [json.loads(x) for x in (tmp_path / "live" / "job.jsonl").read_text().splitlines()]
    traces = [x for x in lines if x["kind"] == "trace"]
    starts = [i for i, x in enumerate(traces) if x["start"] == 0]
    assert len(starts) == 2  # two MHE runs, each from sample 0
    for a, b in zip(starts, [*starts[1:], len(traces)], strict=True):
        assert traces[b - 1]["done"] == 50
        np.testing.assert_array_equal(_indices(traces[a:b]), np.arange(50))
    assert lines[-1] == {"kind": "end"}


# ---- the service -------------------------------------------------------------------------------
@contextmanager
def serving(tmp_path: Path, **settings: Any) -> Iterator[tuple[str, Any]]:
    """A real HTTP server (uvicorn in a thread) on a free loopback port: its /api base URL and
    its settings."""
    import socket

    import uvicorn
    from estune.api.app import create_app

    s = make_settings(tmp_path, **settings)
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(s), host="127.0.0.1", port=port,
                                           log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        assert server.started, "the test server did not start"
        yield f"http://127.0.0.1:{port}/api", s
    finally:
        server.should_exit = True
        thread.join(timeout=30)


def _recv(ws: Any) -> dict[str, Any]:
    return json.loads(ws.recv(timeout=240))  # type: ignore[no-any-return]


def _events_until_final(ws: Any) -> list[dict[str, Any]]:
    events = []
    while True:
        ev = _recv(ws)
        events.append(ev)
        if ev["type"] == "status" and ev["status"] in ("succeeded", "failed", "cancelled"):
            return events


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


def _watch_live_rrd(url: str, run_url: str, out: dict[str, Any]) -> None:
    """A viewer's fetch of live.rrd: the whole body, the run's status when the first bytes
    came, and the bytes received by then."""
    import httpx

    body = bytearray()
    with httpx.stream("GET", url, timeout=240) as r:
        out["status_code"], out["type"] = r.status_code, r.headers.get("content-type")
        for part in r.iter_bytes():
            if part and "first" not in out:
                out["run_status"] = httpx.get(run_url, timeout=30).json()["status"]
                out["first"] = bytes(body + part)
            body += part
    out["body"] = bytes(body)


def live_job_scenario(tmp_path: Path, **settings: Any) -> None:
    """Submit the job to a real server; one WebSocket client from the start, one joining
    mid-run; a viewer fetching live.rrd mid-run; all checked against the stored results."""
    import httpx
    from estune.store.traces import read_trace
    from websockets.sync.client import connect

    with serving(tmp_path, **settings) as (base, s):
        job_id = httpx.post(f"{base}/jobs", json={"yaml": LIVE_JOB}, timeout=60).json()["id"]
        runs = httpx.get(f"{base}/runs", params={"job_id": job_id}, timeout=30).json()
        rid = next(r["run_id"] for r in runs if r["estimator"] == "mhe")
        full_id = f"{job_id}:{rid}"
        events_url = base.replace("http://", "ws://") + f"/jobs/{job_id}/events"
        first: list[dict[str, Any]] = []
        late: list[dict[str, Any]] = []
        rrd: dict[str, Any] = {}
        with connect(events_url) as ws:
            snap = _recv(ws)
            assert snap["type"] == "snapshot" and "traces" in snap
            first.extend(snap["traces"].values())
            while sum(e["type"] == "trace" for e in first) < 2:
                ev = _recv(ws)
                assert not (ev["type"] == "run" and ev["run_id"] == rid), \
                    "the MHE run finished before two trace events arrived"
                first.append(ev)
            viewer = threading.Thread(target=_watch_live_rrd, args=(
                f"{base}/runs/{full_id}/live.rrd", f"{base}/runs/{full_id}", rrd))
            viewer.start()
            ekf_id = f"{job_id}:{next(r['run_id'] for r in runs if r['estimator'] == 'ekf')}"
            ekf_rrd: dict[str, Any] = {}
            ekf_viewer = threading.Thread(target=_watch_live_rrd, args=(
                f"{base}/runs/{ekf_id}/live.rrd", f"{base}/runs/{ekf_id}", ekf_rrd))
            ekf_viewer.start()
            with connect(events_url) as ws2:
                snap2 = _recv(ws2)
                assert snap2["type"] == "snapshot"
                hist = snap2["traces"][rid]
                assert hist["start"] == 0 and 0 < hist["done"] < SAMPLES
                late.append(hist)
                late.extend(_events_until_final(ws2))
            first.extend(_events_until_final(ws))
            viewer.join(timeout=240)
            ekf_viewer.join(timeout=240)
        mine = [e for e in first if e.get("run_id") == rid]
        kinds = [e["type"] for e in mine]
        run_at = kinds.index("run")
        assert kinds[:run_at].count("trace") >= 2 and "trace" not in kinds[run_at:]
        assert all(e["label"] == "MHE ipopt" for e in mine if e["type"] == "trace")
        assert any(e["type"] == "run_progress" for e in mine)
        # the EKF run is fast and batched: it does not stream
        assert not [e for e in first if e["type"] == "trace" and e["run_id"] != rid]
        cols, _ = read_trace(s.artifacts_dir / f"jobs/{job_id}/runs/{rid}.parquet")
        traces = [e for e in mine if e["type"] == "trace"]
        _check_against_stored(traces, cols, SAMPLES)
        # the late client: the history in its snapshot, then only new chunks (no repeats)
        _check_against_stored([e for e in late if e.get("run_id") == rid and
                               e["type"] == "trace"], cols, SAMPLES)
        # the viewer: bytes while the run executed, a prefix that already decodes, and at the
        # end a recording of exactly the streamed samples
        assert rrd["status_code"] == 200 and rrd["type"] == "application/x-rerun"
        assert rrd["run_status"] == "running"
        (tmp_path / "prefix.rrd").write_bytes(rrd["first"])
        n_prefix = len(_scalars(tmp_path / "prefix.rrd")["/states/SOC/estimate"][0])
        assert 0 < n_prefix < SAMPLES
        _check_recording(rrd["body"], tmp_path / "live.rrd", traces, cols)
        # once final, live.rrd answers the finished recording
        done = httpx.get(f"{base}/runs/{full_id}/live.rrd", timeout=60)
        assert done.content == httpx.get(f"{base}/runs/{full_id}/recording.rrd",
                                         timeout=60).content
        # a run that does not stream: live.rrd waited for it, then sent its recording
        assert ekf_rrd["body"] == httpx.get(f"{base}/runs/{ekf_id}/recording.rrd",
                                            timeout=60).content
        assert httpx.get(f"{base}/runs/{job_id}:nothere/live.rrd",
                         timeout=30).status_code == 404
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
            t = rb.column("time").cast(pa.int64()).to_numpy() / 1e9
            v = np.array([x[0] for x in rb.column(vcol).to_pylist()], dtype=float)
            out.setdefault(str(chunk.entity_path), []).append((t, v))
    return {k: (np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts]))
            for k, parts in out.items()}


def _check_recording(data: bytes, path: Path, traces: list[dict[str, Any]],
                     cols: dict[str, np.ndarray]) -> None:
    path.write_bytes(data)
    series = _scalars(path)
    assert "/states/SOC/estimate" in series and "/states/SOC/truth" in series
    assert "/errors/SOC" not in series  # the live recording, not the finished one
    t, v = series["/states/SOC/estimate"]
    order = np.argsort(t, kind="stable")
    idx = _indices(traces)
    np.testing.assert_allclose(t[order], cols["t"][idx], atol=1e-6)
    np.testing.assert_allclose(v[order], cols["xhat:SOC"][idx], rtol=0, atol=1e-12)


@pytest.mark.timeout(400)
def test_live_traces_of_a_slow_mhe_run_on_the_local_pool(tmp_path: Path) -> None:
    live_job_scenario(tmp_path, workers=1)
