// Shared set-up of the Tune page scripts (bench-slider, profile-tune): the page on the battery
// dataset, the four cards and one timed slider step.
import { batteryDataset, waitPlotVersion } from "./harness.mjs";

export const PLOT = "plot-residual-U_t";
export const EKF_R_SLIDER = '[data-testid="ekf-R-0"] input[type="range"]';

/** The Tune page on the battery dataset once the residual plot has data. */
export async function openTune(server, browser) {
  const ds = await batteryDataset(server);
  const { page, problems } = await browser.newPage();
  await page.goto(`${server.url}/#/tune?dataset=${ds.name}&model=battery`);
  await page.waitForSelector('[data-testid="metrics-table"]', { timeout: 180_000 });
  const version = await waitPlotVersion(page, PLOT, 0);
  return { ds, page, problems, version };
}

/**
 * Cards 2-4: UKF, MHE gn and the fourth quick estimator "Add estimator" offers; waits for
 * `columns` metrics-table card columns and no run in flight, then scrolls the plot into view.
 */
export async function addFourCards(page, { columns = 4 } = {}) {
  const addCard = async (n) => {
    await page.getByRole("toolbar", { name: "Main actions" }).getByRole("button", { name: /Add estimator/ }).click();
    await page.locator(`section[aria-label="Estimator ${n}"]`).waitFor();
  };
  await addCard(2);
  await page.getByLabel("Estimator 2 type").selectOption("ukf");
  await addCard(3);
  await page.getByLabel("Estimator 3 type").selectOption("mhe");
  const mhe = page.locator('section[aria-label="Estimator 3"]');
  const solver = mhe.getByLabel(/^solver$/i);
  if (!(await solver.isVisible())) await mhe.locator("details > summary").first().click();
  if ((await solver.inputValue()) !== "gn") await solver.selectOption("gn");
  await addCard(4);
  const fourth = await page.getByLabel("Estimator 4 type").inputValue();
  const head = '[data-testid="metrics-table"] thead th[colspan]';
  await page.waitForFunction(([sel, n]) => document.querySelectorAll(sel).length >= n, [head, columns], { timeout: 600_000 });
  await page.waitForFunction(() => !document.querySelector('[data-testid="run-status"] .busy'), null, { timeout: 600_000 });
  const cards = (await page.locator(head).allTextContents()).map((x) => x.replace(/vs (pinned|first run)/, "").trim());
  await page.locator(`[data-testid="${PLOT}"]`).scrollIntoViewIfNeeded();
  return { fourth, cards };
}

/**
 * One slider step (an input event) until the plot's next data version, no run in flight, plus
 * two frames: `ms`; `before` / `after`: input to the quick run's request start / its answer to
 * the end (Resource Timing; null without a request).
 */
export async function sliderStep(page, sliderSel, plot, dir) {
  const version = Number(await page.locator(`[data-testid="${plot}"]`).getAttribute("data-version"));
  return page.evaluate(
    ([sel, p, d, v]) =>
      new Promise((resolve, reject) => {
        const input = document.querySelector(sel);
        const fig = document.querySelector(`[data-testid="${p}"]`);
        if (!input || !fig) return reject(new Error(`slider ${sel} or plot missing`));
        const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
        const t0 = performance.now();
        setter.call(input, String(Number(input.value) + d * Number(input.step || 1)));
        input.dispatchEvent(new Event("input", { bubbles: true }));
        const check = () => {
          const busy = document.querySelector('[data-testid="run-status"] .busy');
          if (!busy && Number(fig.getAttribute("data-version")) > v) {
            requestAnimationFrame(() => requestAnimationFrame(() => {
              const t1 = performance.now();
              const run = performance.getEntriesByType("resource").filter((e) => e.name.endsWith("/api/runs") && e.startTime >= t0).pop();
              performance.clearResourceTimings();
              resolve({ ms: t1 - t0, after: run ? t1 - run.responseEnd : null, before: run ? run.startTime - t0 : null });
            }));
          } else setTimeout(check, 1);
        };
        setTimeout(check, 1);
      }),
    [sliderSel, plot, dir, version],
  );
}
