// Tune page as an instrument (issue 14): the session survives a reload and Back/Forward, a
// pinned baseline is what the change column compares with, a failed card shows its error, the
// Gauss–Newton MHE re-runs live from its N slider, zoom is linked across plots, and PNG, CSV
// and session downloads work. Chromium at 1440×900.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";
import { batteryTuneSuite, screenshot, waitPlotVersion } from "./harness.mjs";

const suite = batteryTuneSuite({ width: 1440, height: 900 });
const TABLE = '[data-testid="metrics-table"]';

/** The session part of the URL, decoded. */
async function session(page) {
  return page.evaluate(() => {
    const q = new URLSearchParams(location.hash.split("?")[1] ?? "");
    const s = q.get("s");
    if (!s) return null;
    const b64 = s.replace(/-/g, "+").replace(/_/g, "/");
    const bin = atob(b64 + "=".repeat((4 - (b64.length % 4)) % 4));
    return JSON.parse(new TextDecoder().decode(Uint8Array.from(bin, (c) => c.charCodeAt(0))));
  });
}

async function idle(page) {
  await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'), null, { timeout: 120_000 });
}

async function stepSlider(page, testId, key, n) {
  await page.locator(`[data-testid="${testId}"] input[type="range"]`).focus();
  for (let i = 0; i < n; i++) await page.keyboard.press(key);
}

test("Tune session: reload restores it, Back/Forward step through it, the pinned run is the baseline", async (t) => {
  const { browser, dataset } = suite;
  t.diagnostic(dataset.note);
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    await idle(page);
    const s0 = await session(page);
    assert.ok(s0, "the URL holds the session");
    assert.equal(s0.v, 1);
    assert.equal(s0.cards.length, 1);
    assert.equal(s0.cards[0].estimator, "ekf");
    const preset = page.locator('select[id$="-preset"]').first();
    assert.equal(await preset.getAttribute("data-modified"), "false", "fresh preset is not modified");

    // pin the first run, then move R: the change column compares with the pinned run
    await page.getByTestId("pin-1").click();
    const rmseCell = page.locator(`${TABLE} td[data-metric="rmse:SOC"]`).first();
    const pinnedValue = await rmseCell.textContent();
    await stepSlider(page, "ekf-R-0", "ArrowLeft", 30);
    await page.waitForTimeout(300);
    await idle(page);
    await stepSlider(page, "ekf-R-0", "ArrowLeft", 10);
    await page.waitForTimeout(300);
    await idle(page);
    assert.equal(await preset.getAttribute("data-modified"), "true", "edited preset says modified");
    await page.getByTestId("preset-modified-1").waitFor();
    const s1 = await session(page);
    assert.equal(s1.cards[0].baseline.pinned, true, "the pin is in the session");
    const pinnedRmse = s1.cards[0].baseline.metrics.rmse.SOC;
    const nowText = await rmseCell.textContent();
    const now = Number(nowText);
    const delta = await page.locator(`${TABLE} td[data-metric="rmse:SOC"] + td`).first().textContent();
    const expected = ((now - pinnedRmse) / Math.abs(pinnedRmse)) * 100;
    const shown = Number((delta ?? "").replace(/[ %+]/g, ""));
    assert.ok(Math.abs(shown - expected) <= Math.max(0.05 * Math.abs(expected), 0.6),
      `change ${delta} is against the pinned run (${pinnedValue} -> ${nowText}, expected ${expected.toFixed(2)} %)`);
    assert.match(await page.locator(`${TABLE} thead th`).nth(1).textContent(), /vs pinned/);

    // a second card, then reload: both cards, the edited R and the pin come back
    await page.getByRole("toolbar", { name: "Main actions" }).getByRole("button", { name: /Add estimator/ }).click();
    await page.locator('section[aria-label="Estimator 2"]').waitFor();
    await page.waitForFunction(() => document.querySelectorAll('[data-testid="metrics-table"] thead th').length >= 3, null, { timeout: 120_000 });
    await idle(page);
    const s2 = await session(page);
    assert.equal(s2.cards.length, 2);
    const rBefore = await page.locator('[data-testid="ekf-R-0"] input[type="text"]').inputValue();
    await page.reload();
    await page.waitForSelector(TABLE, { timeout: 120_000 });
    await page.locator('section[aria-label="Estimator 2"]').waitFor();
    assert.equal(await page.locator('[data-testid="ekf-R-0"] input[type="text"]').inputValue(), rBefore, "R survives the reload");
    assert.match(await page.locator(`${TABLE} thead th`).nth(1).textContent(), /vs pinned/, "the pin survives the reload");

    // local storage: the bare #/tune link (as the nav bar has it) restores the same session
    await page.goto(page.url().split("#")[0] + "#/jobs");
    await page.goto(page.url().split("#")[0] + "#/tune");
    await page.locator('section[aria-label="Estimator 2"]').waitFor({ timeout: 60_000 });

    // Back: past #/jobs to the two cards, then to the single (pinned) card; Forward: two again
    await page.goBack();
    await page.waitForFunction(() => location.hash.startsWith("#/jobs"), null, { timeout: 30_000 });
    await page.goBack();
    await page.locator('section[aria-label="Estimator 2"]').waitFor({ timeout: 30_000 });
    assert.equal((await session(page)).cards.length, 2);
    await page.goBack();
    await page.waitForFunction(() => !document.querySelector('section[aria-label="Estimator 2"]'), null, { timeout: 30_000 });
    const back = await session(page);
    assert.equal(back.cards.length, 1, "Back returns to the single card");
    assert.equal(back.cards[0].baseline.pinned, true, "…with its pinned baseline");
    await idle(page);
    assert.match(await page.locator(`${TABLE} thead th`).nth(1).textContent(), /vs pinned/);
    await page.goForward();
    await page.locator('section[aria-label="Estimator 2"]').waitFor({ timeout: 30_000 });
    assert.equal((await session(page)).cards.length, 2, "Forward brings the second card back");
    await idle(page);
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "tune-session");
    await page.close();
  }
});

