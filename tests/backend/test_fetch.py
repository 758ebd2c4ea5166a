"""Downloads tested for real against a local HTTP server on 127.0.0.1 that serves a copy of the
shared data files, with Range support, a truncating mode and corrupted files."""

import hashlib
import http.server
import re
import shutil
import threading
import zipfile
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from estune.data import fetch
from estune.data.fetch import FetchError


class _Handler(http.server.BaseHTTPRequestHandler):
    root: Path
    truncate_first: set[str]
    ignore_range = False
    log: list[tuple[str, str | None]]

    def log_message(self, *args):  # keep the test output clean
        pass

    def do_GET(self):
        name = unquote(self.path.split("?")[0].removeprefix("/files/"))
        path = self.root / name
        rng = self.headers.get("Range")
        self.log.append((name, rng))
        if not path.is_file():
            self.send_error(404)
            return
        data = path.read_bytes()
        start = 0
        if rng and not self.ignore_range:
            m = re.match(r"bytes=(\d+)-$", rng)
            start = int(m.group(1))
            if start >= len(data):
                self.send_error(416)
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if name in self.truncate_first:
            self.truncate_first.discard(name)
            self.wfile.write(body[: len(body) // 3])  # then drop the connection
            self.wfile.flush()
            self.close_connection = True
            return
        self.wfile.write(body)


@pytest.fixture
def server(tmp_path, monkeypatch):
    root = tmp_path / "srv"
    root.mkdir()
    handler = type("H", (_Handler,), {"root": root, "truncate_first": set(), "log": []})
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    th = threading.Thread(target=httpd.serve_forever, daemon=True)
    th.start()
    monkeypatch.setenv("ESTUNE_FETCH_BASE_URL", f"http://127.0.0.1:{httpd.server_port}/files")
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path / "cache"))
    yield handler
    httpd.shutdown()
    httpd.server_close()


def _sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def _yes(source, text):
    assert text  # the licence text is shown
    return True


def test_tyre_demo_download_with_pinned_checksums(server, shared_datasets):
    for n in ("cornering.mat", "drivebrake.mat"):
        shutil.copy(shared_datasets / "ttc_tire_deidentified" / n, server.root / n)
    seen = []
    paths = fetch.fetch_tyre_demo(accept=_yes, progress=lambda d, t: seen.append((d, t)))
    assert [p.name for p in paths] == ["cornering.mat", "drivebrake.mat"]
    assert _sha(paths[0]) == fetch.TYRE_FILES["cornering.mat"]
    assert seen and seen[-1][0] == seen[-1][1]  # progress reached the total
    # second call: cached, verified, no request
    n_requests = len(server.log)
    fetch.fetch_tyre_demo()  # licence already accepted: no prompt needed
    assert len(server.log) == n_requests


def _blob(server, name="blob.bin", size=3_000_000):
    data = np.random.default_rng(0).integers(0, 256, size, dtype=np.uint8).tobytes()
    (server.root / name).write_bytes(data)
    return fetch.Remote(name, "unused", "nasa-rw", sha256=hashlib.sha256(data).hexdigest())


def test_truncated_download_is_resumed_with_range(server):
    remote = _blob(server)
    server.truncate_first.add(remote.filename)
    path = fetch.download(remote, fetch.cache_dir() / "t")
    assert _sha(path) == remote.sha256
    ranges = [r for n, r in server.log if n == remote.filename]
    assert ranges[0] is None and ranges[1] == "bytes=1000000-"  # a third came through
    assert not path.with_name(path.name + ".part").exists()


def test_resume_against_a_server_without_range_support_restarts(server):
    remote = _blob(server)
    server.truncate_first.add(remote.filename)
    server.ignore_range = True
    path = fetch.download(remote, fetch.cache_dir() / "t")
    assert _sha(path) == remote.sha256 and len(server.log) == 2


def test_checksum_mismatch_leaves_nothing(server):
    remote = _blob(server)
    data = bytearray((server.root / remote.filename).read_bytes())
    data[1000] ^= 0xFF
    (server.root / remote.filename).write_bytes(bytes(data))
    d = fetch.cache_dir() / "t"
    with pytest.raises(FetchError, match="^checksum: blob.bin has SHA-256"):
        fetch.download(remote, d)
    assert list(d.iterdir()) == []


def test_unknown_checksum_is_recorded_then_enforced(server, tmp_path):
    (server.root / "blob.bin").write_bytes(b"x" * 200_000)
    remote = fetch.Remote("blob.bin", "unused", "nasa-rw")
    p = fetch.download(remote)
    assert fetch._json(fetch.cache_dir() / "checksums.json")["blob.bin"] == _sha(p)
    p.unlink()
    (server.root / "blob.bin").write_bytes(b"y" * 200_000)  # the source changed
    with pytest.raises(FetchError, match="recorded at its first download"):
        fetch.download(remote)


def test_licence_must_be_accepted(server):
    with pytest.raises(FetchError, match="^licence: the terms of nasa-rw"):
        fetch.fetch_nasa_cells(["RW9"])
    with pytest.raises(FetchError, match="were not accepted"):
        fetch.fetch_nasa_cells(["RW9"], accept=lambda s, t: False)
    with pytest.raises(FetchError, match="^cells: unknown"):
        fetch.fetch_nasa_cells(["RW99"], accept=_yes)


def test_nasa_zip_download_and_extract(server, shared_datasets, monkeypatch):
    name = fetch.NASA_ZIPS[4][0]
    with zipfile.ZipFile(server.root / name, "w", zipfile.ZIP_STORED) as zf:
        zf.write(shared_datasets / "nasa_randomized_battery_rw26" / "RW26.mat",
                 "RW_Skewed_High_40C_DataSet_2Post/data/Matlab/RW26.mat")
    # the served zip is ours, not NASA's: its MD5 is unknown (recorded at first download)
    monkeypatch.setitem(fetch.NASA_ZIPS, 4, (name, None, fetch.NASA_ZIPS[4][2]))
    out = fetch.fetch_nasa_cells(["rw26"], accept=_yes)
    assert _sha(out["RW26"]) == _sha(shared_datasets / "nasa_randomized_battery_rw26" /
                                     "RW26.mat")
    assert [n for n, _ in server.log] == [name]
    with pytest.raises(FetchError, match="has no RW27.mat"):
        fetch.fetch_nasa_cells(["RW27"], accept=_yes)


def test_http_error_is_one_clear_line(server):
    remote = fetch.Remote("missing.bin", "unused", "nasa-rw")
    with pytest.raises(FetchError, match="^download: missing.bin: HTTP 404"):
        fetch.download(remote)


def test_cli_fetch_shows_licence_and_needs_consent(server, shared_datasets):
    from estune.cli import _register, app
    from typer.testing import CliRunner

    _register()
    for n in ("cornering.mat", "drivebrake.mat"):
        shutil.copy(shared_datasets / "ttc_tire_deidentified" / n, server.root / n)
    r = CliRunner()
    res = r.invoke(app, ["datasets", "fetch", "tyre-ttc-demo"], input="n\n")
    assert res.exit_code == 1 and "Tire Test Consortium" in res.output
    assert "Traceback" not in res.output
    res = r.invoke(app, ["datasets", "fetch", "tyre-ttc-demo", "--yes"])
    assert res.exit_code == 0, res.output
    assert "cornering.mat" in res.output and "--format tyre-ttc" in res.output
