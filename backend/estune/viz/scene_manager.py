"""At most a few viser scene servers at once, each on loopback at its own port. A scene that
has had no browser connected for ``idle_s`` seconds is stopped by a background reaper; when
the limit is reached, the longest-idle scene without clients makes room, otherwise starting
another is refused."""

from __future__ import annotations

import atexit
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


class SceneLimitError(RuntimeError):
    """Every scene slot is in use by a connected browser."""


@dataclass
class Scene:
    id: str
    port: int
    title: str
    server: Any
    last_seen: float = field(default_factory=time.monotonic)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def clients(self) -> int:
        try:
            return len(self.server.get_clients())
        except Exception:  # a server that is shutting down
            return 0


class SceneManager:
    """Start, find and stop scene servers. ``start_server(motion, title)`` builds one."""

    def __init__(self, max_scenes: int = 3, idle_s: float = 600.0,
                 start_server: Callable[..., Any] | None = None) -> None:
        self.max_scenes = max_scenes
        self.idle_s = idle_s
        self._start = start_server
        self._scenes: dict[str, Scene] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reaper: threading.Thread | None = None
        atexit.register(self.close)

    def start(self, motion: Any, title: str) -> Scene:
        if self._start is None:
            from .scene import start_server

            self._start = start_server
        self.reap()
        with self._lock:
            if len(self._scenes) >= self.max_scenes:
                idle = sorted((s for s in self._scenes.values() if s.clients() == 0),
                              key=lambda s: s.last_seen)
                if not idle:
                    raise SceneLimitError(f"scenes: at most {self.max_scenes} 3-D scenes run "
                                          "at once and all are open; close one first")
                self._stop_locked(idle[0].id)
        server = self._start(motion, title)
        scene = Scene(uuid.uuid4().hex, int(server.get_port()), title, server)
        with self._lock:
            self._scenes[scene.id] = scene
            self._ensure_reaper()
        return scene

    def get(self, scene_id: str) -> Scene | None:
        with self._lock:
            return self._scenes.get(scene_id)

    def list(self) -> list[Scene]:
        with self._lock:
            return list(self._scenes.values())

    def stop(self, scene_id: str) -> bool:
        """Stop one scene; False when there is no such scene."""
        with self._lock:
            return self._stop_locked(scene_id)

    def _stop_locked(self, scene_id: str) -> bool:
        scene = self._scenes.pop(scene_id, None)
        if scene is None:
            return False
        scene.server.stop()
        return True

    def reap(self) -> None:
        """Stop the scenes that have had no client for ``idle_s`` seconds."""
        now = time.monotonic()
        with self._lock:
            for s in list(self._scenes.values()):
                if s.clients() > 0:
                    s.last_seen = now
                elif now - s.last_seen > self.idle_s:
                    self._stop_locked(s.id)

    def _ensure_reaper(self) -> None:
        if self._reaper is None or not self._reaper.is_alive():
            self._reaper = threading.Thread(target=self._reap_loop, name="scene-reaper",
                                            daemon=True)
            self._reaper.start()

    def _reap_loop(self) -> None:
        while not self._stop.wait(min(10.0, self.idle_s / 2)):
            self.reap()

    def close(self) -> None:
        """Stop every scene (app shutdown, interpreter exit)."""
        self._stop.set()
        with self._lock:
            for sid in list(self._scenes):
                self._stop_locked(sid)
