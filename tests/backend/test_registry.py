import json
import os

import numpy as np
import pytest
from estune.data import registry
from estune.data.registry import (
    DatasetExistsError,
    DatasetNotFoundError,
    dataset_info,
    delete_dataset,
    list_datasets,
    load_dataset,
    save_dataset,
)
from estune.data.schema import Dataset, DatasetError


def _ds(name="a", T=50):
    t = np.arange(T) * 0.5
    return Dataset(name=name, t=t, U=np.sin(t)[:, None], Z=np.cos(t)[:, None],
                   input_names=["i"], output_names=["U_t"], units={"i": "A", "U_t": "V"},
                   provenance={"source": "test"}, meta={"capacity_ah": [2.0, 1.9]})


def test_save_list_load_delete_round_trip():
    save_dataset(_ds("cell-1"))
    rows = [r for r in list_datasets() if r["source"] == "imported"]
    assert [r["name"] for r in rows] == ["cell-1"]
    assert rows[0]["source"] == "imported" and rows[0]["samples"] == 50
    assert rows[0]["dt"] == pytest.approx(0.5)
    assert rows[0]["inputs"] == [{"name": "i", "unit": "A"}]
    ds = load_dataset("cell-1")
    assert ds.checksum() == _ds("cell-1").checksum()
    info = dataset_info("cell-1")
    assert info["capacity_ah"] == [2.0, 1.9] and info["samples"] == 50
    delete_dataset("cell-1")
    assert [r for r in list_datasets() if r["source"] == "imported"] == []
    with pytest.raises(DatasetNotFoundError, match="^name: no dataset called 'cell-1'"):
        load_dataset("cell-1")


def test_data_dir_follows_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "elsewhere"))
    path = save_dataset(_ds("x"))
    assert path == tmp_path / "elsewhere" / "datasets" / "x.parquet"


def test_overwrite_needs_permission():
    save_dataset(_ds("a"))
    with pytest.raises(DatasetExistsError, match="^name:"):
        save_dataset(_ds("a", T=20))
    save_dataset(_ds("a", T=20), overwrite=True)
    assert load_dataset("a").T == 20


@pytest.mark.parametrize("bad", ["../etc", "A", "", "-x", "a/b", "a" * 65, "a b", ".hidden",
                                 "x\x00"])
def test_names_cannot_escape(bad):
    with pytest.raises(DatasetError, match="^name:"):
        save_dataset(_ds(bad))
    with pytest.raises(DatasetError, match="^name:"):
        load_dataset(bad)


def test_failed_write_leaves_nothing(monkeypatch):
    def boom(*a, **k):
        raise OSError("disk full")

    import pyarrow.parquet as pq

    monkeypatch.setattr(pq, "write_table", boom)
    with pytest.raises(OSError):
        save_dataset(_ds("b"))
    d = registry.imported_dir()
    assert not d.exists() or os.listdir(d) == []


def test_bundled_manifest(tmp_path, monkeypatch):
    repo = tmp_path / "repo"
    (repo / "datasets").mkdir(parents=True)
    _ds("sample").to_parquet(repo / "datasets" / "sample.parquet")
    manifest = {"datasets": [
        {"name": "sample", "file": "sample.parquet", "licence": "CC0"},
        {"name": "escape", "file": "../../outside.parquet"},
        {"name": "missing", "file": "missing.parquet"},
    ]}
    (repo / "datasets" / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.setenv("ESTUNE_REPO_ROOT", str(repo))
    save_dataset(_ds("mine"))
    rows = list_datasets()
    assert [(r["name"], r["source"]) for r in rows] == [("sample", "bundled"), ("mine", "imported")]
    assert rows[0]["licence"] == "CC0"
    assert load_dataset("sample").T == 50
    with pytest.raises(DatasetExistsError, match="bundled"):
        save_dataset(_ds("sample"))
    with pytest.raises(DatasetError, match="cannot be deleted"):
        delete_dataset("sample")
    with pytest.raises(DatasetNotFoundError):
        load_dataset("escape")


def test_unreadable_imported_file_is_listed_with_error():
    d = registry.imported_dir()
    d.mkdir(parents=True)
    (d / "broken.parquet").write_bytes(b"not parquet")
    rows = [r for r in list_datasets() if r["source"] == "imported"]
    assert rows[0]["name"] == "broken" and rows[0]["error"].startswith("file:")


def test_concurrent_saves_of_one_name_cannot_both_succeed():
    from concurrent.futures import ThreadPoolExecutor

    def attempt(k):
        try:
            save_dataset(_ds("race", T=10 + k))
            return "ok"
        except DatasetExistsError:
            return "exists"

    with ThreadPoolExecutor(8) as pool:
        outcomes = list(pool.map(attempt, range(16)))
    assert outcomes.count("ok") == 1
    assert sorted(os.listdir(registry.imported_dir())) == ["race.parquet"]
