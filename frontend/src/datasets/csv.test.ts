import { describe, expect, it } from "vitest";
import { buildMapping, columnOfError, guessRoles, numbers, parseCsvPreview, splitCsvLine } from "./csv";

describe("CSV preview", () => {
  it("splits quoted fields with escaped quotes", () => {
    expect(splitCsvLine('1, "a, b", "say ""hi"""')).toEqual(["1", "a, b", 'say "hi"']);
  });

  it("reads the header, rows and which columns are numeric", () => {
    const p = parseCsvPreview("t,i,U_t,note\n0,1,3.7,ok\n10,1.1,NaN,\n20,,3.6,x\n");
    expect(p.columns).toEqual(["t", "i", "U_t", "note"]);
    expect(p.rows).toHaveLength(3);
    expect(p.numeric).toEqual([true, true, true, false]);
    expect(numbers(p, 2)).toEqual([3.7, null, 3.6]);
    expect(numbers(p, 1)).toEqual([1, 1.1, null]);
  });

  it("guesses time, inputs, outputs and truth, and ignores text columns", () => {
    const p = parseCsvPreview("time,current,U_t,x:SOC,label\n0,1,3.7,0.9,a\n");
    expect(guessRoles(p)).toEqual(["time", "input", "output", "truth", "ignore"]);
  });

  it("rejects an empty file", () => {
    expect(() => parseCsvPreview("\n\n")).toThrow(/file: the file is empty/);
  });
});

describe("column mapping", () => {
  it("builds the importer's mapping with channel renames and units", () => {
    const m = buildMapping(
      [
        { column: "time", role: "time", channel: "time", unit: "s" },
        { column: "current", role: "input", channel: "i", unit: "A" },
        { column: "U_t", role: "output", channel: "U_t", unit: "V" },
        { column: "x:SOC", role: "truth", channel: "SOC", unit: "" },
        { column: "label", role: "ignore", channel: "label", unit: "" },
      ],
      { nonfinite: "interpolate", timeScale: 60 },
    );
    expect(m).toEqual({
      time: "time",
      time_scale: 60,
      inputs: { i: "current" },
      outputs: { U_t: "U_t" },
      truth: { SOC: "x:SOC" },
      units: { i: "A", U_t: "V" },
      nonfinite: "interpolate",
    });
  });

  it("needs a time column", () => {
    expect(() => buildMapping([{ column: "a", role: "output", channel: "a", unit: "" }])).toThrow(/mapping.time/);
  });
});

describe("errors beside the column", () => {
  it("finds the column a server message names", () => {
    expect(columnOfError("column 'U_t': value 'abc' at row 3 is not a number")).toBe("U_t");
    expect(columnOfError("mapping.outputs: column 'volts' not found in the file (columns: t, v)")).toBe("volts");
    expect(columnOfError("file: data.csv has no data rows")).toBeNull();
  });
});
