"""Closed loop with estimation: the online MHE wrapper equals the batch MHE, and the EV HMPC
fed by it keeps the slip on the stable branch after a friction drop where a dry-asphalt
controller does not (short runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from estune.control.online_mhe import OnlineMHE
from estune.data.simulate import simulate
from estune.estimators.mhe import Config, run
from estune.experiments.runner import load_job, run_job
from estune.models import get_model

REPO = Path(__file__).resolve().parents[2]
MHE = {"N": 10, "P": [1.0, 1.0, 1.0, 1.0, 1.0, 100.0], "Q": [0.1, 1e4, 1e4, 1e4, 1e4],
       "solver": "gn", "max_iter": 3, "arrival": "ekf",
       "arrival_Q": [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-4], "jit": False}


def test_online_mhe_equals_the_batch_estimator() -> None:
    ds = simulate("ev-friction", 0, 0.0, duration=0.2, substeps=10, mu_profile_kind="ramp",
                  mu_dry=1.0, mu_wet=0.5, ramp_time=0.05, noise_channels=["v"])
    m = get_model("ev_longitudinal", Ts=0.002, substeps=10)
    cfg = Config(estimator="mhe", **MHE)  # type: ignore[arg-type]
    x0 = ds.X[0].copy()
    x0[5] = 0.8
    batch = run(m, ds, cfg, x0=x0).x_hat
    on = OnlineMHE(m, cfg, x0)
    online = np.array([on.update(ds.U[k], ds.Z[k]) for k in range(ds.T)])
    np.testing.assert_allclose(online, batch, rtol=0, atol=1e-10)


def test_friction_drop_mhe_keeps_slip_on_the_stable_branch(tmp_path: Path) -> None:
    job = load_job(REPO / "jobs" / "hmpc-ev-friction-estimation.yaml")
    opts = {**job.options, "duration": 1.5,
            "reference": {"steps": [[0.0, 10.0], [0.8, 14.0]]},
            "friction": {"profile": [[0.0, 1.0], [0.3, 0.3]], "mu_assumed": 1.0}}
    opts["controllers"] = [{**c, "mhe": {**c["mhe"], "jit": False}} if "mhe" in c else c
                           for c in job.options["controllers"]]
    recs = run_job(job.model_copy(update={"options": opts}), tmp_path)
    fixed, mhe = (r["metrics"] for r in recs)
    assert fixed["lambda_max"] == mhe["lambda_max"] and 0.148 < mhe["lambda_max"] < 0.1482
    assert mhe["slip_within_stable_branch_after"] is True
    assert fixed["slip_within_stable_branch_after"] is False
    assert abs(mhe["mu_hat_final"] - 0.3) < 0.05 and fixed["mu_hat_final"] == 1.0
    assert (tmp_path / "friction_change.png").is_file()
    import pyarrow.parquet as pq

    for r in recs:  # closed-loop EV states as a trace: the service replays them in 3-D
        cols = pq.read_table(tmp_path / r["trajectory"]).column_names
        assert {"t", "x:v", "x:omega3", "x:mu_p"} <= set(cols)
