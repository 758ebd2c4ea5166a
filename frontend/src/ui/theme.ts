// Colour theme: "system" follows prefers-color-scheme, "light"/"dark" override it; the choice
// is kept in this browser's local storage. The resolved theme is <html data-theme="…">, which
// styles.css reads (every colour is a CSS variable).
import { useEffect, useState } from "react";
import "./theme.css";

export type ThemeChoice = "system" | "light" | "dark";
export const THEME_KEY = "estune.theme";
const CHOICES: ThemeChoice[] = ["system", "light", "dark"];

/** The theme to draw: the choice, or the system's when the choice is "system". */
export function resolveTheme(choice: ThemeChoice, systemDark: boolean): "light" | "dark" {
  return choice === "system" ? (systemDark ? "dark" : "light") : choice;
}

/** The next choice of the toggle: system → the opposite of what the system shows → system… */
export function nextTheme(choice: ThemeChoice, systemDark: boolean): ThemeChoice {
  if (choice === "system") return systemDark ? "light" : "dark";
  return "system";
}

export function loadTheme(storage: Pick<Storage, "getItem"> | undefined = globalThis.localStorage): ThemeChoice {
  try {
    const v = storage?.getItem(THEME_KEY);
    return CHOICES.includes(v as ThemeChoice) ? (v as ThemeChoice) : "system";
  } catch {
    return "system";
  }
}

export function saveTheme(choice: ThemeChoice, storage: Pick<Storage, "setItem" | "removeItem"> | undefined = globalThis.localStorage): void {
  try {
    if (choice === "system") storage?.removeItem(THEME_KEY);
    else storage?.setItem(THEME_KEY, choice);
  } catch {
    /* private mode: the choice lasts for this page only */
  }
}

function systemPrefersDark(): boolean {
  return typeof window !== "undefined" && Boolean(window.matchMedia?.("(prefers-color-scheme: dark)").matches);
}

/** The theme choice, its resolved theme (kept on <html data-theme>) and a setter that persists. */
export function useTheme(): { choice: ThemeChoice; theme: "light" | "dark"; setChoice: (c: ThemeChoice) => void; toggle: () => void } {
  const [choice, setChoiceState] = useState<ThemeChoice>(() => loadTheme());
  const [systemDark, setSystemDark] = useState(systemPrefersDark);
  useEffect(() => {
    const mq = window.matchMedia?.("(prefers-color-scheme: dark)");
    if (!mq) return;
    const on = () => setSystemDark(mq.matches);
    mq.addEventListener("change", on);
    return () => mq.removeEventListener("change", on);
  }, []);
  const theme = resolveTheme(choice, systemDark);
  useEffect(() => {
    document.documentElement.dataset.theme = theme;
    document.documentElement.style.colorScheme = theme;
  }, [theme]);
  const setChoice = (c: ThemeChoice) => {
    saveTheme(c);
    setChoiceState(c);
  };
  return { choice, theme, setChoice, toggle: () => setChoice(nextTheme(choice, systemDark)) };
}
