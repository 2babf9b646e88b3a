"""Neural A*'s metrics (anchors.md §1.8) with our octile cost.

Per problem i: Opt_i = 1 when the planned path's octile length equals the optimal one (relative
tolerance 1e-9: both are sums of 1 and sqrt(2)), Exp_i = max(1 − E_i / E_A*_i, 0) with E the
closed nodes of the search and E_A* those of plain A* on the same problem. Per map: the means
Opt_m, Exp_m over its problems, Hmean_m = 2 / (1/Opt_m + 1/Exp_m). Reported: the mean over maps
of Opt_m, Exp_m and Hmean_m (×100), with a bootstrap 95% interval over maps.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

import vitastar_search

from .data import Bucket
from .features import build_batch, coarsen, expand
from .search import ALPHA, run_search

EPS = 1e-10


def predict(model: torch.nn.Module, b: Bucket, idx: np.ndarray, downsample: int = 1) -> np.ndarray:
    """Guidance maps (len(idx), H, W) float32 of a model on problems idx of a bucket. A network's
    output is read as the planners read it: snapped to the run-time cost grid (multiples of
    1/65535 in [1/65535, 1], ``vitastar_core::cost::snap``), which also bounds values a float
    rounding put just above 1. ``downsample=k > 1`` runs the network on the maps coarsened k times
    per side, as the planners' ``GuidanceOptions::downsample`` (``features.coarsen``, start and
    goal in their coarse cells, every cell taking its coarse cell's guidance)."""
    if hasattr(model, "guidance_for"):  # a reference, no network: constant guidance, path oracle
        return np.ascontiguousarray(model.guidance_for(b, idx), dtype=np.float32)
    k = max(int(downsample), 1)
    free = coarsen(b.free[idx], k)
    ch, cw = free.shape[-2:]
    x = build_batch(model.features, free, b.starts[idx] // k, b.goals[idx] // k, model.size_multiple)
    with torch.no_grad():
        y = model(torch.from_numpy(x))[:, 0, :ch, :cw].numpy()
    y = expand(y, k, b.height, b.width)
    return vitastar_search.snap_guidance(np.ascontiguousarray(y, dtype=np.float32))


COST_MODELS = ("octile", "chebyshev")


def run_planner(model, b: Bucket, batch: int = 64, threads: int = 1, idx=None, shorten: int = 0,
                alpha: float = ALPHA, cost_model: str = "octile", downsample: int = 1):
    """(expansions, path costs, found, search path costs) of the guided search with `model` (plain
    A* when None) on every problem (or problems idx) of a bucket, without an expansion cap. With
    ``shorten=K > 0`` the path costs are those of the shortened paths (the planners' run-time pass,
    lookahead K path cells); the last array always holds the costs of the search's own paths.
    `alpha`: the guided key's weight of g. ``cost_model="chebyshev"`` (Neural A*'s, every move
    costs 1; no shortening): plain A* is the Chebyshev A* and a path's cost is its number of moves.
    `downsample`: the network's input resolution divisor (`predict`)."""
    if cost_model not in COST_MODELS:
        raise ValueError(f"unknown cost model {cost_model!r} (known: {', '.join(COST_MODELS)})")
    chebyshev = cost_model == "chebyshev"
    if chebyshev and shorten > 0:
        raise ValueError("the chebyshev cost model scores the search's own paths: shorten must be 0")
    if idx is None:
        idx = np.arange(len(b))
    exps, costs, found, raw = [], [], [], []
    for i in range(0, len(idx), batch):
        j = idx[i : i + batch]
        if model is None:
            out = run_search(b.free[j], b.starts[j], b.goals[j], "chebyshev-astar" if chebyshev else "astar",
                             threads=threads, shorten=shorten)
        else:
            cost = predict(model, b, j, downsample=downsample)
            out = run_search(b.free[j], b.starts[j], b.goals[j], "guided", cost=cost, alpha=alpha, threads=threads,
                             shorten=shorten)
        c = path_moves(out) if chebyshev else out[4]
        exps.append(out[2])
        found.append(out[3])
        costs.append(c)
        raw.append(out[5] if shorten > 0 else c)
    return np.concatenate(exps), np.concatenate(costs), np.concatenate(found), np.concatenate(raw)


def path_moves(out) -> np.ndarray:
    """The number of moves of each found path of a ``vitastar_search.search`` result (its cells
    but one; 0 when not found): a path's cost when every move costs 1."""
    paths, found = out[1], out[3]
    return np.where(found, paths.reshape(len(paths), -1).sum(1) - 1.0, 0.0)


def chebyshev_truth(b: Bucket, threads: int = 1, batch: int = 256) -> Bucket:
    """The bucket with Neural A*'s ground truth: `opt_dist` the fewest moves from start to goal
    when every move costs 1, `astar_exp` the expansions of the Chebyshev A* (``chebyshev-astar``
    of the core search, exactly optimal under that cost)."""
    moves, exps = [], []
    for i in range(0, len(b), batch):
        j = np.arange(i, min(i + batch, len(b)))
        out = run_search(b.free[j], b.starts[j], b.goals[j], "chebyshev-astar", threads=threads)
        if not out[3].all():
            raise ValueError(f"chebyshev A* found no path for problem {i + int(np.flatnonzero(~out[3])[0])}")
        moves.append(path_moves(out))
        exps.append(out[2])
    return dataclasses.replace(b, opt_dist=np.concatenate(moves).astype(np.float64),
                               astar_exp=np.concatenate(exps).astype(np.int64))


def per_problem(b: Bucket, idx, exps, costs, found):
    opt = found & (np.abs(costs - b.opt_dist[idx]) <= 1e-9 * np.maximum(b.opt_dist[idx], 1.0))
    exp = np.maximum(1.0 - exps / b.astar_exp[idx], 0.0)
    return opt.astype(np.float64), exp, found


def per_map(keys, opt, exp, found):
    """Arrays (Opt_m, Exp_m, Hmean_m) over maps (successful problems only, as Neural A*)."""
    om, em, hm = [], [], []
    for k in np.unique(keys):
        s = (keys == k) & found
        if not s.any():
            o = e = 0.0
        else:
            o, e = opt[s].mean(), exp[s].mean()
        om.append(o)
        em.append(e)
        hm.append(2.0 / (1.0 / (o + EPS) + 1.0 / (e + EPS)))
    return np.array(om), np.array(em), np.array(hm)


def bootstrap(values: np.ndarray, n: int = 1000, seed: int = 0):
    """Mean and 95% percentile interval of the mean."""
    rng = np.random.default_rng(seed)
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    means = values[rng.integers(0, len(values), size=(n, len(values)))].mean(1)
    return float(values.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def summary(keys, opt, exp, found, ci: bool = True) -> dict:
    om, em, hm = per_map(keys, opt, exp, found)
    out = {"maps": int(len(om)), "problems": int(len(opt)), "success": float(found.mean() * 100)}
    for name, v in (("opt", om), ("exp", em), ("hmean", hm)):
        if ci:
            m, lo, hi = bootstrap(v)
            out[name] = round(m * 100, 2)
            out[name + "_ci"] = [round(lo * 100, 2), round(hi * 100, 2)]
        else:
            out[name] = round(float(v.mean()) * 100, 2)
    return out
