import json
import os

import numpy as np
import pandas as pd
import pytest
import scipy.io as sio
from estune.data import registry
from estune.data.importer import DatasetImportError, import_file, read_file
from estune.data.registry import list_datasets, load_dataset
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

MAP = {"time": "time", "inputs": {"i": "current"}, "outputs": {"U_t": "voltage"},
       "truth": ["soc"], "units": {"i": "A", "U_t": "V", "soc": "1"}}


def _frame(T=101, dt=0.1):
    t = np.arange(T) * dt
    return pd.DataFrame({"time": t, "current": np.where(t < 5, 1.0, 2.0),
                         "voltage": 4.0 - 0.01 * t, "soc": 1 - 0.001 * t, "label": "x"})


def _nothing_stored():
    d = registry.imported_dir()
    return not d.exists() or os.listdir(d) == []


def test_csv_import_round_trip(tmp_path):
    p = tmp_path / "log.csv"
    _frame().to_csv(p, index=False)
    ds = import_file(p, "log", mapping=MAP)
    assert ds.input_names == ["i"] and ds.output_names == ["U_t"] and ds.state_names == ["soc"]
    assert ds.T == 101 and ds.dt == pytest.approx(0.1)
    assert ds.units["U_t"] == "V"
    back = load_dataset("log")
    np.testing.assert_allclose(back.Z[:, 0], 4.0 - 0.01 * np.arange(101) * 0.1)
    assert [r["name"] for r in list_datasets() if r["source"] == "imported"] == ["log"]


def test_parquet_and_mat_import(tmp_path):
    f = _frame().drop(columns="label")
    f.to_parquet(tmp_path / "log.parquet")
    a = import_file(tmp_path / "log.parquet", "pq", mapping=MAP)
    sio.savemat(tmp_path / "log.mat", {c: f[c].to_numpy()[:, None] for c in f.columns})
    b = import_file(tmp_path / "log.mat", "mat", mapping=MAP)
    assert a.checksum() == b.checksum()
    # an estune Parquet file needs no mapping
    a.to_parquet(tmp_path / "exported.parquet")
    c = import_file(tmp_path / "exported.parquet", "again")
    assert c.checksum() == a.checksum()


def test_non_uniform_time_is_resampled(tmp_path):
    t = np.cumsum(np.r_[0.0, np.full(10, 1.0), np.full(5, 0.5), np.full(10, 1.0)])
    df = pd.DataFrame({"time": t, "current": 2.0 * t, "voltage": 3.0 + 0.0 * t, "soc": t})
    df.to_csv(tmp_path / "nu.csv", index=False)
    ds = read_file(tmp_path / "nu.csv", "nu", mapping={**MAP, "dt": 0.5})
    assert ds.dt == pytest.approx(0.5) and ds.t[-1] == pytest.approx(t[-1])
    np.testing.assert_allclose(ds.U[:, 0], 2.0 * ds.t)  # linear data survives linear resampling
    assert ds.meta["resampled_from"]["samples"] == len(t)


def test_mean_resampling_conserves_charge(tmp_path):
    t = np.arange(0.0, 100.0, 1.0)
    i = np.where((t // 7) % 2 == 0, 3.0, 0.0)
    df = pd.DataFrame({"time": t, "current": i, "voltage": i, "soc": i})
    df.to_csv(tmp_path / "q.csv", index=False)
    ds = read_file(tmp_path / "q.csv", "q", mapping={**MAP, "dt": 10.0,
                                                     "resample": {"i": "mean"}})
    charge_in = np.trapezoid(i, t)
    charge_out = np.sum(ds.U[:-1, 0]) * 10.0 + ds.U[-1, 0] * (t[-1] - ds.t[-1])
    assert charge_out == pytest.approx(charge_in, rel=1e-9)


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda f: f.drop(columns="voltage"), r"^mapping.outputs: column 'voltage' not found"),
    (lambda f: f.assign(time=f.time.where(f.index != 5, f.time[4])),
     r"^column 'time': duplicate time 0\.4 at rows 4 and 5$"),
    (lambda f: f.assign(time=f.time.where(f.index != 5, 0.0)),
     r"^column 'time': time is not increasing at row 5"),
    (lambda f: f.assign(voltage=f.voltage.where(f.index != 7, np.nan)),
     r"^column 'voltage': 1 NaN/Inf value\(s\), first at row 7"),
    (lambda f: f.assign(current=f.current.where(f.index != 3, np.inf)),
     r"^column 'current': 1 NaN/Inf"),
    (lambda f: f.assign(current=f.current.astype(object).where(f.index != 9, "abc")),
     r"^column 'current': value 'abc' at row 9 is not a number"),
    (lambda f: f.iloc[:1], r"^column 'time': need at least 2 samples"),
])
def test_bad_csv_is_rejected_and_leaves_nothing(tmp_path, mutate, message):
    p = tmp_path / "bad.csv"
    mutate(_frame()).to_csv(p, index=False)
    with pytest.raises(DatasetImportError, match=message):
        import_file(p, "bad", mapping=MAP)
    assert _nothing_stored()


