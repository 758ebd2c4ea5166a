// A small Markdown parser for the subset our job reports use (experiments/report.py and the
// job handlers): ATX headings, paragraphs, bullet and numbered lists (nested by indentation),
// block quotes, fenced code, rules and GitHub tables; inline code, **strong**, *emphasis*,
// links, images and backslash escapes. It produces a tree of plain objects, never HTML: the
// renderer (Markdown.tsx) turns it into React elements, so raw HTML in a report shows as text.

export type Inline =
  | { kind: "text"; text: string }
  | { kind: "code"; text: string }
  | { kind: "strong"; children: Inline[] }
  | { kind: "em"; children: Inline[] }
  | { kind: "link"; href: string; children: Inline[] }
  | { kind: "image"; src: string; alt: string }
  | { kind: "br" };

export type Align = "left" | "right" | "center" | null;

export type Block =
  | { kind: "heading"; level: number; children: Inline[] }
  | { kind: "paragraph"; children: Inline[] }
  | { kind: "list"; ordered: boolean; start: number; items: Block[][] }
  | { kind: "quote"; children: Block[] }
  | { kind: "code"; lang: string; text: string }
  | { kind: "table"; align: Align[]; header: Inline[][]; rows: Inline[][][] }
  | { kind: "hr" };

const ESCAPABLE = "\\`*_{}[]()#+-.!|<>~\"'";

/**
 * A URL the renderer may put in an href/src: absolute http(s), or relative (no scheme, not
 * protocol-relative). Anything else (javascript:, data:, vbscript:, file:, //host, or a URL with
 * whitespace/control characters that browsers would strip before reading the scheme) is null.
 */
