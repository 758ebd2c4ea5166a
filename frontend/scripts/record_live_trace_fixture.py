"""Record the live-trace fixture of the dashboard's tests (frontend/src/jobs/fixtures/): a real
IPOPT MHE run on a short simulated battery record, with estune.estimators.live's TraceChunker
as the sink, wrapped as the job WebSocket's "trace" events (the contract of the live events).

Run: ``.venv/bin/python frontend/scripts/record_live_trace_fixture.py``.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "src" / "jobs" / "fixtures" / "mhe-trace-events.json"


def main() -> None:
    from estune import estimators
    from estune.data.simulate import simulate
    from estune.estimators import live
    from estune.models import get_model

    ds = simulate("battery-soc", seed=0, noise=0.0003, duration=600.0, Ts=10.0)
    model = get_model("battery", Ts=float(ds.t[1] - ds.t[0]))
    cfg = estimators.parse_config({"estimator": "mhe", "N": 5, "solver": "ipopt"})
    truth = {n: ds.X[:, j] for j, n in enumerate(ds.state_names)} if ds.X is not None else None
    chunks: list[dict] = []
    ticks = itertools.count()
    # a clock that advances one unit per call: a chunk every 8 solved samples
    sink = live.TraceChunker(chunks.append, t=ds.t, truth=truth, max_points=30,
                             min_interval_s=8, clock=lambda: float(next(ticks)))
    with live.using(sink):
        estimators.run(model, ds, cfg)
    run_id = "r-mhe-fixture"
    events = [{"type": "trace", "job_id": "j-fixture", "run_id": run_id,
               "label": "MHE N=5 (fixture)", **{k: v for k, v in c.items() if k != "kind"}}
              for c in chunks if c.get("kind") == "trace"]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"source": __doc__.strip().splitlines()[0], "samples": len(ds.t),
                               "events": events}, indent=1) + "\n")
    print(f"wrote {len(events)} events to {OUT}")


if __name__ == "__main__":
    main()
