// Main-thread cost of one slider step on the Tune page with four cards (EKF, UKF, MHE gn and
// the fourth quick estimator offered), from a Chromium trace: the EKF's R slider moves one
// step, the residual plot gets the new data, two frames pass, 150 ms rest (as bench-slider).
// The renderer main thread's self time over the whole stepping window (the rests included:
// plots off screen draw there) is split into scripting (JS, GC), style/layout, paint (paint,
// layerize, commit) and canvas raster (Chromium replays a 2-D canvas's drawing at the end of
// the task that drew it: CanvasRenderingContext2D::FinalizeFrame), divided by the steps; as
// the thread's CPU time (less load-sensitive than the wall time) and as wall time.
// With --cpu-profile a second run of steps under the V8 sampling profiler lists the
// functions with the most self time.
//   node tests/e2e/profile-tune.mjs [--steps 8] [--cpu-profile] [--top 25] [--json] [--trace FILE]
// (--trace writes the trace as JSON: DevTools' Performance panel opens it)
// ESTUNE_BENCH_DIST serves another build (e.g. an older one, for before/after).
import { writeFileSync } from "node:fs";
import { loadavg } from "node:os";
import { benchDistEnv, startBrowser, startServer } from "./harness.mjs";
import { addFourCards, EKF_R_SLIDER, openTune, PLOT, sliderStep } from "./tune-steps.mjs";

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 ? args[i + 1] : dflt;
};
const STEPS = Number(opt("steps", 8));
const TOP = Number(opt("top", 25));

const SCRIPT = new Set(["FunctionCall", "EvaluateScript", "TimerFire", "EventDispatch", "FireAnimationFrame", "RunMicrotasks",
  "v8.compile", "v8.compileModule", "v8.evaluateModule", "v8.run", "v8.callFunction", "V8.Execute", "XHRReadyStateChange", "XHRLoad",
  "FireIdleCallback", "MinorGC", "MajorGC", "V8.GCScavenger", "V8.GCIncrementalMarking", "V8.GCFinalizeMC", "BlinkGC.AtomicPhase",
  "ThreadState::performIdleLazySweep", "ResourceReceivedData", "ResourceFinish", "ParseHTML", "v8.parseOnBackground", "CpuProfiler::StartProfiling",
  "V8.GC_SCAVENGER", "V8.GC_MC", "V8.GCCompactor"]);
const LAYOUT = new Set(["UpdateLayoutTree", "RecalculateStyles", "Layout", "UpdateLayer", "UpdateLayerTree", "HitTest", "PrePaint",
  "IntersectionObserverController::computeIntersections", "ScheduleStyleRecalculation", "InvalidateLayout", "ComputeIntersections"]);
const PAINT = new Set(["Paint", "PaintImage", "CompositeLayers", "Layerize", "Commit", "UpdateLayers", "Decode Image", "PaintSetup",
  "Rasterize", "RasterTask", "draw", "ImageDecodeTask"]);

function bucket(name) {
  if (SCRIPT.has(name) || name.startsWith("V8.GC") || name.startsWith("v8.")) return "script";
  if (LAYOUT.has(name)) return "layout";
  if (PAINT.has(name)) return "paint";
  return "other";
}

/** Self time [µs] per event name on one thread's complete ('X') events: `tdur` is the
 * thread's CPU time (what the work costs, less inflated by other processes than `dur`). */
function selfTimes(events, field) {
  const xs = events.filter((e) => e.ph === "X" && typeof e.dur === "number").sort((a, b) => a.ts - b.ts || b.dur - a.dur);
  const nodes = [];
  const stack = [];
  for (const e of xs) {
    while (stack.length && stack[stack.length - 1].end <= e.ts) stack.pop();
    const parent = stack[stack.length - 1];
    const own = e[field] ?? e.dur;
    if (parent) parent.self -= own;
    const node = { name: e.name, end: e.ts + e.dur, self: own };
    stack.push(node);
    nodes.push(node);
  }
  const out = new Map();
  for (const n of nodes) out.set(n.name, (out.get(n.name) ?? 0) + Math.max(0, n.self));
  return out;
}

/** The page renderer's main thread: the CrRendererMain with the most events. */
function mainThread(events) {
  const names = events.filter((e) => e.ph === "M" && e.name === "thread_name" && e.args?.name === "CrRendererMain");
  let best = null;
  let bestN = -1;
  for (const m of names) {
    const n = events.reduce((k, e) => k + (e.pid === m.pid && e.tid === m.tid ? 1 : 0), 0);
    if (n > bestN) [best, bestN] = [m, n];
  }
  if (!best) throw new Error("no CrRendererMain thread in the trace");
  return events.filter((e) => e.pid === best.pid && e.tid === best.tid);
}

async function step(page, dir) {
  const ms = await sliderStep(page, EKF_R_SLIDER, PLOT, dir);
  await page.waitForTimeout(150);
  return ms;
}

