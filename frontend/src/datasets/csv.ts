// Client-side look at an uploaded CSV before it is sent: the header, the first rows for the
// preview plot, and a first guess of each column's role. The server does the real validation;
// its messages name the column ("column 'U_t': ..."), which the page shows beside that column.

/** "output+truth": one column that is both a measured output and the truth of a state of the
 * same name (truth has its own namespace, e.g. a vehicle's measured and true speed `v`). */
export type Role = "time" | "input" | "output" | "truth" | "output+truth" | "ignore";

export interface CsvPreview {
  columns: string[];
  rows: string[][];
  /** per column: every non-empty preview cell parses as a number */
  numeric: boolean[];
}

/** Split one CSV line (commas, double-quoted fields with "" escapes). */
export function splitCsvLine(line: string, sep = ","): string[] {
  const out: string[] = [];
  let cur = "";
  let quoted = false;
  for (let i = 0; i < line.length; i++) {
    const c = line[i];
    if (quoted) {
      if (c === '"' && line[i + 1] === '"') {
        cur += '"';
        i++;
      } else if (c === '"') quoted = false;
      else cur += c;
    } else if (c === '"') quoted = true;
    else if (c === sep) {
      out.push(cur.trim());
      cur = "";
    } else cur += c;
  }
  out.push(cur.trim());
  return out;
}

const MISSING = new Set(["", "nan", "na", "null", "none"]);

export function parseCsvPreview(text: string, maxRows = 2000, sep = ","): CsvPreview {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== "");
  if (!lines.length) throw new Error("file: the file is empty");
  const columns = splitCsvLine(lines[0], sep);
  const rows = lines.slice(1, maxRows + 1).map((l) => splitCsvLine(l, sep));
  const numeric = columns.map((_, j) =>
    rows.every((r) => MISSING.has((r[j] ?? "").toLowerCase()) || Number.isFinite(Number(r[j]))),
  );
  return { columns, rows, numeric };
}

/** A first guess: the time column by name, the other numeric columns as outputs. */
export function guessRoles(p: CsvPreview): Role[] {
  const timeIdx = p.columns.findIndex((c) => /^(t|time|time_s|time \[s\]|seconds?)$/i.test(c));
  return p.columns.map((c, j) => {
    if (j === timeIdx) return "time";
    if (!p.numeric[j]) return "ignore";
    if (/^(i|current|u:.*|input.*)$/i.test(c)) return "input";
    if (/^x:/i.test(c)) return "truth";
    return "output";
  });
}

export interface ColumnSetting {
  column: string;
  role: Role;
  channel: string;
  unit: string;
}

/** The importer's column mapping (backend ColumnMapping) from the per-column settings. */
export function buildMapping(cols: ColumnSetting[], extra: { nonfinite?: "reject" | "interpolate"; timeScale?: number } = {}) {
  const time = cols.find((c) => c.role === "time");
  if (!time) throw new Error("mapping.time: mark one column as time");
  const pick = (role: Role) =>
    Object.fromEntries(cols.filter((c) => c.role === role || (c.role === "output+truth" && (role === "output" || role === "truth"))).map((c) => [c.channel || c.column, c.column]));
  const units = Object.fromEntries(cols.filter((c) => c.role !== "ignore" && c.role !== "time" && c.unit).map((c) => [c.channel || c.column, c.unit]));
  return {
    time: time.column,
    time_scale: extra.timeScale ?? 1,
    inputs: pick("input"),
    outputs: pick("output"),
    truth: pick("truth"),
    units,
    nonfinite: extra.nonfinite ?? "reject",
  };
}

/**
 * Which column a server message is about: "column 'U_t': …", "mapping.outputs: column 'x' not
 * found …". Returns the column name, or null for file-level messages.
 */
export function columnOfError(message: string): string | null {
  const m = /column\s+'((?:[^'\\]|\\.)*)'|column\s+"([^"]*)"/.exec(message);
  return m ? (m[1] ?? m[2]) : null;
}

/** Numbers of one preview column (missing cells as null) for the preview plot. */
export function numbers(p: CsvPreview, j: number): (number | null)[] {
  return p.rows.map((r) => {
    const v = (r[j] ?? "").trim();
    if (MISSING.has(v.toLowerCase())) return null;
    const x = Number(v);
    return Number.isFinite(x) ? x : null;
  });
}
