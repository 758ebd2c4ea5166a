"""The export writers' registry (``export/targets.py``) and the estimators' declared targets
(``Capabilities.export_targets``) say the same; a bad registration fails loudly."""

from __future__ import annotations

import importlib

import pytest
from estune import estimators
from estune.export import targets


def test_every_declared_target_has_a_writer_and_every_writer_a_declaration() -> None:
    declared = {(t, n) for n in estimators.estimator_names()
                for t in estimators.capabilities_of(n).export_targets}
    assert declared == set(targets.writers())


def test_every_writer_imports() -> None:
    for entry in targets.writers().values():
        module, _, func = entry.partition(":")
        assert callable(getattr(importlib.import_module(module), func)), entry


@pytest.mark.parametrize(("target", "writer", "match"), [
    ("wasm", "estune.export.c_export:export_c", "target: 'wasm'"),
    ("c", "estune.export.c_export.export_c", "module:function"),
    ("c", "", "module:function"),
])
def test_bad_writer_registrations_are_refused(target: str, writer: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        targets.register_writer(target, "pf", writer)


def test_a_second_writer_for_one_pair_is_refused() -> None:
    with pytest.raises(ValueError, match="ekf -> c has one already"):
        targets.register_writer("c", "ekf", "estune.export.c_export:export_c")
