// Live state of one job from the WebSocket /api/jobs/{id}/events: a snapshot first (status,
// progress, the log so far, the traces of running runs), then status, progress, log,
// finished-run, live "trace" and "run_progress" events. If the socket cannot be opened the
// hook polls the REST endpoints instead (no live traces then).
import { useEffect, useReducer } from "react";
import { api, wsUrl } from "../api/client";
import type { JobProgress, JobRow as ApiJobRow, LogLine as ApiLogLine } from "../api/views";
import { mergeChunk, mergeProgress, parseChunk, type LiveTrace, type TraceChunk } from "./liveTrace";

/** A job as GET /api/jobs/{id} answers it (the generated type; the snapshot sends the same row). */
export type JobRow = ApiJobRow;

/** A log line; live "log" events carry no id (their time stamp is set on arrival). */
export type LogLine = Omit<ApiLogLine, "id"> & { id?: number };

export interface PartialTrace {
  t: number[];
  estimate: Record<string, (number | null)[]>;
  truth: Record<string, (number | null)[]>;
}

export interface RunEvent {
  run_id: string;
  status: string;
  label: string;
  seed: number | null;
  noise: number | null;
  metrics?: Record<string, unknown> | null;
  error?: string | null;
  partial?: PartialTrace | null;
}

export interface JobLive {
  job?: JobRow;
  logs: LogLine[];
  runs: RunEvent[];
  /** live traces by run id (running runs; marked finished when their run event arrives) */
  traces: Record<string, LiveTrace>;
  connected: boolean;
  error?: string;
}

const EMPTY: JobLive = { logs: [], runs: [], traces: {}, connected: false };

type Action =
  | { type: "reset" }
  | { type: "connected"; value: boolean }
  | { type: "snapshot"; job: JobRow; logs: LogLine[]; traces?: TraceChunk[] }
  | { type: "trace"; chunk: TraceChunk }
  | { type: "run_progress"; run_id: string; done: number; total: number }
  | { type: "status"; status: JobRow["status"]; error?: string | null; progress?: JobProgress }
  | { type: "progress"; progress: JobProgress }
  | { type: "log"; line: LogLine }
  | { type: "run"; run: RunEvent }
  | { type: "error"; detail: string };

export const FINAL = ["succeeded", "failed", "cancelled"];

/**
 * The manager announces "queued" and the final status but no "running": a job whose runs are
 * running (progress counts, live samples) reads as running.
 */
function startedIf(job: JobRow, running: boolean): JobRow {
  return running && job.status === "queued" ? { ...job, status: "running" } : job;
}

/** Apply one event to the live state (pure; unit-tested). */
export function reduceJob(s: JobLive, a: Action): JobLive {
  switch (a.type) {
    case "reset":
      return EMPTY;
    case "connected":
      return { ...s, connected: a.value };
    case "snapshot": {
      // a reconnect's snapshot repeats what we hold: merging leaves it unchanged
      const traces = { ...s.traces };
      for (const c of a.traces ?? []) traces[c.run_id] = mergeChunk(traces[c.run_id], c);
      return { ...s, job: a.job, logs: a.logs, traces, error: undefined };
    }
    case "trace": {
      const prev = s.traces[a.chunk.run_id];
      if (prev?.finished) return s; // a late chunk of a finished run
      return { ...s, job: s.job && startedIf(s.job, true), traces: { ...s.traces, [a.chunk.run_id]: mergeChunk(prev, a.chunk) } };
    }
    case "run_progress": {
      const prev = s.traces[a.run_id];
      if (prev?.finished) return s;
      return { ...s, traces: { ...s.traces, [a.run_id]: mergeProgress(prev, a.run_id, a.done, a.total) } };
    }
    case "status":
      return s.job
        ? { ...s, job: { ...s.job, status: a.status, error: a.error ?? s.job.error, progress: a.progress ?? s.job.progress } }
        : s;
    case "progress":
      return s.job ? { ...s, job: { ...startedIf(s.job, (a.progress.running ?? 0) > 0), progress: a.progress } } : s;
    case "log":
      return { ...s, logs: [...s.logs, a.line].slice(-2000) };
    case "run": {
      const tr = s.traces[a.run.run_id];
      const traces = tr ? { ...s.traces, [a.run.run_id]: { ...tr, finished: true } } : s.traces;
      return { ...s, runs: [...s.runs.filter((r) => r.run_id !== a.run.run_id), a.run], traces };
    }
    case "error":
      return { ...s, error: a.detail };
  }
}

const isObject = (v: unknown): v is Record<string, unknown> => typeof v === "object" && v !== null && !Array.isArray(v);
const isSeries = (v: unknown): v is (number | null)[] => Array.isArray(v) && v.every((x) => x === null || typeof x === "number");
const isNumbers = (v: unknown): v is number[] => Array.isArray(v) && v.every((x) => typeof x === "number");

function seriesByName(v: unknown): Record<string, (number | null)[]> | null {
  if (!isObject(v)) return null;
  const out: Record<string, (number | null)[]> = {};
  for (const [k, y] of Object.entries(v)) {
    if (!isSeries(y)) return null;
    out[k] = y;
  }
  return out;
}

