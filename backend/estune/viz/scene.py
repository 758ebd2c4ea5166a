"""A viser 3-D scene of one vehicle run: the body as a box, four wheels coloured by their
longitudinal slip, the travelled path as a line, a time slider that moves the vehicle and a
Play/Pause button that steps the slider through the run.

A model has a scene when it declares one (``Model.scene``, ``models/base.py`` ``Scene``; a
model file's ``scene:`` key): which signals give the speed, the wheel speeds and, optionally,
the position, heading and steering. Without a position the vehicle runs along a straight line
(the integral of the speed); with two wheel signals the two wheels of an axle share that
axle's slip and steering. The slip of a wheel is (ω r − v) / max(|ω r|, |v|).

``motion_from_columns`` turns named columns (a dataset's truth or a stored trace) into a
``VehicleMotion``; ``build_scene`` draws it on a running ``viser.ViserServer``. viser is
imported lazily (inside ``start_server``) so importing this module stays cheap.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the slider has at most this many frames, so a 10 000-sample run stays responsive
MAX_FRAMES = 1000
#: |slip| at which a wheel is fully red
SLIP_RED = 0.2


class SceneError(ValueError):
    """A run that has no 3-D scene; the message names the missing field."""


@dataclass
class VehicleMotion:
    model: str
    t: np.ndarray  # (T,)
    x: np.ndarray  # (T,) world position [m]
    y: np.ndarray
    psi: np.ndarray  # (T,) heading [rad]
    slip: np.ndarray  # (T, 4) longitudinal slip of FL, FR, RL, RR
    steer: np.ndarray  # (T, 2) front, rear steering angle [rad]
    length: float = 4.5
    width: float = 1.8


def _slip(omega: np.ndarray, v: np.ndarray, r: float) -> np.ndarray:
    """Longitudinal slip (ω r − v) / max(|ω r|, |v|), defined as 0 at standstill."""
    wr = omega * r
    den = np.maximum(np.maximum(np.abs(wr), np.abs(v)), 0.1)
    return np.clip((wr - v) / den, -1.0, 1.0)


def _integrate(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    steps = 0.5 * (v[1:] + v[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(steps)])


def scene_models() -> list[str]:
    """Registered models that declare a scene."""
    from estune.models import model_class, model_names

    return [n for n in model_names() if model_class(n).scene is not None]


def motion_from_columns(model: str, t: np.ndarray, cols: Mapping[str, np.ndarray]
                        ) -> VehicleMotion:
    """The motion of a run of ``model`` from its signal columns (name → (T,) array), drawn as
    the model's ``scene`` declares."""
    from estune.models import model_class

    try:
        scene = model_class(model).scene
    except KeyError:
        scene = None
    if scene is None:
        raise SceneError(f"model: {model or 'unknown'!r} has no 3-D scene "
                         f"(scenes exist for {', '.join(scene_models())})")
    t = np.asarray(t, dtype=float)

    def col(name: str) -> np.ndarray:
        if name not in cols:
            raise SceneError(f"{name}: the run has no {name!r} column, needed for the "
                             f"{model} scene")
        a = np.asarray(cols[name], dtype=float)
        # a flagged (NaN) sample holds the previous value rather than breaking the scene
        if not np.all(np.isfinite(a)):
            a = a.copy()
            ok = np.isfinite(a)
            if not ok.any():
                raise SceneError(f"{name}: every sample is NaN or Inf")
            idx = np.where(ok, np.arange(len(a)), 0)
            np.maximum.accumulate(idx, out=idx)
            a = a[idx]
            a[: int(np.argmax(ok))] = a[int(np.argmax(ok))]
        return a

    T = len(t)
    v = col(scene.speed)
    slip = np.column_stack([_slip(col(w), v, scene.wheel_radius) for w in scene.wheels])
    if slip.shape[1] == 2:  # axles: both wheels of an axle share its slip
        slip = slip[:, [0, 0, 1, 1]]
    if scene.x is not None and scene.y is not None:
        x, y = col(scene.x), col(scene.y)
    else:
        x, y = _integrate(t, v), np.zeros(T)
    psi = col(scene.heading) if scene.heading is not None else np.zeros(T)
    steer = np.zeros((T, 2))
    for j, name in enumerate(scene.steer):
        steer[:, j] = col(name)
    return VehicleMotion(model, t, x, y, psi, slip, steer, length=scene.length,
                         width=scene.width)


