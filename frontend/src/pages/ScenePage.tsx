import { NotYet } from "./NotYet";

export default function ScenePage() {
  return <NotYet title="3-D view" what="The vehicle runs in a viser scene need a scene endpoint on the server, which does not exist yet." />;
}
