"""Live job events: the job manager publishes from its thread, WebSocket clients of
``/api/jobs/{id}/events`` receive them. A client first gets a snapshot (status, progress,
the log so far, the live traces so far), then every event as it happens: status, progress,
log lines, live trace chunks of running runs and each finished run with its metrics and a
small downsampled trace. The event types are listed in :func:`job_events`."""

from __future__ import annotations

import asyncio
import contextlib
import threading
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

router = APIRouter(tags=["jobs"])


class EventHub:
    """Thread-safe fan-out of events to asyncio queues, one per connected client."""

    def __init__(self) -> None:
        self._subs: dict[str, list[tuple[asyncio.AbstractEventLoop, asyncio.Queue[Any]]]] = {}
        self._lock = threading.Lock()

    def subscribe(self, job_id: str) -> asyncio.Queue[Any]:
        q: asyncio.Queue[Any] = asyncio.Queue(maxsize=1000)
        with self._lock:
            self._subs.setdefault(job_id, []).append((asyncio.get_running_loop(), q))
        return q

    def unsubscribe(self, job_id: str, q: asyncio.Queue[Any]) -> None:
        with self._lock:
            subs = self._subs.get(job_id, [])
            self._subs[job_id] = [(lp, x) for lp, x in subs if x is not q]
            if not self._subs[job_id]:
                del self._subs[job_id]

    def publish(self, job_id: str, event: dict[str, Any]) -> None:
        event = {"job_id": job_id, **event}
        with self._lock:
            subs = list(self._subs.get(job_id, []))
        for loop, q in subs:
            with contextlib.suppress(RuntimeError):  # the client's loop has closed
                loop.call_soon_threadsafe(_put, q, event)


def _put(q: asyncio.Queue[Any], event: dict[str, Any]) -> None:
    if q.full():  # a slow client loses the oldest events, never blocks the manager
        q.get_nowait()
    q.put_nowait(event)


def same_origin(ws: WebSocket, allowed: list[str]) -> bool:
    """WebSockets are not covered by CORS: accept clients without an Origin (CLI, scripts),
    pages of our own host, and the configured CORS origins."""
    from urllib.parse import urlsplit

    origin = ws.headers.get("origin")
    if not origin or origin in allowed:
        return True
    return urlsplit(origin).netloc == ws.headers.get("host", "")


@router.websocket("/jobs/{job_id}/events")
async def job_events(ws: WebSocket, job_id: str) -> None:
    """Events of one job, as JSON text messages, each with ``"type"`` and ``"job_id"``:

    * ``snapshot`` (first): ``job`` (as GET /api/jobs/{id}), ``logs`` (the log so far),
      ``traces``: ``{run_id: trace event}``, everything streamed so far per running run
      (``start`` 0); the socket closes after it if the job is already final;
    * ``status``: ``status``, ``error``, ``progress``; the socket closes after a final one;
    * ``progress``: ``progress`` (run counts by status); ``log``: ``level``, ``message``;
    * ``trace`` (a running slow run, e.g. MHE with IPOPT): ``run_id``, ``label``, ``seq``,
      ``done``, ``total``, ``start``, ``stride``, ``t``, ``state_names``, ``x_hat`` and
      ``x_true`` (one list per state; ``x_true`` null without truth), ``flags`` (per-sample
      status bits). Samples ``start, start + stride, … < done`` are new: append them.
      ``start == 0`` after earlier chunks means the run started over (retry): replace.
      At most ~2000 points per run and ~4 events/s per run; NaN is null;
    * ``run_progress``: ``run_id``, ``done``, ``total`` (+ ``message``, e.g. training);
    * ``run`` (a run finished): ``run_id``, ``status``, ``label``, ``seed``, ``noise``,
      ``metrics``, ``error``, ``partial`` (a 200-point downsampled estimate and truth).

    Run ids are the job's own (``<run_id>``; the REST id is ``<job_id>:<run_id>``)."""
    from estune.serialize import dumps
    from estune.store.tables import JOB_FINAL

    from .routes.jobs import job_logs, job_row

    svc = ws.app.state.service
    if not same_origin(ws, svc.settings.cors_origins):
        await ws.close(code=4403)  # a browser page of another site: no cross-site reads
        return
    await ws.accept()
    hub: EventHub = svc.events
    q = hub.subscribe(job_id)
    try:
        try:
            row = await asyncio.to_thread(job_row, svc, job_id)
        except KeyError:
            await ws.send_text(dumps({"type": "error", "detail": f"job: no job {job_id!r}"})
                               .decode())
            await ws.close(code=4404)
            return
        logs = await asyncio.to_thread(job_logs, svc, job_id, 0)
        live = getattr(svc.jobs, "live", None)
        traces = await asyncio.to_thread(live.snapshot, job_id) if live is not None else {}
        # chunks queued while the snapshot was taken are in it already: skip them by seq
        seen = {rid: int(tr["seq"]) for rid, tr in traces.items()}
        await ws.send_text(dumps({"type": "snapshot", "job": row, "logs": logs,
                                  "traces": traces}).decode())
        if row["status"] in JOB_FINAL:
            await ws.close()
            return
        # wait for the next event or for the client to go away, whichever comes first
        recv: asyncio.Task[Any] = asyncio.create_task(ws.receive())
        try:
            while True:
                get = asyncio.create_task(q.get())
                done, _ = await asyncio.wait({get, recv}, return_when=asyncio.FIRST_COMPLETED)
                if get in done:  # both may be done: never drop an event taken off the queue
                    event = get.result()
                    if event.get("type") == "trace" and \
                            int(event.get("seq", 0)) <= seen.get(event.get("run_id"), 0):
                        continue
                    await ws.send_text(dumps(event).decode())
                    if event.get("type") == "status" and event.get("status") in JOB_FINAL:
                        await ws.close()
                        return
                else:
                    get.cancel()
                if recv in done:
                    if recv.result().get("type") == "websocket.disconnect":
                        return
                    recv = asyncio.create_task(ws.receive())  # ignore client messages
        finally:
            recv.cancel()
    except (WebSocketDisconnect, RuntimeError):  # the client left mid-send
        return
    finally:
        hub.unsubscribe(job_id, q)
