// Empty, loading and error states: every view says what is happening and what to do next.
import type { ReactNode } from "react";
import { ApiError } from "../api/client";

export function Loading({ what }: { what: string }) {
  return (
    <div className="state state-loading" role="status" aria-live="polite">
      <span className="spinner" aria-hidden="true" /> Loading {what}…
    </div>
  );
}

export function Empty({ title, children }: { title: string; children?: ReactNode }) {
  return (
    <div className="state state-empty">
      <strong>{title}</strong>
      {children ? <div>{children}</div> : null}
    </div>
  );
}

export function errorText(err: unknown): string {
  if (err instanceof ApiError) return err.detail;
  if (err instanceof TypeError) return `cannot reach the API (${err.message})`;
  if (err instanceof Error) return err.message;
  return String(err);
}

export function ErrorBox({ error, retry }: { error: unknown; retry?: () => void }) {
  return (
    <div className="state state-error" role="alert">
      <strong>Error:</strong> {errorText(error)}
      {retry ? (
        <button type="button" className="link" onClick={retry}>
          Retry
        </button>
      ) : null}
    </div>
  );
}
