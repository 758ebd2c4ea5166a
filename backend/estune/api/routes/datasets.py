"""/api/datasets: list, detail with a downsampled preview, upload (through the datasets
registry's import and validation), delete."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path as FsPath
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Depends, File, Form, Path, Query, UploadFile

from estune.downsample import minmax
from estune.serialize import finite_list

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..schemas import DatasetDetail, DatasetRow, DatasetSummary, errors

router = APIRouter(prefix="/datasets", tags=["datasets"])

NAME = Path(pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$", description="dataset name")
_EXT = re.compile(r"^\.[A-Za-z0-9]{1,8}$")


def cached_dataset(svc: Service, name: str) -> Any:
    """Load a dataset by name, cached; the key includes the file's mtime so an import made by
    another process (the CLI) is seen."""
    from estune.data.registry import imported_dir, load_dataset

    p = imported_dir() / f"{name}.parquet"
    stamp = p.stat().st_mtime_ns if p.is_file() else 0
    return svc.datasets.get((name, stamp), lambda: load_dataset(name))


def preview(ds: Any, width: int) -> dict[str, Any]:
    """Every channel of a dataset on one downsampled time axis (min/max envelope)."""
    blocks = [("input", ds.input_names, ds.U), ("output", ds.output_names, ds.Z)]
    if ds.X is not None:
        blocks.append(("truth", ds.state_names, ds.X))
    names = [(role, n) for role, ns, _ in blocks for n in ns]
    Y = np.column_stack([a for _, _, a in blocks]) if names else np.zeros((ds.T, 0))
    t, mean, lo, hi = minmax(ds.t, Y, width)
    merged = len(t) < ds.T
    channels = []
    for j, (role, n) in enumerate(names):
        ch: dict[str, Any] = {"name": n, "role": role, "unit": ds.units.get(n, ""),
                              "y": finite_list(mean[:, j])}
        if merged:
            ch["lo"], ch["hi"] = finite_list(lo[:, j]), finite_list(hi[:, j])
        channels.append(ch)
    return {"t": finite_list(t, 10), "downsampled": merged, "channels": channels}


@router.get("", response_model=list[DatasetRow], response_model_exclude_unset=True)
def list_all() -> list[dict[str, Any]]:
    """Bundled and imported datasets with channels, sample count and time step."""
    from estune.data.registry import list_datasets

    rows = list_datasets()
    for r in rows:
        r.pop("path", None)  # server paths are not the client's business
    return rows


@router.get("/{name}", response_model=DatasetDetail, responses=errors(404, 422),
            response_model_exclude_unset=True)
def detail(name: Annotated[str, NAME], svc: Service = Depends(service),
           width: Annotated[int, Query(ge=2, le=20_000)] = 1000) -> dict[str, Any]:
    """Channels, units, provenance, checksum and a preview downsampled to ``width`` points."""
    from estune.data.registry import dataset_info

    ds = cached_dataset(svc, name)  # read once (a large dataset costs one read, cached)
    info = dataset_info(name, ds)
    info.pop("path", None)
    width = min(width, svc.settings.max_trace_width)
    info["preview"] = preview(ds, width)
    return info


@router.post("", status_code=201, dependencies=[Depends(require_token)],
             response_model=DatasetSummary, responses=errors(400, 401, 409, 413, 422))
def upload(file: Annotated[UploadFile, File(description="CSV, Parquet, MAT or a known log")],
           name: Annotated[str, Form(pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$")],
           format: Annotated[str | None, Form(description="csv, parquet, mat, nasa-rw, ...")]
           = None,
           mapping: Annotated[str | None, Form(description="column mapping as JSON")] = None,
           overwrite: Annotated[bool, Form()] = False,
           licence: Annotated[str | None, Form(max_length=200,
                                               description="the data's licence or terms of "
                                               "use, kept in the provenance")] = None,
           svc: Service = Depends(service)) -> dict[str, Any]:
    """Import an uploaded file as dataset ``name``; nothing is stored if validation fails."""
    from estune.data.importer import import_file
    from estune.data.limits import ImportLimits

    limit = svc.settings.max_upload_bytes
    sizes = ImportLimits(max_expanded_bytes=svc.settings.max_expanded_bytes,
                         max_samples=svc.settings.max_dataset_samples)
    mapping_obj = None
    if mapping:
        from estune import yamlio

        try:  # bounded depth: JSON nested 100k deep is a 422, not a RecursionError
            mapping_obj = yamlio.load_json(mapping, "mapping")
        except yamlio.YamlError as exc:
            raise ApiError(422, str(exc), field="mapping") from None
        if not isinstance(mapping_obj, dict):
            raise ApiError(422, "mapping: must be a JSON object", field="mapping")
    ext = FsPath(file.filename or "").suffix
    ext = ext if _EXT.match(ext) else ""
    tmp_dir = svc.settings.data_dir / "uploads"
    tmp_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=tmp_dir) as d:
        tmp = FsPath(d) / f"upload{ext}"
        size = 0
        with tmp.open("wb") as out:
            while chunk := file.file.read(1 << 20):
                size += len(chunk)
                if size > limit:
                    raise ApiError(413, f"file: over the upload limit of {limit} bytes",
                                   field="file")
                out.write(chunk)
        ds = import_file(tmp, name, format, mapping_obj, max_bytes=limit, overwrite=overwrite,
                         source_name=FsPath(file.filename or "upload").name, limits=sizes,
                         licence=licence)
    svc.datasets.discard(lambda k: k[0] == name)
    return ds.summary()  # type: ignore[no-any-return]


@router.delete("/{name}", status_code=204, dependencies=[Depends(require_token)],
               responses=errors(400, 401, 404, 422))
def delete(name: Annotated[str, NAME], svc: Service = Depends(service)) -> None:
    """Delete an imported dataset (bundled ones cannot be deleted)."""
    from estune.data.registry import delete_dataset

    delete_dataset(name)
    svc.datasets.discard(lambda k: k[0] == name)


