"""Downloads of the public datasets from their official sources, into a cache folder.

* NASA Randomized Battery Usage cells: the seven zips of Zenodo record 15277374 (each holds four
  cells as ``<set>/data/Matlab/RWxx.mat`` and ``.../R/RWxx.Rda``); the requested cells' ``.mat``
  files are extracted next to the zip.
* The de-identified FSAE TTC demo files (``cornering.mat``, ``drivebrake.mat``) of the public
  magic-formula-tyre-library repository, pinned to a commit.

Every download goes to ``<name>.part`` first and is resumed with an HTTP Range request after an
interrupted transfer; the finished file is checked against a known checksum (SHA-256, or the
MD5 the record lists) or, where none is known, against the SHA-256 recorded at the first
download (``checksums.json`` in the cache), and only then renamed into place. A checksum
mismatch deletes the download. Each source's licence text is shown before its first use and
the acceptance is remembered (``licences.json``).

Cache folder: ``ESTUNE_CACHE_DIR`` or ``ESTUNE_DATA_DIR/cache``. ``ESTUNE_FETCH_BASE_URL``
replaces the host and path of every source (a mirror, or a local server in tests): the file is
then fetched from ``<base>/<file name>``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import urllib.error
import urllib.parse
import urllib.request
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from http.client import HTTPException
from pathlib import Path
from typing import Any

from estune.data.schema import DatasetError

CHUNK = 1 << 16


class FetchError(DatasetError):
    """A download that failed; the message names the source or the check that failed."""


@dataclass(frozen=True)
class Remote:
    """One downloadable file."""

    filename: str
    url: str
    licence: str
    sha256: str | None = None
    md5: str | None = None


LICENCES = {
    "nasa-rw": (
        "NASA Ames Prognostics Center of Excellence (PCoE), Randomized Battery Usage Data Set "
        "(data set 11), B. Bole, C. Kulkarni, M. Daigle, 2014. Distributed on Zenodo, record "
        "15277374 (reported there under CC BY 4.0; check the record's licence before "
        "redistributing). Acknowledge the data set and cite: B. Bole, C. Kulkarni, M. Daigle, "
        "'Adaptation of an Electrochemistry-based Li-Ion Battery Model to Account for "
        "Deterioration Observed Under Randomized Use', Annual Conference of the PHM Society, "
        "2014."),
    "tyre-ttc-demo": (
        "De-identified FSAE Tire Test Consortium (TTC) data, tested at Calspan TIRF, published "
        "in the magic-formula-tyre-library (teasit) with the TTC's permission for demonstration "
        "purposes. Raw TTC data is restricted to consortium members: use these files for "
        "demonstration and testing only and do not redistribute them."),
}

ZENODO = "https://zenodo.org/records/15277374/files/"
#: zip number -> (file name, MD5 listed for the Zenodo record, cells)
NASA_ZIPS: dict[int, tuple[str, str | None, tuple[str, ...]]] = {
    1: ("1. Battery_Uniform_Distribution_Charge_Discharge_DataSet_2Post.zip",
        "4c140b2223fbd31c5f17f6c4ff470d9e", ("RW9", "RW10", "RW11", "RW12")),
    2: ("2. Battery_Uniform_Distribution_Discharge_Room_Temp_DataSet_2Post.zip",
        "aa53dce833e0ce7ee75376846dec4e59", ("RW3", "RW4", "RW5", "RW6")),
    3: ("3. Battery_Uniform_Distribution_Variable_Charge_Room_Temp_DataSet_2Post.zip",
        "f7a4bd5502895073f362f09327b323af", ("RW1", "RW2", "RW7", "RW8")),
    4: ("4. RW_Skewed_High_40C_DataSet_2Post.zip",
        "b871415f3dc1da96f0f8848e66162767", ("RW25", "RW26", "RW27", "RW28")),
    5: ("5. RW_Skewed_High_Room_Temp_DataSet_2Post.zip",
        "9a0fabc687ae3a8d990c9d6f2f0412d4", ("RW17", "RW18", "RW19", "RW20")),
    6: ("6. RW_Skewed_Low_40C_DataSet_2Post.zip",
        "120d9f075fcd3672d76ac625324234f8", ("RW21", "RW22", "RW23", "RW24")),
    7: ("7. RW_Skewed_Low_Room_Temp_DataSet_2Post.zip",
        "14130c74dd2caa3c6fbda83df26eb55d", ("RW13", "RW14", "RW15", "RW16")),
}

TYRE_COMMIT = "642592f9769c5ad010ddeee950e50ecc0573405a"
TYRE_BASE = ("https://raw.githubusercontent.com/teasit/magic-formula-tyre-library/"
             f"{TYRE_COMMIT}/doc/examples/ttc/")
TYRE_FILES = {
    "cornering.mat": "4a0cbc31edd53041a5321b17e1f9124261f700d92092c58eb9af6104d32031bb",
    "drivebrake.mat": "7093b8475e41118f49eab98f9da33b96825d5621b1267005e012f6930069723f",
}


def nasa_remote(zip_no: int) -> Remote:
    name, md5, _ = NASA_ZIPS[zip_no]
    return Remote(name, ZENODO + urllib.parse.quote(name) + "?download=1", "nasa-rw", md5=md5)


def tyre_remotes() -> list[Remote]:
    return [Remote(n, TYRE_BASE + n, "tyre-ttc-demo", sha256=h) for n, h in TYRE_FILES.items()]


def cell_zip(cell: str) -> int:
    c = cell.strip().upper()
    for k, (_, _, cells) in NASA_ZIPS.items():
        if c in cells:
            return k
    raise FetchError(f"cells: unknown NASA random-walk cell {cell!r} (RW1 to RW28)")


# ---- cache, checksums, licences -------------------------------------------------------------
def cache_dir() -> Path:
    env = os.environ.get("ESTUNE_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    from estune.data.registry import data_dir

    return data_dir() / "cache"


def _json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_json(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def file_digest(path: Path, algo: str = "sha256") -> str:
    h = hashlib.new(algo)
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def ensure_licence(source: str, accept: Callable[[str, str], bool] | None) -> None:
    """Show the licence of ``source`` on first use; remember the acceptance in the cache."""
    path = cache_dir() / "licences.json"
    accepted = _json(path)
    if accepted.get(source):
        return
    text = LICENCES[source]
    if accept is None:
        raise FetchError(f"licence: the terms of {source} have not been accepted yet; read "
                         f"them and accept (CLI: --yes):\n{text}")
    if not accept(source, text):
        raise FetchError(f"licence: the terms of {source} were not accepted; nothing downloaded")
    accepted[source] = {"accepted_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    _write_json(path, accepted)


def _source_url(remote: Remote) -> str:
    base = os.environ.get("ESTUNE_FETCH_BASE_URL")
    if base:
        return base.rstrip("/") + "/" + urllib.parse.quote(remote.filename)
    return remote.url


def _verify(remote: Remote, path: Path) -> str:
    """Check ``path`` against the known or recorded checksum; return its SHA-256."""
    sha = file_digest(path)
    recorded = _json(cache_dir() / "checksums.json").get(remote.filename)
    if remote.sha256 and sha != remote.sha256:
        raise FetchError(f"checksum: {remote.filename} has SHA-256 {sha}, expected "
                         f"{remote.sha256}")
    if remote.md5:
        md5 = file_digest(path, "md5")
        if md5 != remote.md5:
            raise FetchError(f"checksum: {remote.filename} has MD5 {md5}, expected {remote.md5}")
    if not remote.sha256 and recorded and sha != recorded:
        raise FetchError(f"checksum: {remote.filename} has SHA-256 {sha}, but {recorded} was "
                         "recorded at its first download")
    return sha


def _record(remote: Remote, sha: str) -> None:
    path = cache_dir() / "checksums.json"
    data = _json(path)
    if data.get(remote.filename) != sha:
        data[remote.filename] = sha
        _write_json(path, data)


# ---- download -------------------------------------------------------------------------------
ProgressFn = Callable[[int, int | None], None]


def _rich_progress(label: str) -> tuple[ProgressFn, Callable[[], None]]:
    from rich.progress import (
        BarColumn,
        DownloadColumn,
        Progress,
        TransferSpeedColumn,
    )

    prog = Progress("[progress.description]{task.description}", BarColumn(), DownloadColumn(),
                    TransferSpeedColumn())
    prog.start()
    task = prog.add_task(label, total=None)

    def update(done: int, total: int | None) -> None:
        prog.update(task, completed=done, total=total)

    return update, prog.stop


def download(remote: Remote, dest: Path | None = None, *,
             progress: bool | ProgressFn = False, retries: int = 5,
             timeout: float = 60.0) -> Path:
    """Download ``remote`` into ``dest`` (default: the cache), resuming interrupted transfers,
    and verify it. An already downloaded file that verifies is returned at once."""
    dest = dest or cache_dir()
    dest.mkdir(parents=True, exist_ok=True)
    final = dest / remote.filename
    if final.is_file():
        try:
            _record(remote, _verify(remote, final))
            return final
        except FetchError:
            final.unlink()  # a corrupted cache entry: fetch it again
    part = final.with_name(final.name + ".part")
    url = _source_url(remote)
    if callable(progress):
        update: ProgressFn | None = progress
        stop: Callable[[], None] = lambda: None  # noqa: E731
    elif progress:
        update, stop = _rich_progress(remote.filename)
    else:
        update, stop = None, lambda: None
    try:
        last_error: Exception | None = None
        for attempt in range(retries + 1):
            try:
                if _transfer(url, part, update, timeout):
                    break
            except (urllib.error.URLError, HTTPException, OSError) as exc:
                if isinstance(exc, urllib.error.HTTPError) and exc.code not in (416, 500, 502,
                                                                                 503, 504):
                    raise FetchError(f"download: {remote.filename}: HTTP {exc.code} from "
                                     f"{url}") from None
                last_error = exc
                time.sleep(min(0.2 * 2 ** attempt, 5.0))
        else:
            raise FetchError(f"download: {remote.filename} did not complete after "
                             f"{retries + 1} attempts ({last_error}); run again to resume")
    finally:
        stop()
    try:
        sha = _verify(remote, part)
    except FetchError:
        part.unlink(missing_ok=True)
        raise
    os.replace(part, final)
    _record(remote, sha)
    return final


def _transfer(url: str, part: Path, update: ProgressFn | None, timeout: float) -> bool:
    """One request: resume ``part`` if it exists. True when the file is complete."""
    have = part.stat().st_size if part.exists() else 0
    req = urllib.request.Request(url, headers={"User-Agent": "estune-fetch"})
    if have:
        req.add_header("Range", f"bytes={have}-")
    try:
        resp = urllib.request.urlopen(req, timeout=timeout)  # noqa: S310 (https/http only)
    except urllib.error.HTTPError as exc:
        if exc.code == 416 and have:  # nothing left to send: the part is complete or wrong
            part.unlink()
        raise
    with resp:
        status = resp.status
        length = resp.headers.get("Content-Length")
        if status == 206:
            m = re.match(r"bytes (\d+)-(\d+)/(\d+|\*)", resp.headers.get("Content-Range", ""))
            if not m or int(m.group(1)) != have:
                raise OSError("the server resumed at the wrong offset")
            total = int(m.group(3)) if m.group(3) != "*" else None
            mode = "ab"
        else:  # 200: the server ignored the range, start over
            have = 0
            total = int(length) if length is not None else None
            mode = "wb"
        done = have
        with part.open(mode) as f:
            while True:
                block = resp.read(CHUNK)
                if not block:
                    break
                f.write(block)
                done += len(block)
                if update:
                    update(done, total)
    if total is not None and done < total:
        raise OSError(f"connection closed after {done} of {total} bytes")
    return True


# ---- the two sources ------------------------------------------------------------------------
def fetch_nasa_cells(cells: list[str], *, accept: Callable[[str, str], bool] | None = None,
                     progress: bool | ProgressFn = False) -> dict[str, Path]:
    """Download the zips holding ``cells`` and extract each cell's ``RWxx.mat``."""
    if not cells:
        raise FetchError("cells: name at least one cell, e.g. RW9,RW10")
    ensure_licence("nasa-rw", accept)
    out: dict[str, Path] = {}
    for no in sorted({cell_zip(c) for c in cells}):
        remote = nasa_remote(no)
        z = download(remote, cache_dir() / "nasa-rw", progress=progress)
        want = [c.strip().upper() for c in cells if cell_zip(c) == no]
        try:
            with zipfile.ZipFile(z) as zf:
                names = zf.namelist()
                for cell in want:
                    member = next((n for n in names if re.search(
                        rf"(^|/)Matlab/{cell}\.mat$", n, re.IGNORECASE)), None)
                    if member is None:
                        raise FetchError(f"download: {remote.filename} has no {cell}.mat")
                    target = z.parent / f"{cell}.mat"
                    tmp = target.with_name(target.name + ".tmp")
                    with zf.open(member) as src, tmp.open("wb") as dst:
                        while block := src.read(1 << 20):
                            dst.write(block)
                    os.replace(tmp, target)
                    out[cell] = target
        except zipfile.BadZipFile:
            z.unlink()
            raise FetchError(f"download: {remote.filename} is not a valid zip; deleted, run "
                             "again") from None
    return out


def fetch_tyre_demo(*, accept: Callable[[str, str], bool] | None = None,
                    progress: bool | ProgressFn = False) -> list[Path]:
    """Download ``cornering.mat`` and ``drivebrake.mat`` (SHA-256 pinned)."""
    ensure_licence("tyre-ttc-demo", accept)
    return [download(r, cache_dir() / "tyre-ttc-demo", progress=progress)
            for r in tyre_remotes()]
