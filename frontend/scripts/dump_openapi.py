"""Write the API's OpenAPI document to frontend/src/api/openapi.json (the source of the
generated TypeScript client), or with --check, fail if the committed snapshot is stale.

Run with the project's venv: ``.venv/bin/python frontend/scripts/dump_openapi.py [--check]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

SNAPSHOT = Path(__file__).resolve().parents[1] / "src" / "api" / "openapi.json"


def current() -> str:
    from estune.api.app import create_app

    # start_jobs=False: building the schema must never start workers
    doc = create_app(start_jobs=False).openapi()
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="compare instead of writing")
    ap.add_argument("--out", type=Path, default=SNAPSHOT)
    args = ap.parse_args()
    text = current()
    if args.check:
        old = args.out.read_text() if args.out.is_file() else ""
        if old != text:
            print(f"{args.out}: stale OpenAPI snapshot; run `make frontend-openapi` "
                  "(dump_openapi.py, then npm run gen:types) and commit both files",
                  file=sys.stderr)
            return 1
        return 0
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
