import { describe, expect, it } from "vitest";
import { renderToStaticMarkup } from "react-dom/server";
import { ExportButton } from "./ExportButton";

describe("Export C button", () => {
  it("an estimator without an export path: focusable, aria-disabled, with the reason as tooltip and description", () => {
    const html = renderToStaticMarkup(<ExportButton body={() => ({ source: "x" })} disabledReason="rls has no c export path" testId="e" />);
    expect(html).toContain('aria-disabled="true"');
    expect(html).not.toMatch(/<button[^>]* disabled=""/); // stays reachable by keyboard
    expect(html).toContain('title="Cannot export: rls has no c export path"');
    const id = /aria-describedby="([^"]+)"/.exec(html)?.[1];
    expect(id).toBeTruthy();
    expect(html).toContain(`id="${id}" class="visually-hidden">Cannot export: rls has no c export path</span>`);
  });

  it("an exportable one is a plain button", () => {
    const html = renderToStaticMarkup(<ExportButton body={() => ({ source: "x" })} />);
    expect(html).not.toContain("aria-disabled");
    expect(html).toContain(">Export C</button>");
  });
});
