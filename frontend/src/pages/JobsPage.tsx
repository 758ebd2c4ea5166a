import { NotYet } from "./NotYet";

export default function JobsPage() {
  return <NotYet title="Jobs" what="Submitting job files, live progress, logs, cancel and reports land here next." now="Use `estune run jobs/<file>.yaml` from the command line meanwhile." />;
}
