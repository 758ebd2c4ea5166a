// The Tune page's session: dataset, model, the cards with their configs, presets and pinned
// baselines, and the plot choices. It lives in the URL hash (`#/tune?dataset=…&model=…&s=…`,
// `s` = base64url of versioned JSON, so a link reproduces the page) and in local storage (a
// reload, or coming back from another page, restores it). Pure functions; the page writes.
import type { ConfigValue } from "../forms/SchemaForm";

export const SESSION_VERSION = 1;
export const STORAGE_KEY = "estune.tune.session";

/** Metrics of the run a card's changes are measured against. */
export interface Baseline {
  metrics: Record<string, unknown>;
  /** true: pinned by the user; false: the card's first run since its type last changed */
  pinned: boolean;
  /** when it was taken (ISO time), for the column's title */
  at: string;
}

export interface CardSession {
  estimator: string;
  config: ConfigValue;
  color: string;
  /** the preset the card started from (its id), "" when none */
  preset?: string;
  baseline?: Baseline;
  /** hidden from the plots (the metrics table still shows it) */
  hidden?: boolean;
}

export interface PlotPrefs {
  /** the state of the RMSE(t) plot ("" = the default) */
  rmseVar?: string;
  /** draw the ±2σ bands (default true) */
  bands?: boolean;
  /** y ranges from the data after the start-up transient (the first TRANSIENT_FRACTION) */
  skipTransient?: boolean;
}

export interface Session {
  v: number;
  dataset: string;
  model: string;
  cards: CardSession[];
  plots: PlotPrefs;
}

/** The share of the record a "skip the start-up transient" y range leaves out. */
export const TRANSIENT_FRACTION = 0.05;

/** Numbers to 6 significant digits: baselines in the URL stay short. */
function compactNumbers(v: unknown): unknown {
  if (typeof v === "number") return Number.isFinite(v) ? Number(v.toPrecision(6)) : null;
  if (Array.isArray(v)) return v.map(compactNumbers);
  if (v && typeof v === "object") return Object.fromEntries(Object.entries(v).map(([k, x]) => [k, compactNumbers(x)]));
  return v;
}

