import { NotYet } from "./NotYet";

export default function RecordingPage() {
  return <NotYet title="Recording" what="The Rerun web viewer opening a run's .rrd lands here." />;
}
