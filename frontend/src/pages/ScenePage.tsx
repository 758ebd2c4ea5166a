// 3-D view: a vehicle run (a dataset's truth or a stored run) in a viser scene. The server starts
// one scene server per view on 127.0.0.1 (POST /api/scenes); its self-contained page is embedded
// in an iframe and the scene is stopped when the view closes (DELETE /api/scenes/{id}).
import { useEffect, useRef, useState } from "react";
import { api, getToken } from "../api/client";
import type { DatasetRow, StoredRun } from "../api/views";
import { Empty, ErrorBox, Loading } from "../components/status";
import { useSceneModels } from "../models/sceneModels";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

/** The datasets whose generating model has a 3-D scene (`models`: sceneModels.ts), by name. */
export function sceneDatasets(rows: DatasetRow[], models: Set<string>): DatasetRow[] {
  return rows
    .filter((r) => !r.error && models.has(String(r.provenance?.model ?? "")))
    .sort((a, b) => a.name.localeCompare(b.name));
}

/** Stored runs with a trace of a model that has a 3-D scene, newest first as the API lists them. */
export function sceneRuns<R extends Pick<StoredRun, "status" | "has_trace" | "model">>(rows: R[], models: Set<string>): R[] {
  return rows.filter((r) => r.status === "succeeded" && r.has_trace && models.has(r.model));
}

interface Scene {
  id: string;
  url: string;
  port: number;
  title: string;
}

function stopScene(id: string, onLeave = false): void {
  if (onLeave) {
    // the page is going away: a keepalive request outlives it
    const headers: Record<string, string> = {};
    const token = getToken();
    if (token) headers.Authorization = `Bearer ${token}`;
    void fetch(`/api/scenes/${id}`, { method: "DELETE", keepalive: true, headers }).catch(() => undefined);
    return;
  }
  void api.del("/api/scenes/{scene_id}", { path: { scene_id: id } }).catch(() => undefined);
}

export default function ScenePage() {
  const list = useAsync((signal) => api.get("/api/datasets", { signal }), []);
  const sceneModels = useSceneModels();
  const choices = sceneDatasets(list.data ?? [], sceneModels);
  const runs = useAsync((signal) => api.get("/api/runs", { query: { limit: 500, status: "succeeded" }, signal }), []);
  const runChoices = sceneRuns(runs.data ?? [], sceneModels);
  // #/scene?run=<id> or ?dataset=<name> (links from other pages) pre-select the source
  const [q] = useQueryState("scene");
  const [source, setSource] = useState<"dataset" | "run">(q.get("run") ? "run" : "dataset");
  const [dataset, setDataset] = useState(q.get("dataset") ?? "");
  const [runId, setRunId] = useState(q.get("run") ?? "");
  const [scene, setScene] = useState<Scene | null>(null);
  const [starting, setStarting] = useState(false);
  const [error, setError] = useState<unknown>(null);
  const current = useRef<string | null>(null);

  const picked = dataset || choices[0]?.name || "";

  // stop the scene when the view closes or the tab goes away
  useEffect(() => {
    const leave = () => {
      if (current.current) stopScene(current.current, true);
      current.current = null;
    };
    window.addEventListener("pagehide", leave);
    return () => {
      window.removeEventListener("pagehide", leave);
      if (current.current) stopScene(current.current);
      current.current = null;
    };
  }, []);

  async function start() {
    setError(null);
    setStarting(true);
    if (current.current) stopScene(current.current);
    current.current = null;
    setScene(null);
    try {
      const body = source === "dataset" ? { dataset: picked } : { run_id: runId.trim() };
      const s = (await api.post("/api/scenes", { body })) as Scene;
      current.current = s.id;
      setScene(s);
    } catch (e) {
      setError(e);
    } finally {
      setStarting(false);
    }
  }

  function stop() {
    if (current.current) stopScene(current.current);
    current.current = null;
    setScene(null);
  }

  const ready = source === "dataset" ? Boolean(picked) : Boolean(runId.trim());
  return (
    <section className="panel scene" aria-label="3-D view">
      <div className="toolbar">
        <h1>3-D view</h1>
        <form
          className="toolbar"
          onSubmit={(e) => {
            e.preventDefault();
            if (ready && !starting) void start();
          }}
        >
          <label>
            show{" "}
            <select aria-label="What to show" value={source} onChange={(e) => setSource(e.target.value as "dataset" | "run")}>
              <option value="dataset">a dataset</option>
              <option value="run">a stored run</option>
            </select>
          </label>
          {source === "dataset" ? (
            <label>
              dataset{" "}
              <select value={picked} onChange={(e) => setDataset(e.target.value)} disabled={!choices.length} data-testid="scene-dataset">
                {choices.map((d) => (
                  <option key={d.name} value={d.name}>
                    {d.name} ({String(d.provenance?.model)})
                  </option>
                ))}
              </select>
            </label>
          ) : (
            <>
              <label>
                run{" "}
                <select value={runChoices.some((r) => r.id === runId) ? runId : ""} onChange={(e) => setRunId(e.target.value)} data-testid="scene-run">
                  <option value="">{runs.loading ? "loading runs…" : runChoices.length ? "choose a run…" : "no vehicle runs stored yet"}</option>
                  {runChoices.map((r) => (
                    <option key={r.id} value={r.id}>
                      {r.label || r.estimator} · {r.model} · {r.dataset}{r.seed !== null ? ` · seed ${r.seed}` : ""}
                    </option>
                  ))}
                </select>
              </label>
              <label>
                or run id{" "}
                <input type="text" value={runId} onChange={(e) => setRunId(e.target.value)} placeholder="from the Jobs page" />
              </label>
            </>
          )}
          <button type="submit" disabled={!ready || starting} data-testid="scene-start">
            {scene ? "Restart scene" : "Start scene"}
          </button>
          {scene ? (
            <button type="button" className="secondary" onClick={stop}>
              Stop
            </button>
          ) : null}
        </form>
      </div>
      {list.loading ? <Loading what="the datasets" /> : null}
      {list.error ? <ErrorBox error={list.error} retry={list.reload} /> : null}
      {error ? <ErrorBox error={error} /> : null}
      {starting ? <Loading what="the 3-D scene" /> : null}
      {scene ? (
        <>
          <p className="hint">
            {scene.title}: body, wheels coloured by longitudinal slip (green 0, red ≥ 0.2), the path in blue. Drag
            the time [s] slider in the scene's panel to move the vehicle, or press Play there to run through it. The scene stops when you leave this page.
          </p>
          <iframe
            className="scene-frame"
            title={`3-D scene: ${scene.title}`}
            src={scene.url}
            data-testid="scene-frame"
            style={{ width: "100%", height: "75vh", border: "1px solid #ccc" }}
          />
        </>
      ) : !starting && !error && !list.loading ? (
        <Empty title="No scene running">
          {choices.length
            ? "Pick a vehicle dataset (EV straight line or single-track) or enter a stored run's id, then start the scene."
            : "No vehicle dataset is available; generate the bundled data (make datasets) or enter a stored run's id."}
        </Empty>
      ) : null}
    </section>
  );
}
