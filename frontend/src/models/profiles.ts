// The Models page's simulation form as plain data, and its translation into the body of
// POST /api/simulations (the generic simulator's options, ARCHITECTURE "Simulated datasets").
// Every number is typed as text in the form; a bad one raises an Error whose message starts
// with the field it belongs to ("inputs.F.values: ..."), which the page shows beside it.

export type ProfileKind = "constant" | "steps" | "random_walk" | "chirp";

export const PROFILE_KINDS: { kind: ProfileKind; title: string }[] = [
  { kind: "constant", title: "constant" },
  { kind: "steps", title: "steps" },
  { kind: "random_walk", title: "random walk" },
  { kind: "chirp", title: "chirp" },
];

/** One input's profile as typed (all numbers as text). */
export interface ProfileForm {
  kind: ProfileKind;
  value: string;
  /** steps: comma lists of switching times [s] and the values from each time on */
  times: string;
  values: string;
  /** random walk: step std, hold time [s], start value, optional bounds */
  std: string;
  hold: string;
  start: string;
  lower: string;
  upper: string;
  /** chirp: amplitude, start/end frequency [Hz], offset */
  amplitude: string;
  f0: string;
  f1: string;
  offset: string;
}

const round2 = (x: number) => Number(x.toPrecision(2));

/**
 * A sensible first profile for an input of the given nominal size; with the record's timing the
 * chirp sweeps from two periods per record to a fifth of the Nyquist frequency and the steps
 * and the random walk's hold follow the duration.
 */
export function defaultProfile(nominal = 1, timing?: { duration: number; Ts: number }): ProfileForm {
  const a = Number.isFinite(nominal) && nominal !== 0 ? Math.abs(nominal) : 1;
  const d = timing && timing.duration > 0 ? timing.duration : 10;
  const f0 = timing ? round2(2 / d) : 0.1;
  const f1 = timing && timing.Ts > 0 ? round2(0.1 / timing.Ts) : 2;
  return {
    kind: "chirp",
    value: String(a),
    times: `0, ${round2(d / 5)}, ${round2(d / 2)}`,
    values: `0, ${a}, ${-a}`,
    std: String(a / 2),
    hold: String(round2(d / 20)),
    start: "0",
    lower: "",
    upper: "",
    amplitude: String(a),
    f0: String(f0),
    f1: String(Math.max(f1, f0)),
    offset: "0",
  };
}

export type Profile =
  | { kind: "constant"; value: number }
  | { kind: "steps"; times: number[]; values: number[] }
  | { kind: "random_walk"; std: number; hold: number; start: number; lower?: number; upper?: number }
  | { kind: "chirp"; amplitude: number; f0: number; f1: number; offset: number };

/** A number typed in a field; "" is an error unless `optional` (then undefined). */
export function parseNumber(text: string, field: string, opts: { optional?: boolean; min?: number; positive?: boolean } = {}): number | undefined {
  const s = text.trim();
  if (s === "") {
    if (opts.optional) return undefined;
    throw new Error(`${field}: enter a number`);
  }
  const x = Number(s);
  if (!Number.isFinite(x)) throw new Error(`${field}: '${s}' is not a number`);
  if (opts.positive && !(x > 0)) throw new Error(`${field}: must be greater than 0 (got ${s})`);
  if (opts.min !== undefined && x < opts.min) throw new Error(`${field}: must be at least ${opts.min} (got ${s})`);
  return x;
}

function req(text: string, field: string, opts: { min?: number; positive?: boolean } = {}): number {
  return parseNumber(text, field, opts) as number;
}

/** "1, 2.5; 3" or "1 2 3" -> [1, 2.5, 3]; errors name the field and the bad item. */
export function parseList(text: string, field: string): number[] {
  const items = text.split(/[\s,;]+/).filter((s) => s !== "");
  if (!items.length) throw new Error(`${field}: enter at least one number (a comma list)`);
  return items.map((s, i) => {
    const x = Number(s);
    if (!Number.isFinite(x)) throw new Error(`${field}: item ${i + 1} '${s}' is not a number`);
    return x;
  });
}

