// 3-D view: start the scene of the bundled EV run, see viser's page in the iframe with its time
// slider, move the slider and see the scene's readout change, leave the page and check the scene
// server was stopped (its port refuses connections).
import assert from "node:assert/strict";
import net from "node:net";
import { after, before, test } from "node:test";
import { screenshot, startBrowser, startServer } from "./harness.mjs";

let server;
let browser;

before(async () => {
  server = await startServer();
  browser = await startBrowser({ width: 1366, height: 1000 });
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

function portOpen(port) {
  return new Promise((resolve) => {
    const s = net.connect({ host: "127.0.0.1", port }, () => {
      s.destroy();
      resolve(true);
    });
    s.on("error", () => resolve(false));
  });
}

test("the EV scene opens in an iframe and stops when the page is left", async () => {
  const { page, problems } = await browser.newPage();
  try {
    await page.goto(`${server.url}/#/scene`);
    await page.locator('[data-testid="scene-dataset"] option[value="ev-friction-sim"]').waitFor({ state: "attached", timeout: 60_000 });
    await page.selectOption('[data-testid="scene-dataset"]', "ev-friction-sim");
    const answer = page.waitForResponse((r) => r.url().endsWith("/api/scenes") && r.request().method() === "POST");
    await page.click('[data-testid="scene-start"]');
    const scene = await (await answer).json();
    assert.match(scene.url, /^http:\/\/127\.0\.0\.1:\d+\/$/);
    const frame = page.frameLocator('[data-testid="scene-frame"]');
    // viser's control panel with our slider
    await frame.getByText("time [s]").first().waitFor({ timeout: 60_000 });
    await page.waitForTimeout(1500);
    // a click three quarters along the slider moves time on; the scene's slip readout follows
    const before = await frame.getByText(/^slip FL/).first().textContent();
    const box = await frame.locator(".mantine-Slider-root").first().boundingBox();
    await page.mouse.click(box.x + box.width * 0.75, box.y + box.height / 2);
    await frame.getByText(/^slip FL/).filter({ hasNotText: before }).first().waitFor({ timeout: 10_000 });
    await page.waitForTimeout(500);
    await screenshot(page, "scene-ev");
    assert.deepEqual(problems, [], "no console errors");
    assert.ok(await portOpen(scene.port), "the scene server answers while the view is open");
    await page.goto(`${server.url}/#/jobs`);
    let open = true;
    for (let i = 0; i < 50 && open; i++) {
      await new Promise((r) => setTimeout(r, 100));
      open = await portOpen(scene.port);
    }
    assert.equal(open, false, "leaving the 3-D view stops its scene server");
  } finally {
    await page.close();
  }
});
