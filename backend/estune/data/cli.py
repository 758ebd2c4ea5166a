"""``estune datasets ...``: list, inspect, import, delete, fetch and generate datasets.

Errors are one line on stderr and exit code 1 (2 for usage errors), never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NoReturn

import typer

from estune.data.schema import DatasetError

app = typer.Typer(help="Bundled and imported datasets.", no_args_is_help=True,
                  add_completion=False, pretty_exceptions_enable=False)
fetch_app = typer.Typer(help="Download datasets from their official sources.",
                        no_args_is_help=True, add_completion=False)
app.add_typer(fetch_app, name="fetch")


def _fail(msg: str, code: int = 1) -> NoReturn:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(code)


def _echo_json(obj: Any) -> None:
    typer.echo(json.dumps(obj, indent=2, default=str))


@app.command("list")
def list_cmd(as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List bundled and imported datasets."""
    from estune.data.registry import list_datasets

    rows = list_datasets()
    if as_json:
        _echo_json(rows)
        return
    if not rows:
        typer.echo("no datasets (bundled: `estune datasets generate`; yours: `estune datasets "
                   "import`)")
    for r in rows:
        if "error" in r:
            typer.echo(f"{r['name']:32s} {r['source']:8s} {r['error']}")
            continue
        chans = ",".join(c["name"] for c in r["inputs"] + r["outputs"])
        typer.echo(f"{r['name']:32s} {r['source']:8s} {r['samples']:>9d} x {r['dt']:g} s  {chans}")


