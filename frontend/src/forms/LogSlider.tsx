// One covariance entry: a log-scale slider (arrow keys move one step = 10^(1/20)) and a text box
// for typed values. The range is fixed when the slider appears so it never jumps under the
// mouse; a typed value outside it widens the range.
import { useEffect, useId, useState } from "react";
import { STEPS_PER_DECADE, fmt, fromStep, parseNumber, rangeAround, toStep, type LogRange } from "./logscale";

export interface LogSliderProps {
  label: string;
  unit?: string;
  value: number;
  onChange: (v: number) => void;
  /** allow 0 (process noise may be zero); otherwise strictly positive */
  allowZero?: boolean;
  testId?: string;
}

export function LogSlider({ label, unit, value, onChange, allowZero, testId }: LogSliderProps) {
  const id = useId();
  const [range, setRange] = useState<LogRange>(() => rangeAround(value));
  const [text, setText] = useState(fmt(value, 3));
  const [error, setError] = useState<string | null>(null);

  useEffect(() => {
    setText(fmt(value, 3));
    if (value > 0) {
      const e = Math.log10(value);
      if (e < range.minExp || e > range.maxExp) setRange(rangeAround(value));
    }
  }, [value]); // eslint-disable-line react-hooks/exhaustive-deps

  const commit = () => {
    const v = parseNumber(text);
    if (v === null) return setError("not a number");
    if (v < 0 || (!allowZero && v === 0)) return setError(allowZero ? "must be ≥ 0" : "must be > 0");
    setError(null);
    if (v !== value) onChange(v);
  };

  return (
    <div className="logslider" data-testid={testId}>
      <label htmlFor={`${id}-r`} className="logslider-label" title={label}>
        {label}
        {unit ? <span className="unit"> [{unit}]</span> : null}
      </label>
      <input
        id={`${id}-r`}
        type="range"
        min={range.minExp * STEPS_PER_DECADE}
        max={range.maxExp * STEPS_PER_DECADE}
        step={1}
        value={toStep(value, range)}
        aria-valuetext={`${fmt(value, 3)}${unit ? ` ${unit}` : ""}`}
        onChange={(e) => onChange(fromStep(Number(e.target.value)))}
      />
      <input
        type="text"
        inputMode="decimal"
        className={error ? "num invalid" : "num"}
        aria-label={`${label} value`}
        aria-invalid={error ? true : undefined}
        value={text}
        onChange={(e) => setText(e.target.value)}
        onBlur={commit}
        onKeyDown={(e) => {
          if (e.key === "Enter") commit();
          if (e.key === "Escape") {
            setText(fmt(value, 3));
            setError(null);
          }
        }}
      />
      {error ? (
        <span className="field-error" role="alert">
          {error}
        </span>
      ) : null}
    </div>
  );
}
