"""Training loop: MSE on the sigmoid output (optionally with a loss on the
order of each node and its parent), Adam, cosine learning rate, seeded, a
checkpoint per epoch, the best validation epoch kept."""

from __future__ import annotations

import json
import math
import os
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .dataset import CLASSES, CachedFrame, batch_classes, batch_parents, make_batch_inputs
from .model import PointNet2, Preset, build_model

__all__ = [
    "TrainConfig",
    "train",
    "load_checkpoint",
    "predict",
    "per_class_mse",
    "rank_pairs",
    "rank_loss",
    "order_error",
    "VAL_GROUPS",
]

# The groups per-class validation errors are reported for: a node counts
# for the class of the object holding most of its points.
VAL_GROUPS = ("Car", "Pedestrian", "Cyclist")


def _sample_weights(frames: Sequence[CachedFrame], class_weights: dict[str, float] | None) -> np.ndarray | None:
    """Per training sample (`make_batch_inputs`' order) its class's loss
    weight, 1 for the classes not named and for background; None without
    weights. Unknown class names and weights that are not positive raise
    ValueError."""
    if not class_weights:
        return None
    bad = sorted(set(class_weights) - set(CLASSES))
    if bad:
        raise ValueError(f"class_weights: unknown classes {bad}; expected some of {list(CLASSES)}")
    if any(not (w > 0 and np.isfinite(w)) for w in class_weights.values()):
        raise ValueError(f"class_weights: expected positive finite weights, got {class_weights}")
    classes = batch_classes(frames)
    out = np.ones(len(classes), np.float32)
    for name, w in class_weights.items():
        out[classes == CLASSES.index(name)] = w
    return out


def per_class_mse(pred: np.ndarray, target: np.ndarray, classes: np.ndarray) -> dict[str, float | None]:
    """Validation MSE per group of `VAL_GROUPS` and "other" (every other
    class and background); None where a group has no node."""
    out: dict[str, float | None] = {}
    rest = np.ones(len(classes), bool)
    for name in VAL_GROUPS:
        sel = classes == CLASSES.index(name)
        rest &= ~sel
        out[name] = float(np.mean((pred[sel] - target[sel]) ** 2)) if sel.any() else None
    out["other"] = float(np.mean((pred[rest] - target[rest]) ** 2)) if rest.any() else None
    return out


def rank_pairs(
    nodes: np.ndarray, parents: np.ndarray, targets: np.ndarray, gap: float
) -> tuple[np.ndarray, np.ndarray]:
    """The (child, parent) sample pairs among ``nodes`` whose targets differ
    by at least ``gap``: the pairs whose order the search depends on (a
    merged group against one of its members, an object against a
    fragment)."""
    nodes = np.asarray(nodes, np.int64)
    p = parents[nodes]
    ok = p >= 0
    ok[ok] = np.abs(targets[nodes[ok]] - targets[p[ok]]) >= gap
    return nodes[ok], p[ok]


def rank_loss(
    pred_child: torch.Tensor, pred_parent: torch.Tensor, t_child: torch.Tensor, t_parent: torch.Tensor
) -> torch.Tensor:
    """Hinge on the order of a child and its parent: zero once their scores
    are in the targets' order by at least half the targets' gap, linear
    beyond. The per-node MSE leaves that order to chance when both errors
    are small next to the gap's noise; the search decides on it alone."""
    d = t_child - t_parent
    return torch.relu(0.5 * d.abs() - torch.sign(d) * (pred_child - pred_parent)).mean()


def order_error(pred: np.ndarray, targets: np.ndarray, parents: np.ndarray, gap: float) -> float | None:
    """The share of (child, parent) pairs with targets at least ``gap``
    apart whose scores are in the other order (ties count as wrong); None
    without such pairs."""
    c, p = rank_pairs(np.arange(len(targets)), parents, targets, gap)
    if not len(c):
        return None
    return float(np.mean(np.sign(pred[c] - pred[p]) != np.sign(targets[c] - targets[p])))


