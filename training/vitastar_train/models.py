"""Guidance encoders: the ViT of ViT-A* and the fully convolutional CNN of Neural A*.

Both map a (B, C, H, W) input (layout: ``features.py`` / ``core/src/features.rs``) to a
(B, 1, H, W) guidance map in [1e-6, 1). H and W must already be multiples of the model's
``size_multiple`` (the caller pads: ``features.build_input``), so the exported ONNX graphs have
no internal padding and accept any multiple (symbolic ``H``, ``W``).

ViTGuidance (ViT-A*):
  1. stem: Conv 4x4 stride 4 (C -> stem) + GELU: a 1/4-resolution feature map that sees every
     input pixel of its 4x4 block;
  2. patch embedding: Conv 4x4 stride 4 (stem -> dim): one token per 16x16 patch (S = 16);
  3. positional information: a depthwise 3x3 convolution over the token grid added to the tokens
     (a convolutional, relative positional encoding: no table, so there is no bound on the number
     of patches and nothing at run time was left untrained; absolute position carries no
     information for path planning, the geometric input channels give the direction and distance
     to the goal);
  4. `depth` pre-norm transformer blocks with multi-head self-attention inside non-overlapping
     windows of `window` x `window` tokens, the windows shifted by half a window on odd blocks
     (torch.roll), MLP with GELU;
  5. decoder: a transposed 4x4 stride-4 conv back to the 1/4 grid, added to the stem features,
     a 3x3 conv (`fuse`: full, depthwise or none), a transposed 4x4 stride-4 conv to one logit
     per pixel, plus a 1x1 conv of the raw input (pixel-level detail; of the input channels
     `pixel_channels`, all by default); the logits normalised per sample over the map (mean 0,
     variance 1, then a learned scale and shift); sigmoid.
  size_multiple = 16 * window (64 for the default window of 4 tokens). Attention is written out (q k^T, softmax, v):
  torch 1.13 has no scaled_dot_product_attention, and the export stays MatMul/Softmax (or, when
  the weights bound the logits, MatMul/Exp/Div: `WindowAttention.bounded_logits`). The 1x1 conv
  of the raw input is computed as a weighted channel sum (`channel_mix`, same weights): both forms
  are the same functions as the plain ones, chosen because tract runs them faster.

CNNGuidance (Neural A*'s encoder, fully convolutional): `len(channels)` blocks of
Conv3x3-BN-ReLU, then Conv3x3(-> 1)-BN and sigmoid. size_multiple = 1.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .features import SPECS

FEATURES = {"vit": "vitastar-v2", "cnn": "nastar-v1"}  # the default input layout of each kind

EPS = 1e-6


def guidance_from_logits(logits: torch.Tensor) -> torch.Tensor:
    """Sigmoid, kept away from 0 (the search needs a cost in (0, 1])."""
    return torch.clamp(torch.sigmoid(logits), min=EPS)


def channel_mix(x: torch.Tensor, conv: nn.Conv2d, channels: list[int] | None = None) -> torch.Tensor:
    """A 1x1 convolution to one channel (`conv`'s weights) of the input channels `channels` (all
    when None), written as a weighted sum of those channels: the same function, exported as
    slices and one fused multiply-add chain, which tract runs at full resolution 2x faster than
    its 1x1 Conv (which packs the whole input as a matrix first)."""
    if channels is None:
        channels = list(range(x.shape[1]))
    w = conv.weight.reshape(-1)
    z = x[:, channels[0] : channels[0] + 1] * w[0] + conv.bias[0]
    for i, c in enumerate(channels[1:], start=1):
        z = z + x[:, c : c + 1] * w[i]
    return z


class WindowAttention(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        assert dim % heads == 0
        self.heads = heads
        self.scale = 1.0 / math.sqrt(dim // heads)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)
        # False: torch.softmax (training, and any export whose logits are not bounded). True:
        # exp(logits) @ v / (exp(logits) @ 1), the same function without the max subtraction,
        # safe only when |logits| is bounded well inside f32's exp range (see `logit_bound`);
        # tract runs it 4x faster than its Softmax over 16-token rows. Set by the export.
        self.bounded_logits = False

    @torch.no_grad()
    def logit_bound(self, norm: nn.LayerNorm) -> float:
        """An upper bound on |logit| = |q . k| * scale for every input, when the attention's
        input comes out of `norm`. A LayerNorm output is gamma * u + beta with u of zero mean and
        |u| <= sqrt(dim), so per head q = A_q u + c_q with A_q = W_q diag(gamma) P (P the
        projection onto zero-mean vectors, P u = u) and c_q = W_q beta + b_q, likewise k; then
        |q . k| <= |A_q^T A_k|_2 dim + (|A_k^T c_q| + |A_q^T c_k|) sqrt(dim) + |c_q . c_k|
        (|.|_2 the spectral norm)."""
        d = self.qkv.in_features
        hd = d // self.heads
        w, b = self.qkv.weight.double(), self.qkv.bias.double()
        gamma, beta = norm.weight.double(), norm.bias.double()
        p = torch.eye(d, dtype=torch.float64) - torch.full((d, d), 1.0 / d, dtype=torch.float64)
        r = math.sqrt(d)
        worst = 0.0
        for h in range(self.heads):
            q, k = slice(h * hd, (h + 1) * hd), slice(d + h * hd, d + (h + 1) * hd)
            aq, ak = w[q] * gamma @ p, w[k] * gamma @ p
            cq, ck = w[q] @ beta + b[q], w[k] @ beta + b[k]
            bound = (float(torch.linalg.matrix_norm(aq.T @ ak, 2)) * d
                     + (float((ak.T @ cq).norm()) + float((aq.T @ ck).norm())) * r + abs(float(cq @ ck)))
            worst = max(worst, bound * self.scale)
        return worst

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # x: (N, T, dim) with N windows of T tokens.
        return self.attend(self.qkv(x))

    def attend(self, qkv: torch.Tensor) -> torch.Tensor:
        """The attention from the projected tokens `qkv` (N, T, 3·dim) of N windows, projected
        back: (N, T, dim)."""
        n, t, d3 = qkv.shape
        d = d3 // 3
        qkv = qkv.reshape(n, t, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        logits = torch.matmul(q, k.transpose(-2, -1)) * self.scale
        if self.bounded_logits:
            e = torch.exp(logits)
            y = torch.matmul(e, v) / torch.matmul(e, torch.ones(t, 1, dtype=e.dtype))
        else:
            y = torch.matmul(torch.softmax(logits, dim=-1), v)
        y = y.permute(0, 2, 1, 3).reshape(n, t, d)
        return self.proj(y)


class Block(nn.Module):
    def __init__(self, dim: int, heads: int, window: int, shift: bool, mlp_ratio: int):
        super().__init__()
        self.window = window
        self.shift = shift
        self.norm1 = nn.LayerNorm(dim)
        self.attn = WindowAttention(dim, heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, mlp_ratio * dim), nn.GELU(), nn.Linear(mlp_ratio * dim, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # x: (B, h, w, dim), h and w multiples of the window.
        b, h, w, d = x.shape
        s = self.window
        # The q/k/v projection acts on each token alone, so it runs before the shift and the
        # window partition (the same function; tract fuses its bias only in this layout).
        y = self.attn.qkv(self.norm1(x))
        if self.shift:
            y = torch.roll(y, shifts=(-(s // 2), -(s // 2)), dims=(1, 2))
        y = y.reshape(b, h // s, s, w // s, s, 3 * d).permute(0, 1, 3, 2, 4, 5).reshape(-1, s * s, 3 * d)
        y = self.attn.attend(y)
        y = y.reshape(b, h // s, w // s, s, s, d).permute(0, 1, 3, 2, 4, 5).reshape(b, h, w, d)
        if self.shift:
            y = torch.roll(y, shifts=(s // 2, s // 2), dims=(1, 2))
        x = x + y
        return x + self.mlp(self.norm2(x))


class ViTGuidance(nn.Module):
    kind = "vit"

    def __init__(
        self,
        in_channels: int | None = None,
        features: str | None = None,
        stem: int = 16,
        dim: int = 64,
        depth: int = 3,
        heads: int = 4,
        window: int = 4,
        mlp_ratio: int = 2,
        fuse: str = "conv",
        pixel_channels: list[int] | None = None,
    ):
        super().__init__()
        # The input layout: the default unless a checkpoint of the 7-channel vitastar-v1 says so.
        if features is None:
            features = "vitastar-v1" if in_channels == 7 else FEATURES["vit"]
        if features not in ("vitastar-v1", "vitastar-v2"):
            raise ValueError(f"the ViT takes vitastar-v1 or vitastar-v2 features, not {features!r}")
        if in_channels is None:
            in_channels = SPECS[features]
        if in_channels != SPECS[features]:
            raise ValueError(f"{features} has {SPECS[features]} channels, the config says in_channels={in_channels}")
        self.features = features
        if fuse not in ("conv", "depthwise", "none"):
            raise ValueError(f"fuse must be conv, depthwise or none, not {fuse!r}")
        if pixel_channels is not None:
            pixel_channels = [int(c) for c in pixel_channels]
            if not pixel_channels or any(not 0 <= c < in_channels for c in pixel_channels):
                raise ValueError(
                    f"pixel_channels must list input channels in 0..{in_channels - 1}, got {pixel_channels}"
                )
        self.config = dict(
            in_channels=in_channels, features=features, stem=stem, dim=dim, depth=depth, heads=heads, window=window,
            mlp_ratio=mlp_ratio,
        )
        # Options added after the first shipped models: recorded only when they differ from the
        # defaults, so that older checkpoints keep their configs.
        if fuse != "conv":
            self.config["fuse"] = fuse
        if pixel_channels is not None:
            self.config["pixel_channels"] = pixel_channels
        self.pixel_channels = list(range(in_channels)) if pixel_channels is None else pixel_channels
        self.patch = 16
        self.size_multiple = self.patch * window
        self.stem = nn.Conv2d(in_channels, stem, 4, stride=4)
        self.embed = nn.Conv2d(stem, dim, 4, stride=4)
        self.pos = nn.Conv2d(dim, dim, 3, padding=1, groups=dim)
        self.blocks = nn.ModuleList(
            Block(dim, heads, window, shift=(i % 2 == 1), mlp_ratio=mlp_ratio) for i in range(depth)
        )
        self.norm = nn.LayerNorm(dim)
        self.up1 = nn.ConvTranspose2d(dim, stem, 4, stride=4)
        # The decoder's 3x3 mixing at quarter resolution: a full convolution (`conv`), a
        # depthwise one (`depthwise`: each channel on its own) or none (`none`).
        if fuse == "conv":
            self.fuse = nn.Conv2d(stem, stem, 3, padding=1)
        elif fuse == "depthwise":
            self.fuse = nn.Conv2d(stem, stem, 3, padding=1, groups=stem)
        else:
            self.fuse = None
        self.up2 = nn.ConvTranspose2d(stem, 1, 4, stride=4)
        self.pixel = nn.Conv2d(len(self.pixel_channels), 1, 1)
        # Per-sample normalisation of the logits over the (padded) map, then a learned scale and
        # shift: keeps the sigmoid out of saturation during training (the role of the final
        # BatchNorm in Neural A*'s CNN) with no running statistics (the same at train and run time).
        self.out_scale = nn.Parameter(torch.ones(1))
        self.out_shift = nn.Parameter(torch.zeros(1))

    def attention_logit_bound(self) -> float:
        """The largest `WindowAttention.logit_bound` over the blocks."""
        return max(blk.attn.logit_bound(blk.norm1) for blk in self.blocks)

    def set_bounded_softmax(self, on: bool) -> None:
        for blk in self.blocks:
            blk.attn.bounded_logits = on

    @torch.no_grad()
    def fold_layer_norms(self) -> None:
        """Folds the affine part of each block's two LayerNorms into the linear layer after it:
        `lin(gamma * u + beta) = (W diag(gamma)) u + (W beta + b)`, the norms left with gamma 1 and
        beta 0. The same function (up to float rounding); the export does this on a copy, which
        saves tract a multiply and an add over every token per norm."""
        for blk in self.blocks:
            for norm, lin in ((blk.norm1, blk.attn.qkv), (blk.norm2, blk.mlp[0])):
                w, b = lin.weight.clone(), lin.bias.clone()
                lin.weight.copy_(w * norm.weight[None, :])
                lin.bias.copy_(b + w @ norm.bias)
                norm.weight.fill_(1.0)
                norm.bias.fill_(0.0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        s4 = F.gelu(self.stem(x))
        t = self.embed(s4)
        t = t + self.pos(t)
        t = t.permute(0, 2, 3, 1)
        for blk in self.blocks:
            t = blk(t)
        t = self.norm(t).permute(0, 3, 1, 2)
        y = F.gelu(self.up1(t) + s4)
        if self.fuse is not None:
            y = F.gelu(self.fuse(y))
        z = self.up2(y) + channel_mix(x, self.pixel, self.pixel_channels)
        mean = z.mean(dim=(2, 3), keepdim=True)
        var = ((z - mean) ** 2).mean(dim=(2, 3), keepdim=True)
        z = (z - mean) / torch.sqrt(var + 1e-5)
        return guidance_from_logits(z * self.out_scale + self.out_shift)


class CNNGuidance(nn.Module):
    kind = "cnn"

    def __init__(self, in_channels: int = 2, channels: tuple[int, ...] = (16, 32, 32, 32)):
        super().__init__()
        self.features = FEATURES["cnn"]
        self.config = dict(in_channels=in_channels, channels=list(channels))
        self.size_multiple = 1
        layers: list[nn.Module] = []
        c = in_channels
        for n in channels:
            layers += [nn.Conv2d(c, n, 3, padding=1), nn.BatchNorm2d(n), nn.ReLU()]
            c = n
        layers += [nn.Conv2d(c, 1, 3, padding=1), nn.BatchNorm2d(1)]
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return guidance_from_logits(self.net(x))




def build_model(kind: str, **config) -> nn.Module:
    """A model by kind ("vit" or "cnn") and its config (as stored in checkpoints)."""
    if kind == "vit":
        return ViTGuidance(**config)
    if kind == "cnn":
        if "channels" in config:
            config["channels"] = tuple(config["channels"])
        return CNNGuidance(**config)
    raise ValueError(f"unknown model kind {kind!r} (use vit or cnn)")


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
