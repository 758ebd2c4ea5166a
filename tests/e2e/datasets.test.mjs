// Datasets end to end: a CSV with a text cell in a measured column is refused and the message
// appears beside that column of the mapping; a good CSV imports, previews and deletes.
import assert from "node:assert/strict";
import { test } from "node:test";
import { screenshot, serverAndBrowser } from "./harness.mjs";

function csv(bad) {
  const lines = ["t,current,U_t"];
  for (let k = 0; k < 200; k++) {
    const u = k === 57 && bad ? "abc" : (3.7 - 0.001 * k + 0.002 * Math.sin(k)).toFixed(5);
    lines.push(`${10 * k},${(1 + 0.5 * Math.sin(k / 7)).toFixed(4)},${u}`);
  }
  return Buffer.from(lines.join("\n") + "\n");
}

const suite = serverAndBrowser({ width: 1366, height: 900 });

test("Datasets: a bad CSV shows the error beside the column; a good one imports and deletes", async () => {
  const { page, problems } = await suite.browser.newPage();
  // the refused upload answers 400: that failed request is expected, not a page error
  const expected = (p) => !/Failed to load resource: the server responded with a status of (400|409)/.test(p);
  try {
    await page.goto(`${suite.server.url}/#/datasets`);
    await page.locator("#ds-file").setInputFiles({ name: "bad-cell.csv", mimeType: "text/csv", buffer: csv(true) });
    const mapping = page.locator('[data-testid="column-mapping"]');
    await mapping.waitFor();
    assert.equal(await page.getByLabel("role of t").inputValue(), "time");
    assert.equal(await page.getByLabel("role of current").inputValue(), "input");
    // U_t has a text cell, so the page guesses "ignore"; the user says it is an output
    assert.equal(await page.getByLabel("role of U_t").inputValue(), "ignore");
    await page.getByLabel("role of U_t").selectOption("output");
    await page.getByLabel("unit of U_t").fill("V");
    await page.getByRole("button", { name: "Import" }).click();
    const err = mapping.locator('tr[data-column="U_t"] [data-testid="column-error"]');
    await err.waitFor({ timeout: 30_000 });
    assert.match((await err.textContent()) ?? "", /column 'U_t': value 'abc' at row 57 is not a number/);
    // only that column is marked
    assert.equal(await mapping.locator("tr.has-error").count(), 1);
    await screenshot(page, "datasets-bad-csv");

    await page.locator("#ds-file").setInputFiles({ name: "good-cell.csv", mimeType: "text/csv", buffer: csv(false) });
    await page.getByLabel("channel name of current").fill("i");
    await page.getByLabel("unit of current").fill("A");
    await page.getByLabel("Licence").fill("CC-BY-4.0");
    await page.getByRole("button", { name: "Import" }).click();
    const detail = page.locator('[data-testid="dataset-detail"]');
    await detail.waitFor({ timeout: 30_000 });
    assert.match((await detail.textContent()) ?? "", /good-cell/);
    assert.match((await detail.textContent()) ?? "", /licence:\s*CC-BY-4\.0/, "the licence field is stored");
    // the form is fresh for the next file
    assert.equal(await page.locator("#ds-name").inputValue(), "");
    assert.equal(await page.getByLabel("Licence").inputValue(), "");
    assert.equal(await page.locator('[data-testid="column-mapping"]').count(), 0);
    assert.ok(await page.getByRole("button", { name: "Import" }).isDisabled());
    // the same name again: refused with a pointer to the overwrite control, then replaced with it
    await page.locator("#ds-file").setInputFiles({ name: "good-cell.csv", mimeType: "text/csv", buffer: csv(false) });
    await page.getByRole("button", { name: "Import" }).click();
    const nameErr = page.locator('[data-testid="name-error"]');
    await nameErr.waitFor({ timeout: 30_000 });
    assert.match((await nameErr.textContent()) ?? "", /exists already: tick “overwrite”/);
    await page.getByTestId("ds-overwrite").check();
    assert.equal(await nameErr.count(), 0, "a stale error clears on new input");
    await page.getByRole("button", { name: "Import" }).click();
    await page.waitForFunction(() => document.querySelector("#ds-name")?.value === "", null, { timeout: 30_000 });
    await page.locator('[data-testid="preview-output-U_t"] canvas').waitFor();
    await page.locator('[data-testid="preview-input-i"] canvas').waitFor();
    await screenshot(page, "datasets-imported");

    await detail.getByRole("button", { name: "Delete…" }).click();
    await detail.getByRole("button", { name: "Delete", exact: true }).click();
    await page.locator('[data-testid="dataset-detail"]').waitFor({ state: "detached" });
    const rows = await (await fetch(`${suite.server.url}/api/datasets`)).json();
    assert.ok(!rows.some((r) => r.name === "good-cell"), "deleted on the server");
    assert.deepEqual(problems.filter(expected), [], "no console errors");
  } finally {
    await screenshot(page, "datasets-final");
    await page.close();
  }
});
