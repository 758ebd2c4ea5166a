// 3-D view: start the scene of the bundled EV run, see viser's page in the iframe with its time
// slider, move the slider and see the scene's readout change, leave the page and check the scene
// server was stopped (its port refuses connections). Then a single-track run: the job
// jobs/single-track-ekf.yaml, its stored run picked from the page's run picker and replayed.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import net from "node:net";
import path from "node:path";
import { after, before, test } from "node:test";
import { ROOT, screenshot, startBrowser, startServer } from "./harness.mjs";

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

test("a single-track job's stored run is in the 3-D page's run picker and replays", async () => {
  // jobs/single-track-ekf.yaml: the one job whose runs are of the single-track model
  const yaml = readFileSync(path.join(ROOT, "jobs/single-track-ekf.yaml"), "utf8");
  const sub = await fetch(`${server.url}/api/jobs`, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ yaml }) });
  assert.equal(sub.status, 201, await sub.clone().text());
  const job = await sub.json();
  let row = job;
  for (let i = 0; i < 600 && !["succeeded", "failed", "cancelled"].includes(row.status); i++) {
    await new Promise((r) => setTimeout(r, 500));
    row = await (await fetch(`${server.url}/api/jobs/${job.id}`)).json();
  }
  assert.equal(row.status, "succeeded", `the single-track job finished: ${row.error ?? row.status}`);
  const { page, problems } = await browser.newPage();
  try {
    await page.goto(`${server.url}/#/scene`);
    await page.getByLabel("What to show").selectOption("run");
    const picker = page.locator('[data-testid="scene-run"]');
    const option = picker.locator("option", { hasText: /single_track/ }).first();
    await option.waitFor({ state: "attached", timeout: 60_000 });
    await picker.selectOption(await option.getAttribute("value"));
    const answer = page.waitForResponse((r) => r.url().endsWith("/api/scenes") && r.request().method() === "POST");
    await page.click('[data-testid="scene-start"]');
    const res = await answer;
    const scene = await res.json();
    assert.equal(res.status(), 201, JSON.stringify(scene));
    assert.match(scene.title, /single_track/);
    const frame = page.frameLocator('[data-testid="scene-frame"]');
    await frame.getByText("time [s]").first().waitFor({ timeout: 60_000 });
    await page.waitForTimeout(1500);
    await screenshot(page, "scene-single-track");
    assert.deepEqual(problems, [], "no console errors");
  } finally {
    await page.close();
  }
});
