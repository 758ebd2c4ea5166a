// "Open live recording" of a running run: the Rerun web viewer (loaded on demand, like the
// Recording page) following GET /api/runs/{job}:{run}/live.rrd, which grows while the run goes.
import { RerunViewer } from "../components/RerunViewer";

/** The API path of a running run's live recording (REST run ids are `<job id>:<run id>`). */
export function liveRecordingPath(jobId: string, runId: string): string {
  return `/api/runs/${encodeURIComponent(`${jobId}:${runId}`)}/live.rrd`;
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
  return <RerunViewer path={liveRecordingPath(jobId, runId)} follow height="60vh" testId="live-rerun-viewer" label={`Live recording of ${label}`} />;
}