function parsePartial(v: unknown): PartialTrace | null {
  if (!isObject(v) || !isNumbers(v.t)) return null;
  const estimate = seriesByName(v.estimate);
  const truth = seriesByName(v.truth ?? {});
  return estimate && truth ? { t: v.t, estimate, truth } : null;
}

/** A "run" event (a run finished) read field by field; null without a run id and status. */
export function parseRunEvent(msg: Record<string, unknown>): RunEvent | null {
  const { run_id, status, label, seed, noise, metrics, error, partial } = msg;
  if (typeof run_id !== "string" || !run_id || typeof status !== "string") return null;
  return {
    run_id,
    status,
    label: typeof label === "string" ? label : "",
    seed: typeof seed === "number" ? seed : null,
    noise: typeof noise === "number" ? noise : null,
    metrics: isObject(metrics) ? metrics : null,
    error: typeof error === "string" ? error : null,
    // a malformed trace only costs the plot its line
    partial: parsePartial(partial),
  };
}

/** Parse one WebSocket message into an action (unknown types are ignored). */
export function eventToAction(msg: Record<string, unknown>): Action | null {
  switch (msg.type) {
    case "snapshot": {
      // traces: {run_id: merged trace event}; malformed entries are dropped
      const raw = msg.traces && typeof msg.traces === "object" ? Object.entries(msg.traces as Record<string, unknown>) : [];
      const traces = raw
        .map(([id, c]) => (c && typeof c === "object" ? parseChunk({ run_id: id, ...(c as Record<string, unknown>) }) : null))
        .filter((c): c is TraceChunk => c !== null);
      return { type: "snapshot", job: msg.job as JobRow, logs: (msg.logs as LogLine[]) ?? [], traces };
    }
    case "trace": {
      const chunk = parseChunk(msg);
      return chunk ? { type: "trace", chunk } : null;
    }
    case "run_progress": {
      const { run_id, done, total } = msg;
      if (typeof run_id !== "string" || typeof done !== "number" || typeof total !== "number") return null;
      return { type: "run_progress", run_id, done, total };
    }
    case "status":
      return { type: "status", status: String(msg.status) as JobRow["status"], error: (msg.error as string | null) ?? null, progress: msg.progress as JobProgress | undefined };
    case "progress":
      return { type: "progress", progress: msg.progress as JobProgress };
    case "log":
      // live log events carry no time stamp: stamp them on arrival
      return { type: "log", line: { ts: String(msg.ts ?? new Date().toISOString()), level: String(msg.level ?? "info"), message: String(msg.message ?? "") } };
    case "run": {
      const run = parseRunEvent(msg);
      return run ? { type: "run", run } : null;
    }
    case "error":
      return { type: "error", detail: String(msg.detail ?? "error") };
    default:
      return null;
  }
}

export function useJobEvents(jobId: string | null): JobLive {
  const [state, dispatch] = useReducer(reduceJob, EMPTY);
  useEffect(() => {
    dispatch({ type: "reset" });
    if (!jobId) return;
    let closed = false;
    let timer: ReturnType<typeof setTimeout> | null = null;
    let lastLog = 0;

    // fallback: poll the REST endpoints until the job is final
    const poll = async () => {
      if (closed) return;
      try {
        const job = (await api.get("/api/jobs/{job_id}", { path: { job_id: jobId } }));
        const logs = (await api.get("/api/jobs/{job_id}/logs", { path: { job_id: jobId }, query: { after: lastLog } }));
        if (closed) return;
        if (lastLog === 0) dispatch({ type: "snapshot", job, logs });
        else {
          dispatch({ type: "status", status: job.status, error: job.error, progress: job.progress });
          logs.forEach((line) => dispatch({ type: "log", line }));
        }
        lastLog = logs.length ? Number(logs[logs.length - 1].id ?? lastLog) : lastLog;
        if (!FINAL.includes(job.status)) timer = setTimeout(poll, 2000);
      } catch (e) {
        if (!closed) dispatch({ type: "error", detail: String(e) });
      }
    };

    let ws: WebSocket | null = null;
    try {
      ws = new WebSocket(wsUrl(`/api/jobs/${encodeURIComponent(jobId)}/events`));
    } catch {
      void poll();
    }
    if (ws) {
      let opened = false;
      ws.onopen = () => {
        opened = true;
        dispatch({ type: "connected", value: true });
      };
      ws.onmessage = (ev) => {
        try {
          const a = eventToAction(JSON.parse(String(ev.data)) as Record<string, unknown>);
          if (a) dispatch(a);
        } catch {
          /* a malformed event is dropped, the stream goes on */
        }
      };
      ws.onerror = () => {
        if (!opened && !closed) void poll();
      };
      ws.onclose = () => {
        if (!closed) dispatch({ type: "connected", value: false });
      };
    }
    return () => {
      closed = true;
      if (timer) clearTimeout(timer);
      if (ws && ws.readyState <= WebSocket.OPEN) ws.close();
    };
  }, [jobId]);
  return state;
}
