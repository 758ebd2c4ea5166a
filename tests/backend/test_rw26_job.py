"""The committed real-cell job (jobs/battery-rw26.yaml) end to end on an imported RW26 extract:
EKF and MHE estimate SOC against the Coulomb-counting reference (skipped without the data)."""

from pathlib import Path

from estune.data.importer import import_file
from estune.experiments.runner import execute_run, expand, load_job

REPO = Path(__file__).resolve().parents[2]


def test_battery_rw26_job_runs_ekf_and_mhe(shared_datasets):
    import_file(shared_datasets / "nasa_randomized_battery_rw26" / "RW26.mat", "rw26-9h",
                format="nasa-rw", mapping={"preset": "thesis-9h"})
    job = load_job(REPO / "jobs" / "battery-rw26.yaml")
    results = {r.estimator.label: execute_run(r) for r in expand(job)}
    assert set(results) == {"EKF", "MHSE EKF arrival", "MHSE max_iter 6", "MHSE ekf_filtered"}
    for label, res in results.items():
        assert res.status == "ok", (label, res.reason)
        assert res.samples == 3241
        # SOC within 2 % (mean |error|) of the Coulomb-counting reference over the 9 h
        assert res.metrics["rmse"]["SOC"] < 0.02, (label, res.metrics["rmse"])
    # the EKF never fails a sample on this record; MHE windows that do not converge are
    # flagged and fall back to the prediction (issue 3 note), never more than a tenth
    assert results["EKF"].failed_samples == 0
    assert results["MHSE EKF arrival"].failed_samples < 3241 // 10
