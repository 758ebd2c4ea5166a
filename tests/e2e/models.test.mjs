// Own systems end to end, with no Python written: on the Models page a pasted model file is
// checked as it is typed (a broken line is named and highlighted, the fixed file summarised),
// saved, simulated (plots), saved as a dataset and tuned on in the Tune page (an EKF runs, a
// slider move re-runs it, Export C downloads its C code). And a model-first CSV import on the
// Datasets page: roles from the model's channel names, a parameter set in the panel (a bad
// value is refused beside it) and carried by the stored dataset.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";
import { screenshot, serverAndBrowser, waitPlotVersion } from "./harness.mjs";

// the example (frontend/src/models/example.ts fills the same text via "New from example")
const MODEL = `name: mass_spring
title: Mass-spring-damper with unknown stiffness
default_Ts: 0.01
states:
  - {name: x, unit: m}
  - {name: v, unit: m/s}
  - {name: k, unit: N/m, lower: 0, nominal: 100, description: "stiffness (augmented parameter)"}
inputs:
  - {name: F, unit: N}
outputs:
  - {name: x_meas, unit: m}
params:
  m: {value: 1.0, unit: kg}
  c: {value: 0.5, unit: N s/m}
rhs:
  x: v
  v: (F - c*v - k*x)/m
  k: 0
output:
  x_meas: x
`;

/** File names in a zip's central directory (PK\x01\x02 records). */
function zipNames(buf) {
  const names = [];
  for (let i = buf.indexOf("PK\x01\x02"); i >= 0; i = buf.indexOf("PK\x01\x02", i + 4)) {
    const n = buf.readUInt16LE(i + 28);
    names.push(buf.subarray(i + 46, i + 46 + n).toString("utf8"));
  }
  return names;
}

const suite = serverAndBrowser({ width: 1440, height: 900 });

