// Benchmark: slider-to-updated-plot time of the EKF on the bundled battery data, measured in
// the browser. Each sample: move the R slider one step (an `input` event, as a drag or an arrow
// key makes), then wait until the residual plot holds the new data and two animation frames
// have passed (the frame with the new plot was produced). Includes the HTTP request, the EKF
// run on the server, downsampling, JSON, React and uPlot (one step skips the debounce).
//   node tests/e2e/bench-slider.mjs [--samples N] [--width 1366] [--markdown]
import { batteryDataset, startBrowser, startServer, waitPlotVersion } from "./harness.mjs";

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 ? args[i + 1] : dflt;
};
const SAMPLES = Number(opt("samples", 25));
const WIDTH = Number(opt("width", 1366));
const PLOT = "plot-residual-U_t";

function quantile(xs, q) {
  const s = [...xs].sort((a, b) => a - b);
  const pos = (s.length - 1) * q;
  const lo = Math.floor(pos);
  const hi = Math.ceil(pos);
  return s[lo] + (s[hi] - s[lo]) * (pos - lo);
}

const server = await startServer();
const browser = await startBrowser({ width: WIDTH, height: 900 });
let out;
try {
  const ds = await batteryDataset(server);
  const { page, problems } = await browser.newPage();
  await page.goto(`${server.url}/#/tune?dataset=${ds.name}&model=battery`);
  await page.waitForSelector('[data-testid="metrics-table"]', { timeout: 180_000 });
  let version = await waitPlotVersion(page, PLOT, 0);
  // warm-up step (not counted)
  const total = [];
  const answer = [];
  for (let i = -1; i < SAMPLES; i++) {
    const dir = i % 2 === 0 ? -1 : 1;
    const ms = await page.evaluate(
      ([plot, d, v]) =>
        new Promise((resolve, reject) => {
          const input = document.querySelector('[data-testid="ekf-R-0"] input[type="range"]');
          const fig = document.querySelector(`[data-testid="${plot}"]`);
          if (!input || !fig) return reject(new Error("slider or plot missing"));
          const done = (t0) => {
            const check = () => {
              if (Number(fig.getAttribute("data-version")) > v) {
                requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - t0)));
              } else setTimeout(check, 1);
            };
            check();
          };
          const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
          const t0 = performance.now();
          setter.call(input, String(Number(input.value) + d));
          input.dispatchEvent(new Event("input", { bubbles: true }));
          done(t0);
        }),
      [PLOT, dir, version],
    );
    version = Number(await page.locator(`[data-testid="${PLOT}"]`).getAttribute("data-version"));
    const status = (await page.locator('[data-testid="run-status"]').textContent()) ?? "";
    const m = /last run (\d+) ms/.exec(status);
    if (i >= 0) {
      total.push(ms);
      if (m) answer.push(Number(m[1]));
    }
    await page.waitForTimeout(150);
  }
  const samples = await page.evaluate(() => document.querySelector('[data-testid="run-status"]')?.textContent ?? "");
  out = {
    dataset: ds.note,
    samplesInfo: samples,
    n: total.length,
    width: WIDTH,
    median_ms: quantile(total, 0.5),
    p90_ms: quantile(total, 0.9),
    min_ms: Math.min(...total),
    max_ms: Math.max(...total),
    answer_median_ms: answer.length ? quantile(answer, 0.5) : null,
    console_errors: problems.length,
  };
} finally {
  await browser.close();
  await server.stop();
}

if (args.includes("--markdown")) {
  const f = (x) => (x === null ? "—" : x.toFixed(0));
  console.log(`## Dashboard: slider to updated plot (EKF, battery)

In the browser (playwright-core driving Debian's chromium, headless, viewport ${out.width} px wide):
move the EKF's R slider on the Tune page one step, then wait until the residual plot holds the
new data and two animation frames have passed. A single step is sent at once (the 80 ms
debounce only merges the later moves of a drag); the time includes the HTTP
request, the EKF run on the server, downsampling to the plot width, JSON, React and uPlot.
Data: ${out.dataset}. Target: median ≤ 300 ms.

| steps | median [ms] | p90 [ms] | min [ms] | max [ms] | request → answer, median [ms] | console errors |
|---:|---:|---:|---:|---:|---:|---:|
| ${out.n} | **${f(out.median_ms)}** | ${f(out.p90_ms)} | ${f(out.min_ms)} | ${f(out.max_ms)} | ${f(out.answer_median_ms)} | ${out.console_errors} |

Command: \`node tests/e2e/bench-slider.mjs --samples ${out.n} --markdown\`.`);
} else {
  console.log(JSON.stringify(out, null, 2));
}
