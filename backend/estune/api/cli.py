"""``estune serve`` and ``estune submit``."""

from __future__ import annotations

import ipaddress
from pathlib import Path

import typer

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@app.command("serve")
def serve(host: str = typer.Option("127.0.0.1", help="interface to bind (loopback by default)"),
          port: int = typer.Option(8000, min=1, max=65535, help="TCP port"),
          log_level: str = typer.Option("info", help="uvicorn log level")) -> None:
    """Start the API and dashboard (jobs run on the local process pool, or on Dask when
    ESTUNE_DASK_ADDRESS is set)."""
    from pydantic import ValidationError

    from estune.settings import Settings

    try:
        settings = Settings()
    except ValidationError as exc:
        err = exc.errors()[0]
        typer.echo(f"error: ESTUNE_{str(err['loc'][0]).upper()}: {err['msg']}", err=True)
        raise typer.Exit(2) from None
    if not is_loopback(host) and settings.token() is None:
        typer.echo(f"error: --host {host} is not a loopback address; set ESTUNE_API_TOKEN "
                   "so that write endpoints need a bearer token", err=True)
        raise typer.Exit(2)
    if settings.auth is None:  # a server on a network protects its reads too
        settings.auth = "writes" if is_loopback(host) else "all"
    if settings.auth == "all" and settings.token() is None:
        typer.echo("error: ESTUNE_AUTH=all needs ESTUNE_API_TOKEN", err=True)
        raise typer.Exit(2)
    if is_loopback(host) and not settings.allowed_hosts:
        # a page on another site must not reach us through a rebound DNS name
        settings.allowed_hosts = ["127.0.0.1", "localhost", "::1", "[::1]"]
    import uvicorn

    from .app import create_app

    executor = f"dask {settings.dask_address}" if settings.dask_address else "local"
    typer.echo(f"estune: http://{host}:{port}  (data: {settings.data_dir}, executor: {executor}, "
               f"token protects: {settings.auth if settings.token() else 'nothing'})")
    uvicorn.run(create_app(settings), host=host, port=port, log_level=log_level,
                ws="websockets-sansio")


@app.command("submit")
def submit(job_file: Path = typer.Argument(..., help="a job file (YAML or JSON)"),
           server: str = typer.Option("http://127.0.0.1:8000", help="server URL"),
           follow: bool = typer.Option(True, help="follow progress until the job ends"),
           token: str | None = typer.Option(None, envvar="ESTUNE_API_TOKEN",
                                            help="bearer token of the server")) -> None:
    """Submit a job to a running server, print its id and follow its progress."""
    import httpx

    from estune import remote

    try:
        text = job_file.read_text()
    except OSError as exc:
        typer.echo(f"error: job_file: cannot read {job_file}: {exc.strerror}", err=True)
        raise typer.Exit(2) from None
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    base = server.rstrip("/")
    try:
        with httpx.Client(base_url=base, headers=headers, timeout=30) as c:
            r = c.post("/api/jobs", json={"yaml": text})
            if r.status_code >= 400:
                typer.echo(f"error: {remote.detail(r)}", err=True)
                raise typer.Exit(1)
            job = r.json()
            typer.echo(job["id"])
            if not follow:
                return
            status = remote.follow(c, job["id"])
    except httpx.HTTPError as exc:
        typer.echo(f"error: server: cannot reach {base}: {exc}", err=True)
        raise typer.Exit(1) from None
    raise typer.Exit(0 if status == "succeeded" else 1)
