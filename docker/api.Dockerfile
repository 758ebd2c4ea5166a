# estune API + dashboard. Stage 1 builds the frontend (Vite) into frontend/dist; stage 2 is the
# Python service that serves it. Build from the repository root:
#   docker build -f docker/api.Dockerfile -t estune-api .
FROM node:20-bookworm-slim AS frontend
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json frontend/.npmrc ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
RUN npm run build

FROM python:3.11-slim-bookworm AS service
# gcc: CasADi JIT-compiles the filter loops with the system C compiler
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
ENV UV_PYTHON_DOWNLOADS=never PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1 \
    ESTUNE_REPO_ROOT=/app ESTUNE_DATA_DIR=/data
WORKDIR /app
COPY backend/requirements.txt backend/requirements.txt
RUN pip install --no-cache-dir -r backend/requirements.txt
COPY backend/ backend/
RUN pip install --no-cache-dir --no-deps ./backend && rerun analytics disable || true
COPY datasets/ datasets/
COPY jobs/ jobs/
COPY --from=frontend /src/frontend/dist frontend/dist
RUN useradd --create-home --uid 1000 estune && mkdir -p /data && chown estune /data
USER estune
EXPOSE 8000
# binding all interfaces inside the container needs ESTUNE_API_TOKEN (estune serve refuses
# otherwise); compose publishes the port on the host's loopback only
CMD ["estune", "serve", "--host", "0.0.0.0", "--port", "8000"]
