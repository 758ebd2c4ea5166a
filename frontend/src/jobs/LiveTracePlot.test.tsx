import { describe, expect, it } from "vitest";
import { renderToStaticMarkup } from "react-dom/server";
import { LiveTracePlot } from "./LiveTracePlot";
import { mergeChunk, type LiveTrace } from "./liveTrace";
import { traceChunks as events } from "./fixtures/traceEvents";

describe("live trace plot", () => {
  it("shows a determinate progress bar and the samples received so far", () => {
    const tr = events.slice(0, 3).reduce<LiveTrace | undefined>((t, c) => mergeChunk(t, c), undefined)!;
    const html = renderToStaticMarkup(<LiveTracePlot trace={tr} testId="lt" />);
    expect(html).toContain(`data-samples="${tr.k.length}"`);
    expect(html).toContain(`<progress max="${tr.total}" value="${tr.done}">`);
    expect(html).toContain(`${tr.done} of ${tr.total} samples (${Math.round((100 * tr.done) / tr.total)} %)`);
    // SOC is the state shown first on a battery run, with the truth beside it
    expect(html).toMatch(/<option selected="">SOC<\/option>|<option value="SOC" selected="">SOC<\/option>/);
    expect(html).toContain("SOC: live estimate vs truth");
  });

  it("a progress-only run has a bar but no plot", () => {
    const tr: LiveTrace = { run_id: "r", label: "NNMHE", done: 2, total: 8, state_names: [], k: [], t: [], x_hat: [], x_true: null, flags: [], restarts: 0 };
    const html = renderToStaticMarkup(<LiveTracePlot trace={tr} unit="epochs" />);
    expect(html).toContain("2 of 8 epochs (25 %)");
    expect(html).not.toContain("<figure");
  });
});
