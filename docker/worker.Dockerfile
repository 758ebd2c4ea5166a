# estune Dask scheduler / worker image: the same Python environment as the API, so workers
# run exactly the code the API submits (experiments.runner via estune.execution.tasks).
#   docker build -f docker/worker.Dockerfile -t estune-worker .
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1 ESTUNE_REPO_ROOT=/app \
    ESTUNE_DATA_DIR=/data
WORKDIR /app
COPY backend/requirements.txt backend/requirements.txt
RUN pip install --no-cache-dir -r backend/requirements.txt
COPY backend/ backend/
RUN pip install --no-cache-dir --no-deps ./backend
COPY datasets/ datasets/
RUN useradd --create-home --uid 1000 estune && mkdir -p /data && chown estune /data
USER estune
CMD ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--no-dashboard"]
