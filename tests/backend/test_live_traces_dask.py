"""Live traces when the runs execute on a Dask cluster (ESTUNE_TEST_DASK_ADDRESS, started by
.ci/run): the workers are other processes that share the data directory with the API, the
same scenario as test_live_traces.py on the local pool."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from test_live_traces import live_job_scenario

ADDRESS = os.environ.get("ESTUNE_TEST_DASK_ADDRESS")
pytestmark = [pytest.mark.dask,
              pytest.mark.skipif(not ADDRESS, reason="ESTUNE_TEST_DASK_ADDRESS not set "
                                 "(.ci/run starts a Dask scheduler and two workers)")]


@pytest.mark.timeout(400)
def test_live_traces_of_a_slow_mhe_run_on_dask(tmp_path: Path) -> None:
    live_job_scenario(tmp_path, dask_address=ADDRESS)