async function steps(page, n) {
  const out = [];
  for (let i = 0; i < n; i++) out.push(await step(page, i % 2 === 0 ? -1 : 1));
  return out;
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};

const server = await startServer({ env: benchDistEnv() });
const browser = await startBrowser({ width: 1366, height: 900 });
const report = { steps: STEPS, load_before: loadavg()[0] };
try {
  const { page, problems } = await openTune(server, browser);
  report.cards = (await addFourCards(page)).cards;
  await steps(page, 3); // warm-up (JIT, caches)

  const cdp = await page.context().newCDPSession(page);
  const events = [];
  cdp.on("Tracing.dataCollected", (m) => events.push(...m.value));
  const done = new Promise((r) => cdp.once("Tracing.tracingComplete", r));
  await cdp.send("Tracing.start", {
    traceConfig: { includedCategories: ["devtools.timeline", "disabled-by-default-devtools.timeline", "v8", "v8.execute", "blink", "cc", "gpu", "__metadata"] },
    transferMode: "ReportEvents",
  });
  const t0 = Date.now();
  const timed = await steps(page, STEPS);
  const wall = timed.map((x) => x.ms);
  const clientMs = timed.filter((x) => x.after !== null).map((x) => x.after + x.before);
  const windowMs = Date.now() - t0;
  await cdp.send("Tracing.end");
  await done;
  if (opt("trace", null)) writeFileSync(opt("trace", null), JSON.stringify({ traceEvents: events }));
  const main = mainThread(events);
  const perStep = (us) => +(us / 1000 / STEPS).toFixed(1);
  const split = (field) => {
    const self = selfTimes(main, field);
    const sum = { script: 0, layout: 0, paint: 0, canvas: 0, other: 0 };
    for (const [name, us] of self) sum[name.startsWith("Canvas") ? "canvas" : bucket(name)] += us;
    return {
      per_step_ms: Object.fromEntries(Object.entries(sum).map(([k, v]) => [k, perStep(v)])),
      total_ms: perStep(Object.values(sum).reduce((a, b) => a + b, 0)),
      top: [...self].sort((a, b) => b[1] - a[1]).slice(0, 12).map(([n, us]) => `${n} ${perStep(us)}`),
    };
  };
  Object.assign(report, {
    wall_median_ms: median(wall),
    wall_ms: wall.map((x) => Math.round(x)),
    // the step's wall time outside the request (input to request start, answer to frame)
    client_median_ms: clientMs.length ? median(clientMs) : null,
    client_ms: clientMs.map((x) => Math.round(x)),
    window_ms: windowMs,
    cpu: split("tdur"),
    wall: split("dur"),
    console_errors: problems.length,
  });

  if (args.includes("--cpu-profile")) {
    await cdp.send("Profiler.enable");
    await cdp.send("Profiler.setSamplingInterval", { interval: 200 });
    await cdp.send("Profiler.start");
    await steps(page, STEPS);
    const { profile } = await cdp.send("Profiler.stop");
    const byId = new Map(profile.nodes.map((n) => [n.id, n]));
    const self = new Map();
    profile.samples.forEach((id, i) => {
      const f = byId.get(id).callFrame;
      const key = `${f.functionName || "(anon)"} ${f.url.split("/").pop()}:${f.lineNumber + 1}:${f.columnNumber + 1}`;
      self.set(key, (self.get(key) ?? 0) + (profile.timeDeltas[i] ?? 0));
    });
    report.cpu_profile_top = [...self].filter(([k]) => !k.startsWith("(idle)")).sort((a, b) => b[1] - a[1]).slice(0, TOP)
      .map(([k, us]) => `${(us / 1000 / STEPS).toFixed(2)} ms/step  ${k}`);
  }
} finally {
  await browser.close();
  await server.stop();
}
report.load_after = loadavg()[0];
if (args.includes("--json")) console.log(JSON.stringify(report, null, 2));
else {
  console.log(`cards: ${report.cards?.join(", ")}; ${STEPS} steps; load ${report.load_before.toFixed(1)} → ${report.load_after.toFixed(1)}`);
  console.log(`step to plot, wall median ${report.wall_median_ms?.toFixed(0)} ms (${report.wall_ms?.join(" ")})`);
  console.log(`  of it outside the request (input → request start, answer → frame): median ${report.client_median_ms?.toFixed(0)} ms (${report.client_ms?.join(" ")})`);
  for (const k of ["cpu", "wall"]) {
    const r = report[k];
    if (!r) continue;
    const p = r.per_step_ms;
    console.log(`main thread ${k === "cpu" ? "CPU" : "wall"} time per step: ${r.total_ms} ms = script ${p.script}, style/layout ${p.layout}, paint ${p.paint}, canvas raster ${p.canvas}, other ${p.other}`);
    console.log(`  top [ms/step]: ${r.top.join(", ")}`);
  }
  if (report.cpu_profile_top) console.log(`V8 self time:\n  ${report.cpu_profile_top.join("\n  ")}`);
  console.log(`console errors: ${report.console_errors}`);
}
