"""Public registries (loaders, control scenarios, job kinds) refuse a bad entry loudly and dispatch by
their table alone (export writers: test_export_targets.py)."""

from __future__ import annotations

import pytest
from estune.data import loaders
from estune.experiments import control_job, kinds
from pydantic import BaseModel


def test_loader_registry_lists_the_formats_and_imports_each() -> None:
    assert set(loaders.formats()) >= {"csv", "parquet", "mat", "nasa-rw", "tyre-ttc",
                                      "bucknell"}
    for fmt in loaders.formats():
        assert callable(loaders.loader(fmt))


@pytest.mark.parametrize(("fmt", "target", "match"), [
    ("CSV", "m:f", "format: 'CSV'"),
    ("xlsx", "no_function_here", "module:function"),
    ("csv", "estune.data.loaders.tabular:load_tabular", "has a loader already"),
])
def test_bad_loader_registrations_are_refused(fmt: str, target: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        loaders.register_loader(fmt, target)


def test_a_broken_loader_entry_names_itself() -> None:
    loaders.register_loader("broken-fmt", "estune.no_such_module:load")
    try:
        with pytest.raises(ImportError, match="broken-fmt"):
            loaders.loader("broken-fmt")
    finally:
        loaders._LOADERS.pop("broken-fmt")


class _Entry(BaseModel):
    label: str


@pytest.mark.parametrize(("name", "entry", "runner", "match"), [
    ("Bad Name", _Entry, "m:f", "scenario: 'Bad Name'"),
    ("new_one", dict, "m:f", "pydantic model"),
    ("new_one", _Entry, "m.f", "module:function"),
    ("quarter_car", _Entry, "m:f", "registered already"),
])
def test_bad_scenario_registrations_are_refused(name: str, entry: type, runner: str,
                                                match: str) -> None:
    with pytest.raises(ValueError, match=match):
        control_job.register_scenario(name, entry, runner)


def test_an_unknown_scenario_names_the_field() -> None:
    with pytest.raises(ValueError, match="(?s)scenario.*unknown scenario 'nope'; known: "):
        control_job.ControlOptions.model_validate({"scenario": "nope",
                                                   "controllers": [{"label": "a"}]})


def test_every_job_kind_resolves_to_a_job_kind_of_its_name_with_options() -> None:
    for name in kinds.KINDS:
        kind = kinds.job_kind(name)
        assert isinstance(kind, kinds.JobKind) and kind.name == name
        assert issubclass(kind.Options, BaseModel)


@pytest.mark.parametrize(("name", "entry", "match"), [
    ("Bad Name", "m:C", "kind: 'Bad Name'"),
    ("new_kind", "m.C", "module:Class"),
    ("control", "estune.experiments.control_job:ControlKind", "registered already"),
])
def test_bad_kind_registrations_are_refused(name: str, entry: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        kinds.register_kind(name, entry)
