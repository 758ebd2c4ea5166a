"""One router per resource; ``app.create_app`` includes them under /api."""

from __future__ import annotations

from . import datasets, estimators, models, runs

#: (router, request-body limit override or None)
ROUTERS = [models.router, estimators.router, datasets.router, runs.router]
UPLOAD_ROUTERS = {id(datasets.router)}
