import { describe, expect, it } from "vitest";
import type { StoredRun } from "../api/views";
import { runsTableRows } from "./useJobDetail";

function stored(id: string, over: Partial<StoredRun> = {}): StoredRun {
  return {
    id, run_id: id, status: "succeeded", label: "EKF", seed: 1, noise: "0.01", error: null, metrics: { time_per_sample_s: 2e-5 }, model: "single_track", has_trace: true,
    record: {}, attempts: 1, config: null, created_at: "2026-01-01T00:00:00Z", dataset: "d", dataset_checksum: null, estimator: "ekf", finished_at: null, job_id: "j",
    software_version: null, started_at: null, ...over,
  };
}

describe("runs table rows", () => {
  const scene = new Set(["single_track"]);
  it("offers the recording of a succeeded run and the 3-D view of a scene model's trace", () => {
    const [r] = runsTableRows([stored("a")], scene);
    expect(r).toEqual({ id: "a", label: "EKF", seed: 1, noise: "0.01", status: "succeeded", error: null, timePerSample: 2e-5, recording: true, scene: true });
  });

  it("no recording for a failed run or a control trajectory, no 3-D without a trace or a scene", () => {
    const rows = runsTableRows([
      stored("f", { status: "failed", error: "diverged", metrics: null, has_trace: false }),
      stored("c", { record: { trajectory: "trajectories/c.parquet" } }),
      stored("b", { model: "battery" }),
    ], scene);
    expect(rows.map((r) => [r.id, r.recording, r.scene, r.timePerSample])).toEqual([
      ["f", false, false, null],
      ["c", false, true, 2e-5],
      ["b", true, false, 2e-5],
    ]);
  });

  it("reads a time per sample only when it is a number", () => {
    expect(runsTableRows([stored("s", { metrics: { time_per_sample_s: "fast" } })], scene)[0].timePerSample).toBeNull();
  });
});
