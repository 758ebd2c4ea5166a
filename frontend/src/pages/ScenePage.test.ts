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
