// Visual regression and accessibility of every page at 1440×900 in Debian chromium.
//
// Each page is opened on a fresh server (bundled datasets only, no jobs), with animations off,
// reduced motion, the light colour scheme and a fixed clock; numbers that vary from run to run
// (timings) are masked. The viewport is compared with tests/e2e/baselines/<page>.png at half
// resolution (720×450, which keeps the files small and forgives sub-pixel font rendering): a
// pixel differs when a channel moves by more than PIXEL_TOLERANCE, and a page fails when more
// than VISUAL_THRESHOLD of its pixels differ. PNGs are decoded and compared in the browser
// (canvas pixel data), so no image library is needed. The diff image of a failure is written
// to tests/e2e/artifacts/visual-<page>-diff.png (changed pixels red).
//
// Update the baselines after an intended change (then look at them and commit them):
//   ESTUNE_UPDATE_BASELINES=1 node --test tests/e2e/visual.test.mjs
//
// Every page is also checked with axe-core (WCAG 2 A/AA rules): any violation fails, colour
// contrast included (the Tune page in both themes: card colours are swatches, not text colours).
import assert from "node:assert/strict";
import { existsSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import { test } from "node:test";
import { ARTIFACTS, ROOT, serverAndBrowser } from "./harness.mjs";

const BASELINES = path.join(ROOT, "tests/e2e/baselines");
const UPDATE = process.env.ESTUNE_UPDATE_BASELINES === "1";
const VISUAL_THRESHOLD = Number(process.env.ESTUNE_VISUAL_THRESHOLD ?? 0.02);
const PIXEL_TOLERANCE = 48;
const require = createRequire(path.join(ROOT, "frontend/package.json"));
const AXE = require.resolve("axe-core/axe.min.js");

/** The pages, how to know each is ready, and what varies between runs (masked). */
const PAGES = [
  { name: "tune", hash: "#/tune?dataset=battery-soc-sim&model=battery", ready: '[data-testid="metrics-table"]', mask: ['[data-testid="metrics-table"]', ".timing", '[data-testid$="-timing"]'], timeout: 240_000 },
  { name: "jobs", hash: "#/jobs", ready: 'section[aria-label="Submit a job"]', waitFn: () => !document.querySelector("#job-example option")?.textContent?.includes("loading") },
  { name: "compare", hash: "#/compare", ready: "main .state-empty, main [data-testid='compare-table']" },
  { name: "datasets", hash: "#/datasets?name=battery-soc-sim", ready: '[data-testid="dataset-detail"]', settle: '[data-testid^="preview-"] canvas' },
  { name: "models", hash: "#/models", ready: "main h1, main h2" },
  { name: "recording", hash: "#/recording", ready: "main .state-empty" },
  { name: "scene", hash: "#/scene", ready: "main .state-empty" },
  { name: "tune-dark", hash: "#/tune?dataset=battery-soc-sim&model=battery", dark: true, ready: '[data-testid="metrics-table"]', mask: ['[data-testid="metrics-table"]', ".timing", '[data-testid$="-timing"]'], timeout: 240_000 },
  { name: "jobs-dark", hash: "#/jobs", dark: true, ready: 'section[aria-label="Submit a job"]', waitFn: () => !document.querySelector("#job-example option")?.textContent?.includes("loading") },
];

const suite = serverAndBrowser({ width: 1440, height: 900 });

/** Open a page in a deterministic state and wait until it has settled. */
async function openPage(page, p) {
  await page.emulateMedia({ colorScheme: p.dark ? "dark" : "light", reducedMotion: "reduce" });
  await page.clock.setFixedTime(new Date("2026-01-01T12:00:00Z"));
  await page.goto(`${suite.server.url}/${p.hash}`);
  await page.locator(p.ready).first().waitFor({ timeout: p.timeout ?? 60_000 });
  if (p.settle) await page.locator(p.settle).first().waitFor({ timeout: 60_000 });
  if (p.waitFn) await page.waitForFunction(p.waitFn, null, { timeout: 30_000 });
  await page.waitForFunction(() => !document.querySelector(".state-loading, .spinner"), null, { timeout: 60_000 });
  await page.evaluate(() => document.fonts?.ready);
  await page.waitForTimeout(400); // plots size themselves to their container on the next frame
}

/** Half-resolution PNG of a full-resolution one (a canvas in the page does the scaling). */
async function halfSize(page, png) {
  const url = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = Math.round(img.width / 2);
    c.height = Math.round(img.height / 2);
    const ctx = c.getContext("2d");
    ctx.imageSmoothingQuality = "high";
    ctx.drawImage(img, 0, 0, c.width, c.height);
    return c.toDataURL("image/png");
  }, png.toString("base64"));
  return Buffer.from(url.split(",")[1], "base64");
}

