// "Save tuning": store the column's settings (and the metrics they gave) under a name.
import { useState } from "react";
import { ApiError, api } from "../api/client";
import type { RunMetrics } from "../api/views";
import { errorText } from "../components/status";

export function SaveTuning({ model, dataset, config, metrics, onSaved }: {
  model: string;
  dataset: string;
  config: Record<string, unknown>;
  metrics?: RunMetrics;
  onSaved: () => void;
}) {
  const [open, setOpen] = useState(false);
  const [name, setName] = useState("");
  const [overwrite, setOverwrite] = useState(false);
  const [error, setError] = useState<unknown>(null);
  const [saved, setSaved] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  if (!open) {
    return (
      <div className="toolbar">
        <button type="button" className="secondary small" onClick={() => { setOpen(true); setSaved(null); }}>
          Save tuning…
        </button>
        {saved ? <span className="better small" role="status">saved as “{saved}”</span> : null}
      </div>
    );
  }
  const save = async () => {
    setBusy(true);
    setError(null);
    try {
      await api.post("/api/tunings", {
        body: { name: name.trim(), model, dataset, config, metrics: (metrics ?? null) as Record<string, unknown> | null, overwrite },
      });
      setSaved(name.trim());
      setOpen(false);
      onSaved();
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  const exists = error instanceof ApiError && error.status === 409;
  return (
    <form className="save-tuning" onSubmit={(e) => { e.preventDefault(); void save(); }}>
      <label>
        Name
        <input type="text" value={name} required maxLength={100} autoFocus onChange={(e) => setName(e.target.value)} placeholder="e.g. battery EKF low R" />
      </label>
      {exists ? (
        <label className="check">
          <input type="checkbox" checked={overwrite} onChange={(e) => setOverwrite(e.target.checked)} /> replace the stored one
        </label>
      ) : null}
      <div className="toolbar">
        <button type="submit" disabled={busy || !name.trim()}>{busy ? "Saving…" : "Save"}</button>
        <button type="button" className="secondary" onClick={() => setOpen(false)}>Cancel</button>
      </div>
      {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
    </form>
  );
}