@app.command("info")
def info_cmd(name: str, as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """Channels, units, samples, time step and provenance of one dataset."""
    from estune.data.registry import dataset_info

    try:
        info = dataset_info(name)
    except DatasetError as exc:
        _fail(str(exc))
    if as_json:
        _echo_json(info)
        return
    typer.echo(f"{info['name']}  ({info['source']})  {info['samples']} samples x {info['dt']:g} s"
               f" = {info['duration_s'] / 3600:.3g} h")
    for role in ("inputs", "outputs", "states"):
        if info[role]:
            typer.echo(f"  {role:8s} " + ", ".join(
                f"{c['name']} [{c['unit']}]" if c["unit"] else c["name"] for c in info[role]))
    if "capacity_ah" in info:
        caps = info["capacity_ah"]
        typer.echo(f"  capacity {len(caps)} reference discharges, "
                   f"{caps[0]:.4g} -> {caps[-1]:.4g} Ah")
    if "ocv" in info:
        typer.echo(f"  OCV fit  order {info['ocv'].get('order')}, held-out RMS "
                   f"{1e3 * info['ocv'].get('rms_holdout_v', float('nan')):.2f} mV")
    # parameters the dataset carries, merged under a job's model.params at run time
    for model, params in (info.get("model_params") or {}).items():
        typer.echo(f"  params   {model}: " + ", ".join(f"{k} = {_short(v)}"
                                                       for k, v in params.items()))
    for k, v in info["provenance"].items():
        typer.echo(f"  {k}: {v}")
    typer.echo(f"  checksum {info['checksum']}")


def _short(v: Any, items: int = 12) -> str:
    """A parameter value on one line (--json prints it in full)."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        more = f", ... ({len(v)} values)" if len(v) > items else ""
        return "[" + ", ".join(_short(x) for x in v[:items]) + more + "]"
    return str(v)


@app.command("import")
def import_cmd(
    path: Path = typer.Argument(..., help="file to import"),
    name: str = typer.Option(..., "--name", help="dataset name"),
    fmt: str | None = typer.Option(
        None, "--format", help="nasa-rw | bucknell | tyre-ttc | csv | parquet | mat"),
    mapping: Path | None = typer.Option(
        None, "--mapping", help="JSON/YAML column mapping (or NASA selection spec)"),
    interpolate: bool = typer.Option(
        False, "--interpolate-nonfinite", help="fill NaN/Inf from neighbours instead of failing"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace a dataset of that name"),
) -> None:
    """Import a file as a dataset under ESTUNE_DATA_DIR (nothing is kept if it fails)."""
    from estune.data.columns import load_mapping_file
    from estune.data.importer import import_file

    try:
        m = load_mapping_file(mapping) if mapping else None
        ds = import_file(path, name, fmt, m, overwrite=overwrite,
                         nonfinite="interpolate" if interpolate else None)
    except DatasetError as exc:
        _fail(str(exc))
    typer.echo(f"imported {ds.name}: {ds.T} samples x {ds.dt:g} s, inputs "
               f"{ds.input_names}, outputs {ds.output_names}, truth {ds.state_names}")


@app.command("delete")
def delete_cmd(name: str) -> None:
    """Delete an imported dataset."""
    from estune.data.registry import delete_dataset

    try:
        delete_dataset(name)
    except DatasetError as exc:
        _fail(str(exc))
    typer.echo(f"deleted {name}")


@app.command("simulate")
def simulate_cmd(
    spec: Path = typer.Argument(..., help="YAML/JSON simulation spec: model: NAME plus the "
                                "options of docs/simulate.md"),
    name: str = typer.Option(..., "--name", help="dataset name to store it under"),
    seed: int = typer.Option(0, "--seed", min=0, help="measurement/process noise seed"),
    noise: float = typer.Option(0.0, "--noise", min=0.0,
                                help="measurement noise, fraction of each channel's rms"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace a dataset of that name"),
) -> None:
    """Simulate any model from a spec (generic simulator) and store it as a dataset."""
    from estune.data.registry import save_dataset, validate_name
    from estune.data.simulate_model import simulate_spec_file

    try:
        validate_name(name)
        ds = simulate_spec_file(spec, seed=seed, noise=noise)
    except ValueError as exc:  # bad spec or name: a usage error
        _fail(str(exc), code=2)
    ds.name = name
    try:
        save_dataset(ds, overwrite=overwrite)
    except DatasetError as exc:
        _fail(str(exc))
    typer.echo(f"simulated {name}: {ds.provenance['model']}, {ds.T} samples x {ds.dt:g} s, "
               f"noise std {ds.provenance['noise_std']}")


@app.command("generate")
def generate_cmd(out: Path = typer.Option(Path("datasets"), "--out", help="output folder")) -> None:
    """Regenerate the bundled samples and their manifest."""
    try:
        from estune.data.bundle import generate_bundled
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("estune."):
            _fail("the bundled-sample generator (estune.data.bundle) is not available yet")
        raise
    try:
        generate_bundled(out)
    except DatasetError as exc:
        _fail(str(exc))
    typer.echo(f"wrote bundled samples and manifest to {out}")


@fetch_app.command("nasa-rw")
def fetch_nasa_cmd(
    cells: str = typer.Option(..., "--cells", help="comma-separated cells, e.g. RW9,RW10"),
    yes: bool = typer.Option(False, "--yes", help="accept the data licence without asking"),
) -> None:
    """Download NASA random-walk cells (Zenodo record 15277374) into the cache."""
    from estune.data.fetch import FetchError, fetch_nasa_cells

    try:
        paths = fetch_nasa_cells([c.strip() for c in cells.split(",") if c.strip()],
                                 accept=_licence_prompt(yes), progress=True)
    except (FetchError, DatasetError) as exc:
        _fail(str(exc))
    for cell, p in paths.items():
        typer.echo(f"{cell}: {p}   (import: estune datasets import {p} --name "
                   f"nasa-{cell.lower()} --format nasa-rw)")


@fetch_app.command("tyre-ttc-demo")
def fetch_tyre_cmd(
    yes: bool = typer.Option(False, "--yes", help="accept the data licence without asking"),
) -> None:
    """Download the de-identified TTC demo files of the magic-formula-tyre-library."""
    from estune.data.fetch import FetchError, fetch_tyre_demo

    try:
        paths = fetch_tyre_demo(accept=_licence_prompt(yes), progress=True)
    except (FetchError, DatasetError) as exc:
        _fail(str(exc))
    for p in paths:
        typer.echo(f"{p}   (import: estune datasets import {p} --name tyre-{p.stem} "
                   "--format tyre-ttc)")


def _licence_prompt(yes: bool) -> Any:
    """Show the licence text on first use and ask (``--yes`` accepts it)."""

    def accept(source: str, text: str) -> bool:
        typer.echo(f"--- licence / terms of {source} ---\n{text}\n---")
        if yes:
            return True
        return bool(typer.confirm("Accept these terms and download?", default=False))

    return accept
