# estune with PostgreSQL and a Dask cluster (scheduler + two workers).
#   POSTGRES_PASSWORD=... ESTUNE_API_TOKEN=... docker compose up --build
# Only the API is published, on the host's loopback (http://127.0.0.1:8000).
name: estune

x-estune-env: &estune-env
  ESTUNE_DATA_DIR: /data
  ESTUNE_REPO_ROOT: /app
  ESTUNE_DATABASE_URL: postgresql+psycopg://estune:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/estune

services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: estune
      POSTGRES_DB: estune
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U estune -d estune"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  scheduler:
    build:
      context: .
      dockerfile: docker/worker.Dockerfile
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    restart: unless-stopped

  worker-1:
    build:
      context: .
      dockerfile: docker/worker.Dockerfile
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--name", "worker-1",
              "--no-dashboard"]
    environment: *estune-env
    volumes:
      - data:/data
    depends_on:
      - scheduler
    restart: unless-stopped

  worker-2:
    build:
      context: .
      dockerfile: docker/worker.Dockerfile
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--name", "worker-2",
              "--no-dashboard"]
    environment: *estune-env
    volumes:
      - data:/data
    depends_on:
      - scheduler
    restart: unless-stopped

  api:
    build:
      context: .
      dockerfile: docker/api.Dockerfile
    environment:
      <<: *estune-env
      ESTUNE_DASK_ADDRESS: tcp://scheduler:8786
      ESTUNE_API_TOKEN: ${ESTUNE_API_TOKEN:?set ESTUNE_API_TOKEN (write endpoints need it)}
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - data:/data
    depends_on:
      postgres:
        condition: service_healthy
      scheduler:
        condition: service_started
    restart: unless-stopped

volumes:
  pgdata: {}
  data: {}
