"""JSON encoding that never fails on numbers: NaN/Inf become null and numpy values become
plain Python, so a bad sample in a trace never turns a response (or a stored document, an
event) into an error. Neutral: the service (``api/``) and the job manager both use it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def jsonable(obj: Any) -> Any:
    """A copy of ``obj`` that ``json.dumps(allow_nan=False)`` accepts."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    return obj


def finite_list(a: np.ndarray, digits: int = 7) -> list[float | None]:
    """A float array as a JSON list with ``digits`` significant digits relative to the
    array's largest magnitude (so a channel keeps its precision and the JSON stays short);
    NaN/Inf become None."""
    a = np.asarray(a, dtype=float)
    finite = np.isfinite(a)
    if not finite.any():
        return [None] * a.size
    big = float(np.max(np.abs(a[finite])))
    decimals = digits - 1 - (int(np.floor(np.log10(big))) if big > 0 else 0)
    out: list[float | None] = np.round(a, decimals).tolist()
    if not finite.all():
        for i in np.flatnonzero(~finite):
            out[int(i)] = None
    return out


def _enc_hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=str)
    return str(obj)


def dumps(content: Any) -> bytes:
    """Fast JSON (msgspec; NaN/Inf -> null, numpy -> Python)."""
    import msgspec

    return msgspec.json.encode(content, enc_hook=_enc_hook)