@dataclass
class TrainConfig:
    preset: str = "fast"
    epochs: int = 20
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_epochs: float = 0.5
    seed: int = 0
    max_steps: int | None = None
    device: str | None = None
    threads: int | None = None
    # Augmentation: keep a random fraction in [lo, hi] of each segment's
    # points, Gaussian jitter (m) on the preprocessed points. None / 0: off.
    thin: tuple[float, float] | None = None
    jitter: float = 0.0
    # Loss weight per node class (`CLASSES` names; a node's class is its
    # majority object's): the MSE becomes the weighted mean over a batch.
    # None: the plain MSE.
    class_weights: dict[str, float] | None = None
    # Weight of `rank_loss` beside the MSE, and the least target gap of a
    # (child, parent) pair it takes. With a weight, each step takes half a
    # batch of random nodes and adds their parents. 0: the plain MSE.
    rank_weight: float = 0.0
    rank_gap: float = 0.1
    progress: bool = True
    extra: dict = field(default_factory=dict)


def _seed_all(seed: int) -> None:
    random.seed(seed)
    torch.manual_seed(seed)


def _device(name: str | None) -> torch.device:
    if name:
        return torch.device(name)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def _tensors(x: np.ndarray, idx: dict[str, np.ndarray], names: Sequence[str], sel: np.ndarray, dev: torch.device):
    out = [torch.from_numpy(x[sel]).to(dev)]
    out += [torch.from_numpy(idx[n][sel]).to(dev) for n in names[1:]]
    return out


@torch.no_grad()
def predict(
    model: PointNet2, x: np.ndarray, idx: dict[str, np.ndarray], batch_size: int = 256, device: str | None = None
) -> np.ndarray:
    """Scores of preprocessed inputs (eval mode)."""
    dev = _device(device)
    model = model.to(dev).eval()
    names = model.preset.input_names()
    outs = []
    for s in range(0, len(x), batch_size):
        sel = np.arange(s, min(s + batch_size, len(x)))
        outs.append(model(*_tensors(x, idx, names, sel, dev)).cpu().numpy())
    return np.concatenate(outs) if outs else np.zeros(0, np.float32)


def _lr_at(step: int, total: int, warmup: int, base: float) -> float:
    if step < warmup:
        return base * (step + 1) / warmup
    t = (step - warmup) / max(1, total - warmup)
    return base * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))


