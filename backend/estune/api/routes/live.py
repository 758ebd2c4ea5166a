"""``GET /api/runs/{id}/live.rrd``: the Rerun recording of a run while it executes.

For a streamed run (a slow estimator, see estimators.live.streams) the response is the
growing .rrd the job manager writes from the run's live chunks (viz/rerun_live.py), sent as
it grows (chunked) until the run's task has returned and the recording has its footer. The
web viewer decodes an http .rrd progressively, so ``viewer.open(url, {follow_if_http:
true})`` shows the run as it goes. A run that is already final answers its finished
recording (the same bytes as ``recording.rrd``); a run that does not stream (EKF, UKF, gn
MHE) is waited for and then answers its finished recording.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from pathlib import Path as FsPath
from typing import Annotated, Any

from fastapi import APIRouter, Depends
from fastapi.responses import FileResponse, StreamingResponse

from ..deps import Service, service
from ..errors import ApiError
from ..schemas import errors
from .recordings import RUN_ID, run_recording_path

router = APIRouter(tags=["recordings"])

POLL_S = 0.25
#: after the run is final, how long to wait for the manager to close a live recording
GRACE_S = 5.0


def _run_status(svc: Service, run_id: str) -> str | None:
    from estune.store.tables import Run

    with svc.db.session() as s:
        r = s.get(Run, run_id)
        return None if r is None else str(r.status)


def _finished(svc: Service, run_id: str) -> bytes:
    return FsPath(svc.artifacts.path(run_recording_path(svc, run_id))).read_bytes()


async def _follow(svc: Service, run_id: str) -> AsyncIterator[bytes]:
    from estune.store.tables import RUN_FINAL

    job_id, short = run_id.split(":", 1)
    live = svc.jobs.live
    fh: Any = None
    final_at: float | None = None
    last_check = 0.0
    try:
        while True:
            path, closed = await asyncio.to_thread(live.recording, job_id, short)
            if fh is None and path is not None:
                fh = open(path, "rb")  # noqa: SIM115 - closed in finally
            if fh is not None:
                data = await asyncio.to_thread(fh.read)
                if data:
                    yield data
                if closed:
                    rest = await asyncio.to_thread(fh.read)
                    if rest:
                        yield rest
                    return
            now = time.monotonic()
            if now - last_check > 1.0:
                last_check = now
                status = await asyncio.to_thread(_run_status, svc, run_id)
                if status in RUN_FINAL and final_at is None:
                    final_at = now
            if final_at is not None and (fh is None or now - final_at > GRACE_S):
                if fh is None:  # nothing was streamed: the finished recording, if any
                    with contextlib.suppress(ApiError, OSError):
                        yield await asyncio.to_thread(_finished, svc, run_id)
                return
            await asyncio.sleep(POLL_S)
    finally:
        if fh is not None:
            fh.close()


@router.get("/runs/{run_id}/live.rrd", response_class=StreamingResponse,
            responses={200: {"content": {"application/x-rerun": {}},
                             "description": "a Rerun recording, streamed while the run "
                                            "executes"}, **errors(404, 422)})
def run_live_rrd(run_id: Annotated[str, RUN_ID], svc: Service = Depends(service)) -> Any:
    """The Rerun recording of a job run as it executes: streamed (chunked) while the run
    runs, then complete; a final run answers its finished recording. Open it in the web
    viewer with ``follow_if_http: true``."""
    from estune.store.tables import RUN_FINAL
    from estune.viz.rerun import MEDIA_TYPE

    status = _run_status(svc, run_id)
    if status is None:
        raise ApiError(404, f"run: no run with id {run_id!r}", field="run")
    name = f"{run_id.replace(':', '-')}-live.rrd"
    if status in RUN_FINAL or ":" not in run_id or svc.jobs is None:
        return FileResponse(svc.artifacts.path(run_recording_path(svc, run_id)),
                            media_type=MEDIA_TYPE, filename=name)
    return StreamingResponse(_follow(svc, run_id), media_type=MEDIA_TYPE,
                             headers={"Content-Disposition": f'inline; filename="{name}"',
                                      "Cache-Control": "no-store"})
