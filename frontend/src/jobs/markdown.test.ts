import { describe, expect, it } from "vitest";
import { imageSources, inlineText, parseInline, parseMarkdown, safeUrl, splitRow, type Block } from "./markdown";
// real reports as `estune run` wrote them (experiments/report.py and the identification handler)
import armseReport from "../../../docs/results/battery-soc-sim-armse/report.md?raw";
import tuneReport from "../../../docs/results/tune-battery/report.md?raw";
import idReport from "../../../docs/results/landing-gear-id/report.md?raw";

const kinds = (bs: Block[]) => bs.map((b) => b.kind);

describe("inline markdown", () => {
  it("reads code, strong, emphasis, links and images", () => {
    expect(parseInline("a `x_1` **b** *c* [d](https://e.org) ![f](g.png)")).toEqual([
      { kind: "text", text: "a " },
      { kind: "code", text: "x_1" },
      { kind: "text", text: " " },
      { kind: "strong", children: [{ kind: "text", text: "b" }] },
      { kind: "text", text: " " },
      { kind: "em", children: [{ kind: "text", text: "c" }] },
      { kind: "text", text: " " },
      { kind: "link", href: "https://e.org", children: [{ kind: "text", text: "d" }] },
      { kind: "text", text: " " },
      { kind: "image", src: "g.png", alt: "f" },
    ]);
  });

  it("keeps snake_case names, lone stars and unmatched brackets as text", () => {
    expect(parseInline("R_s and rmse_total, 2 * 3 * 4, [a] (b)")).toEqual([{ kind: "text", text: "R_s and rmse_total, 2 * 3 * 4, [a] (b)" }]);
    expect(parseInline("_whole_ word")).toEqual([{ kind: "em", children: [{ kind: "text", text: "whole" }] }, { kind: "text", text: " word" }]);
  });

  it("does not look for markup inside code spans and honours escapes", () => {
    expect(parseInline("`**not bold**` \\*not em\\*")).toEqual([
      { kind: "code", text: "**not bold**" },
      { kind: "text", text: " *not em*" },
    ]);
    expect(parseInline("``a ` b``")).toEqual([{ kind: "code", text: "a ` b" }]);
  });

  it("keeps raw HTML as text", () => {
    expect(parseInline('<img src=x onerror="alert(1)"> <b>x</b>')).toEqual([{ kind: "text", text: '<img src=x onerror="alert(1)"> <b>x</b>' }]);
  });

  it("nests emphasis in links and strong in emphasis", () => {
    const n = parseInline("[**T9.3** table](https://x.org/a_(b))");
    expect(n).toEqual([{ kind: "link", href: "https://x.org/a_(b)", children: [{ kind: "strong", children: [{ kind: "text", text: "T9.3" }] }, { kind: "text", text: " table" }] }]);
    expect(inlineText(parseInline("*a **b** c*"))).toBe("a b c");
  });
});

describe("safe URLs", () => {
  it("accepts http(s) and relative, rejects every other scheme", () => {
    expect(safeUrl("https://example.org/x")).toBe("https://example.org/x");
    expect(safeUrl("HTTP://example.org")).toBe("HTTP://example.org");
    expect(safeUrl("estimate_noise0.0003.png")).toBe("estimate_noise0.0003.png");
    expect(safeUrl("figs/a.png?x=1:2")).toBe("figs/a.png?x=1:2");
    for (const bad of ["javascript:alert(1)", "JavaScript:alert(1)", "java\tscript:alert(1)", " data:text/html,x", "vbscript:x", "file:///etc/passwd", "//evil.org/x", "\\\\evil", "mailto:a@b", ""]) {
      expect(safeUrl(bad), bad).toBeNull();
    }
  });
});

