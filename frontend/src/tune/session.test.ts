import { describe, expect, it } from "vitest";
import { decodeSession, encodeSession, presetModified, sessionHash, shouldPush, structuralChange, SETTLE_MS, type Session } from "./session";
import { baselineTitle, pushTiming, timingChange, timingJitter } from "./changes";

const base: Session = {
  v: 1,
  dataset: "battery-soc-sim",
  model: "battery",
  cards: [
    { estimator: "ekf", config: { estimator: "ekf", R: [1e-3], Q: [1e-8, 2e-8] }, color: "#1f77b4", preset: "job:battery:0" },
    { estimator: "mhe", config: { estimator: "mhe", N: 20, solver: "gn" }, color: "#d62728", hidden: true,
      baseline: { metrics: { rmse: { SOC: 0.0123456789 } }, pinned: true, at: "2024-01-01T00:00:00Z" } },
  ],
  plots: { rmseVar: "SOC", bands: false, skipTransient: true },
};

describe("session encoding", () => {
  it("round-trips through the URL-safe form", () => {
    const s = encodeSession(base);
    expect(s).toMatch(/^[A-Za-z0-9_-]+$/);
    const back = decodeSession(s).session!;
    expect(back.cards[0]).toEqual(base.cards[0]);
    expect(back.cards[1].hidden).toBe(true);
    expect(back.plots).toEqual(base.plots);
    // baseline numbers are kept to 6 significant digits
    expect((back.cards[1].baseline!.metrics.rmse as Record<string, number>).SOC).toBe(0.0123457);
    expect(back.cards[1].baseline!.pinned).toBe(true);
  });

  it("keeps non-ASCII text", () => {
    const s = { ...base, cards: [{ ...base.cards[0], config: { estimator: "ekf", note: "ρ µ Ω" } }] };
    expect(decodeSession(encodeSession(s)).session!.cards[0].config.note).toBe("ρ µ Ω");
  });

  it("says why a session cannot be read", () => {
    expect(decodeSession("%%%").error).toMatch(/not readable/);
    const wrongVersion = btoa(JSON.stringify({ v: 99, dataset: "a", model: "b", cards: [] }));
    expect(decodeSession(wrongVersion).error).toMatch(/version 99/);
    const badCard = btoa(JSON.stringify({ v: 1, dataset: "a", model: "b", cards: [{ estimator: "ekf" }] }));
    expect(decodeSession(badCard).error).toMatch(/card 1/);
  });

  it("puts dataset and model beside s in the hash", () => {
    const h = sessionHash(base);
    expect(h.startsWith("#/tune?dataset=battery-soc-sim&model=battery&s=")).toBe(true);
  });
});

describe("history entries", () => {
  it("pushes structural changes, replaces quick config edits, pushes settled ones", () => {
    const edited: Session = { ...base, cards: [{ ...base.cards[0], config: { ...base.cards[0].config, R: [2e-3] } }, base.cards[1]] };
    expect(structuralChange(base, edited)).toBe(false);
    expect(shouldPush(base, edited, 100)).toBe(false);
    expect(shouldPush(base, edited, SETTLE_MS + 1)).toBe(true);
    expect(structuralChange(base, { ...base, cards: [base.cards[0]] })).toBe(true);
    expect(structuralChange(base, { ...base, cards: [{ ...base.cards[0], estimator: "ukf" }, base.cards[1]] })).toBe(true);
    expect(structuralChange(base, { ...base, plots: { ...base.plots, bands: true } })).toBe(true);
    expect(structuralChange(null, base)).toBe(true);
    // the automatic first-run baseline is no history step; a pin is
    const auto = { metrics: { rmse: { SOC: 1 } }, pinned: false, at: "" };
    const withAuto: Session = { ...base, cards: [{ ...base.cards[0], baseline: auto }, base.cards[1]] };
    expect(structuralChange(base, withAuto)).toBe(false);
    expect(structuralChange(base, { ...base, cards: [{ ...base.cards[0], baseline: { ...auto, pinned: true } }, base.cards[1]] })).toBe(true);
    // …nor is it one after a pause: it replaces the entry, whatever the time since the last write
    expect(shouldPush(base, withAuto, SETTLE_MS + 1)).toBe(false);
    expect(shouldPush(withAuto, { ...withAuto, cards: [{ ...withAuto.cards[0], baseline: { ...auto, at: "later" } }, base.cards[1]] }, SETTLE_MS + 1)).toBe(false);
  });
});

describe("preset modified", () => {
  it("is modified once a preset value differs", () => {
    const preset = { R: [1e-3], Q: [1e-8, 2e-8] };
    expect(presetModified(preset, { estimator: "ekf", R: [1e-3], Q: [1e-8, 2e-8], P0: [1] })).toBe(false);
    expect(presetModified(preset, { estimator: "ekf", R: [1.1e-3], Q: [1e-8, 2e-8] })).toBe(true);
    expect(presetModified(undefined, { estimator: "ekf" })).toBe(false);
  });
});

describe("timing jitter", () => {
  it("needs a few timings before it colours anything", () => {
    let h: number[] = [];
    h = pushTiming(h, 1e-6);
    h = pushTiming(h, 1.1e-6);
    expect(timingJitter(h)).toBeNull();
    // +458 % with no jitter estimate: shown, not coloured
    expect(timingChange(5.58e-6, 1e-6, h).better).toBeNull();
  });

  it("colours a change only above the card's measured jitter", () => {
    const h = [1e-6, 1.4e-6, 0.8e-6, 1.2e-6]; // median 1.1e-6, jitter ≈ 27 %
    const j = timingJitter(h)!;
    expect(j).toBeCloseTo(0.3 / 1.1, 6);
    expect(timingChange(1.2e-6, 1e-6, h).better).toBeNull(); // +20 %: within jitter
    expect(timingChange(2e-6, 1e-6, h).better).toBe(false); // +100 %: slower
    expect(timingChange(0.5e-6, 1e-6, h).better).toBe(true); // −50 %: faster
    expect(timingChange(0.5e-6, 1e-6, h).relative).toBeCloseTo(-0.5);
  });

  it("keeps the last few positive timings", () => {
    let h: number[] = [];
    for (let i = 1; i <= 10; i++) h = pushTiming(h, i);
    h = pushTiming(h, null);
    h = pushTiming(h, -1);
    expect(h).toEqual([5, 6, 7, 8, 9, 10]);
  });
});

describe("baseline title", () => {
  it("names pinned and automatic baselines", () => {
    expect(baselineTitle({ pinned: true, at: "" })).toBe("change against the pinned run");
    expect(baselineTitle({ pinned: false, at: "" })).toBe("change against this card's first run");
    expect(baselineTitle(undefined)).toBe("no baseline yet");
  });
});
