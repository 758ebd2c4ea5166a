// Dark mode and keyboard shortcuts: the page follows prefers-color-scheme, the toggle overrides
// it and the choice survives a reload; "?" lists the shortcuts, number keys change pages, and
// single keys never fire while typing in a field.
import assert from "node:assert/strict";
import { test } from "node:test";
import { screenshot, serverAndBrowser } from "./harness.mjs";

const suite = serverAndBrowser({ width: 1440, height: 900 });

const bodyColour = (page) => page.evaluate(() => getComputedStyle(document.documentElement).backgroundColor);
const theme = (page) => page.evaluate(() => document.documentElement.dataset.theme);

test("dark mode follows the system, the toggle overrides it and is kept; shortcuts", async () => {
  const { page, problems } = await suite.browser.newPage();
  try {
    await page.emulateMedia({ colorScheme: "dark" });
    await page.goto(`${suite.server.url}/#/jobs`);
    await page.locator("textarea.code").waitFor();
    assert.equal(await theme(page), "dark", "follows prefers-color-scheme: dark");
    assert.equal(await bodyColour(page), "rgb(17, 21, 28)");
    await screenshot(page, "theme-dark-jobs");
    await page.emulateMedia({ colorScheme: "light" });
    await page.waitForFunction(() => document.documentElement.dataset.theme === "light");
    assert.equal(await bodyColour(page), "rgb(246, 247, 249)");

    // the toggle overrides the system setting, and the override survives a reload
    await page.getByTestId("theme-toggle").click();
    assert.equal(await theme(page), "dark");
    assert.equal(await page.getByTestId("theme-toggle").getAttribute("data-choice"), "dark");
    await page.reload();
    await page.locator("textarea.code").waitFor();
    assert.equal(await theme(page), "dark", "the choice is kept in local storage");
    // back to the system's (light) with the keyboard
    await page.keyboard.press("d");
    assert.equal(await theme(page), "light");
    assert.equal(await page.evaluate(() => localStorage.getItem("estune.theme")), null);

    // "?" lists the shortcuts; Esc closes; a number key changes page
    await page.keyboard.press("?");
    const help = page.getByTestId("shortcuts-help");
    await help.waitFor();
    assert.match((await help.textContent()) ?? "", /go to Tune, Jobs, Compare/);
    await screenshot(page, "theme-shortcuts");
    await page.keyboard.press("Escape");
    await help.waitFor({ state: "detached" });
    await page.keyboard.press("3");
    await page.waitForFunction(() => location.hash.startsWith("#/compare"));
    // typing in a field is never taken over
    await page.goto(`${suite.server.url}/#/jobs`);
    const editor = page.locator("textarea.code");
    await editor.fill("");
    await editor.type("d?3");
    assert.equal(await editor.inputValue(), "d?3");
    assert.ok(page.url().includes("#/jobs"));
    assert.equal(await theme(page), "light");
    assert.equal(await help.count(), 0);
    // Ctrl+Enter in the job editor submits it (the server's answer shows: not a valid job)
    await page.keyboard.press("Control+Enter");
    const err = page.getByTestId("job-submit-error");
    await err.waitFor({ timeout: 30_000 });
    await editor.type(" ");
    assert.equal(await err.count(), 0, "a stale submit error clears on new input");
    const expected = /status of 422/;
    assert.deepEqual(problems.filter((p) => !expected.test(p)), [], "no console errors");
  } finally {
    await page.close();
  }
});
