// "Open live recording" of a running run: the Rerun web viewer (loaded on demand, like the
// Recording page) following GET /api/runs/{job}:{run}/live.rrd, which grows while the run goes.
import { Component, Suspense, lazy, type ReactNode } from "react";
import { Loading } from "../components/status";

const WebViewer = lazy(() => import("@rerun-io/web-viewer-react"));

/** The API path of a running run's live recording (REST run ids are `<job id>:<run id>`). */
export function liveRecordingPath(jobId: string, runId: string): string {
  return `/api/runs/${encodeURIComponent(`${jobId}:${runId}`)}/live.rrd`;
}

class Boundary extends Component<{ children: ReactNode }, { error: unknown }> {
  state = { error: null as unknown };
  static getDerivedStateFromError(error: unknown) {
    return { error };
  }
  render() {
    if (this.state.error) {
      return (
        <div className="state state-error" role="alert">
          The Rerun viewer could not start in this browser ({String(this.state.error)}). Download the .rrd and open it with <code>rerun</code> 0.33.
        </div>
      );
    }
    return this.props.children;
  }
}

/** The toggle and the download link of one running run's live recording. */
export function LiveRecordingLinks({ jobId, runId, open, onToggle }: { jobId: string; runId: string; open: boolean; onToggle: () => void }) {
  return (
    <div className="live-recording small">
      <button type="button" className="link" aria-expanded={open} onClick={onToggle} data-testid="open-live-recording">
        {open ? "Close live recording" : "Open live recording"}
      </button>
      <a href={liveRecordingPath(jobId, runId)} download={`${runId}-live.rrd`}>download .rrd so far</a>
    </div>
  );
}

/** The Rerun web viewer following a running run's growing recording. */
export function LiveRecordingViewer({ jobId, runId, label }: { jobId: string; runId: string; label: string }) {
  const path = liveRecordingPath(jobId, runId);
  return (
    <Boundary>
      <Suspense fallback={<Loading what="the Rerun viewer" />}>
        <div className="viewer-host" data-testid="live-rerun-viewer" aria-label={`Live recording of ${label}`}>
          <WebViewer rrd={new URL(path, window.location.href).toString()} follow_if_http width="100%" height="60vh" hide_welcome_screen />
        </div>
      </Suspense>
    </Boundary>
  );
}