test("Tune: a card whose run fails shows the server's message", async () => {
  const { browser, server, dataset } = suite;
  const { page, problems } = await browser.newPage();
  try {
    // a shared link whose card carries a key the estimator refuses
    const s = { v: 1, dataset: dataset.name, model: "battery", plots: {},
      cards: [{ estimator: "ekf", color: "#1f77b4", config: { estimator: "ekf", P0: [1e-4, 1e-3, 1e-4, 1e-4, 1e4], Q: [1e-10, 1e-12, 1e-10, 1e-10, 1e-2], R: [1e-3], bogus_setting: 1 } }] };
    const enc = Buffer.from(JSON.stringify(s)).toString("base64url");
    await page.goto(`${server.url}/#/tune?dataset=${dataset.name}&model=battery&s=${enc}`);
    const err = page.getByTestId("card-error-1");
    await err.waitFor({ timeout: 120_000 });
    assert.match(await err.textContent(), /bogus_setting/);
    assert.match(await page.getByTestId("run-errors").textContent(), /Card 1 \(EKF\) failed: .*bogus_setting/);
    // LS is not offered for a model without a regressor (GET /api/models says which are)
    const options = await page.getByLabel("Estimator 1 type").locator("option").allTextContents();
    assert.ok(!options.some((o) => /^LS\b/.test(o)), `no LS for the battery: ${options}`);
    assert.deepEqual(problems.filter((p) => !/status of 422/.test(p)), [], "no console errors but the refused request");
  } finally {
    await screenshot(page, "tune-failed-card");
    await page.close();
  }
});

