import { describe, expect, it } from "vitest";
import { toDb } from "./downsample";

describe("dB", () => {
  it("plots RMSE in dB as 20·log10 and has no value for zero", () => {
    expect(toDb([1, 0.1, 0, 10])).toEqual([0, -20, null, 20]);
  });
});
