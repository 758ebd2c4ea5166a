"""Standing abuse suite for uploads and the HTTP layer (issue 15): decompression and size bombs
rejected before allocation, cross-site writes, ESTUNE_AUTH modes, no server paths in errors,
compiled variants of quick runs bounded.

Every bomb is measured: wall time and the peak of Python allocations (tracemalloc sees numpy,
pandas and pyarrow buffers) or the growth of the process's RSS; the bounds are generous (the
target is < 1 s and < 50 MB on an idle machine; the measured numbers are printed)."""

from __future__ import annotations

import bz2
import gzip
import io
import json
import lzma
import time
import tracemalloc
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import EKF_BATTERY, make_settings

#: generous bounds for one bomb (targets: 1 s, 50 MB)
BOMB_SECONDS = 5.0
BOMB_BYTES = 200 * 1024 * 1024


def rss_bytes() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


def measured(fn: Callable[[], Any]) -> tuple[Any, float, int, int]:
    """(result, seconds, peak traced bytes, RSS growth) of ``fn()``."""
    tracemalloc.start()
    r0 = rss_bytes()
    t0 = time.perf_counter()
    try:
        out = fn()
    finally:
        dt = time.perf_counter() - t0
        _cur, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return out, dt, peak, rss_bytes() - r0


def zeros_csv(mb: int) -> Iterator[bytes]:
    """``mb`` MB of a valid two-column CSV that compresses ~1000:1."""
    yield b"t,y\n"
    row = b"0,0\n" * (1 << 18)  # 1 MB
    for _ in range(mb):
        yield row


def compress(kind: str, mb: int) -> bytes:
    buf = io.BytesIO()
    if kind == "zip":
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf, zf.open("a.csv", "w") as f:
            for c in zeros_csv(mb):
                f.write(c)
        return buf.getvalue()
    opener: Any = {"gzip": gzip.GzipFile, "bz2": bz2.BZ2File, "xz": lzma.LZMAFile}[kind]
    with opener(fileobj=buf, mode="wb") if kind == "gzip" else opener(buf, "wb") as f:
        for c in zeros_csv(mb):
            f.write(c)
    return buf.getvalue()


MAPPING = json.dumps({"time": "t", "outputs": ["y"]})


@pytest.fixture(scope="module")
def bombs() -> dict[str, bytes]:
    return {k: compress(k, 300) for k in ("gzip", "bz2", "xz", "zip")}


@pytest.fixture
def small_limits(tmp_path: Path) -> Iterator[Any]:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, max_expanded_bytes=32 * 1024 * 1024,
                      max_dataset_samples=1_000_000)
    with TestClient(create_app(s, start_jobs=False)) as c:
        yield c


def _upload(client: Any, data: bytes, filename: str, name: str = "bomb",
            mapping: str | None = MAPPING, fmt: str | None = "csv") -> Any:
    form: dict[str, str] = {"name": name}
    if mapping is not None:
        form["mapping"] = mapping
    if fmt is not None:
        form["format"] = fmt
    return client.post("/api/datasets", files={"file": (filename, data)}, data=form)


def _stored(client: Any) -> list[str]:
    return [r["name"] for r in client.get("/api/datasets").json()]


def _report(label: str, dt: float, peak: int, rss: int) -> None:
    print(f"\n[bomb] {label}: {dt * 1000:.0f} ms, peak traced {peak / 2**20:.1f} MB, "
          f"RSS +{rss / 2**20:.1f} MB")


