"""NNMHE: training on MHE estimates, saved files (both formats), closed-loop inference, and the
nnmhe job on a short real NASA RW26 extract (skipped without the data)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from estune.estimators import mhe, nnmhe
from mhe_toys import tank_data

torch = pytest.importorskip("torch")

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def teacher():
    m, d = tank_data(400, noise=0.01, seed=5)
    x0 = np.array([1.0, 0.8])
    tr = mhe.run(m, d, mhe.Config(N=5, rho=[1.0, 0.1], Q=1e4, solver="gn", jit=False,
                                  x0=x0.tolist()))
    return m, d, x0, tr


@pytest.fixture(scope="module")
def trained(teacher):
    """The first format: a plain two-hidden-layer network predicting the state."""
    m, d, x0, tr = teacher
    cfg = nnmhe.TrainConfig(N=5, hidden=16, max_epochs=600, patience=150, lr=1e-2,
                            train_fraction=0.6)
    net, report = nnmhe.train(m, d.U, d.Z, tr.x_hat, x0, cfg)
    return m, d, x0, tr, net, report


@pytest.fixture(scope="module")
def trained_increment(teacher):
    """Increment target, linear skip path, perturbed priors (the job's settings)."""
    m, d, x0, tr = teacher
    cfg = nnmhe.TrainConfig(N=5, hidden=8, max_epochs=400, patience=100, lr=1e-2,
                            train_fraction=0.6, target="increment", skip=True,
                            prior_noise=0.2)
    net, report = nnmhe.train(m, d.U, d.Z, tr.x_hat, x0, cfg)
    return net, report


def test_training_reaches_r2_bound_on_validation(trained):
    *_, report = trained
    assert report["val"]["r2"]["h"] >= 0.97
    assert report["train"]["r2"]["h"] >= 0.97
    assert report["n_train"] == 240 and report["n_val"] == 160


def test_increment_target_with_skip_reaches_tighter_bound(trained_increment):
    net, report = trained_increment
    assert net.target == "increment" and net.skip
    # the plain network reaches ~0.98 here; the identity from the prior is exact now
    assert report["val"]["r2"]["h"] >= 0.995


def test_closed_loop_with_own_priors_stays_bounded(teacher, trained_increment):
    """The estimator feeds its own estimates back as priors over a record four times longer
    than the training record, on another noise realisation: it must not drift away."""
    m, _, x0, _ = teacher
    net, _ = trained_increment
    _, long = tank_data(1600, noise=0.01, seed=6)
    X = nnmhe.infer(net, m, long.U, long.Z, x0, clip=True)
    assert np.all(np.isfinite(X))
    err = np.abs(X[20:, 0] - long.X[20:, 0])
    assert err.max() < 0.15
    assert np.sqrt(np.mean(err**2)) < 0.03
    # no trend: the error of the last quarter is not larger than that of the first
    q = len(err) // 4
    assert np.sqrt(np.mean(err[-q:] ** 2)) < 2 * np.sqrt(np.mean(err[:q] ** 2)) + 0.01


@pytest.mark.parametrize("which", ["trained", "trained_increment"])
def test_infer_matches_the_torch_forward_closed_loop(which, request):
    """``infer``'s numpy/compiled path against the closed loop written with ``forward``:
    priors from the model step of the previous estimates, clipped, one sample at a time."""
    m, d, x0, _, plain, _ = request.getfixturevalue("trained")
    net = plain if which == "trained" else request.getfixturevalue(which)[0]
    N, T = net.N, 120
    U, Z = d.U[:T], d.Z[:T]
    X = np.empty((T, m.nx))
    for k in range(T):
        prior = x0 if k - N <= 0 else np.asarray(m.F(X[k - N - 1], U[k - N - 1])).ravel()
        idx = np.clip(np.arange(k - N, k + 1), 0, None)
        iv = np.concatenate([prior, Z[idx, 0], U[idx, 0]])[None, :]
        X[k] = m.clip(net.forward(iv))[0]
    np.testing.assert_allclose(nnmhe.infer(net, m, U, Z, x0, clip=True), X, rtol=1e-5,
                               atol=1e-6)


def test_information_vector_layout():
    m, d = tank_data(30)
    X_prior = np.arange(60, dtype=float).reshape(30, 2)
    Iv = nnmhe.information_vectors(m, d.U, d.Z, X_prior, 3, np.array([9.0, 9.0]))
    assert Iv.shape == (30, 2 + 4 * 1 + 4 * 1)
    np.testing.assert_allclose(Iv[10, :2], X_prior[10])
    np.testing.assert_allclose(Iv[2, :2], [9.0, 9.0])  # window not full yet: x0 prior
    np.testing.assert_allclose(Iv[10, 2:6], d.Z[7:11, 0])
    np.testing.assert_allclose(Iv[10, 6:10], d.U[7:11, 0])
    np.testing.assert_allclose(Iv[1, 2:6], d.Z[[0, 0, 0, 1], 0])  # padded with sample 0


def test_save_load_round_trip_and_closed_loop_run(trained, tmp_path):
    m, d, x0, tr, net, _ = trained
    net.save(tmp_path / "net")
    again = nnmhe.NNMHE.load(tmp_path / "net")
    Iv = np.random.default_rng(0).normal(size=(7, len(net.norm.x_mean)))
    np.testing.assert_allclose(again.forward(Iv), net.forward(Iv), rtol=1e-6)
    out = nnmhe.run(m, d, nnmhe.Config(model_dir=str(tmp_path / "net")), x0=x0)
    assert out.x_hat.shape == tr.x_hat.shape and np.all(np.isfinite(out.x_hat))
    err = out.x_hat[100:, 0] - d.X[100:, 0]
    # closed loop (priors from its own estimates) drifts more than the teacher-forced fit
    assert np.sqrt(np.mean(err**2)) < 0.15


def test_format_2_round_trip_and_format_1_folder_still_loads(trained, trained_increment,
                                                             tmp_path):
    net2, _ = trained_increment
    net2.save(tmp_path / "v2")
    cfg = json.loads((tmp_path / "v2" / "config.json").read_text())
    assert cfg["format"] == 2 and cfg["target"] == "increment" and cfg["skip"] is True
    keys = set(torch.load(tmp_path / "v2" / "model.pt", weights_only=True))
    assert "skip.weight" in keys and "mlp.0.weight" in keys
    again = nnmhe.NNMHE.load(tmp_path / "v2")
    Iv = np.random.default_rng(1).normal(size=(5, len(net2.norm.x_mean)))
    np.testing.assert_allclose(again.forward(Iv), net2.forward(Iv), rtol=1e-6)
    # the documented formula: (mlp(z) + skip z) * y_std + y_mean + prior, z in float32
    n = again.norm
    z = torch.from_numpy(((Iv - np.asarray(n.x_mean)) / np.asarray(n.x_std)).astype(np.float32))
    with torch.no_grad():
        raw = (again.net.mlp(z) + again.net.skip(z)).numpy().astype(float)
    expected = raw * np.asarray(n.y_std) + np.asarray(n.y_mean) + Iv[:, :2]
    np.testing.assert_allclose(again.forward(Iv), expected, rtol=1e-12)
    # a folder written before format 2: no format/target/skip keys, a Sequential
    net1 = trained[4]
    net1.save(tmp_path / "v1")
    c1 = json.loads((tmp_path / "v1" / "config.json").read_text())
    for k in ("format", "target", "skip"):
        c1.pop(k)
    (tmp_path / "v1" / "config.json").write_text(json.dumps(c1))
    old = nnmhe.NNMHE.load(tmp_path / "v1")
    assert old.target == "state" and not old.skip
    assert isinstance(old.net, torch.nn.Sequential)
    np.testing.assert_allclose(old.forward(Iv[:, :len(net1.norm.x_mean)]),
                               net1.forward(Iv[:, :len(net1.norm.x_mean)]), rtol=1e-6)


def test_missing_model_dir_names_the_field(tmp_path):
    m, d = tank_data(20)
    with pytest.raises(ValueError, match="model_dir"):
        nnmhe.run(m, d, nnmhe.Config(model_dir=str(tmp_path / "nothing")))


# ---- the real-data job --------------------------------------------------------------------
def _short_rw_job(tmp_path: Path, samples: int = 1500) -> object:
    from estune.experiments.runner import load_job

    job = load_job(REPO / "jobs" / "battery-nnmhe-rw.yaml")
    data = job.model_dump()
    data["dataset"]["name"] = "rw26-nn-short"
    data["options"]["source"]["mapping"] = {"samples": samples, "dt": 10.0}
    data["options"]["neurons"] = [6]
    data["options"]["train"] = {"max_epochs": 60, "patience": 20, "lr": 1e-2,
                                "prior_noise": 0.1}
    data["options"]["variants"] = []
    data["options"]["timing_repeats"] = 1
    return load_job(data)


def test_rw_job_fails_clearly_without_the_data(tmp_path, monkeypatch):
    from estune.experiments.nnmhe_job import run_nnmhe_job
    from estune.experiments.spec import JobError

    monkeypatch.setenv("ESTUNE_SHARED_DATASETS", str(tmp_path / "empty"))
    with pytest.raises(JobError, match=r"options\.source\.file: .*RW26\.mat not found"):
        run_nnmhe_job(_short_rw_job(tmp_path), None)
    job = _short_rw_job(tmp_path).model_dump()
    job["options"]["source"]["file"] = "../etc/passwd"
    from estune.experiments.runner import load_job

    with pytest.raises(JobError, match=r"options\.source\.file: give a path inside"):
        run_nnmhe_job(load_job(job), None)


def test_rw_job_imports_a_short_real_extract_and_sweeps(shared_datasets, tmp_path,
                                                        monkeypatch):
    from estune.data.registry import load_dataset
    from estune.experiments.nnmhe_job import run_nnmhe_job

    monkeypatch.setenv("ESTUNE_SHARED_DATASETS", str(shared_datasets))
    records = run_nnmhe_job(_short_rw_job(tmp_path), tmp_path / "out")
    ds = load_dataset("rw26-nn-short")  # imported by the job through the nasa-rw importer
    assert ds.T == 1500 and ds.meta["cell"] == "RW26" and ds.input_names == ["i"]
    assert [r["estimator"] for r in records] == ["mhe", "nnmhe"]
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    # rmse is sqrt(mean e²): versioned, or read_results would relabel it rmse_thesis
    assert doc["schema_version"] == 2 and {r["schema_version"] for r in doc["runs"]} == {2}
    row = doc["table"][0]
    assert row["neurons"] == 6 and "published" not in row  # no published 6-neuron row
    assert np.isfinite(row["r2_val"]) and row["time_batched_s"] > 0
    assert row["r2_val"] > 0.5  # 60 epochs on 900 samples: learned something, not noise
    assert (tmp_path / "out" / "models" / "n6" / "model.pt").is_file()
    report = (tmp_path / "out" / "report.md").read_text()
    assert "estune run jobs/battery-nnmhe-rw.yaml" in report
    # a second run finds the imported dataset and does not import again
    again = run_nnmhe_job(_short_rw_job(tmp_path), None)
    assert len(again) == 2
