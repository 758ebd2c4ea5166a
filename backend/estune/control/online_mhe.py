"""The moving-horizon estimator run online, one sample at a time, inside a closed loop.

``estimators.mhe`` runs a whole record in one compiled call; a controller that uses the
estimate needs it sample by sample. This wraps the same compiled Gauss–Newton step
(``estimators.mhe_gn.compiled_step``, solver ``gn``) and feeds it the window row of the
newest sample, so the online estimate equals the batch estimator's on the same data.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class OnlineMHE:
    """``update(u_prev, z) -> x̂`` once per sample (u_prev: the input applied since the last
    sample; at the first sample pass the input that will be applied, it is not used)."""

    def __init__(self, model: Any, config: Any, x0: np.ndarray) -> None:
        from estune.estimators.mhe import Weights
        from estune.estimators.mhe_gn import compiled_step

        if config.solver != "gn":
            raise ValueError("solver: the online MHE uses the compiled 'gn' step")
        self.model, self.cfg = model, config
        self.w = Weights.resolve(model, config)
        self.step_fn, self.setup_s = compiled_step(model, config, self.w)
        self.x0 = np.asarray(x0, dtype=float)
        self.reset()

    def reset(self) -> None:
        from estune.estimators.mhe_gn import initial_carry

        # the step's carried inputs (window, arrival covariance, ...): mhe_gn.build_step
        self.carry = initial_carry(self.model, self.cfg, self.w, self.x0)
        self.U: list[np.ndarray] = []
        self.Z: list[np.ndarray] = []
        self.x_hat = self.x0.copy()
        self.ok = True

    def update(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Add sample (u, z) — u is the input applied at this sample — and return x̂."""
        from estune.estimators.mhe_gn import next_carry, step_inputs
        from estune.estimators.mhe_problem import window_rows

        N = self.cfg.N
        self.U.append(np.asarray(u, dtype=float).ravel())
        self.Z.append(np.asarray(z, dtype=float).ravel())
        keep = N + 2
        if len(self.U) > keep:  # the window row only needs the last N + 2 samples
            self.U, self.Z = self.U[-keep:], self.Z[-keep:]
        # fewer than N + 2 samples: the row marks the missing slots inactive, as in the batch
        row = window_rows(np.array(self.U), np.array(self.Z), N)[-1]
        out = self.step_fn(*step_inputs(self.model, self.cfg, self.w, self.x0, self.carry,
                                        row))
        self.carry = next_carry(out)
        self.x_hat = np.asarray(out[2]).ravel()
        self.ok = bool(np.asarray(out[3]).ravel()[0] > 0.5)
        return self.x_hat
