# estune: the README's two commands are `make run` and `make test`.
SHELL := /bin/bash
PY := .venv/bin/python
UV := .venv/bin/uv
export UV_PYTHON_DOWNLOADS := never
export ESTUNE_REPO_ROOT := $(CURDIR)

.PHONY: setup run test test-backend test-frontend frontend-openapi lint bench reproduce datasets requirements clean

setup: .venv/.stamp frontend/dist

# Idempotent: re-runs only when the pinned requirements or the package metadata change.
# --compile-bytecode: uv skips .pyc by default, and compiling every import at start-up
# doubles the server's cold start.
.venv/.stamp: backend/requirements.txt backend/pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q --disable-pip-version-check uv==0.13.8
	$(UV) pip install -q --compile-bytecode --python $(PY) -r backend/requirements.txt
	$(UV) pip install -q --python $(PY) --no-deps -e backend
	-.venv/bin/rerun analytics disable >/dev/null 2>&1
	touch $@

# The dashboard: `npm ci` when node_modules is missing or the lock file changed, then build.
FRONTEND_SRC := $(shell find frontend/src frontend/public -type f 2>/dev/null) \
	frontend/index.html frontend/vite.config.ts frontend/tsconfig.json
frontend/node_modules/.stamp: frontend/package.json frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund
	touch $@

frontend/dist: frontend/node_modules/.stamp $(FRONTEND_SRC)
	cd frontend && npm run build
	touch $@

# After an API change: refresh the OpenAPI snapshot and the generated TypeScript types.
frontend-openapi: .venv/.stamp frontend/node_modules/.stamp
	$(PY) frontend/scripts/dump_openapi.py
	cd frontend && npm run gen:types

# Re-pin after editing backend/requirements.in (the output carries no registry URLs).
requirements:
	$(UV) pip compile backend/requirements.in -o backend/requirements.txt --python-version 3.11 --no-header

run: setup
	.venv/bin/estune serve --host 127.0.0.1 --port 8000

lint: setup
	.venv/bin/ruff check backend/estune tests benchmarks
	.venv/bin/mypy --config-file backend/pyproject.toml backend/estune

test-backend: setup
	.venv/bin/pytest

# Vitest (incl. the OpenAPI snapshot check), then the browser tests against a real server.
test-frontend: setup
	cd frontend && npm test
	@test -x "$${ESTUNE_CHROMIUM:-/usr/bin/chromium}" || { echo "browser tests need Debian's chromium: apt-get install chromium (or set ESTUNE_CHROMIUM to a chromium binary)"; exit 1; }
	node --test --test-concurrency=1 tests/e2e/

test: setup lint test-backend test-frontend

bench: setup
	$(PY) -m benchmarks.run

reproduce: setup
	$(PY) -m estune.experiments.reproduce

datasets: setup
	.venv/bin/estune datasets generate --out datasets

clean:
	rm -rf .venv frontend/node_modules frontend/dist
