"""One router per resource; ``app.create_app`` includes them under /api."""

from __future__ import annotations

from . import datasets, estimators, jobs, models, runs

ROUTERS = [models.router, estimators.router, datasets.router, runs.router, jobs.router]
UPLOAD_ROUTERS = {id(datasets.router)}
