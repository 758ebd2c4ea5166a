"""One router per resource; ``app.create_app`` includes them under /api."""

from __future__ import annotations

from . import (
    comparisons,
    datasets,
    estimators,
    examples,
    jobs,
    live,
    models,
    recordings,
    runs,
    scenes,
    simulations,
    tuning,
    tunings,
)

ROUTERS = [models.router, estimators.router, datasets.router, runs.router, jobs.router,
           comparisons.router, tunings.router, recordings.router, live.router, examples.router,
           scenes.router, tuning.router, simulations.router]
UPLOAD_ROUTERS = {id(datasets.router)}
