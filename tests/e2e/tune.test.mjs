// Tune page end to end: the bundled battery data, the EKF R slider moves, the plot and the
// metrics change, and the page logs no console errors.
import assert from "node:assert/strict";
import { test } from "node:test";
import { batteryTuneSuite, screenshot, waitPlotVersion } from "./harness.mjs";

const suite = batteryTuneSuite();

test("Tune: moving the EKF R slider updates the plot and the metrics", async (t) => {
  const { browser, dataset } = suite;
  t.diagnostic(dataset.note);
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    const plotId = "plot-residual-U_t";
    const v0 = await waitPlotVersion(page, plotId, 0);
    const metric = page.locator('[data-testid="metrics-table"] td[data-metric="res:U_t"]').first();
    const before = await metric.textContent();
    const canvasBefore = await page.locator(`[data-testid="${plotId}"] canvas`).screenshot();

    // R of the EKF: a log slider; ArrowLeft × 40 lowers R by two decades (one change per key)
    const slider = page.locator('[data-testid="ekf-R-0"] input[type="range"]');
    const valueBox = page.locator('[data-testid="ekf-R-0"] input[type="text"]');
    const r0 = await valueBox.inputValue();
    await slider.focus();
    for (let i = 0; i < 40; i++) await page.keyboard.press("ArrowLeft");
    const r1 = await valueBox.inputValue();
    assert.notEqual(r1, r0, "the typed-entry box follows the slider");
    assert.ok(Number(r1) < Number(r0) / 50, `R went down two decades (${r0} -> ${r1})`);

    await waitPlotVersion(page, plotId, v0);
    await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'));
    const after = await metric.textContent();
    const canvasAfter = await page.locator(`[data-testid="${plotId}"] canvas`).screenshot();
    assert.notEqual(after, before, `residual RMSE changed (${before} -> ${after})`);
    assert.ok(!canvasAfter.equals(canvasBefore), "the residual plot was redrawn with different data");
    // the change column says how it moved against the previous setting
    const delta = await page.locator('[data-testid="metrics-table"] td[data-metric="res:U_t"] + td').first().textContent();
    assert.match(delta ?? "", /%/);
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "tune-ekf-r-slider");
    await page.close();
  }
});

test("Tune: Save tuning stores the settings and offers them as a preset", async () => {
  const { server, browser } = suite;
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    await page.getByRole("button", { name: "Save tuning…" }).click();
    await page.getByLabel("Name").fill("e2e low R");
    await page.getByRole("button", { name: "Save", exact: true }).click();
    await page.getByText("saved as “e2e low R”").waitFor({ timeout: 30_000 });
    const stored = await (await fetch(`${server.url}/api/tunings?model=battery`)).json();
    const t = stored.find((x) => x.name === "e2e low R");
    assert.ok(t, "stored on the server");
    assert.equal(t.estimator, "ekf");
    assert.ok(t.metrics?.rmse, "with the metrics of the last run");
    const preset = page.locator('select[id$="-preset"] option', { hasText: "saved: e2e low R" });
    await preset.waitFor({ state: "attached", timeout: 30_000 });
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "tune-save-tuning");
    await page.close();
  }
});
