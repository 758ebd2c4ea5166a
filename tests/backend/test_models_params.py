"""Model parameters: JSON round trip (datasets store them in meta["model_params"]) and clear
errors for bad values."""

from __future__ import annotations

import json

import numpy as np
import pytest
from estune.models import get_model
from pydantic import ValidationError

NAMES = ["battery", "quarter_car", "ev_longitudinal"]


@pytest.mark.parametrize("name", NAMES)
def test_params_round_trip_through_json(name: str) -> None:
    m = get_model(name)
    dumped = json.loads(json.dumps(m.p.model_dump(mode="json")))
    m2 = get_model(name, dumped)
    assert m2.p == m.p
    x = m.x_nominal
    u = np.ones(m.nu)
    np.testing.assert_array_equal(np.array(m.F(x, u)), np.array(m2.F(x, u)))


def test_current_quarter_car_round_trips() -> None:
    m = get_model("quarter_car", {"input": "current", "tyre": "magic_formula"})
    m2 = get_model("quarter_car", m.p.model_dump(mode="json"))
    assert type(m2) is type(m) and m2.input_names() == ["i"]


@pytest.mark.parametrize("name,bad,field", [
    ("battery", {"eta": 1.5}, "eta"),
    ("quarter_car", {"tyre": "slick"}, "tyre"),
    ("quarter_car", {"burckhardt": {"theta4": 1.0}}, "theta4"),
    ("ev_longitudinal", {"m": 0.0}, "m"),
    ("ev_longitudinal", {"shape": {"C2": "x"}}, "C2"),
    ("ev_longitudinal", {"drag": 0.5}, "drag"),
])
def test_bad_params_name_the_field(name: str, bad: dict, field: str) -> None:
    with pytest.raises(ValidationError, match=field):
        get_model(name, bad)


def test_nested_params_merge_with_defaults() -> None:
    m = get_model("ev_longitudinal", {"shape": {"C2": 2.0}, "slip_guard": {"v_min": 0.5}})
    assert (m.p.shape.C2, m.p.shape.C3) == (2.0, 6.0)
    assert m.p.slip_guard.v_min == 0.5
