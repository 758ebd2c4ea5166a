// The Compare page's reading aids (pure functions): readable dataset names for simulated data,
// units of a row's variable from its model's description, rows grouped by variable, and the
// "best" mark defined as: the lowest value of the shown metric (highest for R²) among the shown
// rows of the same variable, only when that group has at least two rows that differ, so a
// lone row or the worst row never carries it.

export interface ModelUnits {
  name: string;
  states?: { name: string; unit: string }[];
  inputs?: { name: string; unit: string }[];
  outputs?: { name: string; unit: string }[];
}

/** `sim:battery-soc` with noise 0.01 reads "battery-soc (simulated, noise 0.01)"; stored names as they are. */
export function datasetLabel(dataset: string, noise?: string | number | null): string {
  if (!dataset.startsWith("sim:")) return dataset;
  const n = noise === null || noise === undefined || noise === "" ? "" : `, noise ${noise}`;
  return `${dataset.slice(4)} (simulated${n})`;
}

/** model name → variable name → unit, from GET /api/models. */
export function unitTable(models: ModelUnits[] | undefined): Map<string, Map<string, string>> {
  const out = new Map<string, Map<string, string>>();
  for (const m of models ?? []) {
    const vars = new Map<string, string>();
    for (const v of [...(m.inputs ?? []), ...(m.outputs ?? []), ...(m.states ?? [])]) vars.set(v.name, v.unit);
    out.set(m.name, vars);
  }
  return out;
}

/** The unit of a variable of a model ("" when undeclared or unknown; "1" and "-" read "1"). */
export function unitOf(units: Map<string, Map<string, string>>, model: string, variable: string): string {
  const u = (units.get(model)?.get(variable) ?? "").trim();
  return u === "-" ? "1" : u;
}

/** "SOC [1]", or "slip" without a declared unit. */
export function withUnit(variable: string, unit: string): string {
  return unit ? `${variable} [${unit}]` : variable;
}

/** Metrics where larger is better. */
export const HIGHER_IS_BETTER = new Set(["r2", "r2_raw"]);

export interface Groupable {
  key: string;
  variable: string;
  metric: string;
  mean: number | null;
}

/** The keys of the best row of each variable group (see the file comment). */
export function bestKeys(rows: Groupable[]): Set<string> {
  const byVar = new Map<string, Groupable[]>();
  for (const r of rows) byVar.set(`${r.variable}|${r.metric}`, [...(byVar.get(`${r.variable}|${r.metric}`) ?? []), r]);
  const out = new Set<string>();
  for (const group of byVar.values()) {
    const ok = group.filter((r) => typeof r.mean === "number" && Number.isFinite(r.mean));
    if (ok.length < 2) continue;
    const higher = HIGHER_IS_BETTER.has(ok[0].metric);
    const score = (r: Groupable) => (higher ? -(r.mean as number) : (r.mean as number));
    const lo = Math.min(...ok.map(score));
    const hi = Math.max(...ok.map(score));
    if (lo === hi) continue; // all equal: none is better
    for (const r of ok) if (score(r) === lo) out.add(r.key);
  }
  return out;
}

/** Rows in groups by variable (groups in name order, rows keeping their given order). */
export function groupByVariable<R extends { variable: string }>(rows: R[]): { variable: string; rows: R[] }[] {
  const order = [...new Set(rows.map((r) => r.variable))].sort((a, b) => a.localeCompare(b));
  return order.map((variable) => ({ variable, rows: rows.filter((r) => r.variable === variable) }));
}

/** What "best" means, for the badge's title and the caption. */
export function bestDefinition(metricLabel: string, metric: string): string {
  return `best = the ${HIGHER_IS_BETTER.has(metric) ? "highest" : "lowest"} ${metricLabel} among the shown rows of the same variable (marked only when that variable has two or more rows that differ)`;
}