def decimate(m: VehicleMotion, max_frames: int = MAX_FRAMES) -> VehicleMotion:
    """Every k-th sample (and the last), so the slider has at most ``max_frames`` stops."""
    n = len(m.t)
    if n <= max_frames:
        return m
    idx = np.unique(np.r_[np.arange(0, n, int(np.ceil(n / max_frames))), n - 1])
    return VehicleMotion(m.model, m.t[idx], m.x[idx], m.y[idx], m.psi[idx], m.slip[idx],
                         m.steer[idx], m.length, m.width)


def slip_color(s: float) -> tuple[int, int, int]:
    """Green at zero slip through yellow to red at |slip| ≥ SLIP_RED."""
    a = float(min(abs(s) / SLIP_RED, 1.0)) if np.isfinite(s) else 1.0
    if a < 0.5:
        return (int(510 * a), 170, 40)
    return (220, int(170 * (2 - 2 * a)), 40)


def _yaw(angle: float) -> tuple[float, float, float, float]:
    return (float(np.cos(angle / 2)), 0.0, 0.0, float(np.sin(angle / 2)))


@dataclass
class SceneHandles:
    """What ``build_scene`` drew, for callers that drive or inspect the scene."""

    motion: VehicleMotion  # the decimated motion the slider steps through
    slider: Any
    vehicle: Any
    wheels: list[Any]
    player: Player | None = None


#: playback: the whole run in about this many seconds, at this many frames per second
PLAY_SECONDS = 20.0
PLAY_FPS = 25.0


class Player:
    """Play/pause of a scene's time slider: a daemon thread steps the slider through the run
    (whole run in about ``PLAY_SECONDS``) while playing; it starts over from the beginning
    when started at the end, and stops at the end or when the scene's server stops."""

    def __init__(self, slider: Any, t: np.ndarray, button: Any = None) -> None:
        import threading

        self.slider, self.t, self.button = slider, np.asarray(t, dtype=float), button
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._playing = threading.Event()
        n = len(self.t)
        self.stride = max(1, int(np.ceil(n / (PLAY_SECONDS * PLAY_FPS))))

    @property
    def playing(self) -> bool:
        return self._playing.is_set()

    def _label(self) -> None:
        if self.button is not None:
            self.button.label = "Pause" if self.playing else "Play"

    def frames_from(self, value: float) -> list[int]:
        """The frame indices played from slider value ``value`` (the start, at the end)."""
        k = int(np.clip(np.searchsorted(self.t, value), 0, len(self.t) - 1))
        if k >= len(self.t) - 1:
            k = 0
        idx = list(range(k, len(self.t), self.stride))
        if idx[-1] != len(self.t) - 1:
            idx.append(len(self.t) - 1)
        return idx

    def play(self) -> None:
        import threading
        import time

        with self._lock:
            if self.playing or len(self.t) < 2:
                return
            self._playing.set()
            frames = self.frames_from(float(self.slider.value))

            def loop() -> None:
                try:
                    for k in frames:
                        if not self._playing.is_set():
                            return
                        self.slider.value = float(self.t[k])
                        time.sleep(1.0 / PLAY_FPS)
                except Exception:  # the scene's server stopped under us: end quietly
                    return
                finally:
                    self._playing.clear()
                    with contextlib.suppress(Exception):  # the scene stopped: no label to set
                        self._label()

            self._thread = threading.Thread(target=loop, name="scene-play", daemon=True)
            self._thread.start()
        self._label()

    def pause(self) -> None:
        self._playing.clear()
        self._label()

    def toggle(self) -> None:
        if self.playing:
            self.pause()
        else:
            self.play()

    def join(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)


