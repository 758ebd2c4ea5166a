// Issue 13's acceptance in the browser, with the files of docs/own-system.md: a system the
// product does not ship (two tanks, docs/examples/own-system/two_tank.yaml) is pasted on the
// Models page and saved; the logger's CSV (its own column names and order, time in ms) is
// imported model-first on the Datasets page with its roles and channel names set and the
// tank-1 area it carries set in the parameters panel; on the Tune page an EKF and a UKF
// estimate the clogged outlet, and an MHE card runs beside them.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { test } from "node:test";
import { screenshot, serverAndBrowser } from "./harness.mjs";

const EXAMPLE = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "docs", "examples", "own-system");
const MODEL = readFileSync(join(EXAMPLE, "two_tank.yaml"), "utf8");
const CSV = readFileSync(join(EXAMPLE, "tanks.csv"));
const A2_END = 1.5e-4; // the outlet area after the clog (make_tanks_csv.py)

const suite = serverAndBrowser({ width: 1440, height: 900 });

const number = async (loc) => Number(((await loc.textContent()) ?? "").trim());

test("own system: model file and logger CSV to EKF/UKF/MHE estimates in the browser", async () => {
  const { page, problems } = await suite.browser.newPage();
  try {
    // 1. the model file, pasted and saved
    await page.goto(`${suite.server.url}/#/models`);
    await page.locator('[data-testid="model-list"]').getByText("battery", { exact: true }).waitFor();
    await page.locator("#model-text").fill(MODEL);
    await page.locator('[data-testid="model-valid"]').waitFor({ timeout: 30_000 });
    await page.getByRole("button", { name: "Save", exact: true }).click();
    await page.locator('[data-testid="model-saved"]').waitFor({ timeout: 30_000 });

    // 2. the CSV, model first; the logger's names become the model's channels
    await page.goto(`${suite.server.url}/#/datasets`);
    await page.locator("#ds-model option", { hasText: "two_tank" }).first().waitFor({ state: "attached", timeout: 30_000 });
    await page.locator("#ds-model").selectOption("two_tank");
    await page.locator("#ds-file").setInputFiles({ name: "tanks.csv", mimeType: "text/csv", buffer: CSV });
    await page.locator('[data-testid="column-mapping"]').waitFor();
    await page.getByLabel("role of time_ms").selectOption("time");
    await page.getByLabel("time scale to seconds").fill("0.001");
    const assign = async (column, role, channel) => {
      await page.getByLabel(`role of ${column}`).selectOption(role);
      await page.getByLabel(`channel name of ${column}`).fill(channel);
    };
    await assign("flow_in", "input", "q");
    await assign("tank1_level_m", "output", "level1");
    await assign("tank2_level_m", "output", "level2");
    await assign("h1_true", "truth", "h1");
    await assign("h2_true", "truth", "h2");
    await assign("a2_true", "truth", "a2");
    await page.locator("#param-A1").fill("0.04");
    await page.locator("#ds-name").fill("tanks");
    await screenshot(page, "own-system-import");
    await page.getByRole("button", { name: "Import" }).click();
    await page.locator('[data-testid="dataset-detail"]').waitFor({ timeout: 60_000 });
    const ds = await (await fetch(`${suite.server.url}/api/datasets/tanks`)).json();
    assert.equal(ds.samples, 2400);
    assert.equal(ds.dt, 1);
    assert.deepEqual(ds.model_params, { two_tank: { A1: 0.04 } });
    assert.deepEqual(ds.states.map((s) => s.name).sort(), ["a2", "h1", "h2"]);

    // 3. the Tune page: EKF, then a UKF card, both find the clogged outlet
    await page.goto(`${suite.server.url}/#/tune?dataset=tanks&model=two_tank`);
    const table = page.locator('[data-testid="metrics-table"]');
    await table.waitFor({ timeout: 180_000 });
    assert.equal(await page.locator("#tune-model").inputValue(), "two_tank");
    await page.getByRole("button", { name: /Add estimator/ }).click();
    await page.getByLabel("Estimator 2 type").selectOption("ukf");
    const a2 = table.locator('td[data-metric="armse:a2"]');
    await page.waitForFunction(() => document.querySelectorAll('[data-testid="metrics-table"] td[data-metric="armse:a2"]').length === 2
      && [...document.querySelectorAll('[data-testid="metrics-table"] td[data-metric="armse:a2"]')].every((td) => /\d/.test(td.textContent ?? "")),
    null, { timeout: 180_000 });
    for (let i = 0; i < 2; i++) {
      const v = await number(a2.nth(i));
      assert.ok(Number.isFinite(v) && v < 0.02 * A2_END, `estimator ${i + 1}: a2 ARMSE ${v}`);
    }
    await screenshot(page, "own-system-tune");

    // an MHE card (Gauss-Newton, a quick run on a record this size) runs on the same record
    await page.getByRole("button", { name: /Add estimator/ }).click();
    await page.getByLabel("Estimator 3 type").selectOption("mhe");
    const mhe = page.locator('section[aria-label="Estimator 3"]');
    const solver = mhe.getByLabel(/^solver$/i);
    if (!(await solver.isVisible())) await mhe.locator("details > summary").first().click();
    await solver.selectOption("gn");
    await page.waitForFunction(() => {
      const cells = [...document.querySelectorAll('[data-testid="metrics-table"] td[data-metric="armse:a2"]')];
      return cells.length === 3 && /\d/.test(cells[2].textContent ?? "");
    }, null, { timeout: 300_000 });
    assert.ok(Number.isFinite(await number(a2.nth(2))), "MHE a2 ARMSE is a number");

    // leaving the Tune page by the nav bar stays left (its session writer once sent it back)
    await page.getByRole("link", { name: "Datasets", exact: true }).first().click();
    await page.waitForTimeout(3000);
    assert.match(new URL(page.url()).hash, /^#\/datasets/, "the Datasets page stays open");

    assert.deepEqual(problems.filter((p) => !/status of 4\d\d/.test(p)), [], "no console errors");
  } finally {
    await screenshot(page, "own-system-final");
    await page.close();
  }
});
