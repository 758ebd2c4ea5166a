"""Report prose filled from the results (issue 18 #4): no number in a report's text is typed by
hand. A job file's ``description`` (and the other prose fields a report prints) may hold
placeholders that are replaced by stored values when the report is written:

    {{label=MHSE thesis; variable=SOC; metric=rmse_thesis | ratio}}
    {{label=LS-acc-sg-iv; variable=M3; metric=error_pct; noise=0.01; option=dt; value=5e-05 | pm}}
    {{spec=dataset.options.C_p.0}}

Before ``|``: ``key=value`` filters, separated by ``;``, over the rows of the results document
(``summary`` and, for identification jobs, ``sweep``); numbers compare as numbers, so
``noise=0.01`` matches 0.01 whatever its spelling; ``fixed.dt=5e-05`` looks into a nested
mapping, ``fixed=`` matches rows without one, and a list value matches its comma-joined
items. Exactly one row must match. After ``|`` (default
``mean``): ``mean``, ``std``, ``n``, ``published``, ``ratio``, ``pm`` (mean ± std), ``min``,
``max``, ``range`` and ``median`` (the per-realisation extremes and median, from the
``<metric>_min``/``_max``/``_median`` rows that ``metrics.ranges`` asks for) and ``maxabs``
(the largest |mean| of all matching rows, the one field that accepts several) and
``implied_std`` (published RMSE / √(1 − published R²) of the row and its ``metric=r2`` twin:
the spread of the truth that pair implies), each optionally scaled with ``*100`` (a fraction
shown in %). ``spec=path`` prints a value of the validated
job file (a dotted path, list indices as numbers). ``{{defaults: noise=0.01}}`` prints nothing
and adds its filters to the placeholders that follow (``{{defaults:}}`` clears them).
``{{order: labels=A,B,C; metric=...; variable=... | mean}}`` prints the labels sorted by that
value, smallest first, with their values. A
placeholder that cannot be filled prints ``‹?›`` and is listed in the report's warnings, so a
stale or mistyped reference is seen, never a stale number.
"""

from __future__ import annotations

import math
import re
from typing import Any

PLACEHOLDER = re.compile(r"\{\{(.*?)\}\}", re.S)
FIELDS = ("mean", "std", "n", "published", "published_std", "ratio", "pm", "min", "max", "range",
          "median", "maxabs", "implied_std")
#: what an unfilled placeholder prints
MISSING = "‹?›"


def _num(x: Any) -> float | None:
    if isinstance(x, bool):
        return None
    if isinstance(x, int | float):
        return float(x)
    try:
        return float(str(x).strip())
    except ValueError:
        return None


def _equal(row_value: Any, wanted: str) -> bool:
    if isinstance(row_value, list):  # e.g. noise_channels [theta]: "theta", "theta,Fz"
        return ",".join(str(v) for v in row_value) == wanted.replace(" ", "")
    if isinstance(row_value, dict) or row_value is None:  # "fixed=" matches no fixed options
        return not row_value and not wanted.strip()
    a, b = _num(row_value), _num(wanted)
    if a is not None and b is not None:
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)
    return str(row_value if row_value is not None else "").strip() == wanted.strip()


def parse(body: str) -> tuple[dict[str, str], str, float]:
    """``(filters, field, scale)`` of one placeholder's text; raises ValueError."""
    head, _, tail = body.partition("|")
    filters: dict[str, str] = {}
    for part in head.split(";"):
        if not part.strip():
            continue
        key, eq, value = part.partition("=")
        if not eq or not key.strip():
            raise ValueError(f"{part.strip()!r} is not key=value")
        filters[key.strip()] = value.strip()
    field = (tail.strip() or "mean")
    scale = 1.0
    if "*" in field:
        field, _, s = field.partition("*")
        field = field.strip()
        scale = float(s)
    if field not in FIELDS:
        raise ValueError(f"field {field!r}: one of {', '.join(FIELDS)}")
    if not filters:
        raise ValueError("no filter")
    return filters, field, scale


def _spec_value(spec: dict[str, Any], path: str) -> Any:
    node: Any = spec
    for part in path.split("."):
        if isinstance(node, list):
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node[part]
        else:
            raise KeyError(path)
    return node


def _rows(doc: dict[str, Any], filters: dict[str, str]) -> list[dict[str, Any]]:
    """Sweep rows when the placeholder names an ``option``, else the summary rows."""
    if "option" in filters:
        return [r for r in doc.get("sweep") or [] if isinstance(r, dict) and "error" not in r]
    return list(doc.get("summary") or [])


_ABSENT = object()


def _get(row: dict[str, Any], key: str) -> Any:
    """``row[key]``, with dotted keys into nested mappings (``fixed.dt``); absent = no key."""
    node: Any = row
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None if part == key and key == "fixed" else _ABSENT
        node = node[part]
    return node


def _matches(rows: list[dict[str, Any]], filters: dict[str, str]) -> list[dict[str, Any]]:
    return [r for r in rows
            if all((x := _get(r, k)) is not _ABSENT and _equal(x, v) for k, v in filters.items())]


def _one(rows: list[dict[str, Any]], filters: dict[str, str]) -> dict[str, Any]:
    hits = _matches(rows, filters)
    if not hits:
        raise LookupError("no stored row matches")
    if len(hits) > 1:
        raise LookupError(f"{len(hits)} stored rows match (add a filter)")
    return hits[0]


