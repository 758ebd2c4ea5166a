"""Live job events: the job manager publishes from its thread, WebSocket clients of
``/api/jobs/{id}/events`` receive them. A client first gets a snapshot (status, progress,
the log so far), then every event as it happens: status, progress, log lines and each
finished run with its metrics and a small downsampled trace."""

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
    from estune.store.tables import JOB_FINAL

    from .jsonsafe import dumps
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
        await ws.send_text(dumps({"type": "snapshot", "job": row, "logs": logs}).decode())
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
