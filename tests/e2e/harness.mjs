// Shared helpers of the browser tests: a real `estune serve` on a free loopback port with an
// isolated ESTUNE_DATA_DIR, and Debian's chromium driven by playwright-core.
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdtempSync, mkdirSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import net from "node:net";
import { tmpdir } from "node:os";
import path from "node:path";
import { after, before } from "node:test";
import { fileURLToPath } from "node:url";

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const ARTIFACTS = path.join(ROOT, "tests/e2e/artifacts");
// playwright-core is a dev dependency of the frontend package
const require = createRequire(path.join(ROOT, "frontend/package.json"));
const { chromium } = require("playwright-core");

export const CHROMIUM = process.env.ESTUNE_CHROMIUM ?? "/usr/bin/chromium";
export const CHROMIUM_FLAGS = [
  "--headless",
  "--no-sandbox",
  "--disable-gpu",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--no-first-run",
  "--disable-quic",
];

export function freePort() {
  return new Promise((resolve, reject) => {
    const srv = net.createServer();
    srv.unref();
    srv.on("error", reject);
    srv.listen(0, "127.0.0.1", () => {
      const { port } = srv.address();
      srv.close(() => resolve(port));
    });
  });
}

async function waitHealthy(url, proc, timeoutMs) {
  const t0 = Date.now();
  while (Date.now() - t0 < timeoutMs) {
    if (proc.exitCode !== null) throw new Error(`estune serve exited with ${proc.exitCode}`);
    try {
      const r = await fetch(`${url}/api/health`);
      if (r.ok) return;
    } catch {
      /* not up yet */
    }
    await new Promise((r) => setTimeout(r, 200));
  }
  throw new Error(`estune serve did not answer /api/health within ${timeoutMs} ms`);
}

/** The environment without the caller's ESTUNE_* settings (token, database, Dask, limits). */
function isolatedEnv() {
  return Object.fromEntries(Object.entries(process.env).filter(([k]) => !k.startsWith("ESTUNE_")));
}

/** The server environment the bench scripts add for ESTUNE_BENCH_DIST (another build, for before/after). */
export const benchDistEnv = () => (process.env.ESTUNE_BENCH_DIST ? { ESTUNE_FRONTEND_DIST: process.env.ESTUNE_BENCH_DIST } : {});

/** Start `estune serve` on a free loopback port with its own data folder. */
export async function startServer({ env = {} } = {}) {
  const dataDir = mkdtempSync(path.join(tmpdir(), "estune-e2e-"));
  const port = await freePort();
  const log = [];
  const proc = spawn(path.join(ROOT, ".venv/bin/estune"), ["serve", "--host", "127.0.0.1", "--port", String(port), "--log-level", "warning"], {
    cwd: ROOT,
    env: { ...isolatedEnv(), ESTUNE_DATA_DIR: dataDir, ESTUNE_REPO_ROOT: ROOT, ...env },
    stdio: ["ignore", "pipe", "pipe"],
  });
  proc.stdout.on("data", (d) => log.push(String(d)));
  proc.stderr.on("data", (d) => log.push(String(d)));
  const url = `http://127.0.0.1:${port}`;
  try {
    await waitHealthy(url, proc, 60_000);
  } catch (err) {
    proc.kill("SIGKILL");
    rmSync(dataDir, { recursive: true, force: true });
    throw new Error(`${err.message}\n${log.join("")}`);
  }
  return {
    url,
    dataDir,
    log,
    pid: proc.pid,
    async stop() {
      if (proc.exitCode === null) {
        const done = new Promise((r) => proc.once("exit", r));
        proc.kill("SIGTERM");
        const timer = setTimeout(() => proc.kill("SIGKILL"), 10_000);
        await done;
        clearTimeout(timer);
      }
      rmSync(dataDir, { recursive: true, force: true });
    },
  };
}