def build_scene(server: Any, motion: VehicleMotion, title: str) -> SceneHandles:
    """Draw ``motion`` on a viser server (z up): path, body, wheels and a time slider."""
    m = decimate(motion)
    scene = server.scene
    span = float(max(np.ptp(m.x), np.ptp(m.y), 10.0))
    cx, cy = float(m.x.mean()), float(m.y.mean())
    scene.add_grid("/ground", width=span + 20, height=max(float(np.ptp(m.y)), 0) + 20,
                   position=(cx, cy, 0.0), cell_size=1.0, section_size=10.0)
    pts = np.column_stack([m.x, m.y, np.full(len(m.t), 0.02)])
    if len(pts) >= 2:
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        scene.add_line_segments("/path", segs, colors=(30, 90, 200), thickness=0.08)
    h = 0.3  # wheel radius drawn [m]
    vehicle = scene.add_frame("/vehicle", show_axes=False)
    scene.add_box("/vehicle/body", color=(120, 130, 150),
                  dimensions=(m.length, m.width * 0.9, 0.8), position=(0.0, 0.0, h + 0.45))
    wheels = []
    ax, ay = m.length * 0.32, m.width * 0.5
    # a cylinder's axis is its local z; a roll of 90° puts it along the body's y (the axle)
    roll = (float(np.cos(np.pi / 4)), float(np.sin(np.pi / 4)), 0.0, 0.0)
    for i, (px, py) in enumerate([(ax, ay), (ax, -ay), (-ax, ay), (-ax, -ay)]):
        hub = scene.add_frame(f"/vehicle/hub{i}", show_axes=False, position=(px, py, h))
        wheel = scene.add_cylinder(f"/vehicle/hub{i}/wheel", radius=h, height=0.25,
                                   color=slip_color(float(m.slip[0, i])), wxyz=roll)
        wheels.append((hub, wheel))

    gui = server.gui
    gui.add_markdown(f"**{title}**  \nWheel colour: longitudinal slip (green 0, red "
                     f"≥ {SLIP_RED:g}).")
    slider = gui.add_slider("time [s]", min=float(m.t[0]), max=float(m.t[-1]),
                            step=float(np.min(np.diff(m.t))) if len(m.t) > 1 else 1.0,
                            initial_value=float(m.t[0]))
    play_button = gui.add_button("Play")
    readout = gui.add_markdown("")
    player = Player(slider, m.t, play_button)

    @play_button.on_click
    def _(_event: Any) -> None:
        player.toggle()

    def show(k: int) -> None:
        vehicle.position = (float(m.x[k]), float(m.y[k]), 0.0)
        vehicle.wxyz = _yaw(float(m.psi[k]))
        for i, (hub, wheel) in enumerate(wheels):
            hub.wxyz = _yaw(float(m.steer[k, 0 if i < 2 else 1]))
            wheel.color = slip_color(float(m.slip[k, i]))
        readout.content = ("slip FL {:+.3f} · FR {:+.3f} · RL {:+.3f} · RR {:+.3f}"
                           .format(*(float(s) for s in m.slip[k])))

    @slider.on_update
    def _(_event: Any) -> None:
        show(int(np.clip(np.searchsorted(m.t, slider.value), 0, len(m.t) - 1)))

    show(0)
    # start looking at the vehicle from behind and above its first position
    x0, y0, c0 = float(m.x[0]), float(m.y[0]), float(np.cos(m.psi[0]))
    s0 = float(np.sin(m.psi[0]))
    server.initial_camera.position = (x0 - 10 * c0 + 6 * s0, y0 - 10 * s0 - 6 * c0, 6.0)
    server.initial_camera.look_at = (x0, y0, 0.5)
    return SceneHandles(m, slider, vehicle, [w for _, w in wheels], player)


def start_server(motion: VehicleMotion, title: str) -> Any:
    """A viser server on 127.0.0.1 (never another address) at a free port, showing ``motion``.
    The caller stops it with ``server.stop()``."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, label=title, verbose=False)
    try:
        build_scene(server, motion, title)
    except Exception:
        server.stop()
        raise
    return server