describe("block markdown", () => {
  it("reads headings, paragraphs, lists, quotes, rules and fenced code", () => {
    const bs = parseMarkdown("# T\n\npara one\nline two\n\n- a\n- b `c`\n  continued\n\n1. x\n2. y\n\n> quoted\n\n---\n\n```json\n{\"a\": 1}\n\n```\n");
    expect(kinds(bs)).toEqual(["heading", "paragraph", "list", "list", "quote", "hr", "code"]);
    expect(bs[1]).toEqual({ kind: "paragraph", children: [{ kind: "text", text: "para one line two" }] });
    const ul = bs[2] as Extract<Block, { kind: "list" }>;
    expect(ul.ordered).toBe(false);
    expect(ul.items.map((it) => inlineText((it[0] as Extract<Block, { kind: "paragraph" }>).children))).toEqual(["a", "b c continued"]);
    expect((bs[3] as Extract<Block, { kind: "list" }>).ordered).toBe(true);
    expect(bs[6]).toEqual({ kind: "code", lang: "json", text: '{"a": 1}\n' });
  });

  it("nests an indented list inside an item", () => {
    const [list] = parseMarkdown("- outer\n  - inner 1\n  - inner 2\n- next") as Extract<Block, { kind: "list" }>[];
    expect(list.items).toHaveLength(2);
    expect(kinds(list.items[0])).toEqual(["paragraph", "list"]);
    expect((list.items[0][1] as Extract<Block, { kind: "list" }>).items).toHaveLength(2);
  });

  it("reads GitHub tables with alignment, escaped pipes and short rows", () => {
    expect(splitRow("| a | b \\| c | `d` |")).toEqual(["a", "b | c", "`d`"]);
    const [t] = parseMarkdown("| x | y | z |\n|:--|--:|:-:|\n| 1 | 2 |\n") as Extract<Block, { kind: "table" }>[];
    expect(t.kind).toBe("table");
    expect(t.align).toEqual(["left", "right", "center"]);
    expect(t.rows).toEqual([[[{ kind: "text", text: "1" }], [{ kind: "text", text: "2" }], []]]);
  });

  it("an unclosed fence runs to the end instead of swallowing nothing", () => {
    expect(parseMarkdown("```\nraw <b>\n")).toEqual([{ kind: "code", lang: "", text: "raw <b>\n" }]);
  });
});

describe("real reports", () => {
  it("battery ARMSE report: title, bullet list, one table per metric and variable, figures", () => {
    const bs = parseMarkdown(armseReport);
    const first = bs[0] as Extract<Block, { kind: "heading" }>;
    expect(first.level).toBe(1);
    expect(inlineText(first.children)).toMatch(/Table 9\.3/);
    const list = bs.find((b) => b.kind === "list") as Extract<Block, { kind: "list" }>;
    expect(list.items.length).toBeGreaterThanOrEqual(4);
    const tables = bs.filter((b): b is Extract<Block, { kind: "table" }> => b.kind === "table");
    const h2 = bs.filter((b) => b.kind === "heading" && b.level === 2);
    // every metric/variable section has its table (the report writes one table per heading)
    const tableCount = (armseReport.match(/^\|---/gm) ?? []).length;
    expect(tables).toHaveLength(tableCount);
    expect(h2.length).toBeGreaterThanOrEqual(tables.length);
    // columns: noise + one per estimator tuning; ARMSE cells carry the published value and ratio
    expect(tables[0].header.map(inlineText)[0]).toBe("noise");
    // the published values sit beside the thesis's ARMSE (the definition they were measured with)
    const at = bs.findIndex((b) => b.kind === "heading" && /^thesis ARMSE/.test(inlineText(b.children)));
    const armse = bs.slice(at).find((b): b is Extract<Block, { kind: "table" }> => b.kind === "table")!;
    expect(armse.rows[0].some((c) => /\[[^\]]+; [^\]]+\]/.test(inlineText(c)))).toBe(true);
    expect(armse.rows[0]).toHaveLength(armse.header.length);
    expect(imageSources(bs)).toEqual(["estimate_noise0.png", "rmse_db_noise0.png", "estimate_noise0.0003.png", "rmse_db_noise0.0003.png"]);
  });

  it("tuning report keeps its JSON config as a code block", () => {
    const bs = parseMarkdown(tuneReport);
    const code = bs.find((b) => b.kind === "code") as Extract<Block, { kind: "code" }>;
    expect(code.lang).toBe("json");
    expect(() => JSON.parse(code.text)).not.toThrow();
  });

  it("identification report: multi-line paragraphs with bold, wide tables", () => {
    const bs = parseMarkdown(idReport);
    const para = bs.find((b) => b.kind === "paragraph" && b.children.some((n) => n.kind === "strong")) as Extract<Block, { kind: "paragraph" }>;
    expect(inlineText(para.children)).toMatch(/does not reproduce Table 6\.3/);
    expect(inlineText(para.children)).not.toMatch(/\n/); // soft breaks are spaces
    const t = bs.find((b) => b.kind === "table") as Extract<Block, { kind: "table" }>;
    expect(t.header.length).toBeGreaterThan(5);
    expect(t.rows.every((r) => r.length === t.header.length)).toBe(true);
  });
});
