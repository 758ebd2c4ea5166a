import { describe, expect, it } from "vitest";
import { parseRunEvent, type JobRow } from "./useJobEvents";
import { replayJobEvents } from "./fixtures/replayJobEvents";

const job: JobRow = {
  id: "j", name: "tiny", kind: "estimation", status: "queued", error: null, cancel_requested: false, software_version: "test",
  created_at: "2026-01-01T00:00:00Z", started_at: null, finished_at: null, time_limit_s: 3600,
  progress: { pending: 2, running: 0, succeeded: 0, failed: 0, cancelled: 0, total: 2 },
};

describe("job events", () => {
  it("starts from the snapshot and follows status, progress, log and run events", () => {
    const s = replayJobEvents([
      { type: "snapshot", job, logs: [{ id: 1, ts: "2026-01-01T00:00:00", level: "info", message: "submitted: 2 runs" }] },
      { type: "status", status: "running" },
      { type: "log", level: "info", message: "started" },
      { type: "progress", progress: { pending: 1, succeeded: 1, total: 2 } },
      { type: "run", run_id: "r1", status: "succeeded", label: "EKF", seed: 0, noise: 0, metrics: {} },
      { type: "run", run_id: "r1", status: "succeeded", label: "EKF", seed: 0, noise: 0, metrics: { again: true } },
      { type: "status", status: "succeeded", progress: { succeeded: 2, total: 2 } },
    ]);
    expect(s.job?.status).toBe("succeeded");
    expect(s.job?.progress).toEqual({ succeeded: 2, total: 2 });
    expect(s.logs.map((l) => l.message)).toEqual(["submitted: 2 runs", "started"]);
    expect(s.logs[1].ts).toMatch(/^\d{4}-\d\d-\d\dT/); // stamped on arrival
    expect(s.runs).toHaveLength(1); // a repeated run event replaces the earlier one
    expect(s.runs[0].metrics).toEqual({ again: true });
  });

  it("ignores events before the snapshot and unknown event types", () => {
    const s = replayJobEvents([{ type: "status", status: "running" }, { type: "mystery" }]);
    expect(s.job).toBeUndefined();
  });

  it("keeps the error of an unknown job", () => {
    const s = replayJobEvents([{ type: "error", detail: "job: no job 'x'" }]);
    expect(s.error).toBe("job: no job 'x'");
  });

  it("a queued job whose runs are running reads as running (no 'running' status event comes)", () => {
    const queued = { ...job, status: "queued" };
    expect(replayJobEvents([{ type: "snapshot", job: queued, logs: [] }, { type: "progress", progress: { pending: 1, total: 1 } }]).job?.status).toBe("queued");
    expect(replayJobEvents([{ type: "snapshot", job: queued, logs: [] }, { type: "progress", progress: { running: 1, total: 1 } }]).job?.status).toBe("running");
    const chunk = { type: "trace", run_id: "r1", done: 1, total: 10, start: 0, stride: 1, t: [0], state_names: ["x"], x_hat: [[1]], x_true: null, flags: [0] };
    expect(replayJobEvents([{ type: "snapshot", job: queued, logs: [] }, chunk]).job?.status).toBe("running");
    // a final status is never overwritten by a late event
    expect(replayJobEvents([{ type: "snapshot", job: queued, logs: [] }, { type: "status", status: "cancelled" }, { type: "progress", progress: { running: 1 } }]).job?.status).toBe("cancelled");
  });
});

describe("run events", () => {
  const run = { type: "run", run_id: "r1", status: "succeeded", label: "EKF", seed: 3, noise: 0.01, metrics: { rmse: { SOC: 0.01 } }, error: null };
  it("keeps a finished run's fields and its downsampled trace", () => {
    const partial = { t: [0, 1], estimate: { SOC: [0.9, null] }, truth: { SOC: [0.91, 0.9] } };
    expect(parseRunEvent({ ...run, partial })).toEqual({ run_id: "r1", status: "succeeded", label: "EKF", seed: 3, noise: 0.01, metrics: { rmse: { SOC: 0.01 } }, error: null, partial });
  });

  it("drops an event without run id or status and a malformed trace", () => {
    expect(parseRunEvent({ ...run, run_id: 7 })).toBeNull();
    expect(parseRunEvent({ ...run, status: undefined })).toBeNull();
    expect(parseRunEvent({ ...run, partial: { t: [0, "1"], estimate: { SOC: [1, 2] }, truth: {} } })?.partial).toBeNull();
    expect(parseRunEvent({ ...run, partial: { t: [0, 1], estimate: { SOC: ["x", 2] }, truth: {} } })?.partial).toBeNull();
    expect(parseRunEvent({ ...run, metrics: "none", seed: "0" })).toMatchObject({ metrics: null, seed: null });
    expect(replayJobEvents([{ type: "snapshot", job, logs: [] }, { ...run, run_id: "" }]).runs).toEqual([]);
  });
});