/** Chromium with a fresh profile folder; collects console errors and page errors per page. */
export async function startBrowser({ width = 1366, height = 900 } = {}) {
  const profile = mkdtempSync(path.join(tmpdir(), "estune-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport: { width, height },
  });
  return {
    context,
    async newPage() {
      const page = await context.newPage();
      const problems = [];
      page.on("console", (m) => {
        if (m.type() === "error") problems.push(`console.error: ${m.text()}`);
      });
      page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
      return { page, problems };
    },
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** Save a screenshot under tests/e2e/artifacts/ (gitignored) and return its path. */
export async function screenshot(page, name) {
  mkdirSync(ARTIFACTS, { recursive: true });
  const file = path.join(ARTIFACTS, `${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  return file;
}

/**
 * The bundled battery sample the Tune test runs on. When the repository has none yet, a dataset
 * from estune's own battery simulator is imported into this server's data folder, and the
 * returned `note` says so (the test reports it).
 */
export async function batteryDataset(server) {
  const rows = await (await fetch(`${server.url}/api/datasets`)).json();
  const bundled = rows.find((d) => d.source === "bundled" && !d.error && (d.provenance?.model === "battery" || (d.outputs ?? []).some((o) => o.name === "U_t")));
  if (bundled) return { name: bundled.name, note: `bundled dataset ${bundled.name}` };
  const name = "e2e-battery-sim";
  const code = [
    "from estune.data.simulate import simulate",
    "from estune.data.registry import save_dataset",
    "ds = simulate('battery-soc', seed=0, noise=0.0003)",
    `ds.name = '${name}'`,
    "save_dataset(ds, overwrite=True)",
  ].join("\n");
  const { execFileSync } = await import("node:child_process");
  execFileSync(path.join(ROOT, ".venv/bin/python"), ["-c", code], { env: { ...process.env, ESTUNE_DATA_DIR: server.dataDir }, stdio: "pipe" });
  return { name, note: `no bundled battery dataset in datasets/ yet: using simulate('battery-soc', seed=0, noise=0.0003) as ${name}` };
}

/** One server and one Chromium for a test file: `before`/`after` hooks start and stop both
 * (then `setup(suite)`, if given, in the same hook); read `suite.server` and `suite.browser`
 * inside tests (they are set once `before` has run). */
export function serverAndBrowser({ width = 1366, height = 900, env, setup } = {}) {
  const suite = { server: undefined, browser: undefined };
  before(async () => {
    suite.server = await startServer({ env });
    suite.browser = await startBrowser({ width, height });
    if (setup) await setup(suite);
  });
  after(async () => {
    await suite.browser?.close();
    await suite.server?.stop();
  });
  return suite;
}

/**
 * The shared setup of the Tune-page test files: registers the calling file's node:test hooks
 * that start one `estune serve`, one Chromium window of the given size and the battery dataset
 * (`batteryDataset`) before its tests, and close them after. The returned object's `server`,
 * `browser` and `dataset` are set once the `before` hook has run (read them inside tests);
 * `openTune(page)` opens the Tune page on that dataset.
 */
export function batteryTuneSuite({ width = 1366, height = 900 } = {}) {
  const suite = Object.assign(serverAndBrowser({ width, height, setup: async (s) => { s.dataset = await batteryDataset(s.server); } }), {
    /** Open the Tune page on the dataset and wait for its first quick run's metrics (the first
     * run also compiles the filter: seconds). */
    async openTune(page) {
      await page.goto(`${suite.server.url}/#/tune?dataset=${suite.dataset.name}&model=battery`);
      await page.waitForSelector('[data-testid="metrics-table"]', { timeout: 180_000 });
    },
  });
  return suite;
}

/** Record the quick runs (`POST /api/runs`) the server refuses with 422: an estimator whose
 * estimated cost is over the quick-run budget (e.g. MHE with IPOPT) is refused by design and
 * the card offers "Run as a job"; the browser logs each refusal as a failed resource, so the
 * tests discount exactly those. */
export function quickRunRefusals(page) {
  const refused = [];
  page.on("response", (r) => {
    if (r.status() === 422 && r.request().method() === "POST" && new URL(r.url()).pathname === "/api/runs") refused.push(r.url());
  });
  return refused;
}

/** Console problems other than `n` failed-resource 422 lines (the expected refusals). */
export function withoutRefusals(problems, n) {
  const is422 = (p) => /Failed to load resource: the server responded with a status of 422/.test(p);
  const refusals = problems.filter(is422);
  assert.equal(refusals.length, n, `422s in the console: ${refusals.length}, expected ${n}`);
  return problems.filter((p) => !is422(p));
}

/** Wait until a plot's data-version attribute passes `after`; returns the new version. */
export async function waitPlotVersion(page, testId, after, timeout = 60_000) {
  const handle = await page.waitForFunction(
    ([id, v]) => {
      const el = document.querySelector(`[data-testid="${id}"]`);
      const now = Number(el?.getAttribute("data-version") ?? 0);
      return now > v ? now : false;
    },
    [testId, after],
    { timeout },
  );
  return Number(await handle.jsonValue());
}