def train(
    train_frames: Sequence[CachedFrame],
    val_frames: Sequence[CachedFrame],
    out: str | os.PathLike[str],
    config: TrainConfig,
    preset: Preset | None = None,
) -> dict:
    """Trains and writes ``out/last.pt`` (each epoch), ``out/best.pt`` (lowest
    validation loss) and ``out/history.json``. Returns the history."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _seed_all(config.seed)
    if config.threads:
        torch.set_num_threads(config.threads)
    # Tiny gradients late in training turn denormal, which is very slow on CPUs.
    torch.set_flush_denormal(True)
    dev = _device(config.device)
    model = build_model(preset or config.preset).to(dev)
    p = model.preset
    names = p.input_names()
    sampling = p.sampling()
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    # Validation inputs are drawn once with a fixed seed, so epochs compare.
    vx, vidx, vt = make_batch_inputs(val_frames, p.num_points, sampling, seed=config.seed + 999_983)
    vclasses = batch_classes(val_frames)
    n_train = sum(len(f) for f in train_frames)
    steps_per_epoch = max(1, n_train // config.batch_size)
    total = steps_per_epoch * config.epochs
    if config.max_steps is not None:
        total = min(total, config.max_steps)
    warmup = max(1, int(config.warmup_epochs * steps_per_epoch))
    history: dict = {"config": config.__dict__, "preset": p.to_dict(), "epochs": []}
    weights = _sample_weights(train_frames, config.class_weights)
    if not (config.rank_weight >= 0 and np.isfinite(config.rank_weight)):
        raise ValueError(f"rank_weight: expected a finite weight >= 0, got {config.rank_weight}")
    if not (0 <= config.rank_gap <= 1):
        raise ValueError(f"rank_gap: expected a target gap in [0, 1], got {config.rank_gap}")
    ranked = config.rank_weight > 0
    parents = batch_parents(train_frames) if ranked else None
    vparents = batch_parents(val_frames)
    # With the order loss a step's half batch of nodes is joined by their parents.
    kids = config.batch_size // 2 if ranked else config.batch_size
    best = math.inf
    step = 0
    rng = np.random.default_rng(config.seed)
    for epoch in range(config.epochs):
        if step >= total:
            break
        t0 = time.perf_counter()
        # A fresh resampling of every segment each epoch (seeded by epoch).
        x, idx, t = make_batch_inputs(
            train_frames,
            p.num_points,
            sampling,
            seed=config.seed * 1000 + epoch,
            thin=tuple(config.thin) if config.thin else None,
            jitter=config.jitter,
        )
        perm = rng.permutation(len(t))
        model.train()
        losses, rank_losses = [], []
        bar = tqdm(range(steps_per_epoch), desc=f"epoch {epoch + 1}/{config.epochs}", disable=not config.progress)
        for b in bar:
            if step >= total:
                break
            sel = perm[b * kids : (b + 1) * kids]
            if ranked:
                child, parent = rank_pairs(sel, parents, t, config.rank_gap)
                sel = np.unique(np.concatenate([sel, parent]))
            if len(sel) < 2:
                continue
            for g in opt.param_groups:
                g["lr"] = _lr_at(step, total, warmup, config.lr)
            inputs = _tensors(x, idx, names, sel, dev)
            target = torch.from_numpy(t[sel]).to(dev)
            pred = model(*inputs)
            if weights is None:
                mse = torch.nn.functional.mse_loss(pred, target)
            else:
                w = torch.from_numpy(weights[sel]).to(dev)
                mse = (w * (pred - target) ** 2).sum() / w.sum()
            loss = mse
            if ranked and len(child):
                ci = torch.from_numpy(np.searchsorted(sel, child)).to(dev)
                pi = torch.from_numpy(np.searchsorted(sel, parent)).to(dev)
                rl = rank_loss(pred[ci], pred[pi], target[ci], target[pi])
                loss = loss + config.rank_weight * rl
                rank_losses.append(rl.item())
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            losses.append(mse.item())
            step += 1
            if b % 20 == 0:
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", lr=f"{opt.param_groups[0]['lr']:.2e}")
        bar.close()
        train_loss = float(np.mean(losses)) if losses else float("nan")
        val_loss = float("nan")
        val_classes: dict[str, float | None] = {}
        val_order = None
        if len(vt):
            pred = predict(model, vx, vidx, device=str(dev))
            val_loss = float(np.mean((pred - vt) ** 2))
            val_classes = per_class_mse(pred, vt, vclasses)
            val_order = order_error(pred, vt, vparents, config.rank_gap)
        rec = {
            "epoch": epoch + 1,
            "steps": step,
            "train_loss": train_loss,
            "train_rank_loss": float(np.mean(rank_losses)) if rank_losses else None,
            "val_loss": val_loss,
            "val_per_class": val_classes,
            "val_order_error": val_order,
            "seconds": time.perf_counter() - t0,
        }
        history["epochs"].append(rec)
        if config.progress:
            per = ", ".join(f"{k} {v:.4f}" for k, v in val_classes.items() if v is not None)
            print(
                f"epoch {epoch + 1}: train mse {train_loss:.4f}, val mse {val_loss:.4f}"
                + (f" ({per})" if per else "")
                + (f", val order error {val_order:.3f}" if val_order is not None else "")
                + f", {rec['seconds']:.0f} s",
                flush=True,
            )
        ckpt = {"preset": p.to_dict(), "state_dict": model.state_dict(), "optimizer": opt.state_dict(), **rec}
        torch.save(ckpt, out / "last.pt")
        if not (val_loss >= best):  # NaN (no validation set) keeps the last
            best = val_loss
            torch.save(ckpt, out / "best.pt")
        (out / "history.json").write_text(json.dumps(history, indent=1))
    return history


def load_checkpoint(path: str | os.PathLike[str], device: str = "cpu") -> PointNet2:
    """The model of a checkpoint `train` wrote. Loaded with
    ``weights_only=True``: a checkpoint is plain tensors, dicts, lists and
    numbers, and one that needs anything else to unpickle (a received file
    that would run code) is refused with `pickle.UnpicklingError`."""
    ckpt = torch.load(path, map_location=device, weights_only=True)
    model = build_model(Preset.from_dict(ckpt["preset"]))
    model.load_state_dict(ckpt["state_dict"])
    return model.eval()
