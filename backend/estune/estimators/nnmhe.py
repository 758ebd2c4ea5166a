"""Neural-network moving-horizon estimator (NNMHE, thesis §4.x and §9.4.2).

A feed-forward network with two hidden layers maps the information vector of the window,
``I_v(k) = [x⁺_{k−N}, z_{k−N..k}, u_{k−N..k}]``, to the MHE's estimate x̂_k (all states). It is
trained offline on MHE estimates (``train``), with inputs and outputs normalised by the
training set's mean and standard deviation, a split by time (the first part trains, the rest
validates) and early stopping on the validation loss.

As an estimator (``run``), the prior ``x⁺_{k−N} = F(x̂_{k−N−1}, u_{k−N−1})`` comes from the
network's own earlier estimates. x̂_k depends only on estimates at least N+1 samples older, so
the record is processed in blocks of N+1 samples, each one batched forward pass. Before the
window is full, z and u are padded with the first sample and the prior is the initial state
(the training set is built the same way).

Options that change what the network learns (``TrainConfig``; the defaults keep the first
version's behaviour, the ``nnmhe`` job turns the first three on):

- ``target: increment``: the network predicts ``x̂_k − x⁺_{k−N}`` (normalised) and ``forward``
  adds the prior back, so the identity from the prior to the estimate is exact instead of being
  approximated through two tanh layers (the SOC of a battery barely changes over a window).
- ``skip: true``: a bias-free linear map from the normalised information vector straight to the
  normalised output, added to the two hidden layers' output (Coulomb counting and the RC
  voltage are near-linear in the window's currents).
- ``prior_noise``: one extra training copy with perturbed priors and unchanged targets. With the
  prior passed through exactly, a network trained only on the MHE's own priors follows them
  blindly and, fed its own estimates, drifts; the copy teaches it how little the MHE trusts
  the prior.
- ``closed_loop_rounds`` (DAgger-like retraining on the closed loop's own information
  vectors) and ``optimizer: lbfgs``: available, not better on the battery records.

Files (``save``/``load``): ``model.pt`` (a torch state dict, loaded with
``weights_only=True``: tensors only, no pickled code), ``normalisation.json`` and
``config.json``. ``config.json`` has ``format`` (1 when absent, 2 with ``target``/``skip``):
format 1 and 2 folders without the options hold a ``torch.nn.Sequential`` (keys ``0.*``,
``2.*``, ``4.*``); with ``skip`` the state dict has ``mlp.0.*``, ``mlp.2.*``, ``mlp.4.*`` and
``skip.weight``. The estimate is ``(mlp(z) + skip·z) ⊙ y_std + y_mean (+ prior)`` with
``z = (I_v − x_mean) / x_std`` in float32. torch is imported only inside these functions.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..data.binding import bind
from ..models.base import Model
from .base import EstimatorConfig, Status, Trace, initial_state
from .capabilities import Capabilities
from .fields import setting


class Config(EstimatorConfig):
    """NNMHE inference with a trained network saved in ``model_dir``."""

    estimator: Literal["nnmhe"] = "nnmhe"
    model_dir: str = setting(kind="path", description=(
        "folder with model.pt, normalisation.json and config.json (written by save)"))
    clip_to_bounds: bool = setting(True, kind="flag", advanced=True,
                                   description="clip the estimates to the model's state bounds")


# inference is batched torch passes (microseconds per sample); training is the nnmhe job kind
CAPABILITIES = Capabilities(cost_per_sample_s=1e-5, export_targets=("c", "onnx"))


class TrainConfig(EstimatorConfig):
    """How a network is trained on MHE estimates."""

    estimator: Literal["nnmhe"] = "nnmhe"
    N: int = setting(20, ge=1, le=500, kind="count", range=(1, 100), scale="linear",
                     description="window of the information vector (the MHE's N)")
    hidden: int = setting(10, ge=1, le=4096, kind="count", range=(2, 256), scale="log",
                          description="neurons in each of the two hidden layers")
    activation: Literal["tanh", "relu"] = setting("tanh", kind="choice",
                                                  description="hidden-layer activation")
    train_fraction: float = setting(
        0.6157, gt=0.05, lt=0.98, kind="scalar", range=(0.1, 0.95), scale="linear",
        description="fraction of the record (from its start) used for training; the rest "
                    "validates")
    max_epochs: int = setting(3000, ge=1, kind="count", range=(10, 10000), scale="log",
                              description="training epochs at most (per round)")
    patience: int = setting(200, ge=1, kind="count", range=(5, 1000), scale="log",
                            description="stop after this many epochs without a better "
                                        "validation loss")
    lr: float = setting(3e-3, gt=0, kind="scalar", range=(1e-5, 1e-1), scale="log",
                        description="Adam learning rate (ignored by lbfgs)")
    target: Literal["state", "increment"] = setting(
        "state", kind="choice",
        description="what the network predicts: the estimate itself or its increment from "
                    "the window prior")
    skip: bool = setting(False, kind="flag", description=(
        "add a linear input-to-output path beside the two hidden layers"))
    optimizer: Literal["adam", "lbfgs"] = setting(
        "adam", kind="choice",
        description="full-batch Adam (lr) or L-BFGS with a strong-Wolfe line search (lr "
                    "ignored; one epoch = up to 20 L-BFGS iterations, so use far fewer epochs "
                    "and a small patience)")
    closed_loop_rounds: int = setting(
        0, ge=0, le=20, kind="count", range=(0, 10), scale="linear",
        description="after the teacher-forced fit, rounds of closed-loop training: run the "
                    "network as the estimator (priors from its own estimates), add those "
                    "information vectors with the MHE targets to the data and train on (each "
                    "round up to max_epochs)")
    prior_noise: float = setting(
        0.0, ge=0.0, le=10.0, kind="scalar", range=(0.0, 3.0), scale="linear",
        description="augment the training data with one copy whose priors are perturbed by "
                    "Gaussian noise of this many (training) standard deviations per state, "
                    "targets unchanged: teaches the network how little the MHE trusts the "
                    "prior, which the closed loop needs")
    seed: int = setting(0, kind="count", description="seed of the weight initialisation")


def information_vectors(model: Model, U: np.ndarray, Z: np.ndarray, X_prior: np.ndarray,
                        N: int, x0: np.ndarray) -> np.ndarray:
    """Rows ``[x⁺_{k−N}, z_{k−N..k}, u_{k−N..k}]`` for every k, shape (T, nx + (N+1)(nz+nu)).

    ``X_prior[k]`` is the prior of the window starting at k − N, i.e. ``F(x̂_{k−N−1}, u)``;
    rows with k − N ≤ 0 use ``x0``. NaN measurements are replaced by the previous value."""
    T = U.shape[0]
    Zf = _ffill(np.asarray(Z, dtype=float))
    idx = np.clip(np.arange(T)[:, None] - N + np.arange(N + 1)[None, :], 0, None)
    zw = Zf[idx].reshape(T, -1)
    uw = np.asarray(U, dtype=float)[idx].reshape(T, -1)
    prior = np.where((np.arange(T) - N <= 0)[:, None], x0[None, :], X_prior)
    return np.hstack([prior, zw, uw])


def _ffill(Z: np.ndarray) -> np.ndarray:
    Z = Z.copy()
    for j in range(Z.shape[1]):
        col = Z[:, j]
        ok = np.isfinite(col)
        if not ok.any():
            col[:] = 0.0
            continue
        first = int(np.argmax(ok))
        col[:first] = col[first]
        idx = np.where(ok, np.arange(len(col)), 0)
        np.maximum.accumulate(idx, out=idx)
        Z[:, j] = col[idx]
    return Z


def priors_from_estimates(model: Model, X_hat: np.ndarray, U: np.ndarray, N: int) -> np.ndarray:
    """``X_prior[k] = F(x̂_{k−N−1}, u_{k−N−1})`` (rows with k − N − 1 < 0 are left as NaN)."""
    T = X_hat.shape[0]
    out = np.full_like(X_hat, np.nan)
    j = np.arange(T) - N - 1
    ok = j >= 0
    if ok.any():
        out[ok] = np.asarray(model.F.map(int(ok.sum()))(X_hat[j[ok]].T, U[j[ok]].T)).T
    return out


@dataclass
class Normalisation:
    x_mean: list[float]
    x_std: list[float]
    y_mean: list[float]
    y_std: list[float]

    @classmethod
    def fit(cls, Xin: np.ndarray, Y: np.ndarray) -> Normalisation:
        def std(a: np.ndarray) -> np.ndarray:
            s = a.std(axis=0)
            return np.where(s > 1e-12 * np.maximum(1.0, np.abs(a).max(axis=0)), s, 1.0)

        return cls(Xin.mean(axis=0).tolist(), std(Xin).tolist(), Y.mean(axis=0).tolist(),
                   std(Y).tolist())


@dataclass
class NNMHE:
    """A trained network with its normalisation and the settings that produced it."""

    model_name: str
    state_names: list[str]
    N: int
    hidden: int
    activation: str
    norm: Normalisation
    net: Any  # torch.nn.Sequential, or the skip network (``mlp`` + ``skip``)
    history: dict[str, Any] = field(default_factory=dict)
    target: str = "state"
    skip: bool = False

    def forward(self, Iv: np.ndarray) -> np.ndarray:
        """Batched inference on information vectors (rows): the state estimates."""
        import torch

        xm = np.asarray(self.norm.x_mean)
        xs = np.asarray(self.norm.x_std)
        with torch.no_grad():
            inp = torch.from_numpy(((Iv - xm) / xs).astype(np.float32))
            out = self.net(inp).numpy().astype(float)
        out = out * np.asarray(self.norm.y_std) + np.asarray(self.norm.y_mean)
        if self.target == "increment":
            out += Iv[:, :out.shape[1]]
        return out

    def save(self, folder: str | Path, extra: dict[str, Any] | None = None) -> Path:
        import torch

        path = Path(folder)
        path.mkdir(parents=True, exist_ok=True)
        torch.save(self.net.state_dict(), path / "model.pt")
        (path / "normalisation.json").write_text(json.dumps(self.norm.__dict__, indent=1))
        (path / "config.json").write_text(json.dumps({
            "format": 2, "model": self.model_name, "state_names": self.state_names,
            "N": self.N, "hidden": self.hidden, "activation": self.activation,
            "target": self.target, "skip": self.skip, "n_inputs": len(self.norm.x_mean),
            "history": self.history, **(extra or {})}, indent=1))
        return path

    @classmethod
    def load(cls, folder: str | Path) -> NNMHE:
        import torch

        path = Path(folder)
        for name in ("model.pt", "normalisation.json", "config.json"):
            if not (path / name).is_file():
                raise ValueError(f"model_dir: {path} has no {name}")
        cfg = json.loads((path / "config.json").read_text())
        norm = Normalisation(**json.loads((path / "normalisation.json").read_text()))
        # format 1 folders have neither key: a Sequential predicting the state
        target, skip = str(cfg.get("target", "state")), bool(cfg.get("skip", False))
        if target not in ("state", "increment"):
            raise ValueError(f"model_dir: config.json has an unknown target {target!r}")
        net = _network(int(cfg["n_inputs"]), int(cfg["hidden"]), len(cfg["state_names"]),
                       str(cfg["activation"]), skip)
        net.load_state_dict(torch.load(path / "model.pt", weights_only=True))
        net.eval()
        return cls(cfg["model"], list(cfg["state_names"]), int(cfg["N"]), int(cfg["hidden"]),
                   str(cfg["activation"]), norm, net, cfg.get("history", {}), target, skip)


def _network(n_in: int, hidden: int, n_out: int, activation: str, skip: bool = False) -> Any:
    import torch

    act = torch.nn.Tanh if activation == "tanh" else torch.nn.ReLU
    mlp = torch.nn.Sequential(torch.nn.Linear(n_in, hidden), act(),
                              torch.nn.Linear(hidden, hidden), act(),
                              torch.nn.Linear(hidden, n_out))
    if not skip:
        return mlp
    return _skip_network_class()(mlp, torch.nn.Linear(n_in, n_out, bias=False))


@lru_cache(maxsize=1)
def _skip_network_class() -> Any:
    """``mlp(z) + skip(z)``; defined on first use so that torch stays a lazy import."""
    import torch

    class SkipNetwork(torch.nn.Module):
        def __init__(self, mlp: Any, skip: Any) -> None:
            super().__init__()
            self.mlp = mlp
            self.skip = skip

        def forward(self, z: Any) -> Any:
            return self.mlp(z) + self.skip(z)

    return SkipNetwork


def train(model: Model, U: np.ndarray, Z: np.ndarray, X_mhe: np.ndarray, x0: np.ndarray,
          cfg: TrainConfig) -> tuple[NNMHE, dict[str, Any]]:
    """Train on the MHE estimates ``X_mhe`` of one record (teacher forcing: the priors come
    from the MHE). Returns the network and a report with train/validation R² and RMSE per
    state (against the MHE) and the epochs run."""
    import torch

    torch.manual_seed(cfg.seed)
    priors = priors_from_estimates(model, X_mhe, U, cfg.N)
    Iv = information_vectors(model, U, Z, priors, cfg.N, x0)
    T = Iv.shape[0]
    n_tr = int(round(cfg.train_fraction * T))
    if n_tr < 10 or T - n_tr < 10:
        raise ValueError("train_fraction: leaves fewer than 10 samples for training or "
                         "validation")
    Y = X_mhe - Iv[:, :model.nx] if cfg.target == "increment" else X_mhe
    norm = Normalisation.fit(Iv[:n_tr], Y[:n_tr])
    xm, xs = np.asarray(norm.x_mean), np.asarray(norm.x_std)
    ym, ys = np.asarray(norm.y_mean), np.asarray(norm.y_std)
    net = _network(Iv.shape[1], cfg.hidden, model.nx, cfg.activation, cfg.skip)
    nn = NNMHE(model.name, model.state_names(), cfg.N, cfg.hidden, cfg.activation, norm, net,
               target=cfg.target, skip=cfg.skip)
    t0 = time.perf_counter()
    parts = [(Iv, Y)]
    if cfg.prior_noise > 0:
        rng = np.random.default_rng(cfg.seed)
        Iv_n = Iv.copy()
        Iv_n[:, :model.nx] += rng.normal(size=(T, model.nx)) * cfg.prior_noise * \
            xs[:model.nx]
        parts.append((Iv_n, X_mhe - Iv_n[:, :model.nx] if cfg.target == "increment"
                      else X_mhe))
    epochs = []
    for rnd in range(cfg.closed_loop_rounds + 1):
        if rnd > 0:
            # information vectors the estimator itself sees, with the teacher's targets
            X_cl = infer(nn, model, U, Z, x0, clip=True)
            Iv_cl = information_vectors(model, U, Z, priors_from_estimates(model, X_cl, U,
                                                                           cfg.N), cfg.N, x0)
            parts.append((Iv_cl, X_mhe - Iv_cl[:, :model.nx] if cfg.target == "increment"
                          else X_mhe))
        Xa = np.vstack([(p[0] - xm) / xs for p in parts])
        Ya = np.vstack([(p[1] - ym) / ys for p in parts])
        tr = np.concatenate([np.arange(T) < n_tr for _ in parts])
        epochs.append(_fit(net, cfg, Xa[tr], Ya[tr], Xa[~tr], Ya[~tr]))
    net.eval()
    pred = nn.forward(Iv)
    report = {"epochs": sum(e[0] for e in epochs), "best_epoch": epochs[-1][1],
              "epochs_per_round": [e[0] for e in epochs], "train_s":
              time.perf_counter() - t0, "n_train": n_tr, "n_val": T - n_tr,
              "train": _scores(pred[:n_tr], X_mhe[:n_tr], model.state_names()),
              "val": _scores(pred[n_tr:], X_mhe[n_tr:], model.state_names())}
    nn.history = {k: report[k] for k in ("epochs", "best_epoch", "n_train", "n_val")}
    return nn, report


def _fit(net: Any, cfg: TrainConfig, X: np.ndarray, Y: np.ndarray, Xv: np.ndarray,
         Yv: np.ndarray) -> tuple[int, int]:
    """Full-batch training with early stopping on the validation rows; keeps the best
    weights. Returns (epochs run, best epoch)."""
    import torch

    from . import live

    Xt, Yt = (torch.from_numpy(a.astype(np.float32)) for a in (X, Y))
    Xv_t, Yv_t = (torch.from_numpy(a.astype(np.float32)) for a in (Xv, Yv))
    step = _optimizer_step(net, cfg, Xt, Yt)
    net.train()
    best: tuple[float, int, dict[str, Any] | None] = (np.inf, 0, None)
    epoch = 0
    for epoch in range(cfg.max_epochs):
        step()
        with torch.no_grad():
            val = float(torch.mean((net(Xv_t) - Yv_t) ** 2))
        live.progress(epoch + 1, cfg.max_epochs, f"epoch {epoch + 1}: validation loss {val:.4g}")
        if val < best[0]:
            best = (val, epoch, {k: v.clone() for k, v in net.state_dict().items()})
        elif epoch - best[1] > cfg.patience:
            break
    assert best[2] is not None
    net.load_state_dict(best[2])
    net.eval()
    return epoch + 1, best[1] + 1


def _optimizer_step(net: Any, cfg: TrainConfig, X: Any, Y: Any) -> Callable[[], None]:
    """One full-batch epoch of the chosen optimiser on the training part."""
    import torch

    def closure() -> Any:
        opt.zero_grad()
        loss = torch.mean((net(X) - Y) ** 2)
        loss.backward()
        return loss

    if cfg.optimizer == "lbfgs":
        opt = torch.optim.LBFGS(net.parameters(), lr=1.0, max_iter=20, history_size=50,
                                line_search_fn="strong_wolfe")
        return lambda: opt.step(closure)
    return _adam(net, cfg.lr, closure_loss=lambda: torch.mean((net(X) - Y) ** 2))


def _adam(net: Any, lr: float, closure_loss: Callable[[], Any], b1: float = 0.9,
          b2: float = 0.999, eps: float = 1e-8) -> Callable[[], None]:
    """Plain Adam (Kingma & Ba, bias-corrected), the same update as ``torch.optim.Adam``
    with its defaults; written out because the first ``torch.optim`` optimiser imports
    ``torch._dynamo``, 5-20 s on this machine, longer than most trainings here."""
    import torch

    params = [p for p in net.parameters() if p.requires_grad]
    m = [torch.zeros_like(p) for p in params]
    v = [torch.zeros_like(p) for p in params]
    t = [0]

    def step() -> None:
        for p in params:
            p.grad = None
        closure_loss().backward()
        t[0] += 1
        c1, c2 = 1 - b1 ** t[0], 1 - b2 ** t[0]
        with torch.no_grad():
            for p, mi, vi in zip(params, m, v, strict=True):
                g = p.grad
                mi.mul_(b1).add_(g, alpha=1 - b1)
                vi.mul_(b2).addcmul_(g, g, value=1 - b2)
                p.addcdiv_(mi, (vi / c2).sqrt_().add_(eps), value=-lr / c1)

    return step


def _scores(pred: np.ndarray, ref: np.ndarray, names: list[str]) -> dict[str, Any]:
    err = pred - ref
    ss_res = (err**2).sum(axis=0)
    ss_tot = ((ref - ref.mean(axis=0)) ** 2).sum(axis=0)
    r2 = np.where(ss_tot > 0, 1 - ss_res / np.where(ss_tot > 0, ss_tot, 1.0), np.nan)
    return {"rmse": dict(zip(names, np.sqrt((err**2).mean(axis=0)).tolist(), strict=True)),
            "r2": dict(zip(names, r2.tolist(), strict=True))}


def infer(nn: NNMHE, model: Model, U: np.ndarray, Z: np.ndarray, x0: np.ndarray,
          clip: bool = False) -> np.ndarray:
    """Closed-loop estimates over a record: blocks of N+1 samples, one forward pass each.
    ``clip`` clips every estimate to the model's state bounds before it feeds a later prior
    (keeps a stray estimate of a weakly observable parameter from derailing the loop).

    Only the prior depends on earlier estimates, so the measurement/input part of the first
    layer (and of the skip path) is one batched product over the whole record; per block
    the prior's part and the rest of the network run in numpy float32 (the same arithmetic
    as ``forward``, without torch's per-call overhead), after one compiled model step
    (``compiled.py``, through its buffer interface; CasADi's VM without a compiler)."""
    T, N, nx = U.shape[0], nn.N, model.nx
    X = np.empty((T, nx))
    Zf = _ffill(np.asarray(Z, dtype=float))
    idx_all = np.clip(np.arange(T)[:, None] - N + np.arange(N + 1)[None, :], 0, None)
    zu = np.hstack([Zf[idx_all].reshape(T, -1), np.asarray(U, dtype=float)[idx_all]
                    .reshape(T, -1)])
    net = _DenseNet.from_nnmhe(nn)
    xm, xs = np.asarray(nn.norm.x_mean), np.asarray(nn.norm.x_std)
    ym, ys = np.asarray(nn.norm.y_mean), np.asarray(nn.norm.y_std)
    zu_n = ((zu - xm[nx:]) / xs[nx:]).astype(np.float32)
    first = zu_n @ net.W[0][:, nx:].T + net.b[0]
    skip = zu_n @ net.S[:, nx:].T if net.S is not None else None
    block = N + 1
    fmap = _block_step(model, block)
    for b0 in range(0, T, block):
        b1 = min(T, b0 + block)
        ks = np.arange(b0, b0 + block)
        j = np.clip(ks - N - 1, 0, T - 1)
        prior = fmap(X[j].T if b0 > 0 else np.tile(x0[:, None], (1, block)), U[j].T)[0].T
        prior[(ks - N - 1) < 0] = x0
        n = b1 - b0
        p_n = ((prior[:n] - xm[:nx]) / xs[:nx]).astype(np.float32)
        out = net.rest(p_n @ net.W[0][:, :nx].T + first[b0:b1])
        if skip is not None and net.S is not None:
            out = out + (p_n @ net.S[:, :nx].T + skip[b0:b1])
        est = out.astype(float) * ys + ym
        if nn.target == "increment":
            est += prior[:n]
        X[b0:b1] = model.clip(est) if clip else est
    return X


@dataclass
class _DenseNet:
    """The network's weights as float32 arrays (two hidden layers, optional skip matrix)."""

    W: list[np.ndarray]
    b: list[np.ndarray]
    S: np.ndarray | None
    relu: bool

    @classmethod
    def from_nnmhe(cls, nn: NNMHE) -> _DenseNet:
        mlp = nn.net.mlp if nn.skip else nn.net
        lin = [mlp[i] for i in (0, 2, 4)]
        W = [m.weight.detach().cpu().numpy().astype(np.float32) for m in lin]
        b = [m.bias.detach().cpu().numpy().astype(np.float32) for m in lin]
        S = (nn.net.skip.weight.detach().cpu().numpy().astype(np.float32) if nn.skip
             else None)
        return cls(W, b, S, nn.activation == "relu")

    def rest(self, a1: np.ndarray) -> np.ndarray:
        """From the first layer's pre-activation to the (normalised) output."""
        def act(a: np.ndarray) -> np.ndarray:
            return np.maximum(a, 0) if self.relu else np.tanh(a)

        h = act(a1)
        h = act(h @ self.W[1].T + self.b[1])
        return h @ self.W[2].T + self.b[2]


def _block_step(model: Model, block: int) -> Any:
    """``F`` mapped over ``block`` columns, compiled once per model/params/Ts and cached,
    called through CasADi's buffer interface (numpy↔DM conversion costs ~6× the step)."""
    import casadi as ca

    from .compiled import BufferedCall, get_compiled, model_identity

    def build(name: str) -> Any:
        x = ca.MX.sym("x", model.nx, block)
        u = ca.MX.sym("u", model.nu, block)
        return ca.Function(name, [x, u], [model.F.map(block)(x, u)])

    key = {"kind": "nnmhe_prior_step", "model": model.name, "params": model.p.model_dump(),
           "Ts": model.Ts, "substeps": model.substeps, "block": block,
           **model_identity(model)}
    return BufferedCall(get_compiled(key, build).fn)


def run(model: Model, dataset: Any, config: Config, x0: np.ndarray | None = None) -> Trace:
    """NNMHE over a dataset with the network in ``config.model_dir``."""
    t_setup = time.perf_counter()
    nn = NNMHE.load(config.model_dir)
    if nn.model_name != model.name or nn.state_names != model.state_names():
        raise ValueError(f"model_dir: the network was trained for model {nn.model_name!r} "
                         f"with states {nn.state_names}, not {model.name!r}")
    x_init = initial_state(model, dataset, config, x0)
    b = bind(model, dataset)
    U, Z = b.U, b.Z
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    X = infer(nn, model, U, Z, x_init, clip=config.clip_to_bounds)
    total = time.perf_counter() - t0
    Z_hat = np.asarray(model.H.map(len(X))(X.T, U.T)).T
    status = np.zeros(len(X), dtype=np.int64)
    # NaN measurements are forward-filled in the information vector: flag them
    status[~np.all(np.isfinite(Z), axis=1)] |= int(Status.MISSING_MEASUREMENT)
    return Trace(estimator="nnmhe", state_names=model.state_names(), x_hat=X,
                 residuals=Z - Z_hat, status=status, time_per_sample_s=total / len(X),
                 setup_s=setup,
                 extra={"N": nn.N, "hidden": nn.hidden, "target": nn.target, "skip": nn.skip,
                        "model_dir": config.model_dir})
