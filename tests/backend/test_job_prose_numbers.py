"""No hand-typed result numbers in job-file prose (issue 18 #4).

Every number a report's prose states about the results comes from a placeholder filled by
``estune.experiments.prose``; the only numbers typed into a job file's prose are settings and
inputs (a noise level, a weight, a simulator parameter), each listed below with its reason.
References to the thesis (Table 7.1, §8.4.1, eq. 8-11, Fig. 8.4) are not numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from estune import yamlio
from estune.experiments.prose import typed_numbers

JOBS = Path(__file__).resolve().parents[2] / "jobs"

#: "Table 7.1", "Tables 7.2 and 7.3", "§8.4.1", "eqs. 8-5..7", "Fig. 8.4", "Chapter 9.4"
REFERENCE = re.compile(
    r"(Tables?|§|Figs?\.|Figures?|[Ee]qs?\.|Sections?|Chapter)\s*\d+(\.\d+)*"
    r"(\s*(–|-|,|and|…|\.\.)\s*\d+(\.\d+)*)*")

#: prose fields a report prints
FIELDS = ("title", "description", "options.differences", "options.discussion", "options.notes")

SETTING = "a setting of the job (weight, covariance, tolerance)"
NOISE = "a noise level the job sets"
INPUT = "a simulator input or model parameter (the truth the job simulates)"

#: job file -> {typed number: why it is not a result}
ALLOWED: dict[str, dict[str, str]] = {
    "battery-nnmhe.yaml": {"0.1": "training prior perturbation (options.train)"},
    "battery-nnmhe-rw.yaml": {
        "0.1": "training prior perturbation (options.train)",
        "0.05": "a perturbation setting that was tried", "0.2": "a perturbation setting tried",
        "0.3": "a perturbation setting tried"},
    "battery-soc-sim.yaml": {"2.1002": "C_n of the OCV fit [Ah], a model parameter",
                             "1e4": "ρ_SOC of the strong-prior row, " + SETTING},
    "battery-soc-sim-armse.yaml": {"0.5": "lower current of the random walk, " + INPUT,
                                   "1.1": "voltage noise [mV] the simulator draws, " + NOISE,
                                   "1e4": "ρ_SOC of the strong-prior row, " + SETTING},
    "battery-soc-sim-thesis-truth.yaml": {
        "0.8": "√(2/π): mean |e| / RMS of a Gaussian error, a constant",
        "1e-8": "ρ on the parameters of the thesis MHSE, " + SETTING},
    "battery-window-sweep.yaml": {"1e-8": "ρ, " + SETTING, "1e4": "ρ_SOC, " + SETTING,
                                  "1.1": "voltage noise [mV], " + NOISE},
    "ev-friction-sim.yaml": {"0.1": "MHSE weight on v (thesis eq. 8-11), " + SETTING,
                             "0.01": NOISE},
    "hmpc-ev-friction-estimation.yaml": {"1.0": "friction before the drop, " + INPUT,
                                         "0.3": "friction after the drop, " + INPUT},
    "landing-gear-id.yaml": {"10.2": "gear mass [t], " + INPUT,
                             "1e-10": "CVODES tolerances, " + SETTING,
                             "0.1": "noise level [%], " + NOISE,
                             "1e3": "RLS P0 (thesis), " + SETTING, "1e9": "RLS P0, " + SETTING},
    "quarter-car-slip-abs-noise.yaml": {"0.01": "noise std [rad/s] in the title, " + NOISE},
    **{f"tune-battery{s}.yaml": {
        "0.055": "true R_s start, " + INPUT, "0.060": "true R_s end, " + INPUT,
        "0.045": "true R_p start, " + INPUT, "0.040": "true R_p end, " + INPUT,
        "1.1": "voltage noise [mV], " + NOISE, "0.9": "x0 SOC, " + SETTING,
        "0.05": "x0 U_1/U_2, " + SETTING} for s in ("", "-mhe", "-ukf")},
    **{f"tune-ev-friction{s}.yaml": {
        "0.002": "sample time [s], " + SETTING, "1.0": "true μp before the ramp, " + INPUT,
        "0.5": "true μp after the ramp, " + INPUT} for s in ("", "-mhe", "-ukf")},
}


def _field(doc: dict, path: str) -> str:
    node = doc
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return ""
        node = node[part]
    return node if isinstance(node, str) else ""


def _numbers(path: Path) -> list[str]:
    doc = yamlio.load(path.read_text(), path.name) or {}
    return [n for f in FIELDS for n in typed_numbers(REFERENCE.sub(" ", _field(doc, f)))]


JOB_FILES = sorted(JOBS.glob("*.yaml"))


def test_references_are_not_numbers() -> None:
    text = "Table 7.1 and Tables 7.2 and 7.3, §8.4.1, eqs. 8-5..7, Fig. 8.4: 1.10 vs 0.85"
    assert typed_numbers(REFERENCE.sub(" ", text)) == ["1.10", "0.85"]


@pytest.mark.parametrize("path", JOB_FILES, ids=lambda p: p.name)
def test_no_hand_typed_results(path: Path) -> None:
    allowed = ALLOWED.get(path.name, {})
    typed = sorted({n for n in _numbers(path) if n not in allowed})
    assert not typed, (f"{path.name}: numbers typed into prose {typed}: fill results from a "
                       "placeholder ({{label=...; metric=... | mean}}, {{spec=...}}), or, for a "
                       "setting or input, add it to ALLOWED with the reason")


def test_allow_list_is_used() -> None:
    stale = {name: sorted(set(nums) - set(_numbers(JOBS / name)))
             for name, nums in ALLOWED.items() if (JOBS / name).is_file()}
    stale = {k: v for k, v in stale.items() if v}
    missing = [name for name in ALLOWED if not (JOBS / name).is_file()]
    assert not stale and not missing, f"allow-list entries no job uses: {stale or missing}"