def test_csv_parse_errors_read_in_plain_words(tmp_path):
    p = tmp_path / "ragged.csv"
    p.write_text("time,current,voltage,soc\n0,1,3.7,0.9\n1,1,3.6,0.9,7\n2,1,3.5,0.9\n")
    with pytest.raises(DatasetImportError) as err:
        import_file(p, "ragged", mapping=MAP)
    assert str(err.value) == ("file: line 3 of ragged.csv has 5 fields but the header has 4 "
                              "(a stray separator, or a header name missing?)")
    assert "C error" not in str(err.value) and "tokenizing" not in str(err.value)
    assert _nothing_stored()


def test_licence_is_kept_in_provenance(tmp_path):
    _frame().to_csv(tmp_path / "ok.csv", index=False)
    ds = import_file(tmp_path / "ok.csv", "lic", mapping=MAP, licence=" CC-BY-4.0 ")
    assert ds.provenance["licence"] == "CC-BY-4.0"
    from estune.data.registry import dataset_info, list_datasets, load_dataset
    assert load_dataset("lic").provenance["licence"] == "CC-BY-4.0"
    assert dataset_info("lic")["licence"] == "CC-BY-4.0"
    assert next(r for r in list_datasets() if r["name"] == "lic")["licence"] == "CC-BY-4.0"


def test_nan_interpolated_on_request(tmp_path):
    f = _frame()
    f.loc[7, "voltage"] = np.nan
    f.to_csv(tmp_path / "nan.csv", index=False)
    ds = import_file(tmp_path / "nan.csv", "nan", mapping=MAP, nonfinite="interpolate")
    assert ds.Z[7, 0] == pytest.approx(4.0 - 0.01 * 0.7)


def test_wrong_lengths_in_mat(tmp_path):
    sio.savemat(tmp_path / "w.mat", {"time": np.arange(10.0), "current": np.ones(9),
                                     "voltage": np.ones(10), "soc": np.ones(10)})
    with pytest.raises(DatasetImportError, match="^column 'current': 9 values, but time column"):
        import_file(tmp_path / "w.mat", "w", mapping=MAP)
    assert _nothing_stored()


def test_size_limit_unreadable_and_bad_mapping(tmp_path):
    p = tmp_path / "log.csv"
    _frame().to_csv(p, index=False)
    with pytest.raises(DatasetImportError, match="^file: log.csv is .* over the size limit"):
        import_file(p, "x", mapping=MAP, max_bytes=100)
    (tmp_path / "junk.mat").write_bytes(os.urandom(500))
    with pytest.raises(DatasetImportError, match="^file: cannot read junk.mat"):
        import_file(tmp_path / "junk.mat", "x", format="mat", mapping=MAP)
    (tmp_path / "junk.parquet").write_bytes(b"PAR1 nonsense")
    with pytest.raises(DatasetImportError, match="^file: cannot read junk.parquet"):
        import_file(tmp_path / "junk.parquet", "x", mapping=MAP)
    with pytest.raises(DatasetImportError, match="^mapping.dt"):
        import_file(p, "x", mapping={**MAP, "dt": -1})
    with pytest.raises(DatasetImportError, match="^mapping.colour"):
        import_file(p, "x", mapping={**MAP, "colour": 1})
    with pytest.raises(DatasetImportError, match="^format:"):
        import_file(p, "x", format="xlsx", mapping=MAP)
    assert _nothing_stored()


