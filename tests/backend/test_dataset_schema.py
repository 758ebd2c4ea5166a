import numpy as np
import pytest
from estune.data.schema import Dataset, DatasetError


def _ds(**kw):
    t = np.arange(5) * 0.1
    args = {"name": "d", "t": t, "U": np.ones((5, 1)), "Z": np.arange(10.0).reshape(5, 2),
                "input_names": ["i"], "output_names": ["a", "b"], "X": np.zeros((5, 1)),
                "state_names": ["s"], "units": {"i": "A"}, "provenance": {"source": "test"}}
    args.update(kw)
    return Dataset(**args)


def test_parquet_round_trip_keeps_everything(tmp_path):
    d = _ds(meta={"ocv": {"coeffs": [1.0, 2.0]}})
    path = d.to_parquet(tmp_path / "d.parquet")
    e = Dataset.from_parquet(path)
    assert e.checksum() == d.checksum()
    assert e.units == {"i": "A"} and e.provenance == {"source": "test"}
    assert e.meta["ocv"]["coeffs"] == [1.0, 2.0]
    np.testing.assert_array_equal(e.Z, d.Z)
    assert e.dt == pytest.approx(0.1)


def test_non_uniform_grid_is_rejected():
    with pytest.raises(DatasetError, match="^t: the time grid is not uniform"):
        _ds(t=np.array([0, 0.1, 0.2, 0.35, 0.4]))


def test_wrong_name_count_names_the_field():
    with pytest.raises(DatasetError, match="^output_names"):
        _ds(output_names=["a"])


def test_nan_input_rejected():
    U = np.ones((5, 1))
    U[2] = np.nan
    with pytest.raises(DatasetError, match="^U:"):
        _ds(U=U)


def test_unreadable_file_gives_dataset_error(tmp_path):
    p = tmp_path / "x.parquet"
    p.write_text("not parquet")
    with pytest.raises(DatasetError, match="^file:"):
        Dataset.from_parquet(p)
