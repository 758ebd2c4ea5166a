"""Job files, the runner, reports and figures (``estune run``)."""
