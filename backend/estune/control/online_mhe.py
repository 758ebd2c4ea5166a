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
        from estune.estimators.mhe_gn import _weights_in, compiled_step

        if config.solver != "gn":
            raise ValueError("solver: the online MHE uses the compiled 'gn' step")
        self.model, self.cfg = model, config
        self.w = Weights.resolve(model, config)
        self.step_fn, self.setup_s = compiled_step(model, config, self.w)
        self._win = _weights_in(model, self.w)
        self.x0 = np.asarray(x0, dtype=float)
        self.reset()

    def reset(self) -> None:
        N = self.cfg.N
        self.X = np.tile(self.x0[:, None], (1, N + 1))
        self.Pi = np.linalg.inv(self.w.P0)
        self.U: list[np.ndarray] = []
        self.Z: list[np.ndarray] = []
        self.x_hat = self.x0.copy()
        self.ok = True

    def update(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Add sample (u, z) — u is the input applied at this sample — and return x̂."""
        from estune.estimators.mhe_problem import window_rows

        N = self.cfg.N
        self.U.append(np.asarray(u, dtype=float).ravel())
        self.Z.append(np.asarray(z, dtype=float).ravel())
        keep = N + 2
        if len(self.U) > keep:  # the window row only needs the last N + 2 samples
            self.U, self.Z = self.U[-keep:], self.Z[-keep:]
        # fewer than N + 2 samples: the row marks the missing slots inactive, as in the batch
        row = window_rows(np.array(self.U), np.array(self.Z), N)[-1]
        out = self.step_fn(self.X, self.Pi, row, self.x0, self.w.P0, *self._win)
        self.X = np.asarray(out[0])
        self.Pi = np.asarray(out[1])
        self.x_hat = np.asarray(out[2]).ravel()
        self.ok = bool(np.asarray(out[3]).ravel()[0] > 0.5)
        return self.x_hat