export function safeUrl(raw: string): string | null {
  const url = raw.trim();
  if (!url || /[\u0000-\u0020\u007f-\u009f]/.test(url)) return null;
  if (/^https?:\/\/[^/]/i.test(url)) return url;
  if (url.startsWith("//") || url.startsWith("\\")) return null;
  // a scheme is letters/digits/+.- before the first ':' that comes before any / ? #
  const colon = url.indexOf(":");
  const cut = url.search(/[/?#]/);
  if (colon >= 0 && (cut < 0 || colon < cut)) return null;
  return url;
}

/** True for a URL without a scheme: it names a file beside the report. */
export function isRelative(url: string): boolean {
  return !/^https?:\/\//i.test(url);
}

// ---------------------------------------------------------------- inline

function findClosingBackticks(s: string, from: number, n: number): number {
  let i = from;
  while (i < s.length) {
    const j = s.indexOf("`", i);
    if (j < 0) return -1;
    let k = j;
    while (k < s.length && s[k] === "`") k++;
    if (k - j === n) return j;
    i = k;
  }
  return -1;
}

/** The backtick run starting at `i`: its length and where the run that closes it starts (-1: none). */
function backtickRun(s: string, i: number): { n: number; close: number } {
  let n = 0;
  while (s[i + n] === "`") n++;
  return { n, close: findClosingBackticks(s, i + n, n) };
}

/**
 * For a scan looking for a delimiter: the last index of the literal that starts at `i` (a
 * backslash escape or a whole code span, inside which delimiters do not count), or `i` itself
 * when none starts there. An unclosed backtick run is skipped whole only with `skipUnclosedRun`.
 */
function endOfLiteral(s: string, i: number, skipUnclosedRun: boolean): number {
  if (s[i] === "\\") return i + 1;
  if (s[i] === "`") {
    const { n, close } = backtickRun(s, i);
    if (close >= 0) return close + n - 1;
    if (skipUnclosedRun) return i + n - 1;
  }
  return i;
}

/** Index of the `]` matching the `[` at `open` (nesting and escapes respected), or -1. */
function matchBracket(s: string, open: number): number {
  let depth = 0;
  for (let i = open; i < s.length; i++) {
    const skipTo = endOfLiteral(s, i, false);
    if (skipTo !== i) {
      i = skipTo;
      continue;
    }
    const c = s[i];
    if (c === "[") depth++;
    else if (c === "]" && --depth === 0) return i;
  }
  return -1;
}

/** `(url "title")` right after a `]`: the url and the index after `)`, or null. */
function linkTarget(s: string, at: number): { url: string; end: number } | null {
  if (s[at] !== "(") return null;
  let depth = 0;
  for (let i = at; i < s.length; i++) {
    if (s[i] === "\\") {
      i++;
      continue;
    }
    if (s[i] === "(") depth++;
    else if (s[i] === ")" && --depth === 0) {
      let inner = s.slice(at + 1, i).trim();
      // an optional title after the URL is dropped
      const titled = /^(\S+)\s+("[^"]*"|'[^']*')$/.exec(inner);
      if (titled) inner = titled[1];
      if (inner.startsWith("<") && inner.endsWith(">")) inner = inner.slice(1, -1);
      return { url: inner.replace(/\\(.)/g, "$1"), end: i + 1 };
    }
  }
  return null;
}

const isWordChar = (c: string | undefined) => c !== undefined && /[\p{L}\p{N}]/u.test(c);
const isSpace = (c: string | undefined) => c === undefined || /\s/.test(c);

/** Position of a closing emphasis delimiter `delim` for an opener ending at `from`, or -1. */
function findCloser(s: string, from: number, delim: string): number {
  const ch = delim[0];
  for (let i = from; i < s.length; i++) {
    // an unclosed run of backticks is plain text, so delimiters in it do not close either
    const skipTo = endOfLiteral(s, i, true);
    if (skipTo !== i) {
      i = skipTo;
      continue;
    }
    if (s[i] === ch) {
      // a whole run of the delimiter character: `**` inside `*…*` is not its closer
      let run = 0;
      while (s[i + run] === ch) run++;
      const closes =
        run === delim.length && i > from && !isSpace(s[i - 1]) &&
        // underscores close only at a word boundary: R_s, rmse_total stay text
        !(ch === "_" && isWordChar(s[i + run]));
      if (closes) return i;
      i += run - 1;
    }
  }
  return -1;
}

/** Parse inline Markdown into a list of nodes (text merged). */
export function parseInline(s: string): Inline[] {
  const out: Inline[] = [];
  let text = "";
  const flush = () => {
    if (text) out.push({ kind: "text", text });
    text = "";
  };
  let i = 0;
  while (i < s.length) {
    const c = s[i];
    if (c === "\\" && i + 1 < s.length) {
      if (s[i + 1] === "\n") {
        flush();
        out.push({ kind: "br" });
        i += 2;
        continue;
      }
      if (ESCAPABLE.includes(s[i + 1])) {
        text += s[i + 1];
        i += 2;
        continue;
      }
    }
    if (c === "`") {
      const { n, close } = backtickRun(s, i);
      if (close >= 0) {
        flush();
        let code = s.slice(i + n, close).replace(/\n/g, " ");
        if (code.length > 1 && code.startsWith(" ") && code.endsWith(" ") && code.trim()) code = code.slice(1, -1);
        out.push({ kind: "code", text: code });
        i = close + n;
        continue;
      }
      text += "`".repeat(n);
      i += n;
      continue;
    }
    if (c === "!" && s[i + 1] === "[") {
      const close = matchBracket(s, i + 1);
      const target = close >= 0 ? linkTarget(s, close + 1) : null;
      if (target) {
        flush();
        out.push({ kind: "image", src: target.url, alt: s.slice(i + 2, close).replace(/\\(.)/g, "$1") });
        i = target.end;
        continue;
      }
    }
    if (c === "[") {
      const close = matchBracket(s, i);
      const target = close >= 0 ? linkTarget(s, close + 1) : null;
      if (target) {
        flush();
        out.push({ kind: "link", href: target.url, children: parseInline(s.slice(i + 1, close)) });
        i = target.end;
        continue;
      }
    }
    if (c === "<") {
      const m = /^<(https?:\/\/[^\s<>]+)>/i.exec(s.slice(i));
      if (m) {
        flush();
        out.push({ kind: "link", href: m[1], children: [{ kind: "text", text: m[1] }] });
        i += m[0].length;
        continue;
      }
    }
    if (c === "*" || c === "_") {
      const double = s[i + 1] === c;
      const delim = double ? c + c : c;
      const after = s[i + delim.length];
      const leftFlanking = !isSpace(after) && !(c === "_" && isWordChar(s[i - 1]));
      if (leftFlanking) {
        const close = findCloser(s, i + delim.length, delim);
        if (close >= 0) {
          flush();
          const children = parseInline(s.slice(i + delim.length, close));
          out.push(double ? { kind: "strong", children } : { kind: "em", children });
          i = close + delim.length;
          continue;
        }
      }
      text += delim;
      i += delim.length;
      continue;
    }
    if (c === "\n") {
      // two trailing spaces before a newline are a hard break; otherwise a soft break (space)
      if (text.endsWith("  ")) {
        text = text.replace(/ +$/, "");
        flush();
        out.push({ kind: "br" });
      } else {
        text = text.replace(/ +$/, "") + " ";
      }
      i++;
      continue;
    }
    text += c;
    i++;
  }
  flush();
  return out;
}

/** The plain text of inline nodes (alt text, test helpers). */
export function inlineText(nodes: Inline[]): string {
  return nodes
    .map((n) => (n.kind === "text" || n.kind === "code" ? n.text : n.kind === "image" ? n.alt : n.kind === "br" ? "\n" : inlineText(n.children)))
    .join("");
}

// ---------------------------------------------------------------- blocks

const FENCE = /^ {0,3}(`{3,}|~{3,})\s*([^`\s]*)/;
const HEADING = /^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$/;
const RULE = /^ {0,3}([-*_])(?:[ \t]*\1){2,}[ \t]*$/;
const ITEM = /^( {0,3})([-*+]|\d{1,9}[.)])([ \t]+|$)(.*)$/;
const QUOTE = /^ {0,3}> ?(.*)$/;
const TABLE_DELIM = /^ {0,3}\|?[ \t]*:?-+:?[ \t]*(\|[ \t]*:?-+:?[ \t]*)*\|?[ \t]*$/;

