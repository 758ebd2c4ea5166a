// Benchmark (issue 14 target: first paint of the Tune page ≤ 1.5 s on a cold server): a fresh
// `estune serve` with an empty data folder and an empty compile cache, a fresh chromium profile
// (no HTTP cache), then `#/tune` opened as a new user would. From the browser's navigation start:
// first contentful paint (the 'paint' PerformanceObserver entries) and the first plotted trace
// (the page's User Timing mark `estune:first-trace`, two animation frames after the first plot
// with data was drawn: the first EKF quick run, answered by CasADi's VM while gcc builds the
// library). Also: server start to its first /api/health answer, and the CPU time of the server's
// process tree (its own, its reaped children's and its live descendants', e.g. gcc) from start
// to the first trace. Each run is a new server, cache, data folder and browser profile.
//   node tests/e2e/bench-first-paint.mjs [--runs 3] [--markdown]
import { mkdtempSync, readFileSync, readdirSync, rmSync } from "node:fs";
import { loadavg, tmpdir } from "node:os";
import path from "node:path";
import { benchDistEnv, startBrowser, startServer } from "./harness.mjs";

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 ? args[i + 1] : dflt;
};
const RUNS = Number(opt("runs", 3));
const MARK = "estune:first-trace";
const TICK = 100; // USER_HZ: /proc/<pid>/stat counts CPU time in 1/100 s on Linux

/** A process's parent, own CPU seconds and its reaped children's; null when it is gone. */
function stat(pid) {
  try {
    const f = readFileSync(`/proc/${pid}/stat`, "utf8").split(")").pop().trim().split(/\s+/);
    // fields after the command name, from state (0): ppid 1, utime 11, stime 12, cutime 13, cstime 14
    return { ppid: Number(f[1]), own: (Number(f[11]) + Number(f[12])) / TICK, children: (Number(f[13]) + Number(f[14])) / TICK };
  } catch {
    return null;
  }
}

/** CPU seconds of a process tree: the root's own and reaped children's, plus live descendants'. */
function treeCpu(root) {
  const s = stat(root);
  if (!s) return NaN;
  let total = s.own + s.children;
  const byParent = new Map();
  for (const d of readdirSync("/proc")) {
    if (!/^\d+$/.test(d)) continue;
    const st = stat(Number(d));
    if (st) byParent.set(Number(d), st);
  }
  const walk = (pid) => {
    for (const [p, st] of byParent) {
      if (st.ppid !== pid) continue;
      total += st.own + st.children;
      walk(p);
    }
  };
  walk(root);
  return total;
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};

async function once() {
  const cache = mkdtempSync(path.join(tmpdir(), "estune-bench-cold-cache-"));
  const browser = await startBrowser({ width: 1366, height: 900 });
  const load = loadavg()[0];
  const t0 = performance.now();
  const server = await startServer({ env: { ESTUNE_CACHE_DIR: cache, ...benchDistEnv() } });
  const healthyMs = performance.now() - t0;
  const cpuHealthy = treeCpu(server.pid);
  try {
    const { page, problems } = await browser.newPage();
    await page.goto(`${server.url}/#/tune`);
    await page.waitForFunction((m) => performance.getEntriesByName(m).length > 0, MARK, { timeout: 180_000, polling: 50 });
    const cpuFirst = treeCpu(server.pid);
    const t = await page.evaluate((m) => {
      const paint = Object.fromEntries(performance.getEntriesByType("paint").map((e) => [e.name, e.startTime]));
      const nav = performance.getEntriesByType("navigation")[0];
      return {
        fcp: paint["first-contentful-paint"] ?? null,
        fp: paint["first-paint"] ?? null,
        trace: performance.getEntriesByName(m)[0].startTime,
        dcl: nav ? nav.domContentLoadedEventEnd : null,
        status: document.querySelector('[data-testid="run-status"]')?.textContent ?? "",
        card: document.querySelector('section[aria-label="Estimator 1"] select')?.value ?? "",
        dataset: document.querySelector("#tune-dataset")?.value ?? "",
        // what the time went to (the JSON output only)
        resources: performance.getEntriesByType("resource").map((e) => `${e.name.replace(location.origin, "")} ${e.startTime.toFixed(0)}–${e.responseEnd.toFixed(0)}`),
      };
    }, MARK);
    return { ...t, healthyMs, cpuHealthy, cpuFirst, load, consoleErrors: problems.length };
  } finally {
    await browser.close();
    await server.stop();
    rmSync(cache, { recursive: true, force: true });
  }
}

const runs = [];
for (let i = 0; i < RUNS; i++) runs.push(await once());
const out = {
  runs: runs.length,
  dataset: runs[0].dataset,
  estimator: runs[0].card,
  fcp_ms: runs.map((r) => r.fcp),
  first_trace_ms: runs.map((r) => r.trace),
  healthy_ms: runs.map((r) => r.healthyMs),
  cpu_start_to_healthy_s: runs.map((r) => r.cpuHealthy),
  cpu_healthy_to_trace_s: runs.map((r) => r.cpuFirst - r.cpuHealthy),
  fcp_median_ms: median(runs.map((r) => r.fcp)),
  first_trace_median_ms: median(runs.map((r) => r.trace)),
  healthy_median_ms: median(runs.map((r) => r.healthyMs)),
  load: runs.map((r) => r.load),
  console_errors: runs.reduce((s, r) => s + r.consoleErrors, 0),
  resources_first_run: runs[0].resources,
};

if (args.includes("--markdown")) {
  const f = (x) => (x === null || Number.isNaN(x) ? "—" : x.toFixed(0));
  const s = (x) => (Number.isNaN(x) ? "—" : x.toFixed(2));
  console.log(`## Dashboard: first paint of the Tune page on a cold server

A fresh \`estune serve\` (empty data folder, empty compile cache) and a fresh chromium profile
(headless, 1366×900, no HTTP cache), then \`#/tune\` opened as a new user would (it shows
${out.dataset} with one ${out.estimator.toUpperCase()} card). Times from the browser's navigation start: first
contentful paint (Paint Timing) and the first plotted trace (the page's \`${MARK}\` mark, two
animation frames after the first plot with data was drawn: the first quick run, answered by
CasADi's VM while gcc builds the library). Server: spawn to its first \`/api/health\` answer
(Python imports), and the CPU time of its process tree (with gcc) up to then and from then to
the first trace. ${out.runs} cold runs, each on a new server; target: first paint ≤ 1.5 s.

| run | first contentful paint [ms] | first trace [ms] | server start → health [ms] | server CPU to health [s] | server CPU health → first trace [s] | load (1 min) |
|---:|---:|---:|---:|---:|---:|---:|
${runs.map((r, i) => `| ${i + 1} | ${f(r.fcp)} | ${f(r.trace)} | ${f(r.healthyMs)} | ${s(r.cpuHealthy)} | ${s(r.cpuFirst - r.cpuHealthy)} | ${r.load.toFixed(1)} |`).join("\n")}
| median | **${f(out.fcp_median_ms)}** | **${f(out.first_trace_median_ms)}** | ${f(out.healthy_median_ms)} | | | |

Console errors: ${out.console_errors}. Command: \`node tests/e2e/bench-first-paint.mjs --runs ${out.runs} --markdown\`.`);
} else {
  console.log(JSON.stringify(out, null, 2));
}
