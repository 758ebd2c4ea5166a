"""NNMHE export: the trained network as dependency-free C99 and as ONNX.

Relies only on the public NNMHE interface (``NNMHE.load``: ``net``, ``norm``, ``N``,
``activation``, ``state_names``) and the saved folder format. The C step reproduces
``nnmhe.infer`` one sample at a time (information vector from a ring buffer of the window,
prior from the model step of the network's own earlier output); the ONNX graph is the network
with its normalisation folded in (double in, float32 network as in Python, double out).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import c_files
from . import nnmhe_templates as tpl
from .build import measure_build, python_per_sample
from .c_files import c_list
from .source import ExportError, ExportRequest, NotExportableError

PREFIX = "estune_nnmhe"
GEN = f"{PREFIX}_casadi_F"
#: ONNX opset of the exported graph (pinned: readers know what they get)
ONNX_OPSET = 17
ACTIVATIONS = {"Tanh": 1, "ReLU": 2}


@dataclass
class Layer:
    """One dense layer ``out = act(W in + b)`` (W: n_out × n_in, float32 values as doubles)."""

    W: np.ndarray
    b: np.ndarray
    act: int  # 0 none, 1 tanh, 2 relu


def layers(net: Any) -> list[Layer]:
    """The layers of a ``torch.nn.Sequential`` as dense layers; anything but Linear/Tanh/ReLU
    has no export path."""
    out: list[Layer] = []
    for i, mod in enumerate(net):
        kind = type(mod).__name__
        if kind == "Linear":
            W = mod.weight.detach().cpu().double().numpy()
            b = (mod.bias.detach().cpu().double().numpy() if mod.bias is not None
                 else np.zeros(W.shape[0]))
            out.append(Layer(W, b, 0))
        elif kind in ACTIVATIONS and out and out[-1].act == 0:
            out[-1].act = ACTIVATIONS[kind]
        else:
            raise NotExportableError(f"config.model_dir: layer {i} ({kind}) of the network "
                                     "has no export path (dense layers with tanh/relu only)")
    if not out:
        raise NotExportableError("config.model_dir: the network has no dense layer")
    return out


def network_parts(nn: Any) -> tuple[list[Layer], np.ndarray | None]:
    """The dense layers and, for a ``skip`` network (format 2), the bias-free linear map
    added to their output (``mlp(z) + skip·z``)."""
    net = nn.net
    if getattr(nn, "skip", False):
        if not (hasattr(net, "mlp") and hasattr(net, "skip")):
            raise NotExportableError("config.model_dir: a skip network without mlp/skip "
                                     "parts has no export path")
        return layers(net.mlp), net.skip.weight.detach().cpu().double().numpy()
    if not hasattr(net, "__iter__"):
        raise NotExportableError(f"config.model_dir: network {type(net).__name__} has no "
                                 "export path (a Sequential of dense layers expected)")
    return layers(net), None


def prior_is_clipped(clip_to_bounds: bool) -> bool:
    """Whether ``nnmhe.run`` feeds the clipped estimates back into later priors (``infer``
    with a ``clip`` argument) or clips only its output (the first NNMHE version)."""
    import inspect

    from estune.estimators import nnmhe

    return clip_to_bounds and "clip" in inspect.signature(nnmhe.infer).parameters


def describe_layers(ls: list[Layer], skip: bool = False, increment: bool = False) -> str:
    names = {0: "linear", 1: "tanh", 2: "relu"}
    text = " -> ".join(f"{L.W.shape[0]} {names[L.act]}" for L in ls)
    return (text + (" + linear skip" if skip else "")
            + (", predicts the increment from the prior" if increment else ""))


@dataclass
class PreparedNN:
    model: Any
    dataset: Any
    config: Any
    request: ExportRequest
    nn: Any  # estimators.nnmhe.NNMHE
    layers: list[Layer]
    skip: np.ndarray | None  # format-2 skip weights (nx × n_in) or None
    increment: bool  # the network predicts the estimate minus the prior
    x0: np.ndarray


def prepare_nnmhe(req: ExportRequest) -> PreparedNN:
    """Dataset, model, config and the loaded network (checked against the model)."""
    from estune.estimators.base import initial_state
    from estune.estimators.nnmhe import NNMHE

    from .c_export import prepare

    p = prepare(req)
    try:
        nn = NNMHE.load(p.config.model_dir)
    except ValueError as exc:
        raise ExportError(f"config.{exc}") from None
    except (OSError, RuntimeError, KeyError, TypeError, json.JSONDecodeError) as exc:
        raise ExportError(f"config.model_dir: cannot load the network "
                          f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                          ) from None
    if nn.model_name != p.model.name or nn.state_names != p.model.state_names():
        raise ExportError(f"config.model_dir: the network was trained for model "
                          f"{nn.model_name!r} with states {nn.state_names}, not "
                          f"{p.model.name!r}")
    target = getattr(nn, "target", "state")
    if target not in ("state", "increment"):
        raise NotExportableError(f"config.model_dir: network target {target!r} has no export "
                                 "path")
    ls, skip = network_parts(nn)
    n_in = p.model.nx + (nn.N + 1) * (p.model.nz + p.model.nu)
    if ls[0].W.shape[1] != n_in or ls[-1].W.shape[0] != p.model.nx:
        raise ExportError(f"config.model_dir: the network maps {ls[0].W.shape[1]} inputs to "
                          f"{ls[-1].W.shape[0]} outputs; the information vector of N = "
                          f"{nn.N} has {n_in} and the model {p.model.nx} states")
    x0 = initial_state(p.model, p.dataset, p.config)
    return PreparedNN(p.model, p.dataset, p.config, req, nn, ls, skip, target == "increment",
                      x0)


def _common(p: PreparedNN) -> dict[str, Any]:
    return {**c_files.common_fields(PREFIX, GEN, p.model, p.dataset,
                                    p.request.origin or "a model folder",
                                    f"Trained NNMHE for the {p.model.name} model"),
            "N": p.nn.N, "layers": describe_layers(p.layers, p.skip is not None, p.increment)}


def _manifest(p: PreparedNN, target: str, extra: dict[str, Any]) -> dict[str, Any]:
    model, nn = p.model, p.nn
    saved = json.loads((Path(p.config.model_dir) / "config.json").read_text())
    return c_files.base_manifest(
        target, p.request.origin, "nnmhe", model, p.dataset, p.config, p.x0,
        network={"N": nn.N, "layers": [{"n_in": int(L.W.shape[1]), "n_out": int(L.W.shape[0]),
                                        "activation": ["none", "tanh", "relu"][L.act]}
                                       for L in p.layers],
                 "skip": p.skip is not None, "target": "increment" if p.increment
                 else "state", "saved_config": saved},
        normalisation={"in_mean": list(nn.norm.x_mean), "in_std": list(nn.norm.x_std),
                       "out_mean": list(nn.norm.y_mean), "out_std": list(nn.norm.y_std)},
        information_vector=_iv_layout(model, nn.N, prior_is_clipped(p.config.clip_to_bounds)),
        metrics=p.request.metrics, **extra)


def _iv_layout(model: Any, N: int, clipped: bool) -> dict[str, Any]:
    return {"order": "[prior (states); z[k-N..k] (outputs, sample-major); u[k-N..k] "
                     "(inputs, sample-major)]",
            "length": model.nx + (N + 1) * (model.nz + model.nu),
            "prior": "x0 for k <= N, else F(x[k-N-1], u[k-N-1]): the model step of the "
                     "network's own estimate (clipped to the state bounds when the estimator "
                     "clips, see prior_uses_clipped_estimate)",
            "padding": "indices below 0 repeat sample 0; missing z repeats the last finite "
                       "value", "prior_uses_clipped_estimate": clipped}


def export_nnmhe_c(req: ExportRequest, out_dir: str | Path, measure: bool = True,
                   bench_steps: int = 1_000_000) -> dict[str, Any]:
    """Write the C export of an NNMHE request into ``out_dir``; returns the manifest."""
    import casadi as ca

    from estune.estimators.compiled import compiler

    p = prepare_nnmhe(req)
    model, nn = p.model, p.nn
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
    fn = ca.Function(GEN, [x, u], [model.F(x, u)], ["x", "u"], ["x_next"], {"cse": True})
    c_files.generate(fn, out, GEN)

    common = _common(p)
    ni = p.layers[0].W.shape[1]
    nh = max(L.W.shape[0] for L in p.layers)
    (out / f"{PREFIX}.h").write_text(tpl.HEADER.format(
        **common, **c_files.header_fields(PREFIX, model, fn, 2, 1), ni=ni, nh=nh,
        clip=1 if p.config.clip_to_bounds else 0,
        prior_clipped=1 if prior_is_clipped(p.config.clip_to_bounds) else 0,
        increment=1 if p.increment else 0))
    weights, forward = [], []
    for i, L in enumerate(p.layers):
        n_out, n_in = L.W.shape
        weights.append(f"static const double W{i}[{n_out * n_in}] = {{"
                       f"{c_list(L.W.T)}}};")  # c_list is column-major: W.T gives rows
        weights.append(f"static const double B{i}[{n_out}] = {{{c_list(L.b)}}};")
        src = "s->iv" if i == 0 else f"s->h[{(i - 1) % 2}]"
        forward.append(f"  dense(W{i}, B{i}, {n_in}, {n_out}, {L.act}, {src}, s->h[{i % 2}]);")
    last = (len(p.layers) - 1) % 2
    if p.skip is not None:
        weights.append(f"static const double WS[{p.skip.size}] = {{{c_list(p.skip.T)}}};")
        forward.append(f"  skip_add(WS, s->iv, s->h[{last}]);")
    norm = nn.norm
    (out / f"{PREFIX}.c").write_text(tpl.SOURCE.format(
        **common, x0=c_list(p.x0), lb=c_list(model.x_lower), ub=c_list(model.x_upper),
        in_mean=c_list(np.asarray(norm.x_mean)), in_std=c_list(np.asarray(norm.x_std)),
        out_mean=c_list(np.asarray(norm.y_mean)), out_std=c_list(np.asarray(norm.y_std)),
        weights="\n".join(weights), forward="\n".join(forward), last=last,
        skip_fn=tpl.SKIP_ADD if p.skip is not None else ""))
    c_files.write_example(out, model, p.dataset, common)
    cc = compiler() if measure else None
    measured = (measure_build(out, cc, bench_steps, PREFIX, GEN, ("dense",)) if cc else None)
    if measured is not None:
        measured["python_per_sample_s"] = python_per_sample(p.model, p.dataset, p.config)
    manifest = _manifest(p, "c", {"measured": measured})
    c_files.write_manifest_readme(out, manifest, tpl.README, common, cc, "the step's own frame "
                                  "plus dense() and the generated model step it calls")
    return manifest


def normalised_module(nn: Any, increment: bool, nx: int) -> Any:
    """torch module: double information vector → normalised float32 → network → double
    (+ the prior for an increment network): ``NNMHE.forward`` as one graph."""
    import torch

    class Normalised(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = nn.net
            for name, values in (("in_mean", nn.norm.x_mean), ("in_std", nn.norm.x_std),
                                 ("out_mean", nn.norm.y_mean), ("out_std", nn.norm.y_std)):
                self.register_buffer(name, torch.tensor(values, dtype=torch.float64))

        def forward(self, iv: Any) -> Any:
            z = ((iv - self.in_mean) / self.in_std).to(torch.float32)
            y = self.net(z).to(torch.float64) * self.out_std + self.out_mean
            return y + iv[:, :nx] if increment else y

    return Normalised()


def export_nnmhe_onnx(req: ExportRequest, out_dir: str | Path,
                      measure: bool = False) -> dict[str, Any]:
    """Write ``estune_nnmhe.onnx`` (information vectors → estimates, normalisation folded in),
    the manifest, a README and ``iv.csv``/``expected.csv`` (the dataset's closed-loop
    information vectors and the Python estimates) into ``out_dir``; checks the graph with
    ``onnx.checker``. Returns the manifest (``measure``: an ONNX export builds nothing)."""
    import onnx
    import torch

    p = prepare_nnmhe(req)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wrapped = normalised_module(p.nn, p.increment, p.model.nx).eval()
    ni = p.layers[0].W.shape[1]
    path = out / f"{PREFIX}.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(wrapped, (torch.zeros(1, ni, dtype=torch.float64),), str(path),
                          opset_version=ONNX_OPSET, dynamo=False, input_names=["iv"],
                          output_names=["x_hat"],
                          dynamic_axes={"iv": {0: "batch"}, "x_hat": {0: "batch"}})
    graph = onnx.load(str(path))
    onnx.checker.check_model(graph, full_check=True)
    iv, X = closed_loop_vectors(p)
    np.savetxt(out / "iv.csv", iv, delimiter=",", fmt="%.17g")
    np.savetxt(out / "expected.csv", X, delimiter=",", fmt="%.17g",
               header=",".join(p.model.state_names()), comments="")
    manifest = _manifest(p, "onnx", {"onnx": {
        "file": path.name, "opset": ONNX_OPSET, "onnx_version": onnx.__version__,
        "torch_version": torch.__version__, "input": {"name": "iv", "shape": ["batch", ni],
                                                      "dtype": "float64"},
        "output": {"name": "x_hat", "shape": ["batch", p.model.nx], "dtype": "float64"},
        "normalisation": "folded in: (iv - in_mean) / in_std, cast to float32, network, "
                         "cast to float64, * out_std + out_mean" + (
                             " + the prior iv[:nx]" if p.increment else "")
                         + " (not clipped to the state bounds)"}})
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2, allow_nan=False) + "\n")
    (out / "README.md").write_text(ONNX_README.format(**_common(p), ni=ni, opset=ONNX_OPSET,
                                                      samples=len(iv)))
    return manifest


def closed_loop_vectors(p: PreparedNN) -> tuple[np.ndarray, np.ndarray]:
    """The information vectors the Python estimator builds over the dataset (priors from its
    own estimates) and the network's outputs for them (``NNMHE.forward``, unclipped)."""
    from estune.data.binding import bind
    from estune.estimators import nnmhe

    b = bind(p.model, p.dataset)
    U, Z = b.U, b.Z
    if prior_is_clipped(p.config.clip_to_bounds):
        X = nnmhe.infer(p.nn, p.model, U, Z, p.x0, clip=True)  # type: ignore[call-arg]
    else:
        X = nnmhe.infer(p.nn, p.model, U, Z, p.x0)
    priors = nnmhe.priors_from_estimates(p.model, X, U, p.nn.N)
    iv = nnmhe.information_vectors(p.model, U, Z, priors, p.nn.N, p.x0)
    return iv, p.nn.forward(iv)


ONNX_README = """\
# {title} (ONNX)

Exported by estune {version} from {origin}: model `{model}` (Ts = {Ts} s), NNMHE network for
window N = {N} ({layers}), checked on dataset `{dataset}` (checksum `{checksum}`).

`{prefix}.onnx` (opset {opset}) maps information vectors `iv` (float64, batch × {ni}) to
estimates `x_hat` (float64, batch × {nx}, not clipped to the state bounds). The normalisation
is folded in; the network itself runs in float32, as in estune's Python NNMHE.

The information vector of sample k is `[prior ({nx}); z[k-N] .. z[k] ({nz} each);
u[k-N] .. u[k] ({nu} each)]`: indices below 0 repeat sample 0, a missing measurement repeats
its last finite value, and the prior is x0 for k <= N, else the model step
F(x_hat[k-N-1], u[k-N-1]) of the network's own estimate (`manifest.json`:
`information_vector`, `model`). The model step is not part of the graph: the C export
(`estune export SOURCE --target c`) has it.

`iv.csv` holds the dataset's closed-loop information vectors ({samples} rows) and
`expected.csv` the Python estimates for them; the full configuration, normalisation and
metrics are in `manifest.json`.
"""
