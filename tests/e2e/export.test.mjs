// Export C end to end: on the Tune page with the bundled battery data, the EKF card's
// "Export C" downloads a zip with the export's manifest.json; an MHE configuration without an
// export path gets the server's reason next to its button (no alert dialog).
import assert from "node:assert/strict";
import { mkdirSync, readFileSync } from "node:fs";
import path from "node:path";
import { test } from "node:test";
import { ARTIFACTS, batteryTuneSuite, quickRunRefusals, screenshot, withoutRefusals } from "./harness.mjs";

/** The settings column scrolls on its own: photograph an element (and what is around it). */
async function shotOf(locator, name) {
  mkdirSync(ARTIFACTS, { recursive: true });
  await locator.screenshot({ path: path.join(ARTIFACTS, `${name}.png`) });
}

const suite = batteryTuneSuite();

/** File names in a zip's central directory (PK\x01\x02 records). */
function zipNames(buf) {
  const names = [];
  for (let i = buf.indexOf("PK\x01\x02"); i >= 0; i = buf.indexOf("PK\x01\x02", i + 4)) {
    const n = buf.readUInt16LE(i + 28);
    names.push(buf.subarray(i + 46, i + 46 + n).toString("utf8"));
  }
  return names;
}

test("Tune: Export C of the EKF card downloads a zip with manifest.json", async (t) => {
  const { browser, dataset } = suite;
  t.diagnostic(dataset.note);
  const { page, problems } = await browser.newPage();
  const quickRefused = quickRunRefusals(page);
  const dialogs = [];
  page.on("dialog", (d) => {
    dialogs.push(d.message());
    void d.dismiss();
  });
  try {
    await suite.openTune(page);
    const exportBox = page.locator('[data-testid="export-c-1"]');
    const button = exportBox.getByRole("button", { name: "Export C" });
    assert.equal(await button.getAttribute("aria-disabled"), null, "EKF has an export path");
    const [download] = await Promise.all([page.waitForEvent("download", { timeout: 180_000 }), button.click()]);
    assert.match(download.suggestedFilename(), /^estune-ekf-battery\.zip$/);
    const zip = readFileSync(await download.path());
    assert.equal(zip.subarray(0, 4).toString("latin1"), "PK\x03\x04", "a zip archive");
    const names = zipNames(zip);
    assert.ok(names.some((n) => n === "manifest.json" || n.endsWith("/manifest.json")), `manifest.json in ${names.join(", ")}`);
    assert.ok(names.some((n) => n.endsWith(".h")), "with a C header");
    await exportBox.getByText("downloaded estune-ekf-battery.zip").waitFor({ timeout: 10_000 });
    await shotOf(exportBox, "export-tune-ekf");

    // MHE solved by IPOPT has no export path (only the fixed-iteration Gauss-Newton solver
    // compiles to plain C): the reason shows by the button (up front, or as the server's 422)
    const card = page.locator('section[aria-label="Estimator 1"]');
    await page.getByLabel("Estimator 1 type").selectOption("mhe");
    const solver = card.getByLabel(/^solver$/i);
    if (!(await solver.isVisible())) await card.locator("details > summary").first().click();
    await solver.selectOption("ipopt");
    const mheButton = page.locator('[data-testid="export-c-1"] button');
    let refusals = 0;
    if ((await mheButton.getAttribute("aria-disabled")) === "true") {
      // a server without any MHE export path says so up front, in the tooltip and description
      assert.match((await mheButton.getAttribute("title")) ?? "", /^Cannot export: .*mhe/i);
      await mheButton.focus();
      await page.keyboard.press("Enter"); // focusable, but it requests nothing
      assert.equal(await page.locator('[data-testid="export-c-1-error"]').count(), 0);
    } else {
      await mheButton.click();
      const err = page.locator('[data-testid="export-c-1-error"]');
      await err.waitFor({ timeout: 60_000 });
      assert.match((await err.textContent()) ?? "", /cannot be exported/);
      await err.scrollIntoViewIfNeeded();
      refusals = 1;
    }
    await shotOf(page.locator('[data-testid="export-c-1"]'), "export-tune-mhe-refused");
    assert.deepEqual(dialogs, [], "no alert dialogs");
    // the refused export answers 422, and so does the IPOPT MHE's quick run (over the cost
    // budget: the card offers a job instead): those failed requests are expected
    assert.deepEqual(withoutRefusals(problems, refusals + quickRefused.length), [], "no console errors");
  } finally {
    await screenshot(page, "export-tune");
    await page.close();
  }
});
