// Live traces end to end: an MHE (IPOPT) run submitted from the Tune page on the bundled
// battery data streams its estimate while it runs: the determinate progress bar and the live
// plot grow before the job finishes, then the final result replaces them. The running job's
// page on the Jobs view shows the same live trace and its live Rerun recording.
import assert from "node:assert/strict";
import { test } from "node:test";
import { mkdirSync } from "node:fs";
import path from "node:path";
import { ARTIFACTS, batteryTuneSuite, quickRunRefusals, screenshot, withoutRefusals } from "./harness.mjs";

const suite = batteryTuneSuite();

const LIVE = '[data-testid="live-mhe"]';

/** Samples shown and the job status, read together from the Tune page. */
const readLive = (sel) => {
  const el = document.querySelector(sel);
  const link = document.querySelector('[data-testid="slow-run-mhe"] a[href^="#/jobs"]');
  return { samples: Number(el?.getAttribute("data-samples") ?? -1), done: Number(el?.getAttribute("data-done") ?? -1), total: Number(el?.getAttribute("data-total") ?? -1), status: link?.textContent ?? "" };
};

test("Tune: an IPOPT MHE job's plot grows while it runs, then the result replaces it", async (t) => {
  const { server, browser, dataset } = suite;
  t.diagnostic(dataset.note);
  const { page, problems } = await browser.newPage();
  const refused = quickRunRefusals(page);
  const jobsView = await browser.newPage();
  try {
    await suite.openTune(page);
    await page.getByLabel("Estimator 1 type").selectOption("mhe");
    const card = page.locator('section[aria-label="Estimator 1"]');
    const solver = card.getByLabel(/^solver$/i);
    if (!(await solver.isVisible())) await card.locator("details > summary").first().click();
    await solver.selectOption("ipopt");
    await card.getByRole("button", { name: "Run as a job" }).click();

    // first samples, while the job is still running
    const first = await (await page.waitForFunction(
      ([sel, read]) => {
        const r = new Function("sel", `return (${read})(sel)`)(sel);
        return r.samples > 0 && /running/.test(r.status) ? r : false;
      },
      [LIVE, readLive.toString()],
      { timeout: 180_000, polling: 100 },
    )).jsonValue();
    assert.ok(first.total > first.done, `not finished yet (${first.done}/${first.total})`);
    const bar = page.locator(`${LIVE} progress`);
    assert.equal(Number(await bar.getAttribute("max")), first.total, "a determinate progress bar");
    await page.locator(`${LIVE} canvas`).first().waitFor({ timeout: 30_000 });
    // the settings column scrolls on its own: photograph the live part of the card itself
    mkdirSync(ARTIFACTS, { recursive: true });
    await page.locator('[data-testid="slow-run-mhe"]').screenshot({ path: path.join(ARTIFACTS, "live-tune-mhe-running.png") });

    // the running job on the Jobs page: the same live trace and its live recording
    const href = await page.locator('[data-testid="slow-run-mhe"] a[href^="#/jobs"]').getAttribute("href");
    const jobId = new URLSearchParams(href.split("?")[1]).get("job");
    await jobsView.page.goto(`${server.url}/${href}`);
    const jobLive = jobsView.page.locator('[data-testid="job-live-0"]');
    await jobLive.waitFor({ timeout: 60_000 });
    assert.ok(Number(await jobLive.getAttribute("data-samples")) > 0, "the snapshot brought the trace so far");
    await jobsView.page.locator('[data-testid="job-live-0-plot"] canvas').waitFor({ timeout: 30_000 });
    await jobsView.page.getByRole("button", { name: "Open live recording" }).waitFor();
    const rrdHref = await jobsView.page.locator(".live-recording a[download]").getAttribute("href");
    assert.match(rrdHref, new RegExp(`^/api/runs/${jobId}%3A[^/]+/live\\.rrd$`));
    const magic = await jobsView.page.evaluate(async (u) => {
      const ctl = new AbortController();
      const r = await fetch(u, { signal: ctl.signal });
      const reader = r.body.getReader();
      let got = new Uint8Array();
      while (got.length < 4) {
        const { value, done } = await reader.read();
        if (done) break;
        got = new Uint8Array([...got, ...value]);
      }
      ctl.abort();
      return { status: r.status, magic: String.fromCharCode(...got.slice(0, 4)) };
    }, rrdHref);
    assert.deepEqual(magic, { status: 200, magic: "RRF2" }, "a Rerun recording stream");
    await screenshot(jobsView.page, "live-jobs-running");
    // the embedded viewer follows the growing recording
    await jobsView.page.getByRole("button", { name: "Open live recording" }).click();
    await jobsView.page.locator('[data-testid="live-rerun-viewer"] canvas').waitFor({ timeout: 60_000 });
    await jobsView.page.waitForTimeout(3000); // let the viewer lay out what it has so far
    await screenshot(jobsView.page, "live-jobs-recording");

    // more samples later, still before the job has finished: the plot grows in place
    const later = await (await page.waitForFunction(
      ([sel, read, n]) => {
        const r = new Function("sel", `return (${read})(sel)`)(sel);
        return r.samples > n && /running/.test(r.status) ? r : false;
      },
      [LIVE, readLive.toString(), first.samples],
      { timeout: 180_000, polling: 100 },
    )).jsonValue();
    assert.ok(later.done > first.done, `progress moved (${first.done} -> ${later.done} of ${later.total})`);
    t.diagnostic(`live samples ${first.samples} -> ${later.samples}, done ${first.done} -> ${later.done} of ${later.total}`);

    // the final result replaces the live plot: the page's own plots show the MHE run
    await page.waitForFunction(() => /succeeded/.test(document.querySelector('[data-testid="slow-run-mhe"] a[href^="#/jobs"]')?.textContent ?? ""), null, { timeout: 600_000 });
    await page.locator(LIVE).waitFor({ state: "detached", timeout: 60_000 });
    await page.locator('[data-testid="metrics-table"]').getByText("1 MHE").waitFor({ timeout: 60_000 });
    await screenshot(page, "live-tune-mhe-final");
    // the IPOPT MHE is refused as a quick run (over the cost budget): the card ran it as a job
    assert.ok(refused.length >= 1, "the IPOPT MHE was refused as a quick run");
    assert.deepEqual(withoutRefusals(problems, refused.length), [], "no console errors on the Tune page");
    assert.deepEqual(jobsView.problems, [], "no console errors on the Jobs page");
  } finally {
    await screenshot(page, "live-tune");
    await page.close();
    await jobsView.page.close();
  }
});
