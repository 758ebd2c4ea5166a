"""NNMHE: training on MHE estimates, saved files, closed-loop inference."""

from __future__ import annotations

import numpy as np
import pytest
from estune.estimators import mhe, nnmhe
from mhe_toys import tank_data

torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def trained():
    m, d = tank_data(400, noise=0.01, seed=5)
    x0 = np.array([1.0, 0.8])
    tr = mhe.run(m, d, mhe.Config(N=5, rho=[1.0, 0.1], Q=1e4, solver="gn", jit=False,
                                  x0=x0.tolist()))
    cfg = nnmhe.TrainConfig(N=5, hidden=16, max_epochs=1500, patience=300, lr=1e-2,
                            train_fraction=0.6)
    net, report = nnmhe.train(m, d.U, d.Z, tr.x_hat, x0, cfg)
    return m, d, x0, tr, net, report


def test_training_reaches_r2_bound_on_validation(trained):
    *_, report = trained
    assert report["val"]["r2"]["h"] >= 0.97
    assert report["train"]["r2"]["h"] >= 0.97
    assert report["n_train"] == 240 and report["n_val"] == 160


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


def test_missing_model_dir_names_the_field(tmp_path):
    m, d = tank_data(20)
    with pytest.raises(ValueError, match="model_dir"):
        nnmhe.run(m, d, nnmhe.Config(model_dir=str(tmp_path / "nothing")))
