// A plain code area for model files: a <textarea> (no editor dependency) with a line-number
// gutter and a backdrop that highlights the lines a validation error names. Lines never wrap,
// so textarea line k is gutter row k; the gutter and backdrop follow the textarea's scroll.
import { forwardRef, useImperativeHandle, useRef, type ChangeEvent } from "react";

export interface CodeEditorHandle {
  /** put the caret at the start of a line (1-based), select it and scroll it into view */
  goToLine(line: number): void;
}

export interface CodeEditorProps {
  id: string;
  value: string;
  onChange: (text: string) => void;
  /** 1-based line numbers to highlight */
  errorLines: ReadonlySet<number>;
  placeholder?: string;
  rows?: number;
  describedBy?: string;
  label: string;
}

export const CodeEditor = forwardRef<CodeEditorHandle, CodeEditorProps>(function CodeEditor(
  { id, value, onChange, errorLines, placeholder, rows = 24, describedBy, label },
  ref,
) {
  const area = useRef<HTMLTextAreaElement>(null);
  const gutter = useRef<HTMLDivElement>(null);
  const backdrop = useRef<HTMLDivElement>(null);
  const lines = value.split("\n");

  const sync = () => {
    const t = area.current;
    if (!t) return;
    if (gutter.current) gutter.current.style.transform = `translateY(${-t.scrollTop}px)`;
    if (backdrop.current) backdrop.current.style.transform = `translate(${-t.scrollLeft}px, ${-t.scrollTop}px)`;
  };

  useImperativeHandle(ref, () => ({
    goToLine(line: number) {
      const t = area.current;
      if (!t) return;
      const all = t.value.split("\n");
      const k = Math.min(Math.max(1, line), all.length) - 1;
      const start = all.slice(0, k).reduce((n, l) => n + l.length + 1, 0);
      t.focus();
      t.setSelectionRange(start, start + all[k].length);
      const lh = parseFloat(getComputedStyle(t).lineHeight) || 18;
      t.scrollTop = Math.max(0, (k - 3) * lh);
      sync();
    },
  }));

  return (
    <div className="code-editor" style={{ height: `calc(${rows} * var(--code-lh) + 0.8rem)` }}>
      <div className="code-gutter" aria-hidden="true">
        <div ref={gutter}>
          {lines.map((_, i) => (
            <div key={i} className={errorLines.has(i + 1) ? "code-ln err" : "code-ln"}>
              {i + 1}
            </div>
          ))}
        </div>
      </div>
      <div className="code-area">
        <div className="code-backdrop" aria-hidden="true" ref={backdrop}>
          {lines.map((_, i) => (
            <div key={i} className={errorLines.has(i + 1) ? "code-row err" : "code-row"} data-line={errorLines.has(i + 1) ? i + 1 : undefined} />
          ))}
        </div>
        <textarea
          id={id}
          ref={area}
          aria-label={label}
          aria-describedby={describedBy}
          aria-invalid={errorLines.size > 0 || undefined}
          value={value}
          placeholder={placeholder}
          wrap="off"
          spellCheck={false}
          autoCapitalize="off"
          autoComplete="off"
          onScroll={sync}
          onChange={(e: ChangeEvent<HTMLTextAreaElement>) => {
            onChange(e.target.value);
            requestAnimationFrame(sync);
          }}
        />
      </div>
    </div>
  );
});
