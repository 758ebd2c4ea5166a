import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { ApiError } from "../api/client";
import { filenameFrom, requestExport } from "./exportC";

describe("Export C request", () => {
  beforeEach(() => {
    vi.stubGlobal("localStorage", { getItem: () => "tok", setItem: () => undefined, removeItem: () => undefined });
  });
  afterEach(() => vi.unstubAllGlobals());

  it("takes the file name from Content-Disposition, never a path", () => {
    expect(filenameFrom('attachment; filename="estune-ekf-battery.zip"')).toBe("estune-ekf-battery.zip");
    expect(filenameFrom("attachment; filename*=UTF-8''estune%20ukf.zip")).toBe("estune ukf.zip");
    expect(filenameFrom('attachment; filename="../../etc/x.zip"')).toBe("_.._etc_x.zip");
    expect(filenameFrom(null)).toBe("estune-export.zip");
    expect(filenameFrom('attachment; filename=""')).toBe("estune-export.zip");
  });

  it("posts the body with the token and returns the zip bytes untouched", async () => {
    const bytes = new Uint8Array([0x50, 0x4b, 0x03, 0x04, 0xff, 0x00, 0x80]);
    const fetchMock = vi.fn<typeof fetch>(async () => new Response(bytes, { status: 200, headers: { "content-type": "application/zip", "content-disposition": 'attachment; filename="estune-ekf-battery.zip"' } }));
    vi.stubGlobal("fetch", fetchMock);
    const file = await requestExport({ source: "abc" });
    expect(file.filename).toBe("estune-ekf-battery.zip");
    expect(new Uint8Array(await file.blob.arrayBuffer())).toEqual(bytes); // not decoded as text
    const [url, init] = fetchMock.mock.calls[0];
    expect(url).toBe("/api/exports");
    expect(init?.method).toBe("POST");
    expect(JSON.parse(String(init?.body))).toEqual({ source: "abc" });
    expect(new Headers(init?.headers).get("Authorization")).toBe("Bearer tok");
  });

  it("turns the API's JSON error into an ApiError naming the field", async () => {
    const body = { detail: "config.solver: MHE with solver 'ipopt' cannot be exported", errors: [{ field: "config.solver", message: "cannot be exported" }] };
    vi.stubGlobal("fetch", vi.fn(async () => new Response(JSON.stringify(body), { status: 422, headers: { "content-type": "application/json" } })));
    const err = await requestExport({ tuning: { model: "battery", config: { estimator: "mhe" } } }).catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect((err as ApiError).status).toBe(422);
    expect((err as ApiError).detail).toBe(body.detail);
    expect((err as ApiError).errors[0].field).toBe("config.solver");
  });
});
