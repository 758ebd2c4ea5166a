// Auto-tune end to end: on the bundled battery data, a deliberately poor EKF setting (R three
// decades too high) is tuned by a 40-trial study run as a job; the trial count grows to done,
// "Apply best" puts the best config into the card's sliders and the quick run's metrics change.
import assert from "node:assert/strict";
import { test } from "node:test";
import path from "node:path";
import { ARTIFACTS, batteryTuneSuite, screenshot } from "./harness.mjs";

const suite = batteryTuneSuite({ height: 1000 });

// enough trials that the panel's 1 s polls see the count between 0 and done even on an idle machine
// (10 trials once finished between two polls)
const N_TRIALS = 40;

test("Tune: auto-tune an EKF card, watch the trials, apply the best config", async (t) => {
  const { server, browser, dataset } = suite;
  t.diagnostic(dataset.note);
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    const metric = page.locator('[data-testid="metrics-table"] td[data-metric="res:U_t"]').first();
    const rBox = page.locator('[data-testid="ekf-R-0"] input[type="text"]');

    // a poor starting point: R up three decades (one slider step per key press)
    await page.locator('[data-testid="ekf-R-0"] input[type="range"]').focus();
    for (let i = 0; i < 60; i++) await page.keyboard.press("ArrowRight");
    await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'));
    await page.waitForTimeout(500);
    await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'));
    const rBefore = Number(await rBox.inputValue());
    const metricBefore = await metric.textContent();

    const panel = page.getByTestId("tuning-panel");
    // the objectives are the model's own answer (its tuning declaration), all of them with truth
    const offered = await panel.getByLabel("Objective").locator("option").evaluateAll((os) => os.map((o) => o.value));
    const battery = await (await fetch(`${server.url}/api/models/battery`)).json();
    assert.deepEqual(offered, battery.objectives.map((o) => o.kind));
    assert.ok(offered.includes("coulomb_soc"), `the cell's Coulomb objective is offered (${offered})`);
    await panel.getByLabel("Objective").selectOption("armse");
    await panel.getByLabel("Trials").fill(String(N_TRIALS));
    await panel.getByRole("button", { name: /^Auto-tune card 1/ }).click();

    // the count grows while the job runs, up to the study's total
    const progress = page.getByTestId("tuning-progress");
    await progress.waitFor({ timeout: 60_000 });
    const seen = [];
    const t0 = Date.now();
    while (Date.now() - t0 < 240_000) {
      const txt = (await progress.textContent()) ?? "";
      const n = Number(txt.split("/")[0]);
      if (seen[seen.length - 1] !== n) seen.push(n);
      const status = await panel.locator(".badge").first().textContent();
      if (status === "succeeded" || status === "failed" || status === "cancelled") {
        assert.equal(status, "succeeded", `the tuning job succeeded (${txt})`);
        break;
      }
      await page.waitForTimeout(250);
    }
    t.diagnostic(`trial counts seen: ${seen.join(", ")}`);
    assert.equal(seen[seen.length - 1], N_TRIALS, "all trials finished");
    assert.ok(seen.length >= 3, `the count was seen growing (${seen.join(", ")})`);
    for (let i = 1; i < seen.length; i++) assert.ok(seen[i] > seen[i - 1], "the count never goes back");

    // the history plot has one point per complete trial
    const points = Number(await page.getByTestId("tuning-history").getAttribute("data-points"));
    assert.ok(points >= N_TRIALS - 2 && points <= N_TRIALS, `history points: ${points}`);
    const study = await page.getByTestId("tuning-study").getAttribute("data-study");
    const view = await (await fetch(`${server.url}/api/tuning/${study}`)).json();
    assert.ok(view.best.value < 1, `the study beat its start (best ${view.best.value})`);
    assert.equal(view.importances.available, view.history.length >= 10);

    await panel.getByRole("button", { name: "Apply best to card 1" }).click();
    await panel.getByText(`applied trial ${view.best.number}`).waitFor();
    const rAfter = Number(await rBox.inputValue());
    assert.ok(Math.abs(rAfter - view.best.config.R[0]) <= 0.01 * view.best.config.R[0], `R slider shows the best R (${rAfter} vs ${view.best.config.R[0]})`);
    assert.notEqual(rAfter, rBefore, "the slider moved");
    await page.waitForFunction((before) => {
      const el = document.querySelector('[data-testid="metrics-table"] td[data-metric="res:U_t"]');
      return el && el.textContent !== before && !document.querySelector('[data-testid="run-status"] .busy');
    }, metricBefore, { timeout: 60_000 });
    const metricAfter = await metric.textContent();
    t.diagnostic(`residual RMSE U_t ${metricBefore} -> ${metricAfter}; R ${rBefore} -> ${rAfter}`);
    assert.notEqual(metricAfter, metricBefore, "the quick run re-ran with the applied config");
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "tune-auto-tune");
    // the sidebar scrolls on its own: the panel gets a picture of its own
    const panel = page.getByTestId("tuning-panel");
    if (await panel.count()) {
      // the sidebar is a sticky scroll box as tall as the window: a tall window shows it all
      await page.setViewportSize({ width: 1366, height: 2600 });
      await panel.screenshot({ path: path.join(ARTIFACTS, "tune-auto-tune-panel.png") }).catch(() => {});
    }
    await page.close();
  }
});

test("Tune: auto-tune with time per sample as a second objective draws the Pareto front", async (t) => {
  const { server, browser } = suite;
  const { page, problems } = await browser.newPage();
  try {
    await suite.openTune(page);
    const panel = page.getByTestId("tuning-panel");
    await panel.getByLabel("Trials").fill("8");
    await panel.getByLabel(/time per sample/).check();
    // keep R where it is: only the covariances P0 and Q are searched
    await panel.locator("details > summary").click();
    await panel.getByRole("checkbox", { name: /R U_t/ }).check();
    await panel.getByRole("button", { name: /^Auto-tune card 1/ }).click();
    await page.waitForFunction(() => /^(succeeded|failed|cancelled)$/.test(document.querySelector('[data-testid="tuning-panel"] .badge')?.textContent ?? ""), null, { timeout: 240_000 });
    assert.equal(await panel.locator(".badge").first().textContent(), "succeeded");
    const study = await page.getByTestId("tuning-study").getAttribute("data-study");
    const view = await (await fetch(`${server.url}/api/tuning/${study}`)).json();
    assert.deepEqual(view.directions, ["minimize", "minimize"]);
    assert.ok(view.trials.every((tr) => !("R[0]" in tr.params)), "R was kept fixed");
    const front = view.pareto.filter((p) => p.value > 0 && p.time_per_sample_s > 0);
    t.diagnostic(`Pareto front: ${front.length} of ${view.trials.length} trials`);
    assert.ok(front.length >= 1);
    await panel.getByTestId("scatter").waitFor();
    assert.equal(await panel.locator('[data-testid="scatter"] circle').count(), front.length);
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    const panel = page.getByTestId("tuning-panel");
    if (await panel.count()) {
      // the sidebar is a sticky scroll box as tall as the window: a tall window shows it all
      await page.setViewportSize({ width: 1366, height: 2600 });
      await panel.screenshot({ path: path.join(ARTIFACTS, "tune-auto-tune-pareto.png") }).catch(() => {});
    }
    await page.close();
  }
});
