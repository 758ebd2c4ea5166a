// The "?" overlay listing the keyboard shortcuts, and the global key handler behind them.
import { useEffect, useRef, useState } from "react";
import { SHORTCUTS, actionOf, isField } from "./shortcuts";

function submitFocusedForm(): boolean {
  const el = document.activeElement as HTMLElement | null;
  const form = el?.closest("form");
  if (form) {
    form.requestSubmit();
    return true;
  }
  // panels without a <form>: the panel's first primary button (e.g. "Submit job")
  const panel = el?.closest("section.panel");
  const button = panel?.querySelector<HTMLButtonElement>(".toolbar button:not(.secondary):not(.link):not(.danger):not(:disabled)");
  if (button) {
    button.click();
    return true;
  }
  return false;
}

/** Global shortcuts (see shortcuts.ts) and the help dialog they open. */
export function Shortcuts({ onTheme }: { onTheme: () => void }) {
  const [open, setOpen] = useState(false);
  const closeRef = useRef<HTMLButtonElement>(null);
  useEffect(() => {
    const on = (e: KeyboardEvent) => {
      const a = actionOf({ key: e.key, ctrlKey: e.ctrlKey, metaKey: e.metaKey, altKey: e.altKey, inField: isField(document.activeElement) });
      if (!a) return;
      switch (a.kind) {
        case "help":
          setOpen((o) => !o);
          break;
        case "close":
          setOpen(false);
          return; // Esc also belongs to whatever else is open
        case "page":
          window.location.hash = `#/${a.page}`;
          break;
        case "theme":
          onTheme();
          break;
        case "search": {
          const f = document.querySelector<HTMLElement>("main input[type='search'], main input[type='text'], main select");
          if (!f) return;
          f.focus();
          break;
        }
        case "submit":
          if (!submitFocusedForm()) return;
          break;
      }
      e.preventDefault();
    };
    window.addEventListener("keydown", on);
    return () => window.removeEventListener("keydown", on);
  }, [onTheme]);
  useEffect(() => {
    if (open) closeRef.current?.focus();
  }, [open]);
  return (
    <>
      <button type="button" className="link small help-button" aria-haspopup="dialog" aria-expanded={open} onClick={() => setOpen(!open)} title="Keyboard shortcuts (?)">
        ? shortcuts
      </button>
      {open ? (
        <div className="overlay" role="presentation" onClick={() => setOpen(false)}>
          <div className="dialog panel" role="dialog" aria-modal="true" aria-labelledby="shortcuts-title" data-testid="shortcuts-help" onClick={(e) => e.stopPropagation()}>
            <div className="toolbar">
              <h2 id="shortcuts-title">Keyboard shortcuts</h2>
              <button type="button" className="secondary small" ref={closeRef} onClick={() => setOpen(false)}>
                Close
              </button>
            </div>
            <table className="data">
              <thead>
                <tr>
                  <th scope="col">keys</th>
                  <th scope="col">what they do</th>
                </tr>
              </thead>
              <tbody>
                {SHORTCUTS.map((s) => (
                  <tr key={s.keys}>
                    <td><kbd>{s.keys}</kbd></td>
                    <td style={{ textAlign: "left" }}>{s.what}</td>
                  </tr>
                ))}
              </tbody>
            </table>
            <p className="muted small">Single keys work when the focus is not in a text field.</p>
          </div>
        </div>
      ) : null}
    </>
  );
}