# ---- bombs ----------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["gzip", "bz2", "xz", "zip"])
@pytest.mark.parametrize("named", ["by-suffix", "by-content"])
def test_compressed_csv_bomb_is_413_before_parsing(small_limits: Any, bombs: dict[str, bytes],
                                                   kind: str, named: str) -> None:
    """300 MB of CSV in < 1 MB: refused from the counted expansion, not parsed."""
    data = bombs[kind]
    assert len(data) < 1_000_000
    suffix = {"gzip": ".csv.gz", "bz2": ".csv.bz2", "xz": ".csv.xz", "zip": ".zip"}[kind]
    filename = f"bomb{suffix}" if named == "by-suffix" else "bomb.csv"
    r, dt, peak, rss = measured(lambda: _upload(small_limits, data, filename))
    _report(f"{kind} {named} ({len(data)} B)", dt, peak, rss)
    assert r.status_code == 413, r.text
    body = r.json()
    assert "max_expanded_bytes" in body["detail"] and body["errors"][0]["field"] == "file"
    assert body["errors"][0]["limit"] == "max_expanded_bytes"
    assert "bomb" not in _stored(small_limits)
    assert dt < BOMB_SECONDS and peak < BOMB_BYTES


def test_small_compressed_csv_still_imports_by_content(small_limits: Any) -> None:
    t = np.arange(200) * 0.1
    text = "t,y\n" + "".join(f"{a:.3f},{np.sin(a):.6f}\n" for a in t)
    for filename in ("ok.csv.gz", "ok.csv"):  # gzip named .csv: decompressed by content
        r = _upload(small_limits, gzip.compress(text.encode()), filename, name="ok",
                    fmt="csv")
        assert r.status_code == 201, r.text
        assert r.json()["samples"] == 200
        small_limits.delete("/api/datasets/ok")


