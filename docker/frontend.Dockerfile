# The dashboard alone: builds frontend/dist and serves nothing (the API serves the files).
# Useful to check the frontend build in isolation:
#   docker build -f docker/frontend.Dockerfile --target frontend -o frontend/dist .
FROM node:20-bookworm-slim AS frontend
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json frontend/.npmrc ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
RUN npm run build

FROM scratch AS dist
COPY --from=frontend /src/frontend/dist /
