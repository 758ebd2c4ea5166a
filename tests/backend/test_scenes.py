"""3-D scenes: a viser server on loopback per scene, started and stopped through /api/scenes."""

from __future__ import annotations

import socket
import time
import urllib.request
from typing import Any

import numpy as np
import pytest
from service_fixtures import *

EKF_EV = {"estimator": "ekf", "P0": [1.0, 10.0, 10.0, 10.0, 10.0, 0.1], "Q": [1e-4] * 6,
          "R": [1e-2] * 5, "jit": False}


def _port_closed(port: int, wait_s: float = 5.0) -> bool:
    end = time.monotonic() + wait_s
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) != 0:
                return True
        time.sleep(0.1)
    return False


def _scene_page(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as r:
        assert r.status == 200
        assert r.headers["content-type"].startswith("text/html")
        return str(r.read().decode())


def test_ev_dataset_scene_serves_viser_page_on_loopback_then_stops(client: Any) -> None:
    r = client.post("/api/scenes", json={"dataset": "ev-friction-sim"})
    assert r.status_code == 201, r.text
    out = r.json()
    assert out["url"] == f"http://127.0.0.1:{out['port']}/"
    mgr = client.app.state.scenes
    server = mgr.get(out["id"]).server
    assert server.get_host() == "127.0.0.1"
    assert "<html" in _scene_page(out["url"]).lower()
    assert client.delete(f"/api/scenes/{out['id']}").status_code == 204
    assert _port_closed(out["port"])
    assert client.delete(f"/api/scenes/{out['id']}").status_code == 404


def test_saved_ev_run_has_a_scene(client: Any) -> None:
    run = client.post("/api/runs", json={"model": "ev_longitudinal", "dataset": "ev-friction-sim",
                                         "config": EKF_EV, "save": True})
    assert run.status_code in (200, 201), run.text
    r = client.post("/api/scenes", json={"run_id": run.json()["id"]})
    assert r.status_code == 201, r.text
    out = r.json()
    assert "run" in out["title"]
    _scene_page(out["url"])
    assert client.delete(f"/api/scenes/{out['id']}").status_code == 204
    assert _port_closed(out["port"])


@pytest.mark.parametrize("body,status,field", [
    ({"dataset": "no-such-data"}, 404, "dataset"),
    ({"run_id": "q-nothere"}, 404, "run_id"),
    ({"dataset": "battery-soc-sim"}, 422, "dataset"),  # a battery has no 3-D scene
    ({}, 422, "dataset"),
    ({"dataset": "ev-friction-sim", "run_id": "x"}, 422, "dataset"),
])
def test_scene_errors_are_json_naming_the_field(client: Any, body: dict[str, Any], status: int,
                                                field: str) -> None:
    r = client.post("/api/scenes", json=body)
    assert r.status_code == status, r.text
    j = r.json()
    # the convention: detail is "<field>: <message>"
    assert j["detail"].startswith(field + ":"), j
    assert "Traceback" not in r.text
    assert not getattr(client.app.state, "scenes", None) or not client.app.state.scenes.list()


def test_unknown_scene_id_is_404(client: Any) -> None:
    assert client.delete("/api/scenes/" + "0" * 32).status_code == 404
    assert client.delete("/api/scenes/not-an-id").status_code == 422


def test_ev_motion_integrates_speed_and_computes_slip() -> None:
    from estune.viz.scene import motion_from_columns

    t = np.linspace(0.0, 2.0, 201)
    v = 1.0 + 2.0 * t  # position = t + t²
    omega = np.column_stack([v / 0.3, v / 0.3 * 1.1, v / 0.3 * 0.9, v / 0.3])
    cols = {"v": v, **{f"omega{i + 1}": omega[:, i] for i in range(4)}}
    m = motion_from_columns("ev_longitudinal", t, cols)
    np.testing.assert_allclose(m.x, t + t**2, atol=1e-3)
    assert np.all(m.y == 0) and np.all(m.psi == 0)
    np.testing.assert_allclose(m.slip[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(m.slip[:, 1], 0.1 / 1.1)  # driving: (ωr − v)/ωr
    np.testing.assert_allclose(m.slip[:, 2], -0.1)  # braking: (ωr − v)/v


def test_single_track_motion_uses_pose_and_steering() -> None:
    from estune.viz.scene import SceneError, motion_from_columns

    t = np.linspace(0.0, 1.0, 11)
    cols = {"X": 10 * t, "Y": t**2, "psi": 0.1 * t, "vx": np.full(11, 10.0),
            "omega1": np.full(11, 10.0 / 0.3), "omega2": np.full(11, 11.0 / 0.3),
            "delta1": np.full(11, 0.05), "delta2": np.zeros(11)}
    m = motion_from_columns("single_track", t, cols)
    np.testing.assert_allclose(m.y, t**2)
    np.testing.assert_allclose(m.slip[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(m.slip[:, 3], 1.0 / 11.0)
    np.testing.assert_allclose(m.steer[:, 0], 0.05)
    del cols["psi"]
    with pytest.raises(SceneError, match="psi"):
        motion_from_columns("single_track", t, cols)
    with pytest.raises(SceneError, match="model"):
        motion_from_columns("battery", t, cols)


def test_manager_makes_room_from_idle_scenes_and_refuses_when_all_are_open() -> None:
    from estune.viz.scene_manager import SceneLimitError, SceneManager

    class FakeServer:
        def __init__(self, port: int) -> None:
            self.port, self.stopped, self.n_clients = port, False, 0

        def get_port(self) -> int:
            return self.port

        def get_clients(self) -> dict[int, Any]:
            return dict.fromkeys(range(self.n_clients))

        def stop(self) -> None:
            self.stopped = True

    made: list[FakeServer] = []

    def fake_start(motion: Any, title: str) -> FakeServer:
        made.append(FakeServer(9000 + len(made)))
        return made[-1]

    mgr = SceneManager(max_scenes=2, idle_s=60.0, start_server=fake_start)
    a, b = mgr.start(None, "a"), mgr.start(None, "b")
    made[1].n_clients = 1
    c = mgr.start(None, "c")  # a has no client: it makes room
    assert made[0].stopped and mgr.get(a.id) is None and mgr.get(c.id) is not None
    made[2].n_clients = 1
    with pytest.raises(SceneLimitError, match="at most 2"):
        mgr.start(None, "d")
    made[1].n_clients = 0
    mgr.idle_s = 0.0
    b_scene = mgr.get(b.id)
    assert b_scene is not None
    b_scene.last_seen -= 1.0
    mgr.reap()  # idle past the timeout: stopped; the one with a client stays
    assert made[1].stopped and mgr.get(b.id) is None and mgr.get(c.id) is not None
    mgr.close()
    assert made[2].stopped and not mgr.list()


def test_slider_moves_the_vehicle_and_recolours_the_wheels() -> None:
    import viser
    from estune.viz.scene import build_scene, motion_from_columns, slip_color

    t = np.linspace(0.0, 1.0, 101)
    v = np.full(101, 5.0)
    spin = np.where(t < 0.5, 5.0, 10.0) / 0.3  # FL spins at twice the road speed after 0.5 s
    cols = {"v": v, "omega1": spin, **{f"omega{i}": v / 0.3 for i in (2, 3, 4)}}
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        h = build_scene(server, motion_from_columns("ev_longitudinal", t, cols), "test")
        assert server.get_host() == "127.0.0.1"
        np.testing.assert_allclose(h.vehicle.position, (0.0, 0.0, 0.0), atol=1e-9)
        assert tuple(h.wheels[0].color) == slip_color(0.0)
        h.slider.value = 0.8
        np.testing.assert_allclose(h.vehicle.position[0], 4.0, atol=1e-6)  # 5 m/s × 0.8 s
        assert tuple(h.wheels[0].color) == slip_color(0.5) == (220, 0, 40)  # past SLIP_RED
        assert tuple(h.wheels[1].color) == slip_color(0.0)
    finally:
        server.stop()


def test_play_steps_the_slider_to_the_end_and_pause_stops_it() -> None:
    import time

    import viser
    from estune.viz import scene as sc

    t = np.linspace(0.0, 10.0, 2001)
    cols = {"v": np.full(2001, 5.0), **{f"omega{i}": np.full(2001, 5.0 / 0.3) for i in range(1, 5)}}
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        h = sc.build_scene(server, sc.motion_from_columns("ev_longitudinal", t, cols), "test")
        p = h.player
        assert p is not None and not p.playing
        frames = p.frames_from(float(h.motion.t[0]))
        assert frames[0] == 0 and frames[-1] == len(h.motion.t) - 1
        assert len(frames) <= sc.PLAY_SECONDS * sc.PLAY_FPS + 2  # the whole run in ~20 s
        p.play()
        assert p.playing
        time.sleep(0.3)
        p.pause()
        p.join(2.0)
        moved = float(h.slider.value)
        assert h.motion.t[0] < moved < h.motion.t[-1], moved
        time.sleep(0.2)
        assert float(h.slider.value) == moved, "paused: the slider stays"
        np.testing.assert_allclose(h.vehicle.position[0], 5.0 * moved, atol=0.05)
        # play from the end starts over from the beginning
        assert p.frames_from(float(h.motion.t[-1]))[0] == 0
    finally:
        server.stop()


#: a declared vehicle: straight-line speed, two axles' wheel speeds, and a scene for them
CART = """
name: cart
title: Cart
default_Ts: 0.1
states:
  - {name: v, unit: m/s, nominal: 10}
  - {name: w_front, unit: rad/s}
  - {name: w_rear, unit: rad/s}
inputs: [{name: a, unit: m/s2}]
outputs: [{name: v_meas, unit: m/s}]
rhs: {v: a, w_front: a / 0.3, w_rear: 1.1 * a / 0.3}
output: {v_meas: v}
scene: {speed: v, wheels: [w_front, w_rear]}
"""


def test_a_declared_model_with_a_scene_is_a_scene_model_and_its_dataset_has_a_scene(
        client: Any) -> None:
    from estune.data.registry import save_dataset
    from estune.data.schema import Dataset
    from estune.models import get_model
    from estune.viz.scene import scene_models

    r = client.post("/api/models", json={"text": CART})
    assert r.status_code == 201, r.text
    assert r.json()["scene"]["wheels"] == ["w_front", "w_rear"]
    assert "cart" in scene_models() and "ev_longitudinal" in scene_models()
    listed = {m["name"]: m["scene"] for m in client.get("/api/models").json()}
    assert listed["cart"]["speed"] == "v" and listed["battery"] is None
    T = 50
    U = np.full((T, 1), 0.5)
    X = get_model("cart").simulate(np.array([5.0, 5.0 / 0.3, 5.0 / 0.3]), U)
    save_dataset(Dataset("cart-run", np.arange(T) * 0.1, U, X[:, :1].copy(), ["a"], ["v_meas"],
                         X=X, state_names=["v", "w_front", "w_rear"],
                         provenance={"model": "cart"}))
    sc = client.post("/api/scenes", json={"dataset": "cart-run"})
    assert sc.status_code == 201, sc.text
    assert client.delete(f"/api/scenes/{sc.json()['id']}").status_code == 204


def test_a_scene_naming_an_unknown_signal_is_refused_naming_the_field(client: Any) -> None:
    r = client.post("/api/models", json={"text": CART.replace("wheels: [w_front, w_rear]",
                                                              "wheels: [w_front, nope]")})
    assert r.status_code == 422, r.text
    assert "scene.wheels" in r.text and "'nope' is not a state or output" in r.text