def test_parquet_row_bomb_is_413_from_the_footer(small_limits: Any, tmp_path: Path) -> None:
    """Millions of constant rows compress to almost nothing in Parquet: the row count in the
    footer is checked before a column is read."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 20_000_000
    p = tmp_path / "rows.parquet"
    table = pa.table({"t": pa.array(np.zeros(1, dtype=np.float64)).take(
        pa.array(np.zeros(n, dtype=np.int32))), "y": pa.nulls(n, pa.float64())})
    pq.write_table(table, p, compression="zstd", row_group_size=4_000_000)
    del table
    data = p.read_bytes()
    assert len(data) < 2_000_000
    for mapping in (MAPPING, None):  # a column mapping, and an estune dataset file
        r, dt, peak, rss = measured(lambda m=mapping: _upload(  # type: ignore[misc]
            small_limits, data, "rows.parquet", mapping=m, fmt="parquet"))
        _report(f"parquet {n} rows ({len(data)} B), mapping={mapping is not None}", dt, peak,
                rss)
        assert r.status_code == 413, r.text
        assert "max_dataset_samples" in r.json()["detail"]
        assert dt < BOMB_SECONDS and peak < BOMB_BYTES
    assert "bomb" not in _stored(small_limits)


def test_tiny_csv_with_a_tiny_dt_is_413_before_the_grid(small_limits: Any) -> None:
    """40 bytes asking for dt = 1e-7 s over 64 s (640 M samples): refused from span/dt."""
    csv = b"t,y\n0,1\n1,2\n3,3\n64,4\n"
    for mapping in ({"time": "t", "outputs": ["y"], "dt": 1e-7},   # non-uniform: resampled
                    {"time": "t", "outputs": ["y"], "dt": 1e-9}):
        r, dt, peak, rss = measured(lambda m=mapping: _upload(  # type: ignore[misc]
            small_limits, csv, "tiny.csv", mapping=json.dumps(m)))
        _report(f"csv dt={mapping['dt']}", dt, peak, rss)
        assert r.status_code == 413, r.text
        assert r.json()["errors"][0]["field"] == "mapping.dt"
        assert "max_dataset_samples" in r.json()["detail"]
        assert dt < BOMB_SECONDS and peak < BOMB_BYTES
    # uniform time, and a dt that resamples a uniform record: the same cap on that branch
    uniform = b"t,y\n0,1\n1,2\n2,3\n64,4\n".replace(b"64", b"3")
    r = _upload(small_limits, uniform, "u.csv",
                mapping=json.dumps({"time": "t", "outputs": ["y"], "dt": 1e-7}))
    assert r.status_code == 413 and r.json()["errors"][0]["field"] == "mapping.dt", r.text
    assert "bomb" not in _stored(small_limits)


def test_uniform_record_over_the_sample_cap_is_413(tmp_path: Path) -> None:
    from estune.data.columns import build_dataset
    from estune.data.limits import ImportLimits, ImportTooLargeError, applied

    cols = {"t": np.arange(1001) * 0.5, "y": np.zeros(1001)}
    with applied(ImportLimits(max_samples=1000)), pytest.raises(ImportTooLargeError) as e:
        build_dataset(cols, {"time": "t", "outputs": ["y"]}, "u")
    assert "max_dataset_samples" in str(e.value)
    build_dataset(cols, {"time": "t", "outputs": ["y"]}, "u")  # the library default is larger


def test_mat_bomb_is_413_before_loadmat(small_limits: Any, tmp_path: Path) -> None:
    """A MAT v5 file whose compressed variable inflates to 400 MB."""
    import scipy.io as sio

    p = tmp_path / "bomb.mat"
    # 50 M zeros as uint8 (MATLAB's compact storage): tiny compressed, 50 MB inflated,
    # 400 MB as the float64 array the loader would build
    sio.savemat(p, {"t": np.arange(3.0), "y": np.zeros(50_000_000, dtype=np.uint8)},
                do_compression=True)
    data = p.read_bytes()
    assert len(data) < 1_000_000
    r, dt, peak, rss = measured(lambda: _upload(small_limits, data, "bomb.mat", fmt="mat"))
    _report(f"mat ({len(data)} B)", dt, peak, rss)
    assert r.status_code == 413, r.text
    assert "max_expanded_bytes" in r.json()["detail"]
    assert dt < BOMB_SECONDS and peak < BOMB_BYTES


def test_rdata_compact_sequence_bomb_is_refused() -> None:
    from estune.data.limits import ImportLimits, ImportTooLargeError, applied
    from estune.data.loaders import rdata

    with applied(ImportLimits(max_samples=10_000)), pytest.raises(ImportTooLargeError):
        rdata._check_length(1e12)
    with applied(ImportLimits(max_samples=10_000)), pytest.raises(ImportTooLargeError):
        rdata._check_length(float("inf"))
    rdata._check_length(100.0)


def test_detail_of_a_large_stored_dataset_is_quick(small_limits: Any) -> None:
    """The preview of the biggest dataset the limits allow is read once, not per field."""
    from estune.data.registry import save_dataset
    from estune.data.schema import Dataset

    T = 1_000_000
    ds = Dataset(name="big", t=np.arange(T) * 0.01, U=np.zeros((T, 1)),
                 Z=np.sin(np.arange(T) * 1e-4)[:, None], input_names=["u"],
                 output_names=["y"])
    save_dataset(ds)
    del ds
    r, dt, peak, rss = measured(lambda: small_limits.get("/api/datasets/big"))
    _report(f"GET /api/datasets/big ({T} samples)", dt, peak, rss)
    assert r.status_code == 200 and r.json()["samples"] == T
    assert dt < BOMB_SECONDS


# ---- no server paths in errors --------------------------------------------------------------
def _no_paths(body: dict[str, Any], *paths: Path) -> None:
    text = json.dumps(body)
    for p in paths:
        assert str(p) not in text, text
    assert "/tmp/" not in text and "/home/" not in text, text


def test_errors_never_show_server_paths(client: Any, settings: Any) -> None:
    """The upload's temp path and a stored dataset's path stay on the server (defect 8)."""
    mapping = json.dumps({"time": "t", "outputs": ["y"]})
    r = client.post("/api/datasets", files={"file": ("x.parquet", b"garbage")},
                    data={"name": "x", "format": "parquet", "mapping": mapping})
    assert r.status_code == 400 and "upload.parquet" in r.json()["detail"], r.text
    _no_paths(r.json(), settings.data_dir)
    bad = settings.data_dir / "datasets"
    bad.mkdir(parents=True, exist_ok=True)
    (bad / "bad.parquet").write_bytes(b"PAR1xxxxPAR1")
    r = client.get("/api/datasets/bad")
    assert r.status_code == 400 and "bad.parquet" in r.json()["detail"], r.text
    _no_paths(r.json(), settings.data_dir)
    r = client.post("/api/runs", json={"model": "battery", "dataset": "bad",
                                       "config": EKF_BATTERY})
    assert r.status_code == 400, r.text
    _no_paths(r.json(), settings.data_dir)


def test_the_error_handler_scrubs_any_absolute_path() -> None:
    from estune.api.errors import scrub_paths

    assert scrub_paths("file: cannot read /tmp/a/b/upload.csv: x") == \
        "file: cannot read upload.csv: x"
    assert scrub_paths("source '/home/u/.local/share/estune/datasets/d.parquet'") == \
        "source 'd.parquet'"
    # expressions, ratios and API paths are not file paths
    for keep in ("a/b/c and (x)/y/z", "GET /api/jobs/x", "ratio 1/2"):
        assert scrub_paths(keep) == keep


# ---- cross-site writes ----------------------------------------------------------------------
CSV = b"t,y\n0,1\n1,2\n2,3\n"


def _csv_upload(client: Any, name: str, headers: dict[str, str] | None = None) -> Any:
    return client.post("/api/datasets", files={"file": ("a.csv", CSV)}, headers=headers or {},
                       data={"name": name, "mapping": MAPPING, "overwrite": "true"})


def test_cross_site_writes_are_refused_on_the_tokenless_server(client: Any) -> None:
    """A multipart POST from a foreign page got 201 (defect 6): refused before the body is
    read, nothing stored; same-origin pages and clients without Origin keep working."""
    foreign = [{"Origin": "http://evil.example"}, {"Origin": "null"},
               {"Origin": "http://127.0.0.1:9999"},  # another port is another origin
               {"Sec-Fetch-Site": "cross-site"}]
    for h in foreign:
        r = _csv_upload(client, "csrf", h)
        assert r.status_code == 403, (h, r.text)
        assert r.json()["errors"][0]["field"] == "origin"
        r = client.delete("/api/datasets/battery-soc-sim", headers=h)
        assert r.status_code == 403, (h, r.text)
        r = client.post("/api/jobs", json={"yaml": "job: x"}, headers=h)
        assert r.status_code == 403, (h, r.text)
    assert "csrf" not in _stored(client)
    host = "testserver"
    for h in [{}, {"Origin": f"http://{host}", "Sec-Fetch-Site": "same-origin"},
              {"Sec-Fetch-Site": "none"}]:
        assert _csv_upload(client, "ok", h).status_code == 201, h
    # reads from anywhere are untouched (CORS decides what a page may read)
    assert client.get("/api/datasets", headers={"Origin": "http://evil.example"}) \
        .status_code == 200


def test_configured_cors_origins_may_write(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, cors_origins=["http://localhost:5173"])
    with TestClient(create_app(s, start_jobs=False)) as c:
        assert _csv_upload(c, "ok", {"Origin": "http://localhost:5173",
                                     "Sec-Fetch-Site": "same-site"}).status_code == 201
        assert _csv_upload(c, "no", {"Origin": "http://localhost:5174"}).status_code == 403


# ---- ESTUNE_AUTH ----------------------------------------------------------------------------
def _app(tmp_path: Path, **over: Any) -> Any:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    return TestClient(create_app(make_settings(tmp_path, **over), start_jobs=False))


def test_auth_writes_keeps_reads_open(tmp_path: Path) -> None:
    with _app(tmp_path, api_token="s3cret", auth="writes") as c:
        assert c.get("/api/datasets").status_code == 200
        assert _csv_upload(c, "w").status_code == 401
        assert _csv_upload(c, "w", {"Authorization": "Bearer s3cret"}).status_code == 201


def test_auth_all_protects_reads_and_the_websocket(tmp_path: Path) -> None:
    from starlette.websockets import WebSocketDisconnect

    with _app(tmp_path, api_token="s3cret", auth="all") as c:
        for path in ("/api/datasets", "/api/models", "/api/jobs", "/api/datasets/battery-soc-sim"):
            r = c.get(path)
            assert r.status_code == 401, (path, r.text)
            assert r.json()["errors"][0]["field"] == "authorization"
            assert c.get(path, headers={"Authorization": "Bearer wrong"}).status_code == 401
            assert c.get(path, headers={"Authorization": "Bearer s3cret"}).status_code == 200
        # the dashboard's cookie works for reads (images, downloads, the WebSocket) ...
        c.cookies.set("estune_token", "s3cret")
        assert c.get("/api/datasets").status_code == 200
        # ... never for writes, which need the header
        assert _csv_upload(c, "w").status_code == 401
        c.cookies.clear()
        assert c.get("/api/health").status_code == 200  # probes stay open
        with pytest.raises(WebSocketDisconnect) as e, \
                c.websocket_connect("/api/jobs/nope/events") as ws:
            ws.receive_text()
        assert e.value.code == 4401
        with c.websocket_connect("/api/jobs/nope/events",
                                 headers={"Authorization": "Bearer s3cret"}) as ws:
            msg = json.loads(ws.receive_text())
            assert msg["type"] == "error"  # through the guard: the job does not exist
        c.cookies.set("estune_token", "s3cret")
        with c.websocket_connect("/api/jobs/nope/events") as ws:
            assert json.loads(ws.receive_text())["type"] == "error"


def test_auth_all_without_a_token_is_refused(tmp_path: Path) -> None:
    from estune.api.app import create_app

    with pytest.raises(ValueError, match="ESTUNE_API_TOKEN"):
        create_app(make_settings(tmp_path, auth="all"))


def test_serve_defaults_to_auth_all_off_loopback(monkeypatch: pytest.MonkeyPatch,
                                                 tmp_path: Path) -> None:
    import uvicorn
    from estune.api import cli
    from typer.testing import CliRunner

    seen: dict[str, Any] = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: seen.update(app=app, **kw))
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "d"))
    monkeypatch.setenv("ESTUNE_API_TOKEN", "s3cret")
    monkeypatch.delenv("ESTUNE_AUTH", raising=False)
    out = CliRunner().invoke(cli.app, ["serve", "--host", "0.0.0.0"])
    assert out.exit_code == 0, out.output
    assert "token protects: all" in out.output
    out = CliRunner().invoke(cli.app, ["serve", "--host", "127.0.0.1"])
    assert "token protects: writes" in out.output
    monkeypatch.setenv("ESTUNE_AUTH", "all")
    monkeypatch.delenv("ESTUNE_API_TOKEN")
    out = CliRunner().invoke(cli.app, ["serve", "--host", "127.0.0.1"])
    assert out.exit_code == 2 and "ESTUNE_AUTH=all needs ESTUNE_API_TOKEN" in out.output


# ---- compiled variants of quick runs --------------------------------------------------------
def test_quick_runs_bound_compiled_variants_and_never_compile_in_the_request(
        client: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every new model parameter used to run gcc in the request thread and add a library
    (defect 7): now gcc runs on the background worker, the VM answers meanwhile, and at most
    ESTUNE_JIT_CACHE_VARIANTS libraries per filter and model stay on disk."""
    import threading

    from estune.estimators import compiled
    from service_fixtures import battery_dataset

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    cap = 3
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("ESTUNE_JIT_CACHE_VARIANTS", str(cap))
    compiled.clear_memory_cache()
    gcc_threads: list[str] = []
    real_gcc = compiled._gcc

    def spy(*a: Any) -> None:
        gcc_threads.append(threading.current_thread().name)
        real_gcc(*a)

    monkeypatch.setattr(compiled, "_gcc", spy)
    battery_dataset()
    cfg = {k: v for k, v in EKF_BATTERY.items() if k != "jit"}  # jit on (the default)

    def run(c_n: float, jit: bool = True) -> dict[str, Any]:
        r = client.post("/api/runs", json={"model": "battery", "dataset": "battery-test",
                                           "config": {**cfg, "jit": jit},
                                           "model_params": {"C_n": c_n}, "width": 50})
        assert r.status_code == 200, r.text
        return r.json()["metrics"]  # type: ignore[no-any-return]

    libs = lambda: sorted((tmp_path / "cache" / "casadi").glob("*.so"))
    first = run(2.0)  # the VM's answer while gcc runs
    compiled.wait_for_background(120)
    again = run(2.0)  # the compiled library's
    reference = run(2.0, jit=False)
    for m in (again, reference):
        assert m["rmse"]["SOC"] == pytest.approx(first["rmse"]["SOC"], rel=1e-9)
    for i in range(1, 6):  # each compiled in turn: the oldest are pruned
        run(2.0 + 0.01 * i)
        compiled.wait_for_background(120)
        assert len(libs()) <= cap, libs()
    answers = {}
    for i in range(40):  # a slider dragged through 40 values: nothing waits for gcc
        answers[i] = run(2.5 + 0.001 * i)
    compiled.wait_for_background(120)
    assert len(libs()) <= cap, libs()
    assert gcc_threads and set(gcc_threads) == {"estune-gcc"}, gcc_threads
    for i in (0, 39):  # answers are right whichever backend gave them
        ref = run(2.5 + 0.001 * i, jit=False)
        assert answers[i]["rmse"]["SOC"] == pytest.approx(ref["rmse"]["SOC"], rel=1e-9)
    assert len(compiled._MEMORY) <= 3 * cap  # in memory too, per family (ekf, battery)
    print(f"\n[compile] {len(gcc_threads)} background gcc runs for 46 variants, "
          f"{len(libs())} libraries kept")


