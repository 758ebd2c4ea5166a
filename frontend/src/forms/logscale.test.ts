import { describe, expect, it } from "vitest";
import { STEPS_PER_DECADE, fmt, fromStep, parseNumber, rangeAround, toStep } from "./logscale";

describe("log-scale slider mapping", () => {
  it("round-trips values through slider steps within the 3-digit rounding", () => {
    const r = rangeAround(1e-3);
    for (const v of [1e-9, 3.16e-5, 1e-3, 0.0427, 12.5, 1e3]) {
      const back = fromStep(toStep(v, r));
      expect(Math.abs(Math.log10(back) - Math.log10(v))).toBeLessThanOrEqual(0.5 / STEPS_PER_DECADE + 1e-3);
    }
  });

  it("puts one decade in a fixed number of steps", () => {
    const r = rangeAround(1);
    expect(toStep(10, r) - toStep(1, r)).toBe(STEPS_PER_DECADE);
    expect(fromStep(0)).toBe(1);
    expect(fromStep(-STEPS_PER_DECADE * 3)).toBe(0.001);
  });

  it("clamps to the range and sends zero/negative values to the bottom", () => {
    const r = { minExp: -4, maxExp: 2 };
    expect(toStep(1e-9, r)).toBe(-4 * STEPS_PER_DECADE);
    expect(toStep(1e9, r)).toBe(2 * STEPS_PER_DECADE);
    expect(toStep(0, r)).toBe(-4 * STEPS_PER_DECADE);
  });

  it("spans six decades either side of the starting value", () => {
    expect(rangeAround(1e-3)).toEqual({ minExp: -9, maxExp: 3 });
    expect(rangeAround(0)).toEqual({ minExp: -6, maxExp: 6 });
  });
});

describe("number entry and display", () => {
  it("parses plain, exponent and ×10^ notation", () => {
    expect(parseNumber("1e-3")).toBe(0.001);
    expect(parseNumber(" 0.5 ")).toBe(0.5);
    expect(parseNumber("2 × 10^-4")).toBe(2e-4);
    expect(parseNumber("−3")).toBe(-3);
    expect(parseNumber("abc")).toBeNull();
    expect(parseNumber("")).toBeNull();
  });

  it("formats small and large numbers compactly", () => {
    expect(fmt(1.234e-5)).toBe("1.23e-5");
    expect(fmt(0.0123)).toBe("0.0123");
    expect(fmt(12.345)).toBe("12.3");
    expect(fmt(123456)).toBe("1.23e5");
    expect(fmt(null)).toBe("—");
    expect(fmt(Number.NaN)).toBe("—");
    expect(fmt("0.0003")).toBe("3.00e-4");
    expect(fmt("n/a")).toBe("—");
  });
});
