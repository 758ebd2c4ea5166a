import { describe, expect, it } from "vitest";
import { renderToStaticMarkup } from "react-dom/server";
import { Markdown, type UrlResolver } from "./Markdown";
import armseReport from "../../../docs/results/battery-soc-sim-armse/report.md?raw";

const html = (source: string, resolveUrl?: UrlResolver) => renderToStaticMarkup(<Markdown source={source} resolveUrl={resolveUrl} headingOffset={2} />);

describe("Markdown renderer", () => {
  it("escapes raw HTML instead of rendering it", () => {
    const out = html('<script>alert(1)</script>\n\n<img src=x onerror="alert(1)">\n\n| a |\n|---|\n| <b>x</b> |');
    expect(out).not.toMatch(/<script|<img|<b>/);
    expect(out).toContain("&lt;script&gt;");
    expect(out).toContain("&lt;b&gt;x&lt;/b&gt;");
  });

  it("drops unsafe links and images, keeps their text", () => {
    const out = html("[click](javascript:alert(1)) ![x](data:image/png;base64,AAAA) [ok](https://example.org)");
    expect(out).not.toMatch(/javascript:|data:image/);
    expect(out).toContain("click");
    expect(out).toContain('<a href="https://example.org" target="_blank" rel="noopener noreferrer">ok</a>');
  });

  it("resolves relative figures through the caller and drops what it cannot serve", () => {
    const resolve: UrlResolver = (url, kind) => (kind === "image" && url === "a.png" ? "/api/jobs/j/figures/a.png" : url.startsWith("http") ? url : null);
    const out = html("![first](a.png)\n![second](b.png)\n\nsee [a](a.png)", resolve);
    expect(out).toContain('<figure class="md-figure"><img src="/api/jobs/j/figures/a.png" alt="first" loading="lazy"/><figcaption>first</figcaption></figure>');
    expect(out).not.toContain("b.png\"");
    expect(out).toContain("[figure not available: second]");
    expect(out).not.toMatch(/href="a\.png"/);
  });

  it("renders a real report: shifted headings, a list, tables with numeric cells, figures", () => {
    const figs = new Set(["estimate_noise0.0003.png", "rmse_db_noise0.0003.png"]);
    const out = html(armseReport, (url) => (figs.has(url) ? `/api/jobs/abc/figures/${url}` : null));
    expect(out).toMatch(/^<div class="markdown"><h3>Battery SOC ARMSE/);
    expect(out).toContain("<h4>RMSE sqrt(mean e²), per run: <code>SOC</code></h4>");
    expect(out).toContain("<li>job: <code>battery-soc-sim-armse</code> (reproduces T9.3)</li>");
    expect((out.match(/<table/g) ?? []).length).toBe((armseReport.match(/^\|---/gm) ?? []).length);
    // numeric columns right-aligned (header too), label columns left
    expect(out).toMatch(/<th scope="col" style="text-align:right">noise<\/th>/);
    expect(out).toMatch(/<td class="num" style="text-align:right">3\.000e-04<\/td>/);
    // the Figures section (images on consecutive lines) becomes one figure per image
    expect(out).toContain('<figcaption>estimate_noise0.0003</figcaption>');
    expect(out).toContain('<figcaption>rmse_db_noise0.0003</figcaption>');
    expect(out).toContain('src="/api/jobs/abc/figures/estimate_noise0.0003.png"');
    expect(out).toContain('src="/api/jobs/abc/figures/rmse_db_noise0.0003.png"');
  });
});
