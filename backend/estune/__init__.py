"""estune: tune state estimators and controllers on vehicle and battery data.

The estimation core (models, estimators, analysis, data, experiments) is a plain library:
it never imports FastAPI, SQLAlchemy or Dask.
"""

__version__ = "0.1.0"
