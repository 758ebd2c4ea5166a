// "Export C": the tuned filter as a zip of portable C99 (POST /api/exports). Errors (e.g. 422
// for an estimator or solver without an export path) are shown next to the button. An
// estimator the API says cannot be exported gets a button that explains why instead of acting;
// it stays focusable (aria-disabled) so keyboard users can read the reason too.
import { useId, useRef, useState } from "react";
import { errorText } from "../components/status";
import { requestExport, saveBlob, type ExportBody } from "./exportC";
import "./export.css";

export interface ExportButtonProps {
  /** the request body, built when clicked (the settings may have changed since render) */
  body: () => ExportBody;
  /** why this cannot be exported, if the API already says so */
  disabledReason?: string | null;
  label?: string;
  testId?: string;
  className?: string;
}

export function ExportButton({ body, disabledReason, label = "Export C", testId, className }: ExportButtonProps) {
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<unknown>(null);
  const [done, setDone] = useState<string | null>(null);
  const ctl = useRef<AbortController | null>(null);
  const reasonId = useId();
  const disabled = Boolean(disabledReason);
  const run = async () => {
    if (disabled || busy) return;
    setBusy(true);
    setError(null);
    setDone(null);
    ctl.current?.abort();
    ctl.current = new AbortController();
    try {
      const file = await requestExport(body(), ctl.current.signal);
      saveBlob(file);
      setDone(file.filename);
    } catch (e) {
      if (!ctl.current.signal.aborted) setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <span className={`export-c ${className ?? ""}`.trim()} data-testid={testId}>
      <button
        type="button"
        className={`secondary small${disabled ? " is-disabled" : ""}`}
        aria-disabled={disabled || busy || undefined}
        aria-describedby={disabled ? reasonId : undefined}
        title={disabled ? `Cannot export: ${disabledReason}` : "Download this tuned filter as portable C99 code (zip: header, step, Makefile, example, manifest)"}
        onClick={() => void run()}
      >
        {busy ? "Exporting…" : label}
      </button>
      {disabled ? (
        <span id={reasonId} className="visually-hidden">Cannot export: {disabledReason}</span>
      ) : null}
      <span aria-live="polite" className="export-c-msg">
        {error ? <span className="field-error" data-testid={testId ? `${testId}-error` : undefined}>{errorText(error)}</span> : null}
        {done && !error ? <span className="muted small">downloaded {done}</span> : null}
      </span>
    </span>
  );
}
