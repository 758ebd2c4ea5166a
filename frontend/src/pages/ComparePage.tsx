import { NotYet } from "./NotYet";

export default function ComparePage() {
  return <NotYet title="Compare" what="The comparison store as a sortable table, RMSE(t) overlays and the accuracy–speed scatter land here." />;
}
