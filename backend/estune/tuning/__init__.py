"""Automatic tuning of estimator configs (covariances, MHE window and arrival weights) with
Optuna: a search space generated from the estimator's config schema (:mod:`.space`),
objectives with or without truth (:mod:`.objectives`) and resumable studies on RDB storage
(:mod:`.study`). Optuna is imported only when a study runs."""

from .objectives import Evaluation, ObjectiveSpec, Problem, evaluate
from .space import Override, Param, SearchSpace, build_space
from .study import StudyResult, TuneConfig, delete_study, run_study, storage_url

__all__ = ["Evaluation", "ObjectiveSpec", "Override", "Param", "Problem", "SearchSpace",
           "StudyResult", "TuneConfig", "build_space", "delete_study", "evaluate", "run_study",
           "storage_url"]