test("Models: paste, validate as you type, save, simulate, save as dataset, tune an EKF on it, export C", async () => {
  const { page, problems } = await suite.browser.newPage();
  try {
    await page.goto(`${suite.server.url}/#/models`);
    await page.locator('[data-testid="model-list"]').getByText("battery", { exact: true }).waitFor();
    const editor = page.locator("#model-text");

    // a broken line: an unknown name in v's equation; the error names line 17 and the symbol
    await editor.fill(MODEL.replace("(F - c*v - k*x)/m", "(F - c*v - kk*x)/m"));
    const errors = page.locator('[data-testid="model-errors"]');
    await errors.waitFor({ timeout: 30_000 });
    const item = errors.locator("li").first();
    assert.equal(await item.getAttribute("data-line"), "17");
    assert.match((await item.textContent()) ?? "", /line 17.*rhs\.v.*'kk'/);
    assert.equal(await page.locator('.code-row.err[data-line="17"]').count(), 1, "line 17 highlighted");
    assert.equal(await page.getByRole("button", { name: "Save", exact: true }).isDisabled(), true, "no save while invalid");
    await screenshot(page, "models-error");

    // fixed: the parsed summary with units
    await editor.fill(MODEL);
    await page.locator('[data-testid="model-valid"]').waitFor({ timeout: 30_000 });
    assert.match((await page.locator('[data-testid="model-valid"]').textContent()) ?? "", /mass_spring — 3 states, 1 inputs, 1 outputs/);
    const states = page.locator('[data-testid="editor-summary-states"]');
    assert.match((await states.textContent()) ?? "", /kN\/m0—100stiffness/);
    assert.match((await page.locator('[data-testid="editor-summary-params"]').textContent()) ?? "", /c0\.5N s\/m/);
    assert.equal(await page.locator(".code-row.err").count(), 0);

    // save: stored as a user model
    await page.getByRole("button", { name: "Save", exact: true }).click();
    await page.locator('[data-testid="model-saved"]').waitFor({ timeout: 30_000 });
    const listed = await (await fetch(`${suite.server.url}/api/models`)).json();
    const ms = listed.find((m) => m.name === "mass_spring");
    assert.equal(ms?.source, "user");
    await page.waitForFunction(() => location.hash.includes("name=mass_spring"));
    await page.locator('[data-testid="model-list"]').getByText("mass_spring", { exact: true }).waitFor();
    await page.getByRole("heading", { name: /Saved model/ }).waitFor();

    // simulate: a steps force, 8 s, noise 2 %
    const sim = page.locator('[data-testid="simulate-panel"]');
    await sim.getByLabel("duration [s]").fill("8");
    await sim.getByLabel("noise (× rms)").fill("0.02");
    await sim.getByLabel("profile of F").selectOption("steps");
    await sim.getByLabel("F times [s]").fill("0, 1, 4");
    await sim.getByLabel("F values").fill("0, 5");
    await sim.getByRole("button", { name: "Simulate" }).click();
    // a form error names the field and sends nothing
    assert.match((await sim.locator('[data-testid="sim-form-error"]').textContent()) ?? "", /^inputs\.F\.values: 2 values for 3 times/);
    await sim.getByLabel("F values").fill("0, 5, -2");
    await sim.getByRole("button", { name: "Simulate" }).click();
    for (const id of ["sim-truth-x", "sim-truth-v", "sim-truth-k", "sim-output-x_meas", "sim-input-F"]) {
      await sim.locator(`[data-testid="${id}"] canvas`).first().waitFor({ timeout: 120_000 });
    }
    assert.match((await sim.locator('[data-testid="sim-summary"]').textContent()) ?? "", /801 samples/);
    await screenshot(page, "models-simulated");

    // save as a dataset, then tune on it
    await sim.getByLabel("dataset name").fill("ms-e2e");
    await sim.getByRole("button", { name: "Save as dataset" }).click();
    const saved = sim.locator('[data-testid="sim-saved"]');
    await saved.waitFor({ timeout: 120_000 });
    const ds = await (await fetch(`${suite.server.url}/api/datasets/ms-e2e`)).json();
    assert.equal(ds.samples, 801);
    assert.deepEqual(ds.outputs.map((o) => o.name), ["x_meas"]);
    assert.deepEqual(ds.inputs.map((o) => o.name), ["F"]);
    await saved.getByRole("link", { name: "Tune on it →" }).click();
    await page.waitForFunction(() => location.hash.startsWith("#/tune") && location.hash.includes("dataset=ms-e2e") && location.hash.includes("model=mass_spring"));

    // the EKF card runs on the user model and shows metrics (the first run compiles: seconds)
    await page.waitForSelector('[data-testid="metrics-table"]', { timeout: 180_000 });
    assert.equal(await page.locator("#tune-model").inputValue(), "mass_spring");
    const metric = page.locator('[data-testid="metrics-table"] td[data-metric="res:x_meas"]').first();
    const before = await metric.textContent();
    assert.match(before ?? "", /\d/, "a residual RMSE of x_meas");
    const plotId = "plot-residual-x_meas";
    const v0 = await waitPlotVersion(page, plotId, 0);
    const slider = page.locator('[data-testid="ekf-R-0"] input[type="range"]');
    await slider.focus();
    for (let i = 0; i < 30; i++) await page.keyboard.press("ArrowLeft");
    await waitPlotVersion(page, plotId, v0, 120_000);
    await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'));
    assert.notEqual(await metric.textContent(), before, "the slider move re-ran the EKF");
    await screenshot(page, "models-tune-ekf");

    // Export C of the tuned EKF on the user model
    const exportBox = page.locator('[data-testid="export-c-1"]');
    const [download] = await Promise.all([
      page.waitForEvent("download", { timeout: 180_000 }),
      exportBox.getByRole("button", { name: "Export C" }).click(),
    ]);
    assert.match(download.suggestedFilename(), /^estune-ekf-mass_spring\.zip$/);
    const zip = readFileSync(await download.path());
    const names = zipNames(zip);
    assert.ok(names.some((n) => n.endsWith("manifest.json")), `manifest.json in ${names.join(", ")}`);
    assert.ok(names.some((n) => n.endsWith(".h")), "with a C header");
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await screenshot(page, "models-final");
    await page.close();
  }
});

