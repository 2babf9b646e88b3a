"""The differentiable guided search for training, on the project's own Rust search.

``DifferentiableSearch.apply(cost, free, starts, goals, ...)`` returns the 0/1 closed-set map of
Neural A*'s guided search (``vitastar_core::search``, ``Mode::Guided``) and, in backward, the
exact straight-through gradient of Neural A* (softmax of ``-f/tau`` over the open set at every
step), computed in closed form by ``vitastar_search.guided_grad`` for any upstream gradient.
"""

from __future__ import annotations

import math

import numpy as np
import torch

import vitastar_search

ALPHA = 0.5  # the guided key's weight of g, in training and by default at run time (core::search::DEFAULT_ALPHA)
# The planners' path-shortening lookahead in path cells (core::path::shorten::DEFAULT_WINDOW).
SHORTEN_WINDOW = 64


def default_tau(width: int) -> float:
    """Neural A*'s softmax temperature: sqrt of the map width."""
    return math.sqrt(width)


def _np_cost(cost: torch.Tensor) -> np.ndarray:
    return np.ascontiguousarray(cost.detach().to(torch.float32).cpu().numpy())


class DifferentiableSearch(torch.autograd.Function):
    @staticmethod
    def forward(ctx, cost, free, starts, goals, alpha, tau, max_expansions, threads):  # noqa: D102
        c = _np_cost(cost)
        closed, paths, exps, found, costs = vitastar_search.search(
            free, starts, goals, "guided", cost=c, alpha=alpha, max_expansions=max_expansions, threads=threads
        )
        ctx.args = (free, starts, goals, c, alpha, tau, max_expansions, threads)
        ctx.cost_dtype = cost.dtype
        ctx.extra = (paths, exps, found, costs)
        return torch.from_numpy(closed).to(cost.dtype)

    @staticmethod
    def backward(ctx, grad_closed):  # noqa: D102
        free, starts, goals, c, alpha, tau, max_expansions, threads = ctx.args
        up = np.ascontiguousarray(grad_closed.detach().to(torch.float64).cpu().numpy())
        g = vitastar_search.guided_grad(
            free, starts, goals, c, up, alpha=alpha, tau=tau, max_expansions=max_expansions, threads=threads
        )
        return torch.from_numpy(g).to(ctx.cost_dtype), None, None, None, None, None, None, None


def guided_search(
    cost: torch.Tensor,
    free: np.ndarray,
    starts: np.ndarray,
    goals: np.ndarray,
    alpha: float = ALPHA,
    tau: float | None = None,
    max_expansions: int | None = None,
    threads: int = 1,
) -> torch.Tensor:
    """Closed-set map (B, H, W) of the guided search on `cost` (B, H, W), differentiable.

    free: uint8 (B, H, W); starts/goals: int64 (B, 2) as (row, col)."""
    if tau is None:
        tau = default_tau(cost.shape[-1])
    free = np.ascontiguousarray(free, dtype=np.uint8)
    starts = np.ascontiguousarray(starts, dtype=np.int64)
    goals = np.ascontiguousarray(goals, dtype=np.int64)
    return DifferentiableSearch.apply(cost, free, starts, goals, float(alpha), float(tau), max_expansions, int(threads))


def run_search(free, starts, goals, mode: str, cost=None, alpha: float = ALPHA, max_expansions=None, threads: int = 1,
               shorten: int = 0):
    """Non-differentiable batched search: (closed, paths, expansions, found, costs) as numpy; with
    ``shorten=K > 0`` the paths are shortened (the run-time pass, lookahead K path cells), paths and
    costs are the shortened ones and a sixth array holds the costs before."""
    return vitastar_search.search(
        np.ascontiguousarray(free, dtype=np.uint8),
        np.ascontiguousarray(starts, dtype=np.int64),
        np.ascontiguousarray(goals, dtype=np.int64),
        mode,
        cost=None if cost is None else np.ascontiguousarray(cost, dtype=np.float32),
        alpha=alpha,
        max_expansions=max_expansions,
        threads=threads,
        shorten=shorten,
    )
