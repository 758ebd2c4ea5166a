// Benchmark: slider-to-updated-plot time of the EKF on the bundled battery data, measured in
// the browser. Each sample: move the R slider one step (an `input` event, as a drag or an arrow
// key makes), then wait until the residual plot holds the new data and two animation frames
// have passed (the frame with the new plot was produced). Includes the HTTP request, the EKF
// run on the server, downsampling, JSON, React and uPlot (one step skips the debounce).
// Then (issue 14 targets) with four cards — EKF, UKF, MHE gn and a fourth quick estimator
// (NNMHE needs a trained network folder, so it cannot be a card's quick run here; the fourth
// card is whatever "Add estimator" offers) — the same EKF R step with every plot holding four
// runs, and the MHE card's N slider: N and N+1 alternately (both compiled after the warm-up;
// a never-seen N is answered by CasADi's VM while gcc compiles it, reported apart).
// The watched residual plot is scrolled into view first (plots out of view draw once the
// slider rests, TimeSeriesPlot). The server gets its own compile cache holding every library of the shared
// one except the battery MHE steps (symbolic links), so the MHE window lengths are never seen
// before; the first move to N+1 comes after `--settle` seconds at N (the server pre-compiles
// the neighbouring lengths after a live MHE run).
//   node tests/e2e/bench-slider.mjs [--samples N] [--width 1366] [--markdown] [--cards-samples N] [--settle 30]
import { mkdirSync, mkdtempSync, readdirSync, rmSync, symlinkSync } from "node:fs";
import { homedir, tmpdir } from "node:os";
import path from "node:path";
import { benchDistEnv, startBrowser, startServer } from "./harness.mjs";
import { addFourCards, EKF_R_SLIDER, openTune, PLOT, sliderStep } from "./tune-steps.mjs";

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 ? args[i + 1] : dflt;
};
const SAMPLES = Number(opt("samples", 25));
const WIDTH = Number(opt("width", 1366));
const DRAGS = Number(opt("drags", 5));
const CARD_SAMPLES = Number(opt("cards-samples", 8));
const SETTLE_S = Number(opt("settle", 30));

/** A compile cache with the shared one's libraries but no battery MHE step. */
function isolatedCache() {
  const dir = mkdtempSync(path.join(tmpdir(), "estune-bench-cache-"));
  const shared = path.join(process.env.ESTUNE_CACHE_DIR ?? path.join(homedir(), ".cache/estune"), "casadi");
  mkdirSync(path.join(dir, "casadi"));
  let n = 0;
  try {
    for (const f of readdirSync(shared)) {
      if (!f.endsWith(".so") || f.startsWith("estune_mhe_gn_step_battery_")) continue;
      symlinkSync(path.join(shared, f), path.join(dir, "casadi", f));
      n++;
    }
  } catch {
    /* no shared cache yet: everything compiles */
  }
  return { dir, n };
}

/** One slider step to the plot's next data version plus two frames [ms]. */
const stepTime = async (page, sel, plot, dir) => (await sliderStep(page, sel, plot, dir)).ms;

function quantile(xs, q) {
  const s = [...xs].sort((a, b) => a - b);
  const pos = (s.length - 1) * q;
  const lo = Math.floor(pos);
  const hi = Math.ceil(pos);
  return s[lo] + (s[hi] - s[lo]) * (pos - lo);
}

const cache = isolatedCache();
const server = await startServer({ env: { ESTUNE_CACHE_DIR: cache.dir, ...benchDistEnv(),
  ...(process.env.ESTUNE_JIT_PREFETCH ? { ESTUNE_JIT_PREFETCH: process.env.ESTUNE_JIT_PREFETCH } : {}) } });