def test_cli_import_info_list(tmp_path):
    from estune.cli import _register, app
    from typer.testing import CliRunner

    _register()
    p = tmp_path / "log.csv"
    _frame().to_csv(p, index=False)
    (tmp_path / "map.json").write_text(json.dumps(MAP))
    r = CliRunner()
    res = r.invoke(app, ["datasets", "import", str(p), "--name", "log", "--mapping",
                         str(tmp_path / "map.json")])
    assert res.exit_code == 0, res.output
    res = r.invoke(app, ["datasets", "info", "log", "--json"])
    info = json.loads(res.output)
    assert info["samples"] == 101 and info["outputs"] == [{"name": "U_t", "unit": "V"}]
    res = r.invoke(app, ["datasets", "list"])
    assert "log" in res.output
    res = r.invoke(app, ["datasets", "import", str(p), "--name", "log2"])
    assert res.exit_code == 1 and "mapping" in res.output and "Traceback" not in res.output
    res = r.invoke(app, ["datasets", "info", "nope"])
    assert res.exit_code == 1 and "no dataset called 'nope'" in res.output


_cell = st.one_of(st.just(""), st.just("nan"), st.just("inf"), st.just("x"), st.just("1e400"),
                  st.integers(-5, 5).map(str), st.floats(allow_nan=True).map(repr),
                  st.text(max_size=4))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=st.lists(st.sampled_from(["time", "current", "voltage", "soc", "", "x", "time"]),
                       min_size=0, max_size=5),
       rows=st.lists(st.lists(_cell, min_size=0, max_size=6), max_size=8),
       junk=st.binary(max_size=20), sep=st.sampled_from([",", ";", "\t", '"']))
def test_fuzz_malformed_csv_raises_only_import_error(tmp_path, header, rows, junk, sep):
    text = sep.join(header) + "\n" + "\n".join(sep.join(r) for r in rows)
    p = tmp_path / "fuzz.csv"
    p.write_bytes(text.encode("utf-8", "surrogatepass") + junk)
    try:
        ds = import_file(p, "fuzz", mapping=MAP, overwrite=True)
    except DatasetImportError:
        return
    assert ds.T >= 2  # a file that passes is a valid dataset


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(T=st.integers(0, 30), data=st.data(),
       nonfinite=st.sampled_from(["reject", "interpolate"]))
def test_fuzz_corrupted_numeric_csv(tmp_path, T, data, nonfinite):
    """Near-valid logs with random corruption (gaps, NaN/Inf, text, repeated or backward
    time, dropped cells): either a valid dataset or the importer's own error."""
    t = np.cumsum(data.draw(st.lists(st.floats(-0.5, 2.0), min_size=T, max_size=T)))
    cols = {c: [repr(float(x)) for x in (t if c == "time" else np.sin(t + k))]
            for k, c in enumerate(["time", "current", "voltage", "soc"])}
    for _ in range(data.draw(st.integers(0, 4))):
        if T == 0:
            break
        c = data.draw(st.sampled_from(list(cols)))
        k = data.draw(st.integers(0, T - 1))
        cols[c][k] = data.draw(st.sampled_from(["nan", "inf", "-inf", "", "abc", "1e999",
                                                cols[c][max(k - 1, 0)]]))
    lines = [",".join(cols)] + [",".join(cols[c][k] for c in cols) for k in range(T)]
    if T and data.draw(st.booleans()):
        lines[-1] = lines[-1].rsplit(",", 1)[0]  # a short last row
    p = tmp_path / "corrupt.csv"
    p.write_text("\n".join(lines))
    try:
        ds = import_file(p, "corrupt", mapping={**MAP, "nonfinite": nonfinite}, overwrite=True)
    except DatasetImportError:
        return
    assert ds.T >= 2 and np.all(np.isfinite(ds.U)) and np.all(np.diff(ds.t) > 0)
