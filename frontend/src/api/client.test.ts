import { afterEach, beforeEach, describe, expect, expectTypeOf, it, vi } from "vitest";
import { ApiError, api, buildUrl, setToken, wsUrl, type Resp } from "./client";
import type { QuickRunResult, Traces } from "./views";

function jsonResponse(body: unknown, status = 200): Response {
  return new Response(JSON.stringify(body), { status, headers: { "content-type": "application/json" } });
}

describe("buildUrl", () => {
  it("fills and encodes path parameters and appends the query", () => {
    expect(buildUrl("/api/datasets/{name}", { name: "a b/c" }, { width: 800, skip: undefined })).toBe(
      "/api/datasets/a%20b%2Fc?width=800",
    );
    expect(buildUrl("/api/runs", undefined, { variables: ["SOC", "U_t"] })).toBe("/api/runs?variables=SOC&variables=U_t");
  });

  it("names a missing path parameter", () => {
    expect(() => buildUrl("/api/runs/{run_id}", {})).toThrow(/run_id: path parameter missing/);
  });
});

describe("api calls", () => {
  const store = new Map<string, string>();
  beforeEach(() => {
    vi.stubGlobal("localStorage", {
      getItem: (k: string) => store.get(k) ?? null,
      setItem: (k: string, v: string) => void store.set(k, v),
      removeItem: (k: string) => void store.delete(k),
    });
  });
  afterEach(() => {
    vi.unstubAllGlobals();
    store.clear();
  });

  it("GETs JSON with path and query parameters", async () => {
    const fetchMock = vi.fn<typeof fetch>(async () => jsonResponse({ name: "battery-sample" }));
    vi.stubGlobal("fetch", fetchMock);
    const out = await api.get("/api/datasets/{name}", { path: { name: "battery-sample" }, query: { width: 300 } });
    expect(out).toEqual({ name: "battery-sample" });
    const [url, init] = fetchMock.mock.calls[0];
    expect(url).toBe("/api/datasets/battery-sample?width=300");
    expect(init?.method).toBe("GET");
    expect(new Headers(init?.headers).has("Authorization")).toBe(false);
  });

  it("POSTs a JSON body with the bearer token when one is set, and passes the abort signal", async () => {
    const fetchMock = vi.fn<typeof fetch>(async () => jsonResponse({ estimator: "ekf" }));
    vi.stubGlobal("fetch", fetchMock);
    setToken("s3cret");
    const ctl = new AbortController();
    await api.post("/api/runs", { body: { dataset: "d", model: "battery", config: { estimator: "ekf" }, width: 640 }, signal: ctl.signal });
    const [, init] = fetchMock.mock.calls[0];
    expect(init?.method).toBe("POST");
    expect(JSON.parse(String(init?.body))).toEqual({ dataset: "d", model: "battery", config: { estimator: "ekf" }, width: 640 });
    const h = new Headers(init?.headers);
    expect(h.get("Content-Type")).toBe("application/json");
    expect(h.get("Authorization")).toBe("Bearer s3cret");
    expect(init?.signal).toBe(ctl.signal);
  });

  it("turns the API's error body into an ApiError with per-field messages", async () => {
    vi.stubGlobal("fetch", vi.fn(async () =>
      jsonResponse({ detail: "config.R: diagonal entries must be finite and positive", errors: [{ field: "config.R", message: "R: diagonal entries must be finite and positive" }] }, 422),
    ));
    const err = await api.post("/api/runs", { body: { dataset: "d", model: "m", config: {} } }).catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    const e = err as ApiError;
    expect(e.status).toBe(422);
    expect(e.detail).toMatch(/^config\.R:/);
    expect(e.forField("R")).toMatch(/R: diagonal entries/);
    expect(e.forField("Q")).toBeUndefined();
  });

  it("keeps the status line when the error body is not JSON", async () => {
    vi.stubGlobal("fetch", vi.fn(async () => new Response("bad gateway", { status: 502, statusText: "Bad Gateway" })));
    const err = (await api.get("/api/models").catch((e: unknown) => e)) as ApiError;
    expect(err.status).toBe(502);
    expect(err.detail).toBe("502 Bad Gateway");
  });

  it("reads FastAPI's default validation shape too", async () => {
    vi.stubGlobal("fetch", vi.fn(async () => jsonResponse({ detail: [{ loc: ["body", "width"], msg: "must be ≥ 2" }] }, 422)));
    const err = (await api.post("/api/runs", { body: { dataset: "d", model: "m", config: {} } }).catch((e: unknown) => e)) as ApiError;
    expect(err.errors).toEqual([{ field: "width", message: "must be ≥ 2" }]);
    expect(err.detail).toBe("width: must be ≥ 2");
  });

  it("answers undefined for 204 No Content", async () => {
    vi.stubGlobal("fetch", vi.fn(async () => new Response(null, { status: 204 })));
    await expect(api.del("/api/datasets/{name}", { path: { name: "x" } })).resolves.toBeUndefined();
  });
});

// The answers are typed by the generated schema: these are checked by `npm run typecheck`
// (expectTypeOf and @ts-expect-error fail compilation when a type drifts) and run here.
describe("typed answers", () => {
  afterEach(() => vi.unstubAllGlobals());

  it("types each route's JSON answer from its response model", async () => {
    vi.stubGlobal("fetch", vi.fn(async () => jsonResponse({ status: "ok", version: "0.1.0" })));
    const health = await api.get("/api/health");
    expectTypeOf(health).toEqualTypeOf<{ status: "ok"; version: string }>();
    expect(health.version).toBe("0.1.0");
    // @ts-expect-error: not a field of Health
    expect(health.uptime).toBeUndefined();

    expectTypeOf<Resp<"/api/runs", "post">>().toEqualTypeOf<QuickRunResult>();
    expectTypeOf<QuickRunResult["traces"]>().toEqualTypeOf<Traces>();
    expectTypeOf<Traces["channels"][number]["role"]>().toEqualTypeOf<
      "estimate" | "truth" | "measurement" | "residual" | "innovation" | "nis"
    >();
    expectTypeOf<QuickRunResult["metrics"]["rmse"]>().toEqualTypeOf<{ [key: string]: number | null }>();
    expectTypeOf<Resp<"/api/jobs/{job_id}/logs">[number]["message"]>().toBeString();
    expectTypeOf<Resp<"/api/jobs", "post">["progress"]["total"]>().toBeNumber();
    expectTypeOf<Resp<"/api/datasets", "post">["checksum"]>().toBeString();
  });

  it("reads text answers as strings and 204 answers as undefined", async () => {
    vi.stubGlobal("fetch", vi.fn(async () => new Response("# report", { status: 200, headers: { "content-type": "text/markdown; charset=utf-8" } })));
    const report = await api.get("/api/jobs/{job_id}/report", { path: { job_id: "0".repeat(32) } });
    expectTypeOf(report).toBeString();
    expect(report).toBe("# report");

    vi.stubGlobal("fetch", vi.fn(async () => new Response(null, { status: 204 })));
    const gone = await api.del("/api/tunings/{tuning_id}", { path: { tuning_id: "0".repeat(32) } });
    expectTypeOf(gone).toBeUndefined();
    expect(gone).toBeUndefined();
  });
});

describe("wsUrl", () => {
  it("uses ws or wss after the page's protocol", () => {
    expect(wsUrl("/api/jobs/1/events", { protocol: "http:", host: "127.0.0.1:8123" })).toBe("ws://127.0.0.1:8123/api/jobs/1/events");
    expect(wsUrl("/x", { protocol: "https:", host: "h" })).toBe("wss://h/x");
  });
});
