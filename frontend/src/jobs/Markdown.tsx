// Renders the tree of markdown.ts as React elements. Safe by construction: text goes through
// React (escaped), no dangerouslySetInnerHTML, and every href/src passes safeUrl (http(s) or
// relative) and then the caller's resolver (relative names -> the job's artifact URLs).
import { Fragment, useMemo, type ReactNode } from "react";
import { inlineText, isRelative, parseMarkdown, safeUrl, type Block, type Inline } from "./markdown";
import "./markdown.css";

/** Maps a safe URL found in the report to the URL to use, or null to drop the link/image. */
export type UrlResolver = (url: string, kind: "link" | "image") => string | null;

export interface MarkdownProps {
  source: string;
  /** default: keep http(s) URLs, drop relative ones (they name files we may not serve) */
  resolveUrl?: UrlResolver;
  /** `#` becomes h(1 + offset): the page around the report already has its own headings */
  headingOffset?: number;
  className?: string;
}

const dropRelative: UrlResolver = (url) => (isRelative(url) ? null : url);

// a table cell that holds a number (or "mean ± std") is right-aligned with tabular digits
const NUMERIC = /^[-+−]?(\d[\d.,]*(e[-+]?\d+)?|\.\d+|nan|inf)( ± [-+]?[\d.e+-]+)?( \[[^\]]*\])?$/i;

function resolved(raw: string, kind: "link" | "image", resolve: UrlResolver): string | null {
  const safe = safeUrl(raw);
  return safe === null ? null : resolve(safe, kind);
}

function renderInline(nodes: Inline[], resolve: UrlResolver): ReactNode[] {
  return nodes.map((n, i) => {
    switch (n.kind) {
      case "text":
        return <Fragment key={i}>{n.text}</Fragment>;
      case "code":
        return <code key={i}>{n.text}</code>;
      case "strong":
        return <strong key={i}>{renderInline(n.children, resolve)}</strong>;
      case "em":
        return <em key={i}>{renderInline(n.children, resolve)}</em>;
      case "br":
        return <br key={i} />;
      case "link": {
        const href = resolved(n.href, "link", resolve);
        const children = renderInline(n.children, resolve);
        if (href === null) return <span key={i} className="md-dead-link" title="link not available here">{children}</span>;
        const external = !isRelative(href) && /^https?:/i.test(href);
        return (
          <a key={i} href={href} {...(external ? { target: "_blank", rel: "noopener noreferrer" } : {})}>
            {children}
          </a>
        );
      }
      case "image": {
        const src = resolved(n.src, "image", resolve);
        if (src === null) return <span key={i} className="md-missing-image muted">[figure not available: {n.alt || n.src}]</span>;
        return <img key={i} src={src} alt={n.alt} loading="lazy" />;
      }
    }
  });
}

function renderBlocks(blocks: Block[], resolve: UrlResolver, offset: number, tight = false): ReactNode[] {
  return blocks.map((b, i) => {
    switch (b.kind) {
      case "heading": {
        const level = Math.min(6, b.level + offset);
        const H = `h${level}` as "h1";
        return <H key={i}>{renderInline(b.children, resolve)}</H>;
      }
      case "paragraph": {
        // a paragraph of images only (the reports' "Figures" section) is a row of figures,
        // each with its alt text as the caption
        const images = b.children.filter((n): n is Extract<Inline, { kind: "image" }> => n.kind === "image");
        const onlyImages = images.length > 0 && b.children.every((n) => n.kind === "image" || n.kind === "br" || (n.kind === "text" && !n.text.trim()));
        if (onlyImages) {
          return (
            <div key={i} className="md-figures">
              {images.map((img, k) => (
                <figure key={k} className="md-figure">
                  {renderInline([img], resolve)}
                  {img.alt ? <figcaption>{img.alt}</figcaption> : null}
                </figure>
              ))}
            </div>
          );
        }
        const content = renderInline(b.children, resolve);
        return tight ? <Fragment key={i}>{content}</Fragment> : <p key={i}>{content}</p>;
      }
      case "list": {
        // items that are one paragraph each render without <p> (a "tight" list)
        const isTight = b.items.every((it) => it.length <= 1 || (it.length === 2 && it[1].kind === "list"));
        const items = b.items.map((it, k) => <li key={k}>{renderBlocks(it, resolve, offset, isTight)}</li>);
        return b.ordered ? <ol key={i} start={b.start === 1 ? undefined : b.start}>{items}</ol> : <ul key={i}>{items}</ul>;
      }
      case "quote":
        return <blockquote key={i}>{renderBlocks(b.children, resolve, offset)}</blockquote>;
      case "code":
        return (
          <pre key={i} className="md-code">
            <code className={b.lang ? `language-${b.lang.replace(/[^\w-]/g, "")}` : undefined}>{b.text}</code>
          </pre>
        );
      case "hr":
        return <hr key={i} />;
      case "table": {
        // a column whose cells are all numbers (or "mean ± std [published; ratio]") is right-aligned
        const numeric = b.header.map((_, j) => {
          const cells = b.rows.map((r) => inlineText(r[j]).trim()).filter(Boolean);
          return cells.length > 0 && cells.every((c) => NUMERIC.test(c));
        });
        const align = (j: number) => b.align[j] ?? (numeric[j] ? "right" : null);
        const style = (j: number) => (align(j) ? { textAlign: align(j)! } : undefined);
        return (
          <div key={i} className="table-scroll">
            <table className="data md-table">
              <thead>
                <tr>
                  {b.header.map((c, k) => (
                    <th key={k} scope="col" style={style(k)}>
                      {renderInline(c, resolve)}
                    </th>
                  ))}
                </tr>
              </thead>
              <tbody>
                {b.rows.map((r, k) => (
                  <tr key={k}>
                    {r.map((c, j) => (
                      <td key={j} className={numeric[j] ? "num" : undefined} style={style(j)}>
                        {renderInline(c, resolve)}
                      </td>
                    ))}
                  </tr>
                ))}
              </tbody>
            </table>
          </div>
        );
      }
    }
  });
}

export function Markdown({ source, resolveUrl = dropRelative, headingOffset = 0, className }: MarkdownProps) {
  const blocks = useMemo(() => parseMarkdown(source), [source]);
  return <div className={`markdown ${className ?? ""}`.trim()}>{renderBlocks(blocks, resolveUrl, headingOffset)}</div>;
}
