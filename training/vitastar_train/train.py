"""Trains a guidance model end to end through the project's differentiable guided search.

    python -m vitastar_train.train --kind vit --data data --out runs/vit --minutes 30

Loss (--loss): by default Neural A*'s, the mean L1 between the 0/1 closed set of the guided
search (alpha 0.5, softmax temperature sqrt(W), at most --tmax * H * W expansions) and the
ground-truth path map. ``--loss excess`` (the shipped ViT) trains without the search, towards
1 - exp(-delta / T) with delta the excess length of the best path through each cell (0 on every
optimal path; see the model card for why).
RMSprop, lr 1e-3, gradient norm clipped at 40. Batches hold problems of one map size; sizes are
drawn with --size-weights. Every --val-every seconds the model is scored on a fixed validation
subset (Hmean of Opt and Exp, anchors.md §1.8) and the best one is kept in ``<out>/best.pt``;
``<out>/log.jsonl`` gets one line per validation and ``<out>/summary.json`` the final figures.
One torch thread (oversubscription makes the small ops 10x slower).
Exit codes: 0 done, 1 bad data or arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np
import torch

import vitastar_search

from .data import load_split, parse_shape, shape_label
from .features import build_batch
from .metrics import per_problem, run_planner, summary
from .models import build_model, count_parameters
from .search import ALPHA, default_tau, guided_search


def size_name(key) -> str:
    """A bucket key in logs: the side of a square (``32``), else ``064x192``."""
    return str(key) if isinstance(key, int) else shape_label(key)


def parse_map(s: str, cast=float) -> dict:
    """``SHAPE:V,...`` (a shape ``32`` or ``64x192``) to {bucket key: V}."""
    out = {}
    for part in s.split(","):
        k, v = part.split(":")
        out[parse_shape(k)] = cast(v)
    return out


def start_at_wastar(model) -> None:
    """Makes the model's output exactly 0.5 on every cell (the weighted A* of a constant guidance)
    by zeroing its last scale: the ViT's output scale and shift, the CNN's final BatchNorm weight
    and bias. Training then starts from that search instead of from a random guidance field."""
    with torch.no_grad():
        if model.kind == "vit":
            model.out_scale.zero_()
            model.out_shift.zero_()
        else:
            bn = model.net[-1]
            bn.weight.zero_()
            bn.bias.zero_()


def dilate_path(path: torch.Tensor, free: np.ndarray) -> torch.Tensor:
    """The path map (B, H, W) grown by one cell in all 8 directions, kept on free cells."""
    grown = torch.nn.functional.max_pool2d(path[:, None], 3, stride=1, padding=1)[:, 0]
    return grown * torch.from_numpy(np.ascontiguousarray(free, dtype=np.float32))


def path_l1(closed: torch.Tensor, target: torch.Tensor, path_weight: float = 1.0) -> torch.Tensor:
    """The paper's loss, mean |closed - target| over all cells, with the cells of the target
    weighted `path_weight` times as much as the others (1: the paper's plain mean)."""
    err = (closed - target).abs()
    if path_weight != 1.0:
        err = err * (1.0 + (path_weight - 1.0) * target)
    return err.mean()


def quantile_loss(cost: torch.Tensor, path: torch.Tensor, free: np.ndarray, q: float) -> torch.Tensor:
    """Pinball loss of the guidance against 1 - 0.9 * path (0.1 on the path, 1 off it), mean over
    free cells: its minimiser is the q-quantile of the target, so a cell gets a low cost only
    where it is on the optimal path with probability above q."""
    if not 0.0 < q < 1.0:
        raise ValueError(f"the quantile must be in (0, 1), got {q}")
    f = torch.from_numpy(np.ascontiguousarray(free, dtype=np.float32))
    err = (1.0 - 0.9 * path) - cost
    pin = torch.maximum(q * err, (q - 1.0) * err)
    return (pin * f).sum() / f.sum().clamp(min=1.0)


def excess_target(
    free: np.ndarray, starts: np.ndarray, goals: np.ndarray, scale: float, threads: int = 1
) -> torch.Tensor:
    """The supervised target 1 - exp(-delta / scale) of every problem (B, H, W), with delta the
    excess length of the best path through a cell (``vitastar_search.excess``: 0 on every cell
    of every optimal path, in cells); 1 on blocked and unreachable cells."""
    d = vitastar_search.excess(np.ascontiguousarray(free, dtype=np.uint8), np.ascontiguousarray(starts, dtype=np.int64),
                               np.ascontiguousarray(goals, dtype=np.int64), threads=threads)
    return torch.from_numpy(1.0 - np.exp(-d / scale)).to(torch.float32)


def excess_loss(cost: torch.Tensor, target: torch.Tensor, free: np.ndarray) -> torch.Tensor:
    """Binary cross-entropy of the guidance against the excess target, mean over free cells."""
    f = torch.from_numpy(np.ascontiguousarray(free, dtype=np.float32))
    bce = torch.nn.functional.binary_cross_entropy(cost.clamp(1e-6, 1.0 - 1e-6), target, reduction="none")
    return (bce * f).sum() / f.sum().clamp(min=1.0)


def validate(model, val, threads):
    model.eval()
    keys, opt, exp, found = [], [], [], []
    for b in val.values():
        e, c, f, _ = run_planner(model, b, batch=32, threads=threads)
        o, x, f = per_problem(b, np.arange(len(b)), e, c, f)
        keys.append(b.map_key + len(keys) * 10_000_000)
        opt.append(o)
        exp.append(x)
        found.append(f)
    model.train()
    return summary(np.concatenate(keys), np.concatenate(opt), np.concatenate(exp), np.concatenate(found), ci=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=["vit", "cnn"], required=True, help="model to train")
    ap.add_argument("--data", type=Path, required=True, help="dataset directory written by vitastar-datagen")
    ap.add_argument("--out", type=Path, required=True, help="run directory (checkpoints, logs)")
    ap.add_argument("--minutes", type=float, default=30.0, help="wall-clock training budget in minutes (default 30)")
    ap.add_argument("--cpu-minutes", type=float, default=0.0,
                    help="also stop after this much CPU time of this process, in minutes (0: no limit; default 0). "
                         "On a shared machine this is the budget that transfers to a quiet one")
    ap.add_argument("--max-steps", type=int, default=0, help="stop after this many steps (0: no limit; default 0)")
    ap.add_argument("--sizes", default="32,64,128,256",
                    help="map shapes to train on: SIDE or HEIGHTxWIDTH, comma-separated (default 32,64,128,256)")
    ap.add_argument("--size-weights", default="32:0.4,64:0.25,128:0.2,256:0.15",
                    help="probability of drawing a batch of each size (renormalised over the sizes present)")
    ap.add_argument("--batch", default="32:48,64:24,128:8,256:3", help="batch size per map size")
    ap.add_argument("--tmax", type=float, default=0.25,
                    help="expansion cap during training, fraction of H*W (default 0.25)")
    ap.add_argument("--path-weight", type=float, default=1.0,
                    help="weight of a ground-truth path cell in the L1 loss relative to any other cell "
                         "(default 1: the paper's plain mean L1)")
    ap.add_argument("--dilate-gt", action="store_true",
                    help="train towards the ground-truth path dilated by its 8 neighbours (free cells only), "
                         "Neural A*'s dilate_gt option (default off: the path itself)")
    ap.add_argument("--loss", choices=["search", "quantile", "excess"], default="search",
                    help="search: the paper's mean L1 between the differentiable search's closed set and the "
                         "path map (default); quantile: no search, the pinball loss of the guidance itself "
                         "against 1 - 0.9 * path map on free cells, so a cell gets a low cost only where it "
                         "lies on the optimal path with probability above --quantile; excess: no search, the "
                         "cross-entropy of the guidance against 1 - exp(-delta / --excess-scale) on free "
                         "cells, delta the excess length of the best path through the cell (0 on every "
                         "optimal path)")
    ap.add_argument("--excess-scale", type=float, default=0.5,
                    help="length scale of --loss excess in cells (default 0.5)")
    ap.add_argument("--quantile", type=float, default=0.5,
                    help="the quantile of --loss quantile, in (0, 1) (default 0.5: the median)")
    ap.add_argument("--lr", type=float, default=1e-3, help="RMSprop learning rate (default 1e-3)")
    ap.add_argument("--schedule", choices=["constant", "cosine"], default="constant",
                    help="learning-rate schedule over the wall-clock budget: constant, or cosine from --lr "
                         "down to 0 at the end of --minutes (default constant)")
    ap.add_argument("--clip", type=float, default=40.0, help="gradient norm clip (default 40)")
    ap.add_argument("--val-every", type=float, default=180.0, help="seconds between validations (default 180)")
    ap.add_argument("--val-maps", type=int, default=4, help="validation maps per file (default 4)")
    ap.add_argument("--val-stride", type=int, default=3,
                    help="keep every n-th validation problem of a map (default 3: 5 of 15, all bands)")
    ap.add_argument("--threads", type=int, default=1, help="search threads (default 1)")
    ap.add_argument("--start-at-wastar", action="store_true",
                    help="start from an output of exactly 0.5 everywhere (a weighted A*) instead of the random "
                         "initial guidance (default off)")
    ap.add_argument("--baseline-val", action=argparse.BooleanOptionalAction, default=True,
                    help="score the untrained weights once before training (logged with baseline: true, never "
                         "kept as best.pt; default on)")
    ap.add_argument("--seed", type=int, default=1993, help="seed (default 1993)")
    ap.add_argument("--config", default="{}", help="model config as JSON (default: the model's defaults)")
    args = ap.parse_args(argv)

    if not 0.0 < args.quantile < 1.0:
        ap.error(f"--quantile must be in (0, 1), got {args.quantile}")
    if args.path_weight <= 0.0:
        ap.error(f"--path-weight must be positive, got {args.path_weight}")
    if args.loss != "search" and (args.dilate_gt or args.path_weight != 1.0):
        ap.error(f"--dilate-gt and --path-weight shape the search loss; --loss {args.loss} takes neither")
    if not args.excess_scale > 0.0:
        ap.error(f"--excess-scale must be positive, got {args.excess_scale}")
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    sizes = [parse_shape(s) for s in args.sizes.split(",")]
    train = load_split(args.data, "train", sizes=sizes)
    val = load_split(args.data, "val", sizes=sizes, max_maps_per_file=args.val_maps)
    for s_, vb in list(val.items()):
        keep = np.concatenate([np.flatnonzero(vb.map_key == k)[:: args.val_stride] for k in np.unique(vb.map_key)])
        val[s_] = vb.take(np.sort(keep))
    if not train:
        print(f"error: no training data for sizes {sizes} in {args.data}", file=sys.stderr)
        return 1
    weights = parse_map(args.size_weights)
    batch = parse_map(args.batch, int)
    present = [s for s in train if weights.get(s, 0) > 0]
    p = np.array([weights[s] for s in present])
    p = p / p.sum()

    model = build_model(args.kind, **json.loads(args.config))
    if args.start_at_wastar:
        start_at_wastar(model)
    model.train()
    spec = model.features
    opt = torch.optim.RMSprop(model.parameters(), lr=args.lr)
    args.out.mkdir(parents=True, exist_ok=True)
    log = open(args.out / "log.jsonl", "a")
    print(f"{args.kind}: {count_parameters(model)} parameters; train sizes "
          + ", ".join(f"{s}: {len(train[s])}" for s in present)
          + "; val " + ", ".join(f"{s}: {len(v)}" for s, v in val.items()), flush=True)

    t_start = time.time()
    cpu_start = time.process_time()
    budget = args.minutes * 60
    last_val = t_start
    best = -1.0
    step = 0
    seen = 0
    search_time = 0.0
    losses = []
    per_size_time: dict = {}

    def do_validate(final=False, baseline=False):
        nonlocal best, last_val
        t0 = time.time()
        s = validate(model, val, args.threads)
        if baseline:
            # The untrained weights, scored once as the floor a trained checkpoint should beat;
            # never a candidate for best.pt (what is shipped is always a trained checkpoint).
            rec = dict(step=0, samples=0, minutes=0.0, cpu_minutes=0.0, val=s, baseline=True,
                       val_seconds=round(time.time() - t0, 1))
        else:
            rec = dict(step=step, samples=seen, minutes=round((time.time() - t_start) / 60, 2),
                       cpu_minutes=round((time.process_time() - cpu_start) / 60, 2),
                       loss=round(float(np.mean(losses[-50:])) if losses else float("nan"), 5),
                       lr=opt.param_groups[0]["lr"], val=s, val_seconds=round(time.time() - t0, 1))
            improved = s["hmean"] > best
            if improved:
                best = s["hmean"]
                torch.save(dict(kind=args.kind, config=model.config, state_dict=model.state_dict(), step=step,
                                val=s), args.out / "best.pt")
            rec["best"] = improved
        log.write(json.dumps(rec) + "\n")
        log.flush()
        print(json.dumps(rec), flush=True)
        last_val = time.time()
        return s

    initial_val = do_validate(baseline=True) if args.baseline_val else None
    while True:
        now = time.time()
        cpu = time.process_time() - cpu_start
        if now - t_start >= budget or (args.max_steps and step >= args.max_steps) or (
            args.cpu_minutes and cpu >= args.cpu_minutes * 60
        ):
            break
        if now - last_val >= args.val_every:
            do_validate()
        size = present[int(rng.choice(len(present), p=p))]
        b = train[size]
        h, w = b.height, b.width
        idx = rng.choice(len(b), size=min(batch.get(size, 8), len(b)), replace=False)
        t0 = time.time()
        x = torch.from_numpy(build_batch(spec, b.free[idx], b.starts[idx], b.goals[idx], model.size_multiple))
        cost = model(x)[:, 0, :h, :w]
        target = torch.from_numpy(b.paths[idx].astype(np.float32))
        if args.loss == "quantile":
            loss = quantile_loss(cost, target, b.free[idx], args.quantile)
        elif args.loss == "excess":
            ts = time.time()  # the two distance fields are counted as the step's search time
            target = excess_target(b.free[idx], b.starts[idx], b.goals[idx], args.excess_scale, args.threads)
            search_time += time.time() - ts
            loss = excess_loss(cost, target, b.free[idx])
        else:
            ts = time.time()
            closed = guided_search(cost, b.free[idx], b.starts[idx], b.goals[idx], alpha=ALPHA,
                                   tau=default_tau(w), max_expansions=max(1, int(args.tmax * h * w)),
                                   threads=args.threads)
            search_time += time.time() - ts
            if args.dilate_gt:
                target = dilate_path(target, b.free[idx])
            loss = path_l1(closed, target, args.path_weight)
        if args.schedule == "cosine":
            frac = min((time.time() - t_start) / budget, 1.0) if budget > 0 else 0.0
            for group in opt.param_groups:
                group["lr"] = args.lr * 0.5 * (1.0 + math.cos(math.pi * frac))
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        losses.append(float(loss))
        per_size_time.setdefault(size, []).append(time.time() - t0)
        step += 1
        seen += len(idx)
        if step % 50 == 0:
            print(f"step {step} samples {seen} loss {np.mean(losses[-50:]):.5f} "
                  f"elapsed {(time.time() - t_start) / 60:.1f} min", flush=True)
    do_validate(final=True)
    train_minutes = (time.time() - t_start) / 60
    summ = dict(
        kind=args.kind,
        steps=step,
        samples=seen,
        train_minutes=round(train_minutes, 2),
        cpu_minutes=round((time.process_time() - cpu_start) / 60, 2),
        best_val_hmean=best,
        initial_val_hmean=(initial_val or {}).get("hmean"),
        mean_step_seconds={size_name(s): round(float(np.mean(v)), 4) for s, v in per_size_time.items()},
        steps_per_size={size_name(s): len(v) for s, v in per_size_time.items()},
        search_seconds_total=round(search_time, 1),
        peak_rss_mb=round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        args={k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        torch=torch.__version__,
    )
    (args.out / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    ck = torch.load(args.out / "best.pt", map_location="cpu")
    ck["summary"] = summ
    torch.save(ck, args.out / "best.pt")
    print(json.dumps(summ), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