test("Tune: the Gauss–Newton MHE runs live from its N slider; N sweep; linked zoom; downloads", async (t) => {
  const { browser } = suite;
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    await idle(page);
    await page.getByLabel("Estimator 1 type").selectOption("mhe");
    const card = page.locator('section[aria-label="Estimator 1"]');
    const solver = card.getByLabel(/^solver$/i);
    if (!(await solver.isVisible())) await card.locator("details > summary").first().click();
    if ((await solver.inputValue()) !== "gn") await solver.selectOption("gn");
    await page.waitForFunction(() => /1 MHE/.test(document.querySelector('[data-testid="metrics-table"] thead')?.textContent ?? ""), null, { timeout: 240_000 });
    await idle(page);
    assert.equal(await card.locator(".slow-run").count(), 0, "a quick run, no job button");
    const plot = "plot-residual-U_t";
    let v = await waitPlotVersion(page, plot, 0);
    // the MHE has h(x̂) and residuals too
    await page.getByTestId("plot-output-U_t").waitFor();

    // N slider: each step re-runs the MHE; time it from the key press to the new plot
    const nSlider = card.getByRole("slider", { name: /^N\b/ });
    const times = [];
    for (let i = 0; i < 3; i++) {
      const t0 = Date.now();
      await nSlider.focus();
      await page.keyboard.press(i % 2 ? "ArrowLeft" : "ArrowRight");
      v = await waitPlotVersion(page, plot, v, 240_000);
      await idle(page);
      times.push(Date.now() - t0);
    }
    t.diagnostic(`MHE gn N slider to plot: ${times.join(", ")} ms (first ones may compile)`);
    const cfg = (await session(page)).cards[0].config;
    assert.equal(cfg.solver, "gn");

    // N sweep: ARMSE and time per sample against N
    await page.getByTestId("n-sweep-1").click();
    await page.waitForFunction(() => Number(document.querySelector('[data-testid="n-sweep-result-1"]')?.getAttribute("data-points") ?? 0) >= 3, null, { timeout: 600_000 });
    await page.waitForFunction(() => !/N = /.test(document.querySelector('[data-testid="n-sweep-1"]')?.textContent ?? "N = "), null, { timeout: 600_000 });
    await page.getByTestId("n-sweep-time-1").waitFor();

    // linked zoom: a drag on one plot zooms every time plot
    const a = page.getByTestId("plot-state-SOC");
    const b = page.getByTestId(plot);
    await a.scrollIntoViewIfNeeded();
    const over = a.locator(".u-over");
    const box = await over.boundingBox();
    const fullB = Number(await b.getAttribute("data-xmax")) - Number(await b.getAttribute("data-xmin"));
    await page.mouse.move(box.x + box.width * 0.3, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height / 2, { steps: 5 });
    await page.mouse.up();
    await page.waitForFunction(([id, full]) => {
      const f = document.querySelector(`[data-testid="${id}"]`);
      return Number(f.getAttribute("data-xmax")) - Number(f.getAttribute("data-xmin")) < 0.5 * full;
    }, [plot, fullB], { timeout: 10_000 });
    const spanA = Number(await a.getAttribute("data-xmax")) - Number(await a.getAttribute("data-xmin"));
    const spanB = Number(await b.getAttribute("data-xmax")) - Number(await b.getAttribute("data-xmin"));
    assert.ok(Math.abs(spanA - spanB) <= 1e-6 * Math.max(1, spanA), `same window (${spanA} vs ${spanB})`);
    await screenshot(page, "tune-mhe-live-zoomed");

    // downloads: PNG and CSV of a plot, the whole session as JSON
    const [png] = await Promise.all([page.waitForEvent("download"), a.getByRole("button", { name: /as PNG/ }).click()]);
    assert.match(png.suggestedFilename(), /\.png$/);
    const pngBytes = readFileSync(await png.path());
    assert.deepEqual([...pngBytes.subarray(0, 4)], [0x89, 0x50, 0x4e, 0x47], "a PNG file");
    const [csv] = await Promise.all([page.waitForEvent("download"), a.getByRole("button", { name: /as CSV/ }).click()]);
    const csvText = readFileSync(await csv.path(), "utf8");
    assert.match(csvText.split("\n")[0], /^time \[[sh]\],.*1 MHE/);
    assert.ok(csvText.split("\n").length > 50, "one row per plotted point");
    const [sess] = await Promise.all([page.waitForEvent("download"), page.getByTestId("download-session").click()]);
    const doc = JSON.parse(readFileSync(await sess.path(), "utf8"));
    assert.equal(doc.format, "estune-tune-session");
    assert.equal(doc.cards[0].estimator, "mhe");
    assert.ok(doc.cards[0].result.traces.channels.some((c) => c.role === "residual"), "traces in the session file");
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "tune-mhe-live");
    await page.close();
  }
});