/** Share of pixels that differ by more than `tol` in any channel, and a diff image. */
async function compare(page, actual, expected, tol) {
  return page.evaluate(
    async ([a64, e64, tol]) => {
      const load = async (b64) => {
        const img = new Image();
        img.src = `data:image/png;base64,${b64}`;
        await img.decode();
        const c = document.createElement("canvas");
        c.width = img.width;
        c.height = img.height;
        const ctx = c.getContext("2d", { willReadFrequently: true });
        ctx.drawImage(img, 0, 0);
        return { w: img.width, h: img.height, data: ctx.getImageData(0, 0, img.width, img.height).data };
      };
      const a = await load(a64);
      const e = await load(e64);
      if (a.w !== e.w || a.h !== e.h) return { share: 1, size: `${a.w}×${a.h} vs baseline ${e.w}×${e.h}`, diff: null };
      const c = document.createElement("canvas");
      c.width = a.w;
      c.height = a.h;
      const ctx = c.getContext("2d");
      const out = ctx.createImageData(a.w, a.h);
      let bad = 0;
      for (let i = 0; i < a.data.length; i += 4) {
        const d = Math.max(Math.abs(a.data[i] - e.data[i]), Math.abs(a.data[i + 1] - e.data[i + 1]), Math.abs(a.data[i + 2] - e.data[i + 2]));
        const grey = (e.data[i] + e.data[i + 1] + e.data[i + 2]) / 3;
        if (d > tol) {
          bad++;
          out.data.set([255, 0, 0, 255], i);
        } else out.data.set([grey, grey, grey, 80], i);
      }
      ctx.putImageData(out, 0, 0);
      return { share: bad / (a.w * a.h), size: `${a.w}×${a.h}`, diff: c.toDataURL("image/png").split(",")[1] };
    },
    [actual.toString("base64"), expected.toString("base64"), tol],
  );
}

/** axe-core on the page: violations by rule. */
async function accessibility(page) {
  await page.addScriptTag({ path: AXE });
  return page.evaluate(async () => {
    const r = await window.axe.run(document, { runOnly: { type: "tag", values: ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"] }, resultTypes: ["violations"] });
    return r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.slice(0, 5).map((n) => n.target.join(" ")), count: v.nodes.length }));
  });
}

for (const p of PAGES) {
  test(`visual + accessibility: ${p.name}`, async (t) => {
    const { page, problems } = await suite.browser.newPage();
    try {
      await openPage(page, p);
      const full = await page.screenshot({ animations: "disabled", caret: "hide", mask: (p.mask ?? []).map((m) => page.locator(m)), maskColor: "#888888" });
      const shot = await halfSize(page, full);
      mkdirSync(ARTIFACTS, { recursive: true });
      writeFileSync(path.join(ARTIFACTS, `visual-${p.name}.png`), full);
      const base = path.join(BASELINES, `${p.name}.png`);
      if (UPDATE || !existsSync(base)) {
        mkdirSync(BASELINES, { recursive: true });
        writeFileSync(base, shot);
        if (!UPDATE) t.diagnostic(`no baseline yet: wrote ${path.relative(ROOT, base)} (look at it and commit it)`);
      } else {
        const r = await compare(page, shot, readFileSync(base), PIXEL_TOLERANCE);
        if (r.diff) writeFileSync(path.join(ARTIFACTS, `visual-${p.name}-diff.png`), Buffer.from(r.diff, "base64"));
        t.diagnostic(`${p.name}: ${(100 * r.share).toFixed(2)} % of ${r.size} pixels differ`);
        assert.ok(
          r.share <= VISUAL_THRESHOLD,
          `${p.name}: ${(100 * r.share).toFixed(2)} % of the pixels differ from ${path.relative(ROOT, base)} (limit ${100 * VISUAL_THRESHOLD} %); see tests/e2e/artifacts/visual-${p.name}-diff.png; after an intended change: ESTUNE_UPDATE_BASELINES=1 node --test tests/e2e/visual.test.mjs`,
        );
      }
      const violations = await accessibility(page);
      assert.deepEqual(violations.map((v) => `${v.id} (${v.impact}): ${v.help} — ${v.count}× e.g. ${v.nodes.join(" | ")}`), [], `${p.name}: accessibility violations`);
      assert.deepEqual(problems, [], `${p.name}: no console errors`);
    } finally {
      await page.close();
    }
  });
}
