"""analysis.scoring.linearisation_error (issue 18 #2): ‖F(x) − F(x̂) − J(x̂)(x − x̂)‖/‖F(x) − F(x̂)‖
per state is second order in the error, and the job metric carries it."""

import numpy as np
from estune.analysis.scoring import linearisation_error
from estune.data.simulate import simulate
from estune.models import get_model


def test_second_order_in_the_error() -> None:
    ds = simulate("quarter-car-slip", seed=0, noise=0.0, duration=10.0, substeps=20)
    model = get_model("quarter_car", {}, Ts=0.01, substeps=20)
    X, U = np.asarray(ds.X), np.asarray(ds.U)
    direction = np.array([1.0, -2.0])
    small = linearisation_error(model, X, X + 1e-4 * direction, U, 200)
    large = linearisation_error(model, X, X + 1e-2 * direction, U, 200)
    for key in ("linearisation_error", "linearisation_error_tail"):
        assert set(small[key]) == {"v", "omega"}
        for var in ("v", "omega"):
            assert 0 <= small[key][var] < large[key][var]
            # the remainder is O(δ²) against O(δ): 100× the error, ≈ 100× the ratio
            assert 20 < large[key][var] / small[key][var] < 500, (key, var)
