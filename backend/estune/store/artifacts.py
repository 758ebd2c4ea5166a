"""Artifacts (Parquet traces, .rrd recordings, figures, model files) under the data directory.

Every write goes to a temporary name in the target folder and is renamed into place, so a
reader (or a crash) never sees half a file. Paths stored in the database are relative to the
artifact root and are checked on the way back in, so a stored path can never point outside it.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

_SAFE_PART = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,199}$")


class ArtifactError(OSError):
    """An artifact could not be written or a path is not acceptable."""


class ArtifactStore:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def path(self, rel: str) -> Path:
        """The absolute path of a relative artifact path, refusing traversal."""
        parts = Path(rel).parts
        if not parts or any(not _SAFE_PART.match(p) for p in parts):
            raise ArtifactError(f"path: not a valid artifact path: {rel!r}")
        return self.root.joinpath(*parts)

    def write_bytes(self, rel: str, data: bytes) -> str:
        return self.write_with(rel, lambda tmp: tmp.write_bytes(data))

    def write_with(self, rel: str, writer: Callable[[Path], object]) -> str:
        """Call ``writer(tmp_path)`` then rename the file to ``rel``; returns ``rel``."""
        target = self.path(rel)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                        suffix=".tmp")
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            writer(tmp)
            os.replace(tmp, target)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return rel

    def exists(self, rel: str | None) -> bool:
        return bool(rel) and self.path(str(rel)).is_file()

    def delete(self, rel: str | None) -> None:
        if rel:
            self.path(rel).unlink(missing_ok=True)