/** The simulator's PROFILE for one input form. */
export function profileSpec(form: ProfileForm, field: string): Profile {
  switch (form.kind) {
    case "constant":
      return { kind: "constant", value: req(form.value, `${field}.value`) };
    case "steps": {
      const times = parseList(form.times, `${field}.times`);
      const values = parseList(form.values, `${field}.values`);
      if (times.length !== values.length) {
        throw new Error(`${field}.values: ${values.length} values for ${times.length} times (one value per switching time)`);
      }
      for (let i = 1; i < times.length; i++) {
        if (!(times[i] > times[i - 1])) throw new Error(`${field}.times: times must increase (${times[i - 1]} then ${times[i]})`);
      }
      return { kind: "steps", times, values };
    }
    case "random_walk": {
      const p: Profile = {
        kind: "random_walk",
        std: req(form.std, `${field}.std`, { min: 0 }),
        hold: req(form.hold, `${field}.hold`, { positive: true }),
        start: req(form.start, `${field}.start`),
      };
      const lower = parseNumber(form.lower, `${field}.lower`, { optional: true });
      const upper = parseNumber(form.upper, `${field}.upper`, { optional: true });
      if (lower !== undefined) p.lower = lower;
      if (upper !== undefined) p.upper = upper;
      if (lower !== undefined && upper !== undefined && !(upper > lower)) {
        throw new Error(`${field}.upper: must be greater than lower (${lower})`);
      }
      return p;
    }
    case "chirp":
      return {
        kind: "chirp",
        amplitude: req(form.amplitude, `${field}.amplitude`),
        f0: req(form.f0, `${field}.f0`, { min: 0 }),
        f1: req(form.f1, `${field}.f1`, { min: 0 }),
        offset: req(form.offset, `${field}.offset`),
      };
  }
}

/** The whole simulation form. */
export interface SimulationForm {
  duration: string;
  /** "" = the model's default_Ts */
  Ts: string;
  seed: string;
  /** measurement noise std relative to each output's rms (0 = noise-free) */
  noise: string;
  inputs: Record<string, ProfileForm>;
}

export interface SimulationBody {
  spec: { model: string; duration: number; Ts?: number; inputs: Record<string, Profile> };
  seed: number;
  noise: number;
  model_text?: string;
  save_as?: string;
  /** replace a dataset of the `save_as` name */
  overwrite?: boolean;
  width: number;
}

/**
 * The body of POST /api/simulations. `inputNames` are the model's inputs in order (every one
 * gets a profile); `modelText` is sent for an unsaved declaration.
 */
export function simulationBody(
  model: string,
  inputNames: string[],
  form: SimulationForm,
  opts: { modelText?: string; saveAs?: string; width?: number; maxDuration?: number } = {},
): SimulationBody {
  const duration = req(form.duration, "duration", { positive: true });
  if (opts.maxDuration !== undefined && duration > opts.maxDuration) {
    throw new Error(`duration: at most ${opts.maxDuration} s here (got ${duration})`);
  }
  const Ts = parseNumber(form.Ts, "Ts", { optional: true, positive: true });
  if (Ts !== undefined && Ts >= duration) throw new Error(`Ts: must be shorter than the duration (${duration} s)`);
  const seedText = form.seed.trim() || "0";
  const seed = Number(seedText);
  if (!Number.isInteger(seed) || seed < 0) throw new Error(`seed: a whole number ≥ 0 (got '${form.seed}')`);
  const noise = req(form.noise.trim() === "" ? "0" : form.noise, "noise", { min: 0 });
  const inputs: Record<string, Profile> = {};
  for (const u of inputNames) {
    const f = form.inputs[u];
    if (!f) throw new Error(`inputs.${u}: no profile for input '${u}'`);
    inputs[u] = profileSpec(f, `inputs.${u}`);
  }
  const body: SimulationBody = {
    spec: { model, duration, ...(Ts !== undefined ? { Ts } : {}), inputs },
    seed,
    noise,
    width: opts.width ?? 800,
  };
  if (opts.modelText !== undefined) body.model_text = opts.modelText;
  if (opts.saveAs) body.save_as = opts.saveAs;
  return body;
}

/** The field a message is about: "inputs.F.values: ..." -> "inputs.F.values". */
export function fieldOf(message: string): string | null {
  const m = /^([A-Za-z_][\w.]*(?:\[\d+\])?):\s/.exec(message);
  return m ? m[1] : null;
}
