"""Window observability: known ranks, input dependence, the job kind."""

from __future__ import annotations

import json

import numpy as np
import pytest
from estune.analysis.observability import window_map, window_observability
from mhe_toys import LinearChain, tank_data


def test_linear_chain_rank_grows_one_per_sample():
    m = LinearChain()
    T = 30
    U = np.sin(np.arange(T))[:, None]
    X = m.simulate(np.ones(4), U)
    res = window_observability(m, X, U, L_max=7, rtol=1e-10, scaled=False)
    for j, L in enumerate(res.windows):
        assert np.all(res.rank[:, j] == min(L, 4)), L
    assert res.full_rank_fraction()[7] == 1.0 and res.full_rank_fraction()[3] == 0.0


def test_jacobian_matches_finite_differences():
    m, d = tank_data(40)
    fn = window_map(m, 5)
    x = d.X[10]
    U = d.U[10:15].T
    J = np.asarray(fn(x, U)[1])
    eps = 1e-6
    for i in range(m.nx):
        dx = np.zeros(m.nx)
        dx[i] = eps
        fd = (np.asarray(fn(x + dx, U)[0]) - np.asarray(fn(x - dx, U)[0])).ravel() / (2 * eps)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-5, atol=1e-8)


def test_constant_input_makes_the_tank_parameter_unobservable_at_steady_state():
    m, _ = tank_data(10)
    # at the equilibrium h = (q/k)^2 a change of k is invisible over one sample only;
    # over longer windows it shows up, unless the state sits exactly on the equilibrium
    q, k = 1.0, 0.8
    h_eq = (q / k) ** 2
    T = 20
    U = np.full((T, 1), q)
    X = np.tile([h_eq, k], (T, 1))
    res = window_observability(m, X, U, windows=[1, 2, 5], rtol=1e-8)
    assert np.all(res.rank[:, 0] == 1)
    assert np.all(res.rank[:, 1:] == 2)  # k changes the outflow: seen from the second sample
    X_other = m.simulate(np.array([h_eq * 1.5, k]), U)
    res2 = window_observability(m, X_other, U, windows=[5], rtol=1e-8)
    assert np.all(res2.rank == 2)


def test_segments_and_summary():
    m = LinearChain()
    U = np.zeros((25, 1))
    X = m.simulate(np.ones(4), U)
    res = window_observability(m, X, U, windows=[2, 4], rtol=1e-10, scaled=False)
    assert res.deficient_segments(2) == [(0, int(res.k[-1]), 2)]
    assert res.deficient_segments(4) == []
    rows = res.summary()
    assert [r["L"] for r in rows] == [2, 4] and rows[0]["N"] == 1


@pytest.mark.parametrize(("kw", "field"), [({"windows": [0, 2]}, "windows"),
                                           ({"stride": 0}, "stride"),
                                           ({"windows": [50]}, "windows")])
def test_bad_arguments_name_the_field(kw, field):
    m = LinearChain()
    U = np.zeros((25, 1))
    X = m.simulate(np.ones(4), U)
    with pytest.raises(ValueError, match=field):
        window_observability(m, X, U, **kw)


def test_observability_job_writes_results(tmp_path):
    pytest.importorskip("estune.models.battery")
    from estune.experiments.runner import run_job

    job = {"job": "obs-test", "kind": "observability", "model": {"name": "battery", "Ts": 10.0},
           "dataset": {"simulate": "battery-soc",
                       "options": {"duration": 3000.0, "hold_s": 240.0}},
           "options": {"L_max": 20, "segments_window": 20}}
    records = run_job(job, tmp_path)
    by_L = {r["label"]: r["metrics"] for r in records}
    assert by_L["L = 1"]["rank_median"] == 1  # thesis O9: rank 1 with one sample
    assert by_L["L = 20"]["rank_max"] == 5
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["kind"] == "observability"
    assert doc["schema_version"] == 2  # current names: not read (and relabelled) as v1
    assert doc["deficient_segments"]["segments"]  # constant-current windows lose rank
    assert (tmp_path / "observability.png").is_file()
    assert "| 20 | 19 |" in (tmp_path / "report.md").read_text()
