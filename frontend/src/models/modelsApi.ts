// Calls of the Models page: the registry (GET /api/models), user models (POST/DELETE
// /api/models, POST /api/models/validate) and the generic simulator (POST /api/simulations),
// as agreed in ARCHITECTURE "Service endpoints for own systems".
import { api, type Schema } from "../api/client";
import type { ModelInfo } from "../api/views";
import type { SimulationBody } from "./profiles";

/** A model as GET /api/models describes it (`source`; user models carry their `text`). */
export type ModelDesc = ModelInfo;
export type Validation = Schema<"ModelValidation">;

export function listModels(signal?: AbortSignal): Promise<ModelDesc[]> {
  return api.get("/api/models", { signal });
}

export function validateModel(text: string, signal?: AbortSignal): Promise<Validation> {
  return api.post("/api/models/validate", { body: { text }, signal });
}

export function saveModel(text: string, overwrite: boolean): Promise<ModelDesc> {
  return api.post("/api/models", { body: { text, overwrite } });
}

export function deleteModel(name: string): Promise<unknown> {
  return api.del("/api/models/{name}", { path: { name } });
}

/** The simulated dataset's detail (as GET /api/datasets/{name}, preview included). */
export type Simulation = Schema<"SimulationOut">;

export function simulate(body: SimulationBody, signal?: AbortSignal): Promise<Simulation> {
  return api.post("/api/simulations", { body, signal });
}
