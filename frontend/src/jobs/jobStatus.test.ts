import { describe, expect, it } from "vitest";
import type { StoredRun } from "../api/views";
import { FINAL_STATUSES, defaultReportMetric, finishedRunsPlot, jobCounts, mergeRuns, progressText, withLiveRow } from "./jobStatus";

const progress = (p: Partial<Record<"pending" | "running" | "succeeded" | "failed" | "cancelled", number>>) => {
  const full = { pending: 0, running: 0, succeeded: 0, failed: 0, cancelled: 0, ...p };
  return { ...full, total: Object.values(full).reduce((a, b) => a + b, 0) };
};

function stored(run_id: string, status: StoredRun["status"]): StoredRun {
  return {
    id: `j:${run_id}`, run_id, status, label: "EKF", seed: 0, noise: "0.01", error: null, metrics: null, model: "battery", has_trace: true, record: null,
    attempts: 1, config: null, created_at: "2026-01-01T00:00:00Z", dataset: "d", dataset_checksum: null, estimator: "ekf", finished_at: null, job_id: "j",
    software_version: null, started_at: null,
  } as StoredRun;
}

describe("job status from the live events", () => {
  it("the followed job's list row shows the live counts and status", () => {
    const rows = [
      { id: "a", status: "running" as const, progress: progress({ pending: 30 }), error: null },
      { id: "b", status: "succeeded" as const, progress: progress({ succeeded: 2 }), error: null },
    ];
    const live = { id: "a", status: "running" as const, progress: progress({ succeeded: 8, running: 2, pending: 20 }), error: null };
    const out = withLiveRow(rows, live);
    expect(jobCounts(out[0].progress)).toEqual({ done: 8, all: 30 });
    expect(out[1]).toBe(rows[1]);
    expect(jobCounts(rows[0].progress)).toEqual({ done: 0, all: 30 }); // the stale row is not changed in place
  });

  it("a finished run's live event wins over the store's 'running' row", () => {
    const rows = mergeRuns([stored("r1", "running"), stored("r2", "running"), stored("r3", "pending")], [{ run_id: "r1", status: "succeeded", label: "EKF", seed: 0, noise: 0.01, metrics: { time_per_sample_s: 1e-5 } }], "running");
    expect(rows.map((r) => r.status)).toEqual(["succeeded", "running", "pending"]);
    expect(rows[0].metrics).toEqual({ time_per_sample_s: 1e-5 });
    expect(rows.filter((r) => FINAL_STATUSES.includes(r.status))).toHaveLength(1);
    // a final store row is never overwritten by an event
    expect(mergeRuns([stored("r1", "failed")], [{ run_id: "r1", status: "succeeded", label: "", seed: 0, noise: 0 }], "running")[0].status).toBe("failed");
  });

  it("a queued job reads queued, in its progress text and its pending runs", () => {
    expect(progressText({ status: "queued" as const, progress: progress({ pending: 30 }) })).toBe("Queued: waiting for a worker (30 runs)");
    expect(progressText({ status: "running" as const, progress: progress({ pending: 20, succeeded: 8, failed: 2 }) })).toBe("Progress: 10 of 30 runs finished, 2 failed");
    expect(mergeRuns([stored("r1", "pending")], [], "queued")[0].status).toBe("queued");
  });
});

describe("report metric", () => {
  it("opens on the metric with published values", () => {
    const rows = [
      { metric: "armse", published: null },
      { metric: "armse_thesis", published: 1.2e-3 },
      { metric: "rmse_thesis", published: 2e-3, source: "Table 9.2" },
      { metric: "rmse_thesis", published: 3e-3 },
    ];
    expect(defaultReportMetric(rows)).toBe("rmse_thesis");
    expect(defaultReportMetric([{ metric: "rmse", published: null }, { metric: "armse", published: null }])).toBe("armse");
    expect(defaultReportMetric([])).toBe("");
  });
});

describe("finished-runs plot", () => {
  it("draws one line per tuning (mean of its runs) and the truth last, on top", () => {
    const tr = (y: number[]) => ({ t: [0, 1, 2], estimate: { SOC: y }, truth: { SOC: [1, 1, 1] } });
    const runs = [
      { label: "EKF", partial: tr([1, 2, 3]) },
      { label: "EKF", partial: tr([3, 4, 5]) },
      { label: "MHE", partial: tr([0, 0, 0]) },
      { label: "UKF", partial: { t: [0, 1], estimate: { SOC: [0, 0] }, truth: {} } }, // another grid: left out
    ];
    const p = finishedRunsPlot(runs, "SOC", ["#a", "#b"])!;
    expect(p.series.map((s) => s.label)).toEqual(["EKF (mean of 2 runs)", "MHE", "truth"]);
    expect(p.data[1]).toEqual([2, 3, 4]);
    expect(p.data[3]).toEqual([1, 1, 1]);
    expect(p.runs).toBe(3);
    expect(finishedRunsPlot(runs, "V", ["#a"])).toBeNull();
  });
});