/** Split a table row on unescaped pipes; the outer pipes are optional. */
export function splitRow(line: string): string[] {
  let s = line.trim();
  if (s.startsWith("|")) s = s.slice(1);
  if (s.endsWith("|") && !s.endsWith("\\|")) s = s.slice(0, -1);
  const cells: string[] = [];
  let cur = "";
  for (let i = 0; i < s.length; i++) {
    if (s[i] === "\\" && s[i + 1] === "|") {
      cur += "|";
      i++;
    } else if (s[i] === "|") {
      cells.push(cur.trim());
      cur = "";
    } else cur += s[i];
  }
  cells.push(cur.trim());
  return cells;
}

function isTableStart(lines: string[], i: number): boolean {
  return i + 1 < lines.length && lines[i].includes("|") && TABLE_DELIM.test(lines[i + 1]) && lines[i + 1].includes("-");
}

function startsBlock(lines: string[], i: number): boolean {
  const l = lines[i];
  return FENCE.test(l) || HEADING.test(l) || RULE.test(l) || ITEM.test(l) || QUOTE.test(l) || isTableStart(lines, i);
}

function parseLines(lines: string[]): Block[] {
  const blocks: Block[] = [];
  let i = 0;
  while (i < lines.length) {
    const line = lines[i];
    if (!line.trim()) {
      i++;
      continue;
    }
    const fence = FENCE.exec(line);
    if (fence) {
      const marker = fence[1];
      const body: string[] = [];
      i++;
      while (i < lines.length && !(lines[i].trim().startsWith(marker[0].repeat(marker.length)) && lines[i].trim().replace(new RegExp(`^\\${marker[0]}+`), "").trim() === "")) {
        body.push(lines[i]);
        i++;
      }
      i++; // the closing fence (or the end of the text)
      blocks.push({ kind: "code", lang: fence[2] ?? "", text: body.join("\n") });
      continue;
    }
    const heading = HEADING.exec(line);
    if (heading) {
      blocks.push({ kind: "heading", level: heading[1].length, children: parseInline(heading[2] ?? "") });
      i++;
      continue;
    }
    if (RULE.test(line)) {
      blocks.push({ kind: "hr" });
      i++;
      continue;
    }
    if (isTableStart(lines, i)) {
      const header = splitRow(line);
      const align: Align[] = splitRow(lines[i + 1]).map((d) =>
        d.startsWith(":") && d.endsWith(":") ? "center" : d.endsWith(":") ? "right" : d.startsWith(":") ? "left" : null,
      );
      const width = header.length;
      i += 2;
      const rows: Inline[][][] = [];
      while (i < lines.length && lines[i].trim() && lines[i].includes("|")) {
        const cells = splitRow(lines[i]);
        rows.push(Array.from({ length: width }, (_, k) => parseInline(cells[k] ?? "")));
        i++;
      }
      blocks.push({ kind: "table", align: Array.from({ length: width }, (_, k) => align[k] ?? null), header: header.map(parseInline), rows });
      continue;
    }
    if (QUOTE.test(line)) {
      const body: string[] = [];
      while (i < lines.length && lines[i].trim()) {
        const q = QUOTE.exec(lines[i]);
        body.push(q ? q[1] : lines[i]);
        i++;
      }
      blocks.push({ kind: "quote", children: parseLines(body) });
      continue;
    }
    const item = ITEM.exec(line);
    if (item) {
      const ordered = /\d/.test(item[2]);
      const start = ordered ? parseInt(item[2], 10) : 1;
      const items: Block[][] = [];
      while (i < lines.length) {
        const m = ITEM.exec(lines[i]);
        if (!m || /\d/.test(m[2]) !== ordered) break;
        // the item's content column: continuation lines indented at least this far belong to it
        const col = m[1].length + m[2].length + Math.max(1, Math.min(m[3].length, 4));
        const body = [m[4]];
        i++;
        while (i < lines.length) {
          const l = lines[i];
          if (!l.trim()) {
            // a blank line continues the item only if indented content follows
            const next = lines[i + 1];
            if (next !== undefined && next.trim() && next.length - next.trimStart().length >= col) {
              body.push("");
              i++;
              continue;
            }
            break;
          }
          const indent = l.length - l.trimStart().length;
          if (indent >= col) body.push(l.slice(col));
          else if (ITEM.test(l) || startsBlock(lines, i)) break;
          else body.push(l); // lazy continuation of the item's paragraph
          i++;
        }
        items.push(parseLines(body));
        if (i < lines.length && !lines[i].trim()) break;
      }
      blocks.push({ kind: "list", ordered, start, items });
      continue;
    }
    // a paragraph: up to a blank line or the start of another block
    const body = [line];
    i++;
    while (i < lines.length && lines[i].trim() && !startsBlock(lines, i)) {
      body.push(lines[i]);
      i++;
    }
    blocks.push({ kind: "paragraph", children: parseInline(body.map((l) => l.replace(/^ +/, "")).join("\n").trimEnd()) });
  }
  return blocks;
}

/** Parse a Markdown document into blocks. */
export function parseMarkdown(source: string): Block[] {
  return parseLines(source.replace(/\r\n?/g, "\n").replace(/\t/g, "    ").split("\n"));
}

/** Relative image sources of a document (the figures it embeds). */
export function imageSources(blocks: Block[]): string[] {
  const out: string[] = [];
  const inl = (ns: Inline[]) =>
    ns.forEach((n) => {
      if (n.kind === "image") out.push(n.src);
      else if (n.kind === "strong" || n.kind === "em" || n.kind === "link") inl(n.children);
    });
  const walk = (bs: Block[]) =>
    bs.forEach((b) => {
      if (b.kind === "heading" || b.kind === "paragraph") inl(b.children);
      else if (b.kind === "list") b.items.forEach(walk);
      else if (b.kind === "quote") walk(b.children);
      else if (b.kind === "table") [b.header, ...b.rows].forEach((r) => r.forEach(inl));
    });
  walk(blocks);
  return out;
}
