"""PointNet++ (MSG) objectness regressors whose sampling indices are inputs.

Farthest-point sampling and ball query depend only on coordinates, so the
Rust core computes them (``ptseg_rs.sampling_indices``) and the network takes
them as int64 inputs: the graph is gathers, linear layers and max-pooling
only, and it exports to plain ONNX.

Inputs, in order: ``points`` ``(B, P, 3)`` (preprocessed by
``ptseg_rs.preprocess``), then per set-abstraction level ``l`` (from 1)
``fps{l}`` ``(B, S_l)`` and ``group{l}_{k}`` ``(B, S_l, K_k)``, indices into
the level's input points (level 1: the ``P`` points; level ``l + 1``: the
``S_l`` centres of level ``l``). Output: ``(B,)`` scores in ``[0, 1]``.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, replace
from itertools import pairwise

import torch
from torch import nn

__all__ = ["PRESETS", "Preset", "SetAbstraction", "PointNet2", "build_model", "fuse_batchnorm"]


@dataclass(frozen=True)
class SetAbstraction:
    """One multi-scale-grouping level: ``centres`` FPS centres, and per scale a
    ball of ``radii[k]`` metres holding ``samples[k]`` points, fed through the
    MLP ``mlps[k]``; the scales' max-pooled features are concatenated."""

    centres: int
    radii: tuple[float, ...]
    samples: tuple[int, ...]
    mlps: tuple[tuple[int, ...], ...]


@dataclass(frozen=True)
class Preset:
    """A network: points per segment, SA levels, the group-all MLP, FC head."""

    name: str
    num_points: int
    levels: tuple[SetAbstraction, ...]
    global_mlp: tuple[int, ...]
    fc: tuple[int, ...]
    dropout: float = 0.4
    description: str = field(default="", compare=False)

    def sampling(self) -> list[tuple[int, list[float], list[int]]]:
        """The ``levels`` argument of ``ptseg_rs.sampling_indices``."""
        return [(lv.centres, [float(r) for r in lv.radii], [int(s) for s in lv.samples]) for lv in self.levels]

    def input_names(self) -> list[str]:
        names = ["points"]
        for li, lv in enumerate(self.levels, 1):
            names.append(f"fps{li}")
            names += [f"group{li}_{k}" for k in range(len(lv.samples))]
        return names

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> Preset:
        levels = tuple(
            SetAbstraction(
                int(lv["centres"]),
                tuple(float(r) for r in lv["radii"]),
                tuple(int(s) for s in lv["samples"]),
                tuple(tuple(int(c) for c in m) for m in lv["mlps"]),
            )
            for lv in d["levels"]
        )
        return Preset(
            d["name"],
            int(d["num_points"]),
            levels,
            tuple(int(c) for c in d["global_mlp"]),
            tuple(int(c) for c in d["fc"]),
            float(d.get("dropout", 0.4)),
            d.get("description", ""),
        )


# `fast` on half the points: inference time follows the grouped tensors'
# size (points x centres x samples) more than the multiply count. The sweep
# presets below are variations of it.
_COMPACT = Preset(
    "compact",
    64,
    (
        SetAbstraction(16, (0.3, 0.8), (8, 16), ((16, 32), (32, 64))),
        SetAbstraction(8, (1.0, 2.5), (8, 16), ((48, 64), (48, 64))),
    ),
    (128, 256),
    (128, 64),
    0.4,
    "PointNet++ MSG, reduced for CPU inference on whole sweeps",
)

