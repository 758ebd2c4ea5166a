"""The one place datasets are found: bundled samples and imported datasets.

* Bundled: the repository's ``datasets/manifest.json`` (found through ``ESTUNE_REPO_ROOT`` or,
  for an editable install, the package location). Each manifest entry names a Parquet file
  beside the manifest (``{"name": ..., "file": "x.parquet", ...}``); the manifest is written by
  ``estune.data.bundle.generate_bundled``.
* Imported: ``ESTUNE_DATA_DIR/datasets/<name>.parquet`` (default data dir: the per-user data
  folder). Imports never overwrite a bundled dataset of the same name.

Names are validated (``^[a-z0-9][a-z0-9._-]{0,63}$``), so a name can never leave the folder.
Writes go through a temporary file and a rename: a failed save leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Any

from estune.data.schema import Dataset, DatasetError

NAME_RE = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")


class DatasetNotFoundError(DatasetError):
    """No dataset of that name (bundled or imported)."""


class DatasetExistsError(DatasetError):
    """A dataset of that name exists and overwriting was not asked for (or it is bundled)."""


# ---- locations ------------------------------------------------------------------------------
def default_data_dir() -> Path:
    """The per-user data folder: XDG on Linux, Application Support on macOS, APPDATA on Windows."""
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support" / "estune"
    if os.name == "nt":
        return Path(os.environ.get("APPDATA", Path.home())) / "estune"
    return Path(os.environ.get("XDG_DATA_HOME", Path.home() / ".local" / "share")) / "estune"


def data_dir() -> Path:
    """``ESTUNE_DATA_DIR`` or the per-user default; read on every call so tests can isolate it."""
    env = os.environ.get("ESTUNE_DATA_DIR")
    return Path(env).expanduser() if env else default_data_dir()


def imported_dir() -> Path:
    return data_dir() / "datasets"


def repo_root() -> Path:
    env = os.environ.get("ESTUNE_REPO_ROOT")
    # backend/estune/data/registry.py -> the checkout root of an editable install
    return Path(env) if env else Path(__file__).resolve().parents[3]


def bundled_dir() -> Path:
    return repo_root() / "datasets"


def validate_name(name: str) -> str:
    """Return ``name`` if it is a valid dataset name, else raise ``DatasetError`` naming it."""
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise DatasetError(
            f"name: {name!r} is not a valid dataset name (lower-case letters, digits, '.', '_' "
            "and '-', starting with a letter or digit, at most 64 characters)")
    return name


# ---- bundled manifest -----------------------------------------------------------------------
def _manifest_entries() -> list[dict[str, Any]]:
    path = bundled_dir() / "manifest.json"
    if not path.is_file():
        return []
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return []  # a broken manifest hides the bundled samples rather than every dataset
    entries = raw.get("datasets", []) if isinstance(raw, dict) else raw
    if isinstance(entries, dict):  # {"name": {...}} form
        entries = [{"name": k, **v} for k, v in entries.items() if isinstance(v, dict)]
    out = []
    for e in entries if isinstance(entries, list) else []:
        if isinstance(e, dict) and isinstance(e.get("name"), str) and NAME_RE.match(e["name"]):
            out.append(e)
    return out


def _bundled_path(entry: dict[str, Any]) -> Path:
    rel = entry.get("file") or entry.get("path") or f"{entry['name']}.parquet"
    base = bundled_dir().resolve()
    p = (base / rel).resolve()
    if base not in p.parents:  # the manifest is data too: never follow it outside datasets/
        raise DatasetError(f"manifest: file {rel!r} of {entry['name']!r} is outside datasets/")
    return p


def _bundled() -> dict[str, tuple[Path, dict[str, Any]]]:
    found: dict[str, tuple[Path, dict[str, Any]]] = {}
    for e in _manifest_entries():
        try:
            found[e["name"]] = (_bundled_path(e), e)
        except DatasetError:
            continue
    return found


def _imported_path(name: str) -> Path:
    return imported_dir() / f"{validate_name(name)}.parquet"


def _locate(name: str) -> tuple[str, Path, dict[str, Any]]:
    validate_name(name)
    p = _imported_path(name)
    if p.is_file():
        return "imported", p, {}
    bundled = _bundled()
    if name in bundled and bundled[name][0].is_file():
        return "bundled", *bundled[name]
    raise DatasetNotFoundError(f"name: no dataset called {name!r}")


# ---- public API -----------------------------------------------------------------------------
def _entry(name: str, kind: str, path: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """A listing row read from the Parquet footer and the time column only (cheap)."""
    import pyarrow.parquet as pq

    row: dict[str, Any] = {"name": name, "source": kind, "path": str(path)}
    try:
        pf = pq.ParquetFile(path)
        meta = json.loads((pf.schema_arrow.metadata or {}).get(b"estune", b"{}"))
        n = pf.metadata.num_rows
        # the first and last time only, read from the open file as Python floats:
        # pq.read_table imports pyarrow.dataset and a column's to_numpy() pandas (~0.6 s
        # together, all of a cold server's first dataset list)
        t = pf.read(columns=["t"]).column("t")
        dt = float((t[n - 1].as_py() - t[0].as_py()) / (n - 1)) if n > 1 else 0.0
    except Exception as exc:  # an unreadable file is listed with its error, not hidden
        row["error"] = f"file: cannot read {path.name}: {exc}"
        return row
    units = meta.get("units", {})
    row.update({
        "samples": n, "dt": dt, "duration_s": dt * max(n - 1, 0),
        "inputs": [{"name": c, "unit": units.get(c, "")} for c in meta.get("input_names", [])],
        "outputs": [{"name": c, "unit": units.get(c, "")} for c in meta.get("output_names", [])],
        "states": [{"name": c, "unit": units.get(c, "")} for c in meta.get("state_names", [])],
        "has_truth": bool(meta.get("state_names")),
        "provenance": meta.get("provenance", {}),
    })
    for key in ("licence", "description", "checksum"):
        if key in manifest:
            row[key] = manifest[key]
    if "licence" not in row and isinstance(row["provenance"], dict) \
            and row["provenance"].get("licence"):
        row["licence"] = row["provenance"]["licence"]  # an import's licence field
    return row


def list_datasets() -> list[dict[str, Any]]:
    """Every dataset: bundled ones first, then imported ones, each sorted by name."""
    rows = [_entry(n, "bundled", p, e) for n, (p, e) in sorted(_bundled().items()) if p.is_file()]
    d = imported_dir()
    if d.is_dir():
        for p in sorted(d.glob("*.parquet")):
            if NAME_RE.match(p.stem):
                rows.append(_entry(p.stem, "imported", p, {}))
    return rows


def dataset_exists(name: str) -> bool:
    try:
        _locate(name)
    except DatasetNotFoundError:
        return False
    return True


def load_dataset(name: str) -> Dataset:
    """Load a dataset by name (imported first, then bundled)."""
    _, path, _ = _locate(name)
    ds = Dataset.from_parquet(path)
    ds.name = name
    return ds


def save_dataset(ds: Dataset, overwrite: bool = False) -> Path:
    """Store ``ds`` under ``ESTUNE_DATA_DIR/datasets/<ds.name>.parquet`` atomically."""
    name = validate_name(ds.name)
    if name in _bundled():
        raise DatasetExistsError(f"name: {name!r} is a bundled dataset; choose another name")
    path = _imported_path(name)
    if path.exists() and not overwrite:
        raise DatasetExistsError(f"name: a dataset called {name!r} exists (use overwrite)")
    ds.validate()
    if overwrite:
        return ds.to_parquet(path)
    # no overwrite: write beside it, then link into place, which fails if another writer
    # got there first (two uploads of one name cannot both succeed)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{id(ds)}.new")
    try:
        ds.to_parquet(tmp)
        try:
            os.link(tmp, path)
        except FileExistsError:
            raise DatasetExistsError(
                f"name: a dataset called {name!r} exists (use overwrite)") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


def delete_dataset(name: str) -> None:
    """Delete an imported dataset; bundled ones are part of the repository and stay."""
    kind, path, _ = _locate(name)
    if kind == "bundled":
        raise DatasetError(f"name: {name!r} is a bundled dataset and cannot be deleted")
    path.unlink()


def dataset_info(name: str, ds: Dataset | None = None) -> dict[str, Any]:
    """Channels, units, sample count, time step, provenance, checksum; for NASA cells also
    ``capacity_ah`` (reference-discharge capacities in order) and the OCV fit summary.
    ``ds``: the dataset already loaded (the service's cache), else it is read."""
    kind, path, manifest = _locate(name)
    ds = ds if ds is not None else load_dataset(name)
    info = describe_dataset(ds)
    info.update({"source": kind, "path": str(path)})
    for key in ("licence", "description"):
        if key in manifest:
            info[key] = manifest[key]
    if "licence" not in info and ds.provenance.get("licence"):
        info["licence"] = ds.provenance["licence"]  # an import's licence field
    return info


def describe_dataset(ds: Dataset) -> dict[str, Any]:
    """What :func:`dataset_info` says about the content of ``ds``, without the registry (also
    for a dataset not stored, such as a simulation preview)."""
    info = ds.summary()
    info["units"] = ds.units
    meta = ds.meta
    if "capacity_ah" in meta:
        info["capacity_ah"] = meta["capacity_ah"]
    if "ocv" in meta:
        info["ocv"] = {k: v for k, v in meta["ocv"].items() if k != "points"}
    for key in ("selection", "model_params", "truth", "notes"):
        if key in meta:
            info[key] = meta[key]
    return info
