import { describe, expect, it } from "vitest";
import type { DatasetRow } from "../api/views";
import { sceneDatasets } from "./ScenePage";

describe("sceneDatasets", () => {
  it("keeps only datasets whose model has a 3-D scene, sorted by name", () => {
    const rows: DatasetRow[] = [
      { name: "battery-soc-sim", source: "bundled", provenance: { model: "battery" } },
      { name: "z-track", source: "imported", provenance: { model: "single_track" } },
      { name: "ev-friction-sim", source: "bundled", provenance: { model: "ev_longitudinal" } },
      { name: "broken", source: "imported", provenance: { model: "ev_longitudinal" }, error: "unreadable" },
      { name: "no-provenance", source: "imported" },
    ];
    expect(sceneDatasets(rows).map((r) => r.name)).toEqual(["ev-friction-sim", "z-track"]);
  });
});

describe("scene runs", () => {
  it("offers only finished runs with a trace of a model that has a scene", async () => {
    const { sceneRuns } = await import("./ScenePage");
    const r = (id: string, model: string, status = "succeeded", has_trace = true) => ({ id, model, status, has_trace }) as unknown as Parameters<typeof sceneRuns>[0][number];
    expect(sceneRuns([r("a", "single_track"), r("b", "battery"), r("c", "ev_longitudinal", "failed"), r("d", "ev_longitudinal", "succeeded", false), r("e", "ev_longitudinal")]).map((x) => x.id)).toEqual(["a", "e"]);
  });
});
