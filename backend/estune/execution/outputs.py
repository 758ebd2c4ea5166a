"""A finished job's outputs as artifacts, the same files ``estune run`` writes: ``report.md``
and PNG figures (and, for handler-run kinds, whatever else the handler wrote, e.g. control
trajectories) under ``jobs/<job id>/output/`` of the artifact store, each written atomically.

Estimation jobs: the report is rendered from the stored results document and the figures
from the stored run traces (so a job resumed after a restart still gets all of them)."""

from __future__ import annotations

import tempfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any, NamedTuple

from estune.store import ArtifactStore

#: name of a figure artifact: no folders, no traversal
FIGURE_NAME = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}\.png$"


def output_dir(job_id: str) -> str:
    """Relative artifact folder of a job's outputs."""
    return f"jobs/{job_id}/output"


def store_files(artifacts: ArtifactStore, job_id: str, files: dict[str, bytes]) -> list[str]:
    """Write ``{relative name: bytes}`` under the job's output folder; returns the paths.
    Names the artifact store refuses (traversal, odd characters) are skipped."""
    from estune.store.artifacts import ArtifactError

    stored = []
    for name, data in files.items():
        try:
            stored.append(artifacts.write_bytes(f"{output_dir(job_id)}/{name}", data))
        except ArtifactError:
            continue
    return stored


class StoredRunLabel(NamedTuple):
    """What a figure needs of a stored run's row."""
    label: str
    noise: float
    seed: int | None


class OutputsTask(NamedTuple):
    """The drawing of a finished job's report and figures, picklable: the job manager hands
    it to a local worker process so that matplotlib does not hold the server's GIL (the
    soak's quick runs waited behind it), or draws it itself."""
    artifacts_root: str
    job_id: str
    doc: dict[str, Any]
    traces: list[tuple[StoredRunLabel, str]]


def write_outputs_task(task: OutputsTask) -> list[str]:
    """Draw and store report.md and the figures of ``task`` (in any process on this machine)."""
    from estune.experiments.runner import load_job

    traces = [(row, Path(path)) for row, path in task.traces]
    return write_estimation_outputs(ArtifactStore(Path(task.artifacts_root)), task.job_id,
                                    load_job(task.doc["spec"]), task.doc, traces)


def stored_results(traces: list[tuple[Any, Path]]) -> list[Any]:
    """RunResult-like views (``status``, ``run``, ``variables``, ``t``, ``truth``,
    ``estimate``) of stored runs, enough for experiments.figures.write_figures."""
    import numpy as np

    from estune.store.traces import read_trace

    out = []
    for row, path in traces:
        cols, meta = read_trace(path)
        names = list(meta.get("state_names", []))
        if not names or not all(f"xhat:{n}" in cols for n in names):
            continue
        truth = (np.column_stack([cols[f"x:{n}"] for n in names])
                 if all(f"x:{n}" in cols for n in names) else None)
        run = SimpleNamespace(estimator=SimpleNamespace(label=row.label),
                              noise=float(row.noise or 0.0), seed=row.seed)
        out.append(SimpleNamespace(status="ok", run=run, variables=names, t=cols["t"],
                                   truth=truth,
                                   estimate=np.column_stack([cols[f"xhat:{n}"] for n in names])))
    return out


def write_estimation_outputs(artifacts: ArtifactStore, job_id: str, spec: Any,
                             doc: dict[str, Any], traces: list[tuple[Any, Path]]) -> list[str]:
    """report.md and figures of a finished estimation job (``doc``: its results document,
    ``traces``: (run row, trace file) of its stored runs)."""
    from estune.experiments.figures import write_figures
    from estune.experiments.report import render_report

    with tempfile.TemporaryDirectory(prefix="estune-out-") as tmp:
        out = Path(tmp)
        figs = write_figures(spec, stored_results(traces), out)
        files = {name: (out / name).read_bytes() for name in figs}
    files["report.md"] = (render_report(spec, doc, figs) + "\n").encode()
    return store_files(artifacts, job_id, files)


def figure_names(artifacts: ArtifactStore, job_id: str) -> list[str]:
    """PNG files in the job's output folder, sorted."""
    folder = artifacts.path(output_dir(job_id))
    if not folder.is_dir():
        return []
    return sorted(p.name for p in folder.glob("*.png") if p.is_file())