const browser = await startBrowser({ width: WIDTH, height: 900 });
let out;
try {
  const opened = await openTune(server, browser);
  const { ds, page, problems } = opened;
  let version = opened.version;
  await page.locator(`[data-testid="${PLOT}"]`).scrollIntoViewIfNeeded();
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
  // a drag: 10 steps 16 ms apart (60 Hz); time from the last step until the plot shows the
  // answer for the final setting and nothing is pending (stale requests aborted on the way)
  const drags = [];
  for (let d = 0; d < DRAGS; d++) {
    const ms = await page.evaluate(
      ([plot, dir]) =>
        new Promise((resolve) => {
          const input = document.querySelector('[data-testid="ekf-R-0"] input[type="range"]');
          const fig = document.querySelector(`[data-testid="${plot}"]`);
          const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
          let k = 0;
          let tLast = 0;
          let vLast = 0;
          const step = () => {
            setter.call(input, String(Number(input.value) + dir));
            input.dispatchEvent(new Event("input", { bubbles: true }));
            if (++k < 10) return setTimeout(step, 16);
            tLast = performance.now();
            vLast = Number(fig.getAttribute("data-version"));
            const check = () => {
              const busy = document.querySelector('[data-testid="run-status"] .busy');
              // after 100 ms the trailing request (80 ms after the last step) has started, so
              // "not busy and new data" means its answer is on screen, not an earlier one
              if (!busy && Number(fig.getAttribute("data-version")) > vLast && performance.now() - tLast > 100) {
                requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - tLast)));
              } else setTimeout(check, 1);
            };
            // the answer for the last step arrives after the trailing debounce
            setTimeout(check, 1);
          };
          step();
        }),
      [PLOT, d % 2 === 0 ? -1 : 1],
    );
    drags.push(ms);
    await page.waitForTimeout(300);
  }
  const samples = await page.evaluate(() => document.querySelector('[data-testid="run-status"]')?.textContent ?? "");

  // four cards: EKF (1), UKF (2), MHE gn (3), and the fourth quick estimator offered (4)
  const { fourth, cards: cardsShown } = await addFourCards(page, { columns: 3 });
  const four = [];
  for (let i = -1; i < CARD_SAMPLES; i++) {
    const ms = await stepTime(page, EKF_R_SLIDER, PLOT, i % 2 === 0 ? -1 : 1);
    if (i >= 0) four.push(ms);
    await page.waitForTimeout(150);
  }
  // the MHE N slider: first move to a new N after a while at N (compiled in the background by
  // then, or the VM while gcc compiles), then N+1 / N alternately
  const nSel = 'section[aria-label="Estimator 3"] input[type="range"][aria-label^="N slider"]';
  await page.waitForTimeout(SETTLE_S * 1000);
  const nFirst = await stepTime(page, nSel, PLOT, 1);
  const nFirstBack = await stepTime(page, nSel, PLOT, -1);
  // wait until both variants are compiled (the background gcc): a few alternations
  for (let w = 0; w < 3; w++) {
    await page.waitForTimeout(8000);
    await stepTime(page, nSel, PLOT, 1);
    await stepTime(page, nSel, PLOT, -1);
  }
  const nSteps = [];
  for (let i = 0; i < CARD_SAMPLES; i++) {
    nSteps.push(await stepTime(page, nSel, PLOT, i % 2 === 0 ? 1 : -1));
    await page.waitForTimeout(150);
  }
  out = {
    four_cards: cardsShown.map((x) => x.replace(/vs (pinned|first run)/, "").trim()),
    fourth_card: fourth,
    four_median_ms: quantile(four, 0.5),
    four_max_ms: Math.max(...four),
    four_n: four.length,
    n_first_ms: [nFirst, nFirstBack],
    n_median_ms: quantile(nSteps, 0.5),
    n_max_ms: Math.max(...nSteps),
    n_n: nSteps.length,
    dataset: ds.note,
    samplesInfo: samples,
    n: total.length,
    width: WIDTH,
    median_ms: quantile(total, 0.5),
    p90_ms: quantile(total, 0.9),
    min_ms: Math.min(...total),
    max_ms: Math.max(...total),
    answer_median_ms: answer.length ? quantile(answer, 0.5) : null,
    drag_median_ms: quantile(drags, 0.5),
    drag_max_ms: Math.max(...drags),
    drags: drags.length,
    console_errors: problems.length,
    settle_s: SETTLE_S,
    cache_links: cache.n,
  };
} finally {
  await browser.close();
  await server.stop();
  rmSync(cache.dir, { recursive: true, force: true });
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

A drag (10 steps, 16 ms apart, as a mouse drag at 60 Hz): from the last step until the plot
holds the answer for the final setting and no request is pending — median **${f(out.drag_median_ms)} ms**,
max ${f(out.drag_max_ms)} ms over ${out.drags} drags (the 80 ms debounce collapses the steps;
the request in flight is aborted when a newer one starts).

With four cards (${out.four_cards.join(", ")}; NNMHE needs a trained network folder, so it is
not a quick-run card here): the same EKF R step until the residual plot (four runs) is
redrawn — median **${f(out.four_median_ms)} ms**, max ${f(out.four_max_ms)} ms over ${out.four_n} steps
(target ≤ 150 ms). The MHE (Gauss–Newton) card's N slider, N and N+1 alternately once both are
compiled: median **${f(out.n_median_ms)} ms**, max ${f(out.n_max_ms)} ms over ${out.n_n} steps (target
≤ 600 ms); the first move to a never-seen N took ${out.n_first_ms.map(f).join(" / ")} ms (CasADi's
VM answers while gcc compiles that window length in the background; the server pre-compiles
N±1, N±2 after a live MHE run; the first move comes ${out.settle_s} s after the card settled at N,
with no battery MHE step in the server's compile cache at its start).

Command: \`node tests/e2e/bench-slider.mjs --samples ${out.n} --markdown\`.`);
} else {
  console.log(JSON.stringify(out, null, 2));
}
