// Jobs end to end: submit a small MHE job from the browser, watch it finish over the live
// WebSocket, read its report (table and rendered report.md with its figures), open a run's
// recording in the embedded Rerun viewer, compare its runs and export one as C.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";
import { screenshot, serverAndBrowser } from "./harness.mjs";

// small enough to finish in seconds: 60 samples, 2 realisations, EKF and MHE (N = 5)
const TINY_MHE_JOB = `job: e2e-tiny-mhe
title: "Tiny MHE job (browser test)"
model: {name: battery, Ts: 10.0}
dataset:
  simulate: battery-soc
  options: {duration: 600.0, soc0: 0.9}
noise: [0.0003]
realisations: 2
x0:
  fixed: [0.0, 0.9, 0.05, 0.05, 500.0]
estimators:
  - estimator: ekf
    label: EKF
    config: {P0: [0.1, 0.01, 1.0e-5, 1.0e-5, 1.0e+4], Q: [1.0e-2, 1.0e-12, 1.0e-6, 1.0e-6, 1.0e-2], R: [1.0e-3]}
  - estimator: mhe
    label: MHE N=5
    config: {N: 5}
metrics:
  variables: [SOC, U_t]
  armse_last: 10
`;

const suite = serverAndBrowser({ width: 1366, height: 900 });

