import { describe, expect, it } from "vitest";
import { actionOf } from "./shortcuts";
import { THEME_KEY, loadTheme, nextTheme, resolveTheme, saveTheme } from "./theme";

describe("theme", () => {
  it("follows the system unless overridden, and the toggle flips what is shown", () => {
    expect(resolveTheme("system", true)).toBe("dark");
    expect(resolveTheme("system", false)).toBe("light");
    expect(resolveTheme("light", true)).toBe("light");
    expect(resolveTheme(nextTheme("system", true), true)).toBe("light");
    expect(resolveTheme(nextTheme("system", false), false)).toBe("dark");
    expect(nextTheme("dark", false)).toBe("system");
  });

  it("persists an override and forgets 'system'", () => {
    const m = new Map<string, string>();
    const st = { getItem: (k: string) => m.get(k) ?? null, setItem: (k: string, v: string) => void m.set(k, v), removeItem: (k: string) => void m.delete(k) };
    saveTheme("dark", st);
    expect(m.get(THEME_KEY)).toBe("dark");
    expect(loadTheme(st)).toBe("dark");
    saveTheme("system", st);
    expect(m.has(THEME_KEY)).toBe(false);
    m.set(THEME_KEY, "purple");
    expect(loadTheme(st)).toBe("system");
  });
});

describe("shortcuts", () => {
  it("maps keys to actions outside text fields only", () => {
    expect(actionOf({ key: "?", inField: false })).toEqual({ kind: "help" });
    expect(actionOf({ key: "?", inField: true })).toBeNull();
    expect(actionOf({ key: "3", inField: false })).toEqual({ kind: "page", page: "compare" });
    expect(actionOf({ key: "3", inField: false, ctrlKey: true })).toBeNull();
    expect(actionOf({ key: "d", inField: false })).toEqual({ kind: "theme" });
    expect(actionOf({ key: "Enter", inField: true, ctrlKey: true })).toEqual({ kind: "submit" });
    expect(actionOf({ key: "Escape", inField: true })).toEqual({ kind: "close" });
    expect(actionOf({ key: "x", inField: false })).toBeNull();
  });
});
