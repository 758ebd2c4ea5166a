// The models the 3-D view can draw: those whose description (GET /api/models) declares a
// `scene` (backend Model.scene, or a model file's `scene:` key). Read by the 3-D page and the
// Jobs page's runs table.
import { useAsync } from "../useAsync";
import { listModels, type ModelDesc } from "./modelsApi";

/** Names of the models with a declared scene. */
export function sceneModelNames(models: Pick<ModelDesc, "name" | "scene">[]): Set<string> {
  return new Set(models.filter((m) => m.scene).map((m) => m.name));
}

/** The scene models, loaded once per mount (empty until the registry answers). */
export function useSceneModels(): Set<string> {
  const models = useAsync((signal) => listModels(signal), []);
  return sceneModelNames(models.data ?? []);
}
