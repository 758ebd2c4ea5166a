"""The service's JSON response on :mod:`estune.serialize`: NaN/Inf become null, numpy values
plain Python, so a bad sample in a trace never turns a response into a 500."""

from __future__ import annotations

from typing import Any

from fastapi.responses import JSONResponse

from estune.serialize import dumps


class SafeJSONResponse(JSONResponse):
    def render(self, content: Any) -> bytes:
        return dumps(content)
