// The Rerun web viewer (pinned to the SDK's version, 0.33.0) opening an .rrd the API serves, with
// a message saying how to open the file instead when the viewer cannot start in this browser.
import { Component, Suspense, lazy, type ReactNode } from "react";
import { Loading } from "./status";

// the viewer (tens of MB of wasm) loads only when a recording is opened
const WebViewer = lazy(() => import("@rerun-io/web-viewer-react"));

class ViewerBoundary extends Component<{ children: ReactNode }, { error: unknown }> {
  state = { error: null as unknown };
  static getDerivedStateFromError(error: unknown) {
    return { error };
  }
  render() {
    if (this.state.error) {
      return (
        <div className="state state-error" role="alert">
          The Rerun viewer could not start in this browser ({String(this.state.error)}). Download the
          .rrd and open it with <code>rerun</code> 0.33 instead.
        </div>
      );
    }
    return this.props.children;
  }
}

/**
 * The Rerun web viewer on the recording at API path `path`; with `follow` it keeps reading a
 * recording that is still growing (a running run's live.rrd).
 */
export function RerunViewer({ path, height, testId, label, follow }: { path: string; height: string; testId: string; label?: string; follow?: boolean }) {
  return (
    <ViewerBoundary>
      <Suspense fallback={<Loading what="the Rerun viewer" />}>
        <div className="viewer-host" data-testid={testId} aria-label={label}>
          <WebViewer rrd={new URL(path, window.location.href).toString()} follow_if_http={follow} width="100%" height={height} hide_welcome_screen />
        </div>
      </Suspense>
    </ViewerBoundary>
  );
}
