"""Training speed: the fast search (Rust, closed-form gradient) vs the plain-autograd Neural A*.

    $PY bench/training_speed.py --data data [--sizes 32,64] [--batch 32] [--out speed.json]

$PY is the training environment's python (scripts/install-train.sh prints it); the training
package is imported from training/ beside this folder.

For each map size and method, one child process (so that its peak RSS is its own) trains the
ViT for a few iterations on batches of generated training problems (loss, search cap 0.25·H·W,
RMSprop, one torch thread) and reports the mean seconds per iteration, split into encoder
forward, search forward and backward+step, plus the peak RSS. An epoch is --epoch-problems
problems (800: one Neural A* MP class), so time per epoch = iterations per epoch × mean
iteration time. Prints a table and the fast/reference ratio; the figures are benchmarks, not
assertions. Exit codes: 0 done, 1 a child failed.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

TRAINING = Path(__file__).resolve().parents[1] / "training"


def child(args) -> dict:
    sys.path.insert(0, str(TRAINING))
    from vitastar_train.data import load_split
    from vitastar_train.features import build_batch
    from vitastar_train.models import build_model
    from vitastar_train.reference import neural_astar
    from vitastar_train.search import default_tau, guided_search

    torch.set_num_threads(1)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    b = load_split(args.data, "train", sizes=[args.size])[args.size]
    model = build_model("vit")
    opt = torch.optim.RMSprop(model.parameters(), lr=1e-3)
    cap = int(0.25 * args.size * args.size)
    t_enc, t_search, t_back, t_total, exps = [], [], [], [], []
    warm = 1 if args.method == "fast" else 0  # the fast path's first iteration warms up, uncounted
    for it in range(args.iters + warm):
        idx = rng.choice(len(b), size=args.batch, replace=False)
        t0 = time.perf_counter()
        x = torch.from_numpy(build_batch(model.features, b.free[idx], b.starts[idx], b.goals[idx], model.size_multiple))
        cost = model(x)[:, 0, : args.size, : args.size]
        t1 = time.perf_counter()
        if args.method == "fast":
            closed = guided_search(cost, b.free[idx], b.starts[idx], b.goals[idx], tau=default_tau(args.size),
                                   max_expansions=cap)
        else:
            closed, e, _ = neural_astar(cost, torch.from_numpy(b.free[idx]).bool(), torch.from_numpy(b.starts[idx]),
                                        torch.from_numpy(b.goals[idx]), tau=default_tau(args.size), max_expansions=cap)
            exps.append(float(e.float().mean()))
        t2 = time.perf_counter()
        loss = (closed - torch.from_numpy(b.paths[idx].astype(np.float32))).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        t3 = time.perf_counter()
        if it >= warm:
            t_enc.append(t1 - t0)
            t_search.append(t2 - t1)
            t_back.append(t3 - t2)
            t_total.append(t3 - t0)
    per_epoch = math.ceil(args.epoch_problems / args.batch)
    return dict(
        method=args.method,
        size=args.size,
        batch=args.batch,
        iters=args.iters,
        encoder_s=float(np.mean(t_enc)),
        search_fwd_s=float(np.mean(t_search)),
        backward_step_s=float(np.mean(t_back)),
        iteration_s=float(np.mean(t_total)),
        epoch_s=float(np.mean(t_total)) * per_epoch,
        iterations_per_epoch=per_epoch,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="dataset directory written by vitastar-datagen")
    ap.add_argument("--sizes", default="32,64", help="map sizes (default 32,64)")
    ap.add_argument("--batch", type=int, default=32, help="problems per iteration (default 32)")
    ap.add_argument("--iters-fast", type=int, default=10, help="timed iterations of the fast search (default 10)")
    ap.add_argument("--iters-reference", type=int, default=2, help="timed iterations of the reference (default 2)")
    ap.add_argument("--epoch-problems", type=int, default=800, help="problems per epoch (default 800)")
    ap.add_argument("--out", type=Path, help="write the results as JSON here")
    ap.add_argument("--child", choices=["fast", "reference"], help=argparse.SUPPRESS)
    ap.add_argument("--size", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--iters", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        args.method = args.child
        print(json.dumps(child(args)))
        return 0
    rows = []
    for size in [int(s) for s in args.sizes.split(",")]:
        for method, iters in (("fast", args.iters_fast), ("reference", args.iters_reference)):
            cmd = [sys.executable, __file__, "--data", str(args.data), "--child", method,
                   "--size", str(size), "--iters", str(iters), "--batch", str(args.batch),
                   "--epoch-problems", str(args.epoch_problems)]
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                print(p.stderr, file=sys.stderr)
                return 1
            rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(f"{size:4d} {method:9s} iteration {r['iteration_s']:8.3f} s (encoder {r['encoder_s']:.3f}, "
                  f"search {r['search_fwd_s']:.3f}, backward+step {r['backward_step_s']:.3f}) "
                  f"epoch {r['epoch_s']:8.1f} s  peak RSS {r['peak_rss_mb']:7.0f} MB", flush=True)
    for size in {r["size"] for r in rows}:
        f = next(r for r in rows if r["size"] == size and r["method"] == "fast")
        ref = next(r for r in rows if r["size"] == size and r["method"] == "reference")
        print(f"{size}x{size}: reference/fast time per epoch = {ref['epoch_s'] / f['epoch_s']:.1f}x, "
              f"(iteration - encoder forward) ratio = "
              f"{(ref['iteration_s'] - ref['encoder_s']) / max(f['iteration_s'] - f['encoder_s'], 1e-9):.1f}x")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
