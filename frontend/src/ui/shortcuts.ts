// Keyboard shortcuts of the dashboard (listed by the "?" overlay). Single keys act only when
// the focus is not in a text field, so typing is never taken over; Ctrl/⌘+Enter submits the
// form around the focused field wherever it is.

export interface Shortcut {
  keys: string;
  what: string;
}

export const PAGE_KEYS: Record<string, string> = { "1": "tune", "2": "jobs", "3": "compare", "4": "datasets", "5": "models", "6": "recording", "7": "scene" };

export const SHORTCUTS: Shortcut[] = [
  { keys: "?", what: "show or hide this list" },
  { keys: "1 … 7", what: "go to Tune, Jobs, Compare, Datasets, Models, Recording, 3-D" },
  { keys: "d", what: "switch between light and dark colours (system setting ↔ override)" },
  { keys: "/", what: "focus the first search or filter field of the page" },
  { keys: "Ctrl/⌘ + Enter", what: "submit the focused form (e.g. Submit job in the job-file editor)" },
  { keys: "Esc", what: "close this list" },
];

export type Action = { kind: "help" } | { kind: "close" } | { kind: "page"; page: string } | { kind: "theme" } | { kind: "search" } | { kind: "submit" } | null;

export interface KeyLike {
  key: string;
  ctrlKey?: boolean;
  metaKey?: boolean;
  altKey?: boolean;
  /** the focused element is a text field, select or editor */
  inField: boolean;
}

/** The action of one key press (pure; null = not ours, let the browser have it). */
export function actionOf(e: KeyLike): Action {
  if ((e.ctrlKey || e.metaKey) && e.key === "Enter") return { kind: "submit" };
  if (e.key === "Escape") return { kind: "close" };
  if (e.inField || e.ctrlKey || e.metaKey || e.altKey) return null;
  if (e.key === "?") return { kind: "help" };
  if (PAGE_KEYS[e.key]) return { kind: "page", page: PAGE_KEYS[e.key] };
  if (e.key === "d") return { kind: "theme" };
  if (e.key === "/") return { kind: "search" };
  return null;
}

/** Whether an element takes typed text (shortcuts then stay out of the way). */
export function isField(el: Element | null): boolean {
  if (!el) return false;
  const tag = el.tagName.toLowerCase();
  if (tag === "textarea" || tag === "select") return true;
  if ((el as HTMLElement).isContentEditable) return true;
  if (tag === "input") {
    const type = ((el as HTMLInputElement).type || "text").toLowerCase();
    return !["checkbox", "radio", "button", "submit", "reset", "range", "file", "color"].includes(type);
  }
  return Boolean(el.closest?.(".cm-editor, [role='textbox']"));
}
