"""The battery OCV without traps: a polynomial in SOC or in s = 2 SOC − 1, a (SOC, V) table,
and a warning when the curve is not monotonic on [0, 1]."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune import estimators
from estune.data.ocv import centered_to_soc, ocv_eval, soc_to_centered
from estune.data.simulate import simulate
from estune.models import get_model
from pydantic import ValidationError

# an LFP-like cell: steep at both ends, a long flat plateau (SOC powers, fitted to a made-up
# curve of that shape; not the bundled NASA fit)
_SOC = np.linspace(0, 1, 41)
_V = 3.0 + 0.35 * (1 - np.exp(-_SOC / 0.05)) + 0.05 * _SOC + 0.25 * np.exp((_SOC - 1) / 0.04)
LFP_SOC_COEFFS = np.polynomial.polynomial.polyfit(_SOC, _V, 9).tolist()


def test_conversion_is_exact_both_ways() -> None:
    a = np.array(LFP_SOC_COEFFS)
    c = soc_to_centered(a)
    soc = np.linspace(-0.1, 1.1, 57)
    np.testing.assert_allclose(ocv_eval(c, soc), ocv_eval(a, soc, basis="soc"), rtol=1e-12)
    np.testing.assert_allclose(centered_to_soc(c), a, rtol=1e-9, atol=1e-9 * np.abs(a).max())
    # a hand case: 1 + 2 SOC = 1 + (s + 1) = 2 + s
    np.testing.assert_allclose(soc_to_centered([1.0, 2.0]), [2.0, 1.0])


def test_soc_basis_and_its_conversion_give_the_same_estimates() -> None:
    soc_model = get_model("battery", {"ocv_coeffs": LFP_SOC_COEFFS, "ocv_basis": "soc",
                                      "C_n": 1.1})
    s_model = get_model("battery", {"ocv_coeffs": soc_to_centered(LFP_SOC_COEFFS).tolist(),
                                    "C_n": 1.1})
    ds = simulate("battery-soc", seed=3, noise=0.001, duration=6000.0,
                  params=soc_model.p.model_dump(mode="json"))
    cfg = estimators.parse_config({"estimator": "ekf", "P0": [1e-4, 0.05, 1e-4, 1e-4, 100.0],
                                   "Q": [1e-8, 1e-9, 1e-12, 1e-12, 1e-6], "R": [1e-4],
                                   "x0": [0.0, 0.5, 0.01, 0.015, 2000.0]})
    a = estimators.run(soc_model, ds, cfg)
    b = estimators.run(s_model, ds, cfg)
    assert np.max(np.abs(a.x_hat - b.x_hat) / np.maximum(np.abs(b.x_hat), 1e-12)) < 1e-9
    # and reading the SOC coefficients as centred (the old trap) gives a different estimate
    trap = get_model("battery", {"ocv_coeffs": LFP_SOC_COEFFS, "C_n": 1.1})
    c = estimators.run(trap, ds, cfg)
    assert np.max(np.abs(c.x_hat[:, 1] - a.x_hat[:, 1])) > 0.05


def test_non_monotonic_ocv_warns_and_names_the_other_basis() -> None:
    assert get_model("battery").warnings() == []
    assert get_model("battery", {"ocv_coeffs": LFP_SOC_COEFFS, "ocv_basis": "soc"}).warnings() \
        == []
    # the trap: SOC powers read as powers of s (3.4 V at SOC 0, 4.2 V at SOC 1 in SOC powers;
    # in s it falls from s = -1 until s = -0.08)
    nmc = [3.4, 0.2, 1.2, -0.6]
    assert get_model("battery", {"ocv_coeffs": nmc, "ocv_basis": "soc"}).warnings() == []
    w = get_model("battery", {"ocv_coeffs": nmc}).warnings()
    assert len(w) == 1 and "not monotonic" in w[0] and "model.params.ocv_coeffs" in w[0]
    assert "set ocv_basis: soc" in w[0]
    # a table that folds back
    w = get_model("battery", {"ocv_table": [[0, 3.0], [0.5, 3.7], [0.6, 3.6], [1, 4.1]]}) \
        .warnings()
    assert len(w) == 1 and "model.params.ocv_table" in w[0] and "100 mV" in w[0]


def _curve(model: object) -> ca.Function:
    soc = ca.SX.sym("soc")
    v = model.ocv(soc)  # type: ignore[attr-defined]
    return ca.Function("ocv", [soc], [v, ca.jacobian(v, soc)])


def test_table_pchip_passes_the_knots_and_is_smooth_and_monotone() -> None:
    table = [[0.0, 3.0], [0.05, 3.3], [0.2, 3.32], [0.7, 3.34], [0.95, 3.45], [1.0, 3.6]]
    m = get_model("battery", {"ocv_table": table})
    f = _curve(m)
    for s, v in table:
        assert float(f(s)[0]) == pytest.approx(v, abs=1e-12)
        assert float(m.ocv(s)) == pytest.approx(v, abs=1e-12)
    # C1: the slope is the same just left and right of every inner knot
    for s, _ in table[1:-1]:
        left, right = float(f(s - 1e-9)[1]), float(f(s + 1e-9)[1])
        assert left == pytest.approx(right, rel=1e-5, abs=1e-6)
    grid = np.linspace(-0.05, 1.05, 2001)
    v = np.asarray(m.ocv(grid))
    assert np.all(np.diff(v) > 0)  # monotone data, monotone curve, also beyond the ends
    # numpy and CasADi evaluate the same curve
    np.testing.assert_allclose(v, np.asarray(f(grid)[0]).ravel(), rtol=1e-14)
    assert m.warnings() == []


def test_table_linear_slope_at_a_knot_is_the_right_segment() -> None:
    m = get_model("battery", {"ocv_table": [[0, 3.0], [0.5, 3.5], [1, 3.6]],
                              "ocv_interpolation": "linear"})
    f = _curve(m)
    assert float(f(0.25)[0]) == pytest.approx(3.25)
    assert float(f(0.5)[1]) == pytest.approx(0.2)
    assert float(f(0.5 - 1e-9)[1]) == pytest.approx(1.0)
    assert float(f(1.2)[0]) == pytest.approx(3.64)  # linear beyond the table


@pytest.mark.parametrize("table, msg", [
    ([[0, 3.0]], "2 to 500"),
    ([[0, 3.0], [0.5, 3.5], [0.5, 3.6]], "SOC must increase"),
    ([[0, 3.0], [1, float("nan")]], "finite"),
])
def test_bad_table_is_named(table: list[list[float]], msg: str) -> None:
    with pytest.raises(ValidationError, match=msg) as e:
        get_model("battery", {"ocv_table": table})
    assert e.value.errors()[0]["loc"][0] == "ocv_table"


def test_bad_basis_is_named() -> None:
    with pytest.raises(ValidationError) as e:
        get_model("battery", {"ocv_basis": "percent"})
    assert e.value.errors()[0]["loc"][0] == "ocv_basis"


def _job(params: dict[str, object]) -> dict[str, object]:
    return {"job": "ocv-warning", "model": {"name": "battery", "params": params},
            "dataset": {"simulate": "battery-soc",
                        "options": {"duration": 3000.0, "params": params}},
            "noise": [0.0003], "realisations": 1, "metrics": {"variables": ["SOC"]},
            "estimators": [{"estimator": "ekf", "label": "EKF",
                            "config": {"P0": [1e-4, 0.01, 1e-4, 1e-4, 1e4],
                                       "Q": [1e-10, 1e-12, 1e-10, 1e-10, 1e-2],
                                       "R": [1e-6]}}]}


def test_run_record_and_report_carry_the_warning(tmp_path: object) -> None:
    import json
    from pathlib import Path

    from estune.experiments.runner import run_job

    out = Path(str(tmp_path))
    # monotonic as given: no warning anywhere
    run_job(_job({"ocv_coeffs": [3.4, 0.2, 1.2, -0.6], "ocv_basis": "soc"}), out / "ok")
    doc = json.loads((out / "ok" / "results.json").read_text())
    assert "warnings" not in doc["runs"][0]
    assert "Warnings" not in (out / "ok" / "report.md").read_text()
    # the same coefficients read as powers of s fold back: the run still runs, and says so
    run_job(_job({"ocv_coeffs": [3.4, 0.2, 1.2, -0.6]}), out / "bad")
    run = json.loads((out / "bad" / "results.json").read_text())["runs"][0]
    assert run["status"] == "ok"
    assert len(run["warnings"]) == 1 and "not monotonic" in run["warnings"][0]
    report = (out / "bad" / "report.md").read_text()
    assert "**Warnings**" in report and run["warnings"][0] in report