function batteryCsv() {
  const lines = ["time,i,U_t,SOC,T_amb"];
  let soc = 0.9;
  for (let k = 0; k < 300; k++) {
    const i = 1 + 0.5 * Math.sin(k / 9);
    soc -= (i * 10) / (3600 * 2.3);
    lines.push(`${10 * k},${i.toFixed(4)},${(3.4 + 0.7 * soc - 0.05 * i).toFixed(5)},${soc.toFixed(6)},25`);
  }
  return Buffer.from(lines.join("\n") + "\n");
}

test("Datasets: model-first import guesses roles from the model and carries a parameter", async () => {
  const { page, problems } = await suite.browser.newPage();
  // the refused parameter answers 4xx once: that failed request is expected
  const expected = (p) => !/Failed to load resource: the server responded with a status of 4\d\d/.test(p);
  try {
    await page.goto(`${suite.server.url}/#/datasets`);
    await page.locator("#ds-model option", { hasText: "battery" }).first().waitFor({ state: "attached" });
    await page.locator("#ds-model").selectOption("battery");
    await page.locator("#ds-file").setInputFiles({ name: "cell-b.csv", mimeType: "text/csv", buffer: batteryCsv() });
    await page.locator('[data-testid="column-mapping"]').waitFor();
    assert.equal(await page.getByLabel("role of time").inputValue(), "time");
    assert.equal(await page.getByLabel("role of i").inputValue(), "input");
    assert.equal(await page.getByLabel("role of U_t").inputValue(), "output");
    assert.equal(await page.getByLabel("role of SOC").inputValue(), "truth");
    assert.equal(await page.getByLabel("role of T_amb").inputValue(), "ignore");
    assert.equal(await page.getByLabel("unit of U_t").inputValue(), "V");

    // the parameters panel: from the model's params schema
    const panel = page.locator('[data-testid="params-panel"]');
    await panel.waitFor();
    assert.match(await page.locator("#param-ocv_coeffs").inputValue(), /^3\.83\d*, 0\.23/);
    if (await page.locator("#param-ocv_basis").count()) {
      const opts = await page.locator("#param-ocv_basis option").allTextContents();
      assert.ok(opts.includes("soc") && opts.includes("centered"), `ocv_basis choices ${opts}`);
    }
    // a bad capacity is refused by the server; the message sits beside that parameter
    await page.locator("#param-C_n").fill("-1");
    await page.getByRole("button", { name: "Import" }).click();
    const err = page.locator('[data-testid="param-error-C_n"]');
    await err.waitFor({ timeout: 30_000 });
    assert.match((await err.textContent()) ?? "", /greater than 0/);
    await screenshot(page, "datasets-model-param-error");

    await page.locator("#param-C_n").fill("2.3");
    await page.getByRole("button", { name: "Import" }).click();
    const detail = page.locator('[data-testid="dataset-detail"]');
    await detail.waitFor({ timeout: 30_000 });
    assert.match((await detail.textContent()) ?? "", /cell-b/);
    const ds = await (await fetch(`${suite.server.url}/api/datasets/cell-b`)).json();
    assert.deepEqual(ds.model_params?.battery, { C_n: 2.3 }, `model_params ${JSON.stringify(ds.model_params)}`);
    assert.deepEqual(ds.inputs.map((c) => c.name), ["i"]);
    assert.deepEqual(ds.outputs.map((c) => c.name), ["U_t"]);
    assert.deepEqual(ds.states.map((c) => c.name), ["SOC"]);
    // the detail lists the carried parameters and its Tune link names the model
    assert.match((await detail.locator('[data-testid="dataset-model-params"]').textContent()) ?? "", /battery\{"C_n":2\.3\}/);
    assert.match((await detail.getByRole("link", { name: "tune on it" }).getAttribute("href")) ?? "", /dataset=cell-b&model=battery/);
    // the form is reset for the next file
    assert.equal(await page.locator("#ds-model").inputValue(), "");
    assert.equal(await page.locator("#ds-name").inputValue(), "");
    assert.equal(await page.locator('[data-testid="column-mapping"]').count(), 0);
    assert.equal(await page.locator("#ds-file").inputValue(), "");
    await screenshot(page, "datasets-model-imported");
    assert.deepEqual(problems.filter(expected), [], "no console errors");
  } finally {
    await page.close();
  }
});
