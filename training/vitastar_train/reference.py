"""Plain-autograd Neural A* (tensorised, batched) with the project's search definition.

This is the reference the fast search is tested and timed against. It follows Neural A*'s
differentiable loop (anchors.md §1.3) -- every step takes a softmax of ``-f/tau`` over the whole
open set, selects with a straight-through one-hot, and accumulates the closed ("history") map --
but with the keys, moves and tie-breaking of ``vitastar_core::search`` (``Mode::Guided``):

- 8 moves, a straight step costs ``C(u)``, a diagonal one ``sqrt(2)*C(u)``, no corner cutting;
- ``h = (1 - alpha) * (h0 + C)`` with ``h0 = (max - min) + sqrt(2) * min`` of |d col|, |d row|;
  ``f = alpha * g + h``;
- select the smallest f, then the smallest h, then the lowest flat index;
- a neighbour is opened when never seen, updated when open with a strictly smaller g; closed
  nodes are never re-opened; stop when the goal is selected, the open set is empty, or after
  ``max_expansions`` selections.

Gradients flow only through the softmax (g, the open set and parents are detached), as in Neural A*.
Cost: O(T * H * W) per sample and an autograd graph of T steps.
"""

from __future__ import annotations

import math

import torch

SQRT2 = math.sqrt(2.0)
# (dcol, drow): 0..4 straight, 4..8 diagonal (same order as the Rust search; the order does not
# change the result, the keys decide).
DIRS = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]


def _moves(free: torch.Tensor) -> torch.Tensor:
    """(B, 8, H, W) bool: move k allowed from a cell (both cells free, no corner cutting)."""
    b, h, w = free.shape
    p = torch.zeros((b, h + 2, w + 2), dtype=torch.bool)
    p[:, 1:-1, 1:-1] = free

    def shifted(dc, dr):
        return p[:, 1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]

    out = []
    for k, (dc, dr) in enumerate(DIRS):
        m = free & shifted(dc, dr)
        if k >= 4:
            m = m & shifted(dc, 0) & shifted(0, dr)
        out.append(m)
    return torch.stack(out, 1)


def neural_astar(
    cost: torch.Tensor,
    free: torch.Tensor,
    starts: torch.Tensor,
    goals: torch.Tensor,
    alpha: float = 0.5,
    tau: float | None = None,
    max_expansions: int | None = None,
):
    """Returns (closed (B,H,W) differentiable, expansions (B,), found (B,)).

    cost: (B,H,W) float (use float64 for tests); free: (B,H,W) bool; starts/goals: (B,2) (row, col)."""
    b, h, w = cost.shape
    n = h * w
    dtype = cost.dtype
    if tau is None:
        tau = math.sqrt(w)
    free = free.bool()
    moves = _moves(free).reshape(b, 8, n)
    starts = starts.long()
    goals = goals.long()
    rows = torch.arange(h).view(1, h, 1)
    cols = torch.arange(w).view(1, 1, w)
    dx = (cols - goals[:, 1].view(b, 1, 1)).abs()
    dy = (rows - goals[:, 0].view(b, 1, 1)).abs()
    lo = torch.minimum(dx, dy).to(dtype)
    hi = torch.maximum(dx, dy).to(dtype)
    h0 = ((hi - lo) + lo * SQRT2).reshape(b, n)
    c = cost.reshape(b, n)
    cd = c.detach()
    hkey = (1.0 - alpha) * (h0 + c)  # differentiable through C
    hkey_d = hkey.detach()
    bi = torch.arange(b)
    sidx = starts[:, 0] * w + starts[:, 1]
    gidx = goals[:, 0] * w + goals[:, 1]
    open_ = torch.zeros((b, n), dtype=torch.bool)
    closed_mask = torch.zeros((b, n), dtype=torch.bool)
    open_[bi, sidx] = True
    g = torch.zeros((b, n), dtype=dtype)
    closed = torch.zeros((b, n), dtype=dtype)
    done = torch.zeros(b, dtype=torch.bool)
    found = torch.zeros(b, dtype=torch.bool)
    exps = torch.zeros(b, dtype=torch.long)
    limit = n if max_expansions is None else max_expansions
    rank = (n - torch.arange(n)).view(1, n).to(dtype)  # larger for lower indices
    inf = torch.tensor(float("inf"), dtype=dtype)
    offs = torch.tensor([dr * w + dc for dc, dr in DIRS])
    lens_straight = torch.tensor([k < 4 for k in range(8)])
    for _ in range(limit):
        active = ~done & open_.any(1)
        done = done | ~active
        if not bool(active.any()):
            break
        f = alpha * g + hkey
        fd = f.detach()
        fm = torch.where(open_, fd, inf)
        fmin = fm.min(1, keepdim=True).values
        cand = open_ & (fm == fmin)
        hm = torch.where(cand, hkey_d, inf)
        hmin = hm.min(1, keepdim=True).values
        cand = cand & (hm == hmin)
        idx = (cand.to(dtype) * rank).argmax(1)
        act = active.to(dtype).view(b, 1)
        onehot = torch.zeros((b, n), dtype=dtype)
        onehot[bi, idx] = 1.0
        onehot = onehot * act
        logits = torch.where(open_, -f / tau, -inf)
        logits = torch.where(active.view(b, 1), logits, torch.zeros_like(logits))
        p = torch.softmax(logits, 1) * act
        # Straight-through: forward value exactly the one-hot (p - p.detach() is exactly 0), gradient
        # of the softmax. Every node is selected at most once, so the closed map needs no clamp
        # (Neural A*'s clamp only matters when a solved goal is re-selected; with rounding it can
        # also silently cut the gradient of a cell whose sum lands a ulp above 1).
        sel = onehot + (p - p.detach())
        closed = closed + sel
        on = onehot.bool()
        closed_mask = closed_mask | on
        open_ = open_ & ~on
        exps = exps + active.long()
        hit = active & (idx == gidx)
        found = found | hit
        done = done | hit | (exps >= limit)
        expand = active & ~hit & (exps < limit)
        if not bool(expand.any()):
            continue
        gu = g[bi, idx]
        cu = cd[bi, idx]
        ur, uc = idx // w, idx % w
        for k in range(len(DIRS)):
            ok = expand & moves[bi, k, idx]
            if not bool(ok.any()):
                continue
            v = (idx + offs[k]).clamp(0, n - 1)
            gv = gu + cu if bool(lens_straight[k]) else gu + SQRT2 * cu
            fresh = ~open_[bi, v] & ~closed_mask[bi, v]
            better = open_[bi, v] & (gv < g[bi, v])
            upd = ok & (fresh | better)
            if bool(upd.any()):
                ib, iv = bi[upd], v[upd]
                g = g.clone()
                g[ib, iv] = gv[upd]
                open_[ib, iv] = True
        del ur, uc
    return closed.reshape(b, h, w), exps, found
