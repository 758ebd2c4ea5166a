import { describe, expect, it } from "vitest";
import type { DatasetRow, StoredRun } from "../api/views";
import { sceneModelNames } from "../models/sceneModels";
import { sceneDatasets } from "./ScenePage";

// as GET /api/models declares them: the vehicles (and a model file's) have a scene
const MODELS = sceneModelNames([
  { name: "battery", scene: null },
  { name: "single_track", scene: { speed: "vx", wheels: ["omega1", "omega2"] } },
  { name: "ev_longitudinal", scene: { speed: "v", wheels: ["omega1", "omega2", "omega3", "omega4"] } },
]);

describe("sceneDatasets", () => {
  it("keeps only datasets whose model has a 3-D scene, sorted by name", () => {
    const rows: DatasetRow[] = [
      { name: "battery-soc-sim", source: "bundled", provenance: { model: "battery" } },
      { name: "z-track", source: "imported", provenance: { model: "single_track" } },
      { name: "ev-friction-sim", source: "bundled", provenance: { model: "ev_longitudinal" } },
      { name: "broken", source: "imported", provenance: { model: "ev_longitudinal" }, error: "unreadable" },
      { name: "no-provenance", source: "imported" },
    ];
    expect(sceneDatasets(rows, MODELS).map((r) => r.name)).toEqual(["ev-friction-sim", "z-track"]);
  });
});

describe("scene runs", () => {
  it("offers only finished runs with a trace of a model that has a scene", async () => {
    const { sceneRuns } = await import("./ScenePage");
    const r = (id: string, model: string, status: StoredRun["status"] = "succeeded", has_trace = true) => ({ id, model, status, has_trace });
    expect(sceneRuns([r("a", "single_track"), r("b", "battery"), r("c", "ev_longitudinal", "failed"), r("d", "ev_longitudinal", "succeeded", false), r("e", "ev_longitudinal")], MODELS).map((x) => x.id)).toEqual(["a", "e"]);
  });
});