function toBase64Url(text: string): string {
  const bytes = new TextEncoder().encode(text);
  let bin = "";
  for (let i = 0; i < bytes.length; i++) bin += String.fromCharCode(bytes[i]);
  return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(s: string): string {
  const b64 = s.replace(/-/g, "+").replace(/_/g, "/");
  const bin = atob(b64 + "=".repeat((4 - (b64.length % 4)) % 4));
  const bytes = Uint8Array.from(bin, (c) => c.charCodeAt(0));
  return new TextDecoder("utf-8", { fatal: true }).decode(bytes);
}

/** The `s` parameter of a session: base64url of its JSON (baseline numbers rounded). */
export function encodeSession(s: Session): string {
  const cards = s.cards.map((c) => {
    const out: Record<string, unknown> = { estimator: c.estimator, config: c.config, color: c.color };
    if (c.preset) out.preset = c.preset;
    if (c.baseline) out.baseline = { ...c.baseline, metrics: compactNumbers(c.baseline.metrics) };
    if (c.hidden) out.hidden = true;
    return out;
  });
  const plots: Record<string, unknown> = {};
  if (s.plots.rmseVar) plots.rmseVar = s.plots.rmseVar;
  if (s.plots.bands === false) plots.bands = false;
  if (s.plots.skipTransient) plots.skipTransient = true;
  return toBase64Url(JSON.stringify({ v: SESSION_VERSION, dataset: s.dataset, model: s.model, cards, plots }));
}

export type Decoded = { session: Session; error?: undefined } | { session?: undefined; error: string };

const isObj = (v: unknown): v is Record<string, unknown> => typeof v === "object" && v !== null && !Array.isArray(v);

/** Read an `s` parameter; every problem is a sentence (the page shows it and starts afresh). */
export function decodeSession(s: string): Decoded {
  let doc: unknown;
  try {
    doc = JSON.parse(fromBase64Url(s));
  } catch {
    return { error: "session: the link's session part is not readable (cut off or edited?)" };
  }
  if (!isObj(doc)) return { error: "session: not a session" };
  if (doc.v !== SESSION_VERSION) return { error: `session: version ${String(doc.v)} is not known here (this page reads version ${SESSION_VERSION})` };
  if (typeof doc.dataset !== "string" || typeof doc.model !== "string") return { error: "session: dataset and model are missing" };
  if (!Array.isArray(doc.cards)) return { error: "session: cards are missing" };
  const cards: CardSession[] = [];
  for (const [i, c] of doc.cards.entries()) {
    if (!isObj(c) || typeof c.estimator !== "string" || !isObj(c.config) || typeof c.color !== "string") {
      return { error: `session: card ${i + 1} lacks its estimator, config or colour` };
    }
    const card: CardSession = { estimator: c.estimator, config: c.config as ConfigValue, color: c.color };
    if (typeof c.preset === "string") card.preset = c.preset;
    const b = c.baseline;
    if (isObj(b) && isObj(b.metrics)) card.baseline = { metrics: b.metrics, pinned: b.pinned === true, at: typeof b.at === "string" ? b.at : "" };
    if (c.hidden === true) card.hidden = true;
    cards.push(card);
  }
  const p = isObj(doc.plots) ? doc.plots : {};
  const plots: PlotPrefs = {};
  if (typeof p.rmseVar === "string") plots.rmseVar = p.rmseVar;
  if (p.bands === false) plots.bands = false;
  if (p.skipTransient === true) plots.skipTransient = true;
  return { session: { v: SESSION_VERSION, dataset: doc.dataset, model: doc.model, cards, plots } };
}

/** The Tune hash of a session (dataset and model stay readable beside `s`). */
export function sessionHash(s: Session): string {
  const q = new URLSearchParams();
  if (s.dataset) q.set("dataset", s.dataset);
  if (s.model) q.set("model", s.model);
  q.set("s", encodeSession(s));
  return `#/tune?${q.toString()}`;
}

/**
 * Whether going from one session to the next deserves its own history entry (Back returns to
 * it): a different dataset, model, card list, estimator type, preset, baseline or plot choice.
 * Config edits (a slider drag) replace the current entry unless they come after a pause.
 */
export function structuralChange(a: Session | null, b: Session): boolean {
  if (!a) return true;
  if (a.dataset !== b.dataset || a.model !== b.model || a.cards.length !== b.cards.length) return true;
  if (JSON.stringify(a.plots) !== JSON.stringify(b.plots)) return true;
  return a.cards.some((c, i) => {
    const d = b.cards[i];
    // an automatic baseline (the card's first run) is no step of the user's: only pins count
    const pin = (x: CardSession) => JSON.stringify(x.baseline?.pinned ? x.baseline : null);
    return c.estimator !== d.estimator || (c.preset ?? "") !== (d.preset ?? "") || Boolean(c.hidden) !== Boolean(d.hidden) || pin(c) !== pin(d);
  });
}

/** A config edit this long after the previous history write gets its own entry. */
export const SETTLE_MS = 1500;

/** Whether a card changed in more than its automatic baseline (which no user step sets). */
function userEdit(a: Session, b: Session): boolean {
  const own = (c: CardSession) => JSON.stringify({ ...c, baseline: c.baseline?.pinned ? c.baseline : null });
  return a.cards.some((c, i) => own(c) !== own(b.cards[i]));
}

export function shouldPush(prev: Session | null, next: Session, msSinceWrite: number): boolean {
  if (structuralChange(prev, next)) return true;
  // a run's answer filling a baseline (after a restore from Back/Forward, say) replaces: a push
  // would cut off the entries Forward goes to
  return msSinceWrite >= SETTLE_MS && userEdit(prev!, next);
}

/** Whether the card's config still holds every value of its preset ("modified" otherwise). */
export function presetModified(presetConfig: Record<string, unknown> | undefined, config: ConfigValue): boolean {
  if (!presetConfig) return false;
  return Object.entries(presetConfig).some(([k, v]) => JSON.stringify(config[k]) !== JSON.stringify(v));
}

/** Read a stored session (local storage); null when none or unreadable. */
export function loadStored(storage: Pick<Storage, "getItem"> | undefined): Session | null {
  try {
    const raw = storage?.getItem(STORAGE_KEY);
    if (!raw) return null;
    return decodeSession(raw).session ?? null;
  } catch {
    return null;
  }
}