PRESETS: dict[str, Preset] = {
    # The paper's network, exactly as DESIGN.md lists it (~8 GFLOP a segment).
    "faithful": Preset(
        "faithful",
        1024,
        (
            SetAbstraction(512, (0.1, 0.2, 0.4), (16, 32, 128), ((32, 32, 64), (64, 64, 128), (64, 96, 128))),
            SetAbstraction(128, (0.2, 0.4, 0.8), (32, 64, 128), ((64, 64, 128), (128, 128, 256), (128, 128, 256))),
        ),
        (256, 512, 1024),
        (512, 256),
        0.4,
        "PointNet++ MSG as in Hu et al. (RA-L 2020)",
    ),
    # The embedded default: same structure, fewer points, centres and channels,
    # radii scaled up to the coarser sampling (~1000x fewer FLOPs).
    "fast": Preset(
        "fast",
        128,
        (
            SetAbstraction(32, (0.3, 0.8), (8, 16), ((16, 32), (32, 64))),
            SetAbstraction(8, (1.0, 2.5), (8, 16), ((64, 96), (64, 96))),
        ),
        (128, 256),
        (128, 64),
        0.4,
        "PointNet++ MSG, reduced for CPU inference",
    ),
    "compact": _COMPACT,
    # `compact` on half its points again, same centres and samples: no
    # faster than `compact` (the grouped tensors set the cost, not P); a
    # candidate of the sweep model's selection (MODEL_CARD.md).
    "lean": replace(
        _COMPACT,
        name="lean",
        num_points=32,
        description="PointNet++ MSG, compact on 32 points, for whole sweeps at sensor rate",
    ),
    # `compact` with half the samples per ball: the grouped tensors, hence
    # the time, about halve (the centres, not the points, set the cost).
    "brisk": replace(
        _COMPACT,
        name="brisk",
        levels=tuple(replace(lv, samples=tuple(k // 2 for k in lv.samples)) for lv in _COMPACT.levels),
        description="PointNet++ MSG, compact with half the samples per ball, for whole sweeps at sensor rate",
    ),
    # For tests: tiny and quick.
    "tiny": Preset(
        "tiny",
        32,
        (
            SetAbstraction(8, (0.5, 1.0), (4, 8), ((8,), (8,))),
            SetAbstraction(4, (1.5,), (4,), ((16,),)),
        ),
        (16,),
        (8,),
        0.0,
        "test-sized",
    ),
}


def gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x[b, idx[b, ...]]`` for ``x`` ``(B, N, C)``: shape ``idx.shape + (C,)``.

    One flat Gather (batch offsets added to the indices), which onnxruntime
    runs much faster than a GatherElements over an expanded index.
    """
    b, n, c = x.shape
    offsets = (torch.arange(b, device=x.device, dtype=idx.dtype) * n).view(b, *([1] * (idx.dim() - 1)))
    return x.reshape(b * n, c)[idx + offsets]


class Mlp(nn.Module):
    """Shared per-point MLP on the last axis: Linear, BatchNorm, ReLU."""

    def __init__(self, channels: tuple[int, ...], batchnorm: bool = True) -> None:
        super().__init__()
        self.linears = nn.ModuleList(nn.Linear(a, b, bias=not batchnorm) for a, b in pairwise(channels))
        self.norms = nn.ModuleList((nn.BatchNorm1d(b) if batchnorm else nn.Identity()) for b in channels[1:])

    def forward(self, x: torch.Tensor, start: int = 0) -> torch.Tensor:
        """The layers from ``start`` on (`SALevel`'s first-layer-first form
        runs layer 0 itself)."""
        # On rows of a 2-D view: exported so, each layer is one Gemm that
        # onnxruntime fuses with its ReLU; on the grouped 4-D tensors the
        # bias Add and the ReLU were separate passes costing as much as the
        # MatMul itself.
        shape = x.shape
        x = x.reshape(-1, shape[-1])
        for lin, bn in list(zip(self.linears, self.norms, strict=True))[start:]:
            x = lin(x)
            if isinstance(bn, nn.BatchNorm1d):
                x = batchnorm_last(bn, x)
            x = torch.relu(x)
        return x.reshape(*shape[:-1], x.shape[-1])


def batchnorm_last(bn: nn.BatchNorm1d, x: torch.Tensor) -> torch.Tensor:
    """``bn`` over the last axis of ``x`` (any leading shape), same statistics
    and running-average updates as ``nn.BatchNorm1d``; written out because
    torch's CPU kernel is slow on (many rows, few channels)."""
    if bn.training:
        flat = x.reshape(-1, x.shape[-1])
        var, mean = torch.var_mean(flat, dim=0, unbiased=False)
        with torch.no_grad():
            n = flat.shape[0]
            m = bn.momentum if bn.momentum is not None else 0.1
            bn.running_mean.mul_(1 - m).add_(mean.detach(), alpha=m)
            bn.running_var.mul_(1 - m).add_(var.detach() * (n / max(1, n - 1)), alpha=m)
            bn.num_batches_tracked += 1
    else:
        mean, var = bn.running_mean, bn.running_var
    scale = bn.weight * torch.rsqrt(var + bn.eps)
    return x * scale + (bn.bias - mean * scale)


class SALevel(nn.Module):
    def __init__(self, cfg: SetAbstraction, in_channels: int) -> None:
        super().__init__()
        self.mlps = nn.ModuleList(Mlp((in_channels + 3, *m)) for m in cfg.mlps)
        self.out_channels = sum(m[-1] for m in cfg.mlps)
        # Set by `fuse_batchnorm` (folded first layers only): see `_first_layer_first`.
        self.first_layer_first = False

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor | None, fps: torch.Tensor, groups: list[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        centres = gather(xyz, fps)  # (B, S, 3)
        outs = []
        for mlp, idx in zip(self.mlps, groups, strict=True):
            if self.first_layer_first and feats is not None:
                outs.append(mlp(_first_layer_first(mlp.linears[0], xyz, feats, centres, idx), start=1).amax(dim=2))
                continue
            local = gather(xyz, idx) - centres.unsqueeze(2)  # (B, S, K, 3)
            if feats is not None:
                local = torch.cat([local, gather(feats, idx)], dim=-1)
            outs.append(mlp(local).amax(dim=2))
        return centres, torch.cat(outs, dim=-1)


def _first_layer_first(
    lin: nn.Linear, xyz: torch.Tensor, feats: torch.Tensor, centres: torch.Tensor, idx: torch.Tensor
) -> torch.Tensor:
    """The first layer of a grouped MLP, ``relu(W [x_j - c; f_j] + b)``, as
    ``relu(u_j - v_c)`` with ``u = W_x x + W_f f`` per point and ``v = W_x c
    - b`` per centre: the same values (up to rounding), but the linear map
    runs once per point instead of once per grouped sample, and the gather
    moves the layer's outputs instead of its wider inputs."""
    wx, wf = lin.weight[:, :3], lin.weight[:, 3:]
    u = xyz @ wx.T + feats @ wf.T  # (B, N, C)
    v = centres @ wx.T - lin.bias  # (B, S, C)
    return torch.relu(gather(u, idx) - v.unsqueeze(2))


class PointNet2(nn.Module):
    """PointNet++ MSG regressor: SA levels, group-all SA, FC head, sigmoid."""

    def __init__(self, preset: Preset) -> None:
        super().__init__()
        self.preset = preset
        levels, c = [], 0
        for cfg in preset.levels:
            level = SALevel(cfg, c)
            levels.append(level)
            c = level.out_channels
        self.levels = nn.ModuleList(levels)
        self.global_mlp = Mlp((c + 3, *preset.global_mlp))
        head: list[nn.Module] = []
        c = preset.global_mlp[-1]
        for width in preset.fc:
            head += [nn.Linear(c, width, bias=False), nn.BatchNorm1d(width), nn.ReLU()]
            if preset.dropout > 0:
                head.append(nn.Dropout(preset.dropout))
            c = width
        head.append(nn.Linear(c, 1))
        self.head = nn.Sequential(*head)

    def forward(self, points: torch.Tensor, *indices: torch.Tensor) -> torch.Tensor:
        xyz, feats = points, None
        at = 0
        for cfg, level in zip(self.preset.levels, self.levels, strict=True):
            fps = indices[at]
            groups = list(indices[at + 1 : at + 1 + len(cfg.samples)])
            at += 1 + len(cfg.samples)
            xyz, feats = level(xyz, feats, fps, groups)
        g = self.global_mlp(torch.cat([xyz, feats], dim=-1)).amax(dim=1)
        return torch.sigmoid(self.head(g)).reshape(-1)


def build_model(preset: str | Preset) -> PointNet2:
    return PointNet2(PRESETS[preset] if isinstance(preset, str) else preset)


def _fold(linear: nn.Linear, bn: nn.BatchNorm1d) -> nn.Linear:
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    fused = nn.Linear(linear.in_features, linear.out_features, bias=True)
    bias = linear.bias if linear.bias is not None else torch.zeros_like(bn.running_mean)
    with torch.no_grad():
        fused.weight.copy_(linear.weight * scale[:, None])
        fused.bias.copy_((bias - bn.running_mean) * scale + bn.bias)
    return fused


def fuse_batchnorm(model: PointNet2) -> PointNet2:
    """An eval-mode copy with every BatchNorm folded into the Linear before it
    and the set-abstraction levels past the first in their first-layer-first
    form (same outputs up to rounding; the exported graph has no
    BatchNormalization nodes and about a third fewer multiplies)."""
    m = copy.deepcopy(model).eval()
    for mod in m.modules():
        if isinstance(mod, Mlp):
            for i, bn in enumerate(mod.norms):
                if isinstance(bn, nn.BatchNorm1d):
                    mod.linears[i] = _fold(mod.linears[i], bn)
                    mod.norms[i] = nn.Identity()
    for level in m.levels:
        # Folded, every first layer has its bias and no norm after it.
        level.first_layer_first = True
    layers = list(m.head)
    out: list[nn.Module] = []
    i = 0
    while i < len(layers):
        if isinstance(layers[i], nn.Linear) and i + 1 < len(layers) and isinstance(layers[i + 1], nn.BatchNorm1d):
            out.append(_fold(layers[i], layers[i + 1]))
            i += 2
        elif isinstance(layers[i], nn.Dropout):
            i += 1
        else:
            out.append(layers[i])
            i += 1
    m.head = nn.Sequential(*out)
    return m


def count_macs(preset: Preset) -> int:
    """Multiply-accumulates of one segment's forward pass (linear layers)."""
    total, c = 0, 0
    for lv in preset.levels:
        out = 0
        for k, m in zip(lv.samples, lv.mlps, strict=True):
            chans = (c + 3, *m)
            total += lv.centres * k * sum(a * b for a, b in pairwise(chans))
            out += m[-1]
        c = out
    chans = (c + 3, *preset.global_mlp)
    total += preset.levels[-1].centres * sum(a * b for a, b in pairwise(chans))
    chans = (preset.global_mlp[-1], *preset.fc, 1)
    total += sum(a * b for a, b in pairwise(chans))
    return total
