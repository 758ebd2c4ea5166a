// Every page at a laptop (1366) and a desktop (1920) width: renders, logs no console errors,
// and every control has an accessible name (keyboard and screen-reader users can reach it).
import assert from "node:assert/strict";
import { after, before, test } from "node:test";
import { screenshot, startBrowser, startServer } from "./harness.mjs";

const PAGES = [
  { hash: "#/tune", ready: '[data-testid="metrics-table"]' },
  { hash: "#/jobs", ready: 'textarea.code' },
  { hash: "#/compare", ready: '.state-empty, [data-testid="compare-table"]' },
  { hash: "#/datasets", ready: '[data-testid="dataset-list"], .state-empty' },
  { hash: "#/datasets?name=battery-soc-sim", ready: '[data-testid="dataset-detail"], .state-error' },
  { hash: "#/models", ready: '[data-testid="model-list"]' },
  { hash: "#/models?name=battery", ready: '[data-testid="model-summary"]' },
  { hash: "#/recording", ready: ".state-empty" },
  { hash: "#/scene", ready: ".state-empty" },
];

let server;
const browsers = {};

before(async () => {
  server = await startServer();
  for (const w of [1366, 1920]) browsers[w] = await startBrowser({ width: w, height: 1000 });
});

after(async () => {
  for (const b of Object.values(browsers)) await b.close();
  await server?.stop();
});

function unnamedControls() {
  const out = [];
  for (const el of document.querySelectorAll("input, select, textarea, button")) {
    if (el.closest(".uplot") || el.type === "hidden") continue;
    const name =
      el.getAttribute("aria-label") ||
      el.getAttribute("aria-labelledby") ||
      (el.labels && el.labels.length ? el.labels[0].textContent : "") ||
      (el.tagName === "BUTTON" ? el.textContent : "") ||
      el.getAttribute("title");
    if (!name || !name.trim()) out.push(el.outerHTML.slice(0, 120));
  }
  return out;
}

for (const width of [1366, 1920]) {
  for (const p of PAGES) {
    test(`${p.hash} at ${width} px`, async () => {
      const { page, problems } = await browsers[width].newPage();
      const shot = `page-${p.hash.replace(/[#/?=&]+/g, "-").replace(/^-|-$/g, "")}-${width}`;
      try {
        await page.goto(`${server.url}/${p.hash}`);
        await page.locator(p.ready).first().waitFor({ timeout: 180_000 });
        await page.waitForTimeout(500);
        assert.deepEqual(await page.evaluate(unnamedControls), [], "every control has an accessible name");
        // nothing wider than the window (readable without sideways scrolling)
        const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
        assert.ok(overflow <= 1, `page is ${overflow} px wider than the window`);
        assert.deepEqual(problems, [], "no console errors");
      } finally {
        await screenshot(page, shot);
        await page.close();
      }
    });
  }
}
