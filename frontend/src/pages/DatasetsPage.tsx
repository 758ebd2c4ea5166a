import { NotYet } from "./NotYet";

export default function DatasetsPage() {
  return <NotYet title="Datasets" what="Upload with column mapping, preview, provenance and delete land here." now="Use `estune datasets import` from the command line meanwhile." />;
}
