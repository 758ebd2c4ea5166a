import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { figureResolver, loadOutputs } from "./JobOutputs";

function jsonResponse(body: unknown, status = 200): Response {
  return new Response(JSON.stringify(body), { status, headers: { "content-type": "application/json" } });
}

describe("job outputs", () => {
  const JOB = "a".repeat(32);
  beforeEach(() => {
    vi.stubGlobal("localStorage", { getItem: () => null, setItem: () => undefined, removeItem: () => undefined });
  });
  afterEach(() => vi.unstubAllGlobals());

  it("reads the report as text and lists the figures", async () => {
    const fetchMock = vi.fn(async (url: string) =>
      url.endsWith("/report")
        ? new Response("# job\n| noise | EKF |", { status: 200, headers: { "content-type": "text/markdown" } })
        : jsonResponse([{ name: "path.png", url: `/api/jobs/${JOB}/figures/path.png` }]),
    );
    vi.stubGlobal("fetch", fetchMock);
    const out = await loadOutputs(JOB, new AbortController().signal);
    expect(out.report).toBe("# job\n| noise | EKF |");
    expect(out.figures.map((f) => f.name)).toEqual(["path.png"]);
    const urls = fetchMock.mock.calls.map((c) => c[0]);
    expect(urls).toEqual([`/api/jobs/${JOB}/figures`, `/api/jobs/${JOB}/report`]);
  });

  it("treats a missing report (404) as none but surfaces other errors", async () => {
    vi.stubGlobal("fetch", vi.fn(async (url: string) =>
      url.endsWith("/report") ? jsonResponse({ detail: "report: none" }, 404) : jsonResponse([])));
    expect(await loadOutputs(JOB, new AbortController().signal)).toEqual({ report: null, figures: [] });
    vi.stubGlobal("fetch", vi.fn(async (url: string) =>
      url.endsWith("/report") ? jsonResponse({ detail: "boom" }, 500) : jsonResponse([])));
    await expect(loadOutputs(JOB, new AbortController().signal)).rejects.toThrow(/boom/);
  });

  it("maps the report's relative figure names to the job's artifact URLs and drops other files", () => {
    const resolve = figureResolver([{ name: "rmse_db_noise0.png", url: `/api/jobs/${JOB}/figures/rmse_db_noise0.png` }]);
    expect(resolve("rmse_db_noise0.png", "image")).toBe(`/api/jobs/${JOB}/figures/rmse_db_noise0.png`);
    expect(resolve("./rmse_db_noise0.png", "link")).toBe(`/api/jobs/${JOB}/figures/rmse_db_noise0.png`);
    expect(resolve("results.json", "link")).toBeNull();
    expect(resolve("../../etc/passwd", "image")).toBeNull();
    expect(resolve("https://example.org/paper.pdf", "link")).toBe("https://example.org/paper.pdf");
  });
});