def value(doc: dict[str, Any], filters: dict[str, str], field: str) -> float | str:
    """The number (or pair) a placeholder stands for."""
    rows = _rows(doc, filters)
    if field == "maxabs":  # the largest |mean| of every matching row (e.g. all parameters)
        hits = [r["mean"] for r in _matches(rows, filters) if r.get("mean") is not None]
        if not hits:
            raise LookupError("no stored row matches")
        return max(abs(float(x)) for x in hits)
    if field == "implied_std":  # the truth's spread a published RMSE/R² pair implies
        rmse = _one(rows, filters).get("published")
        r2 = _one(rows, {**filters, "metric": "r2"}).get("published")
        if rmse is None or r2 is None or r2 >= 1:
            raise LookupError("needs a published RMSE and a published R² < 1")
        return float(rmse) / math.sqrt(1.0 - float(r2))
    if field == "median":
        return _one(rows, {**filters, "metric": filters.get("metric", "") + "_median"})["mean"]
    if field in ("min", "max", "range"):
        base = filters.get("metric", "")
        lo = _one(rows, {**filters, "metric": base + "_min"})["mean"]
        hi = _one(rows, {**filters, "metric": base + "_max"})["mean"]
        return {"min": lo, "max": hi}.get(field, (lo, hi))  # type: ignore[return-value]
    row = _one(rows, filters)
    if field == "pm":
        return (row.get("mean"), row.get("std"))  # type: ignore[return-value]
    v = row.get(field)
    if v is None:
        raise LookupError(f"the row has no {field}")
    return v  # type: ignore[no-any-return]


def fmt(x: Any) -> str:
    """A number as reports print it (4 significant digits, or scientific outside
    [1e-3, 1e4); None as an en dash)."""
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    x = float(x)
    if not math.isfinite(x):
        return "nan"
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e4:
        return f"{x:.4g}"
    return f"{x:.3e}"


def fill(text: str, doc: dict[str, Any], problems: list[str] | None = None) -> str:
    """``text`` with every placeholder replaced; the ones that cannot be filled print
    :data:`MISSING` and are appended to ``problems``."""
    spec = doc.get("spec") or {}
    defaults: dict[str, str] = {}

    def one(m: re.Match[str]) -> str:
        body = " ".join(m.group(1).split())
        try:
            if body.startswith("defaults:"):  # filters for the placeholders that follow
                defaults.clear()
                defaults.update(parse(body[9:] + "| mean")[0] if body[9:].strip() else {})
                return ""
            if body.startswith("order:"):  # labels sorted by a stored value, smallest first
                filters, field, scale = parse(body[6:])
                labels = [x.strip() for x in filters.pop("labels", "").split(",") if x.strip()]
                if not labels:
                    raise ValueError("order: give labels=A,B,...")
                vals = [(float(value(doc, {**defaults, **filters, "label": lab}, field)), lab)
                        for lab in labels]
                return " < ".join(f"{lab} ({fmt(v * scale)})" for v, lab in
                                  sorted(vals, key=lambda p: (math.isnan(p[0]), p[0])))
            if body.startswith("spec="):
                path, _, tail = body[5:].partition("|")
                v = _spec_value(spec, path.strip())
                if isinstance(v, list):
                    return " → ".join(fmt(x) for x in v)
                return fmt(v)
            filters, field, scale = parse(body)
            v = value(doc, {**defaults, **filters}, field)
        except (ValueError, LookupError, KeyError, IndexError, TypeError) as exc:
            if problems is not None:
                problems.append(f"prose placeholder {{{{{body}}}}}: {exc}")
            return MISSING

        def s(x: Any) -> str:
            return fmt(None if x is None else float(x) * scale)

        if isinstance(v, tuple):
            a, b = v
            if field == "pm":
                return s(a) + ("" if b is None else f" ± {s(b)}")
            return f"{s(a)} to {s(b)}"
        return str(int(v)) if field == "n" else s(v)

    return PLACEHOLDER.sub(one, text)


def check(text: str, job: Any) -> list[str]:
    """Static check of a job's prose against the job file alone (no results needed): every
    placeholder parses, and its label, estimator and variable exist in the job."""
    problems = []
    labels = {e.label for e in getattr(job, "estimators", [])}
    ests = {e.estimator for e in getattr(job, "estimators", [])}
    spec = job.model_dump(mode="json")
    for m in PLACEHOLDER.finditer(text or ""):
        body = " ".join(m.group(1).split())
        try:
            if body.startswith("spec="):
                _spec_value(spec, body[5:].partition("|")[0].strip())
                continue
            if body.startswith("order:"):
                f = parse(body[6:])[0]
                bad = [x.strip() for x in f.get("labels", "").split(",")
                       if x.strip() and x.strip() not in labels]
                if bad or not f.get("labels"):
                    problems.append(f"{{{{{body}}}}}: labels {bad or 'missing'}")
                continue
            if body.startswith("defaults:"):
                if body[9:].strip():
                    parse(body[9:] + "| mean")
                continue
            filters, _, _ = parse(body)
        except (ValueError, KeyError, IndexError) as exc:
            problems.append(f"{{{{{body}}}}}: {exc}")
            continue
        if "label" in filters and filters["label"] not in labels:
            problems.append(f"{{{{{body}}}}}: no estimator labelled {filters['label']!r}")
        if "estimator" in filters and filters["estimator"] not in ests:
            problems.append(f"{{{{{body}}}}}: the job runs no {filters['estimator']!r}")
    return problems


#: a number typed into prose: a decimal fraction, an exponent or a digit group of 3+ digits
#: (counts such as "N = 20" or "10 neurons" are settings, shown with spec= where they matter)
_TYPED = re.compile(r"(?<![\w.{])[-−+]?(\d+\.\d+|\d+(?:\.\d+)?[eE][-−+]?\d+)(?![\w}])")


def typed_numbers(text: str) -> list[str]:
    """Decimal or exponent numbers written outside placeholders (a stale result risk)."""
    return _TYPED.findall(PLACEHOLDER.sub(" ", text or ""))
