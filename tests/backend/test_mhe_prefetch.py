"""Pre-compiled MHE window lengths (issue 14): after a live Gauss–Newton MHE run the steps for
N±1, N±2 are compiled on the one background gcc worker, so the N slider's next move finds a
compiled library instead of the CasADi VM; the prefetch never takes the queue's last slot and
never queues a variant that is pending, in memory or on disk."""

from __future__ import annotations

from typing import Any

import pytest
from estune import estimators
from estune.estimators import compiled, mhe_gn
from estune.estimators.mhe import Weights
from estune.models import get_model

pytestmark = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler")


def _cfg(N: int) -> Any:
    return estimators.parse_config({"estimator": "mhe", "solver": "gn", "N": N})


def _fail_build(name: str) -> Any:
    raise AssertionError(f"{name}: built again, the prefetched library was not used")


def test_neighbours_are_compiled_in_the_background_and_then_served(
        tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    compiled.clear_memory_cache()
    model = get_model("quarter_car")
    cfg = _cfg(3)
    queued = mhe_gn.prefetch_neighbours(model, cfg, Weights.resolve(model, cfg))
    assert queued and queued[0] == 4, queued  # the nearest length first
    # queued or compiling: a second request queues nothing twice
    assert mhe_gn.prefetch_neighbours(model, cfg, Weights.resolve(model, cfg))[:1] != [4]
    compiled.wait_for_background(timeout=600)
    nxt = _cfg(4)
    got = compiled.get_compiled(mhe_gn._cache_key(model, nxt), _fail_build,
                                sources=lambda: mhe_gn._sources(model))
    assert (got.backend, got.cache) == ("gcc", "memory")
    # compiled now: nothing more to prefetch for that length
    assert not compiled.prefetch(mhe_gn._cache_key(model, nxt), _fail_build,
                                 lambda: mhe_gn._sources(model))


def test_a_prefetch_keeps_a_queue_slot_for_a_miss(tmp_path: Any,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    model = get_model("quarter_car")
    full = [object()] * (compiled._QUEUE_SIZE - 1)
    monkeypatch.setattr(compiled._JOBS, "qsize", lambda: len(full))
    cfg = _cfg(7)
    assert mhe_gn.prefetch_neighbours(model, cfg, Weights.resolve(model, cfg)) == []


def test_lengths_outside_the_rule_are_not_prefetched(tmp_path: Any,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    model = get_model("quarter_car")
    cfg = _cfg(1)
    seen: list[int] = []

    def allowed(n: int) -> bool:
        seen.append(n)
        return False

    assert mhe_gn.prefetch_neighbours(model, cfg, Weights.resolve(model, cfg),
                                      allowed=allowed) == []
    assert seen == [2, 3]  # N = 0 and -1 are never asked