def test_pruning_tolerates_files_vanishing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) \
        -> None:
    from estune.estimators import compiled

    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("ESTUNE_JIT_CACHE_VARIANTS", "2")
    d = compiled.cache_dir()
    d.mkdir(parents=True)
    files = [d / f"estune_ekf_battery_{i:024x}.so" for i in range(5)]
    other = d / f"estune_ekf_battery_x_{0:024x}.so"  # another model's family: never counted
    for k, p in enumerate([*files, other]):
        p.write_bytes(b"")
        import os

        os.utime(p, (1000 + k, 1000 + k))
    real_stat = Path.stat

    def flaky(self: Path, *a: Any, **kw: Any) -> Any:
        if self == files[0]:
            raise FileNotFoundError(self)  # pruned by another process meanwhile
        return real_stat(self, *a, **kw)

    monkeypatch.setattr(Path, "stat", flaky)
    compiled.prune_disk("ekf_battery", keep=files[1])
    left = sorted(p.name for p in d.glob("*.so"))
    assert files[1].name in left and files[4].name in left and other.name in left
    assert files[2].name not in left and files[3].name not in left
    assert compiled._load("estune_ekf_battery_gone", d / "gone.so") is None


def test_unauthenticated_write_is_refused_before_its_body_is_read() -> None:
    """An upload without the token was read in full before the 401 (defect 9): the guard
    answers from the headers alone, so the body is never received."""
    import asyncio

    from estune.api.security import RequestGuard

    inner_called: list[bool] = []

    async def inner(scope: Any, receive: Any, send: Any) -> None:
        inner_called.append(True)

    async def receive() -> dict[str, Any]:
        raise AssertionError("the body was read")

    sent: list[dict[str, Any]] = []

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    guard = RequestGuard(inner, cors_origins=[], auth="writes", token="s3cret")
    scope = {"type": "http", "method": "POST", "path": "/api/datasets",
             "headers": [(b"host", b"127.0.0.1:8000"), (b"content-length", b"52428800")]}
    asyncio.run(guard(scope, receive, send))
    assert not inner_called
    assert sent[0]["status"] == 401
    body = json.loads(b"".join(m.get("body", b"") for m in sent[1:]))
    assert body["errors"][0]["field"] == "authorization"
    # with the token the request goes on to the app
    scope["headers"].append((b"authorization", b"Bearer s3cret"))
    asyncio.run(guard(scope, receive, send))
    assert inner_called