test("Jobs: submit an MHE job, watch it finish, open a run's recording, compare its runs", async () => {
  const { page, problems } = await suite.browser.newPage();
  try {
    await page.goto(`${suite.server.url}/#/jobs`);
    await page.locator("textarea.code").fill(TINY_MHE_JOB);
    await page.getByRole("button", { name: "Submit job" }).click();
    const detail = page.locator('[data-testid="job-detail"]');
    await detail.waitFor({ timeout: 30_000 });
    // one source of truth: sample the list row and the detail every 50 ms while the job runs
    await page.evaluate(() => {
      window.__mismatch = [];
      window.__samples = 0;
      window.__timer = setInterval(() => {
        const prog = document.querySelector('[data-testid="job-progress"]');
        const id = new URLSearchParams(location.hash.split("?")[1] ?? "").get("job");
        const row = document.querySelector(`[data-testid="job-list"] tr[data-job="${id}"]`);
        if (!prog || !row) return;
        window.__samples++;
        const list = row.querySelector('[data-testid="job-list-count"]').textContent;
        const want = `${prog.dataset.done}/${prog.dataset.total}`;
        const status = document.querySelector('[data-testid="job-detail"]').dataset.status;
        if (list !== want || row.dataset.status !== status) window.__mismatch.push(`list ${list} ${row.dataset.status} vs detail ${want} ${status}`);
      }, 50);
    });
    await page.waitForFunction(
      () => ["succeeded", "failed", "cancelled"].includes(document.querySelector('[data-testid="job-detail"]')?.getAttribute("data-status") ?? ""),
      null,
      { timeout: 300_000 },
    );
    assert.equal(await detail.getAttribute("data-status"), "succeeded");
    await page.waitForTimeout(300);
    const agreement = await page.evaluate(() => {
      clearInterval(window.__timer);
      return { mismatch: window.__mismatch, samples: window.__samples };
    });
    assert.ok(agreement.samples > 5, `the list and the detail were compared (${agreement.samples} samples)`);
    assert.deepEqual(agreement.mismatch, [], "the job list and the detail never disagree");
    assert.equal(await page.locator('[data-testid="job-progress"]').getAttribute("data-done"), "4");
    // the runs table agrees too: every run of the finished job reads succeeded, none running
    await page.waitForFunction(() => document.querySelectorAll('[data-testid="job-runs"] tbody tr').length === 4, null, { timeout: 30_000 });
    assert.deepEqual(
      [...new Set(await page.locator('[data-testid="job-runs"] tbody tr').evaluateAll((rows) => rows.map((r) => r.dataset.status)))],
      ["succeeded"],
    );
    const log = (await page.locator('[data-testid="job-log"]').textContent()) ?? "";
    assert.match(log, /finished: 4 succeeded, 0 failed/);
    // the report lists our ARMSE per estimator
    const report = page.locator('[data-testid="job-report"]');
    await report.waitFor({ timeout: 30_000 });
    const reportText = (await report.textContent()) ?? "";
    assert.match(reportText, /MHE N=5/);
    assert.match(reportText, /ARMSE \(last S\+1\)/, "no published values here: the report opens on the conventional ARMSE");
    // report.md rendered as formatted content: headings, tables, figures loaded from the job
    const md = page.locator('[data-testid="job-report-md"]');
    await md.waitFor({ timeout: 30_000 });
    assert.ok((await md.locator("h3").count()) >= 1, "the report title is a heading");
    assert.ok((await md.locator("table.md-table").count()) >= 1, "the report's tables are tables");
    assert.match((await md.locator("table.md-table").first().textContent()) ?? "", /MHE N=5/);
    const imgs = md.locator("figure.md-figure img");
    assert.ok((await imgs.count()) >= 1, "the report embeds its figures");
    await imgs.first().scrollIntoViewIfNeeded();
    await page.waitForFunction(() => {
      const im = document.querySelector('[data-testid="job-report-md"] figure.md-figure img');
      return im && im.complete && im.naturalWidth > 0;
    }, null, { timeout: 30_000 });
    assert.equal(await md.locator("pre.report-md").count(), 0, "not preformatted text");
    await screenshot(page, "jobs-mhe-finished");

    // open the recording of the first MHE run
    const mheRow = page.locator('[data-testid="job-runs"] tr', { hasText: "MHE N=5" }).first();
    await mheRow.getByRole("link", { name: "open" }).click();
    await page.locator('[data-testid="rrd-download"]').waitFor({ timeout: 60_000 });
    // the page names the run and its job, and offers the job's other runs
    const recTitle = page.locator('[data-testid="recording-title"]');
    await page.waitForFunction(() => /e2e-tiny-mhe/.test(document.querySelector('[data-testid="recording-title"]')?.textContent ?? ""), null, { timeout: 30_000 });
    assert.match((await recTitle.textContent()) ?? "", /MHE N=5 · seed \d+ · noise 0\.0003.*job e2e-tiny-mhe/);
    const picker = page.locator('[data-testid="recording-picker"]');
    assert.equal(await picker.locator("option").count(), 5, "the job's comparison and its 4 runs");
    const href = await page.locator('[data-testid="rrd-download"]').getAttribute("href");
    const rrd = await page.evaluate(async (u) => {
      const r = await fetch(u);
      const b = new Uint8Array(await r.arrayBuffer());
      return { status: r.status, type: r.headers.get("content-type"), magic: String.fromCharCode(...b.slice(0, 4)), size: b.length };
    }, href);
    assert.equal(rrd.status, 200);
    assert.equal(rrd.magic, "RRF2", "a Rerun recording file");
    assert.ok(rrd.size > 1000);
    await page.locator('[data-testid="rerun-viewer"] canvas').waitFor({ timeout: 120_000 });
    await page.waitForTimeout(3000); // let the viewer load and lay out the recording
    await screenshot(page, "jobs-recording");
    // the picker opens another run of the job
    const ekfOption = await picker.locator("option", { hasText: "EKF" }).first().getAttribute("value");
    await picker.selectOption(ekfOption);
    await page.waitForFunction(() => /EKF · seed/.test(document.querySelector('[data-testid="recording-title"]')?.textContent ?? ""), null, { timeout: 30_000 });
    assert.match(page.url(), /run=/);

    // the finished job's runs are in the comparison store: table, scatter, RMSE(t) overlay
    await page.goto(`${suite.server.url}/#/compare?metric=armse&variable=SOC`);
    const table = page.locator('[data-testid="compare-table"]');
    await table.waitFor({ timeout: 30_000 });
    const labels = await table.locator("tbody tr:not(.group-row)").allTextContents();
    assert.equal(labels.length, 2, "EKF and MHE rows for SOC");
    assert.equal(await page.locator('[data-testid="scatter"] circle').count(), 2);
    // grouped by variable, simulated data named by its simulator and noise, "best" defined
    assert.equal(await table.locator('[data-testid="compare-group"]').count(), 1, "one variable group (SOC)");
    assert.match((await table.locator("tbody tr:not(.group-row) td").nth(1).textContent()) ?? "", /^battery-soc \(simulated, noise 0\.0003\)$/);
    assert.match((await page.getByTestId("best-definition").textContent()) ?? "", /lowest ARMSE/);
    const means = await table.locator('[data-testid="compare-mean"]').allTextContents();
    const bestRows = table.locator("tr.best-row");
    assert.equal(await bestRows.count(), 1, "one best row of the two");
    const bestMean = Number.parseFloat((await bestRows.locator('[data-testid="compare-mean"]').textContent()) ?? "");
    assert.equal(bestMean, Math.min(...means.map((m) => Number.parseFloat(m))), "the best row has the lowest ARMSE, never the worst");
    // units from the model: U_t in volts
    await page.goto(`${suite.server.url}/#/compare?metric=armse&variable=U_t`);
    await page.locator('[data-testid="compare-group"][data-variable="U_t"]').waitFor({ timeout: 30_000 });
    assert.match((await page.locator('[data-testid="compare-group"]').textContent()) ?? "", /^U_t \[V\]/);
    assert.match((await page.locator('[data-testid="compare-mean"]').first().textContent()) ?? "", / V$/);
    // scatter labels show on hover only
    assert.equal(await page.locator('[data-testid="scatter-label"]').count(), 0);
    await page.locator('[data-testid="scatter-point"]').first().hover();
    await page.locator('[data-testid="scatter-label"]').waitFor();
    await screenshot(page, "jobs-compare-units");
    await page.goto(`${suite.server.url}/#/compare?metric=armse&variable=SOC`);
    await table.waitFor({ timeout: 30_000 });
    await table.locator("tbody tr input[type=checkbox]").first().check();
    await page.locator('[data-testid="compare-rmse"] canvas').waitFor({ timeout: 60_000 });
    assert.match(page.url(), /sel=/, "the selection is part of the shareable URL");

    // Export C of saved tunings on the Compare page: the EKF's zip downloads; the IPOPT MHE's
    // refusal shows inline beside its button. (Rows of runs on simulated data, like this job's,
    // are refused by the server: the export needs a stored dataset; see the report.)
    for (const t of [
      { name: "e2e EKF", model: "battery", dataset: "battery-soc-sim", config: { estimator: "ekf", P0: [1e-3, 1e-4, 1e-3, 1e-3, 1e6], Q: [1e-5, 1e-9, 1e-8, 1e-8, 10], R: [1e-3] } },
      { name: "e2e MHE ipopt", model: "battery", dataset: "battery-soc-sim", config: { estimator: "mhe", N: 5, solver: "ipopt" } },
    ]) {
      const r = await fetch(`${suite.server.url}/api/tunings`, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(t) });
      assert.equal(r.status, 201, await r.text());
    }
    await page.reload();
    const saved = page.locator('[data-testid="saved-tunings"]');
    await saved.waitFor({ timeout: 30_000 });
    const ekfRow = saved.locator("tbody tr", { hasText: "e2e EKF" });
    const [download] = await Promise.all([page.waitForEvent("download", { timeout: 180_000 }), ekfRow.getByRole("button", { name: "Export C" }).click()]);
    assert.match(download.suggestedFilename(), /^estune-ekf-battery\.zip$/);
    const zip = readFileSync(await download.path());
    assert.equal(zip.subarray(0, 4).toString("latin1"), "PK\x03\x04", "a zip archive");
    assert.ok(zip.includes("manifest.json"), "with its manifest");
    const mheTuning = saved.locator("tbody tr", { hasText: "e2e MHE ipopt" });
    await mheTuning.getByRole("button", { name: "Export C" }).click();
    const refusal = mheTuning.locator('[data-testid$="-error"]');
    await refusal.waitFor({ timeout: 60_000 });
    assert.match((await refusal.textContent()) ?? "", /cannot be exported/);
    await refusal.scrollIntoViewIfNeeded();
    await screenshot(page, "jobs-compare-export");
    const refused = /Failed to load resource: the server responded with a status of 422/;
    assert.equal(problems.filter((p) => refused.test(p)).length, 1, "the one expected 422");
    assert.deepEqual(problems.filter((p) => !refused.test(p)), [], "no console errors");
  } finally {
    await screenshot(page, "jobs-compare");
    await page.close();
  }
});
