"""Scores plain A*, N-A* (CNN) and ViT-A* on a generated split with Neural A*'s metrics.

    python -m vitastar_train.evaluate --data data --split test --model cnn=runs/cnn/best.pt \
        --model vit=runs/vit/best.pt --out eval.json

For every (family, shape) file, every shape (all families pooled) and the 32x32 MP classes pooled
(Neural A*'s MP table: all eight classes, 15 problems per test map), prints Opt / Exp / Hmean
(mean over maps, ×100, bootstrap 95% interval) and the mean expansions, and writes them as JSON.
Shapes are squares (``032``) or rectangles (``064x192``, height x width; groups ``all_064x192``,
``warehouse_064x192``); ``--sizes`` and ``--families`` pick some of them.
Neural A*'s protocol scores the search's own paths; the planners shorten them (below), so both are
reported, side by side: ``search_path`` in the JSON (Opt, Exp, Hmean, cost ratio; with
``--shorten 0`` the same as the main figures). ``--baseline NAME`` adds, per group and model, the
expansions (summed over the problems both solved) and the mean cost ratio relative to that model's
(``vs_baseline``), e.g. ``--model wastar=const:0.5 --baseline wastar``.
``--cost-model chebyshev`` scores under Neural A*'s cost model (every one of the 8 moves costs 1):
Opt against the fewest moves and Exp against the expansions of the Chebyshev A* of the core search
(``chebyshev-astar``), on the search's own paths (no shortening); the guided search itself is the
project's (octile steps), so this measures our planners on Neural A*'s terms, the 32x32 MP
classes (``mp_032``) against its published 87.7 / 40.1 / 52.0.
Models may be checkpoints (.pt), exported ONNX files (.onnx, run with onnxruntime), ``const:V``
(the same guidance V everywhere: a weighted A*, the untrained baseline) or ``oracle:V`` (V on the
ground-truth optimal path, 1 elsewhere: not a planner, the ceiling of the paper's training target;
``oracle-band:V[,W]`` puts W (default V) on the path's 8 neighbours too, a one-cell blur of it;
``oracle-excess:T`` is the target of ``--loss excess``, max(1 - exp(-delta / T), 1e-3) with delta the
excess length of the best path through a cell: low on the cells of every optimal path;
``oracle-excess-blur:T,K`` the same blurred by a K×K box filter, how much blur that target tolerates).
The guided searches take the planners' default alpha, ``auto`` (by map size, the rule stated in
``core/src/search/alpha.rs`` and called through the extension), unless ``--alpha`` fixes one. Paths are
shortened as the planners do at run time (``--shorten``, ``core/src/path/shorten.rs``):
Opt counts the shortened paths, and the search's own paths are scored beside them; Exp and the
expansions are the search's whatever the shortening (it expands nothing).
Exit codes: 0 done, 1 bad arguments or data.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

import vitastar_search

from .data import FAMILIES, MP_FAMILIES, load_split, parse_shape, shape_label, shape_of
from .metrics import COST_MODELS, chebyshev_truth, per_problem, run_planner, summary
from .search import ALPHA, SHORTEN_WINDOW


class OnnxModel:
    """An exported model run by onnxruntime, with the interface `metrics.predict` uses."""

    def __init__(self, path: Path):
        import onnxruntime as ort

        manifest = json.loads(path.with_suffix(".json").read_text())
        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        self.sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
        self.kind = manifest["kind"]
        self.features = manifest["features"]
        self.size_multiple = manifest["size_multiple"]
        self.input_name = manifest["input_name"]

    def eval(self):
        return self

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        outs = [self.sess.run(None, {self.input_name: x[i : i + 1].numpy()})[0] for i in range(len(x))]
        return torch.from_numpy(np.concatenate(outs))


class FixedGuidance:
    """Guidance that no network computes (a reference to score the models against): `guidance_for`
    returns the (B, H, W) guidance of problems `idx` of bucket `b`, which `metrics.predict` uses in
    place of a forward pass."""

    def eval(self):
        return self

    def guidance_for(self, b, idx) -> np.ndarray:
        raise NotImplementedError


class ConstantGuidance(FixedGuidance):
    """The same guidance value on every cell: with alpha 0.5 and value c the search orders nodes
    by 0.5 c g + 0.5 h0, a weighted A* with weight 1/c on the heuristic (c = 1 is plain A*) --
    the untrained reference a learned guidance has to beat (Neural A*'s WA* row)."""

    def __init__(self, value: float):
        if not 0.0 < value <= 1.0:
            raise ValueError(f"a constant guidance must be in (0, 1], got {value}")
        self.value = value

    def guidance_for(self, b, idx) -> np.ndarray:
        return np.full(b.free[idx].shape, self.value)


class PathOracle(FixedGuidance):
    """The ground-truth path map itself as guidance: `low` on the cells of the stored optimal
    path, 1 everywhere else. Not a planner (it reads the answer): the ceiling of what a model
    trained towards the path map (the paper's loss) can reach if it learns its target exactly."""

    def __init__(self, low: float, band: float | None = None):
        for v in (low,) if band is None else (low, band):
            if not 0.0 < v <= 1.0:
                raise ValueError(f"the oracle's path value must be in (0, 1], got {v}")
        self.low = low
        self.band = band

    def guidance_for(self, b, idx) -> np.ndarray:
        on = b.paths[idx] > 0
        out = np.where(on, self.low, 1.0)
        if self.band is not None:  # the path's 8 neighbours (free cells): a one-cell blur of the target
            from .train import dilate_path

            near = dilate_path(torch.from_numpy(on.astype(np.float32)), b.free[idx]).numpy() > 0
            out = np.where(near & ~on, self.band, out)
        return out


class ExcessOracle(FixedGuidance):
    """The excess-length target of ``train --loss excess`` as guidance: max(1 - exp(-delta / T),
    1e-3), delta = d(start, v) + d(v, goal) - d(start, goal) in cells (0 on every cell of every
    optimal path; 1 on blocked and unreachable cells). Not a planner (it reads two distance
    fields of the answer): the ceiling of that target."""

    FLOOR = 1e-3

    def __init__(self, scale: float, blur: int = 1):
        if not scale > 0.0:
            raise ValueError(f"the excess oracle's length scale must be positive, got {scale}")
        if blur < 1 or blur % 2 == 0:
            raise ValueError(f"the excess oracle's blur must be an odd number of cells, got {blur}")
        self.scale = scale
        self.blur = blur

    def guidance_for(self, b, idx) -> np.ndarray:
        from .train import excess_target

        t = excess_target(b.free[idx], b.starts[idx], b.goals[idx], self.scale)
        if self.blur > 1:  # box mean over the cells of the map inside the window
            k = self.blur
            t = torch.nn.functional.avg_pool2d(t[:, None], k, stride=1, padding=k // 2, count_include_pad=False)[:, 0]
        return np.maximum(t.numpy(), self.FLOOR)


def load_any(path: Path):
    if str(path).startswith("const:"):
        return ConstantGuidance(float(str(path)[len("const:"):]))
    if str(path).startswith("oracle:"):
        return PathOracle(float(str(path)[len("oracle:"):]))
    if str(path).startswith("oracle-excess-blur:"):
        scale, _, k = str(path)[len("oracle-excess-blur:"):].partition(",")
        return ExcessOracle(float(scale), blur=int(k or 3))
    if str(path).startswith("oracle-excess:"):
        return ExcessOracle(float(str(path)[len("oracle-excess:"):]))
    if str(path).startswith("oracle-band:"):
        low, _, band = str(path)[len("oracle-band:"):].partition(",")
        return PathOracle(float(low), band=float(band or low))
    if path.suffix == ".onnx":
        return OnnxModel(path)
    from .export import load_checkpoint

    return load_checkpoint(path)[0]


def parse_alpha(s: str):
    """``--alpha``: None for ``auto``, else a number in [0, 1]."""
    if s.strip().lower() == "auto":
        return None
    try:
        a = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"alpha must be \"auto\" or a number in [0, 1], got {s!r}") from None
    if not 0.0 <= a <= 1.0:
        raise argparse.ArgumentTypeError(f"alpha must be in [0, 1], got {a}")
    return a


def alpha_for(alpha, size) -> float:
    """The alpha of the guided searches on maps of a bucket's shape (``alpha`` None: the planners'
    auto, by the larger side)."""
    h, w = shape_of(size)
    return vitastar_search.alpha_for_size(w, h) if alpha is None else alpha


def size_name(size) -> str:
    """A bucket key in the JSON: ``32`` for a square, ``064x192`` otherwise."""
    return str(size) if isinstance(size, int) else shape_label(size)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="dataset directory written by vitastar-datagen")
    ap.add_argument("--split", default="test", choices=["train", "val", "test"], help="split to score (default test)")
    ap.add_argument("--model", action="append", default=[], metavar="NAME=PATH",
                    help="a model to score (checkpoint .pt, .onnx with its .json manifest, or const:V for the "
                         "same guidance V in (0, 1] everywhere, a weighted A*, or oracle:V for V on the ground-truth "
                         "path and 1 elsewhere, the ceiling of the training target, or oracle-band:V[,W] for V on the "
                         "path and W (default V) on its 8 neighbours, or oracle-excess:T for the target of train "
                         "--loss excess with length scale T cells, or oracle-excess-blur:T,K for it blurred by a KxK "
                         "box, K odd); repeatable")
    ap.add_argument("--sizes", default=None,
                    help="only these map shapes, SIDE or HEIGHTxWIDTH, comma-separated (default: all)")
    ap.add_argument("--families", default=None, help="only these families, comma-separated (default: all)")
    ap.add_argument("--max-maps", type=int, default=None, help="only the first N maps of each file (default: all)")
    ap.add_argument("--max-maps-per-size", default="", metavar="SHAPE:N,...",
                    help="only the first N maps of each file of these shapes (e.g. 128:10,256:5,64x192:8; "
                         "default none)")
    ap.add_argument("--threads", type=int, default=2, help="search threads (default 2)")
    ap.add_argument("--alpha", type=parse_alpha, default="auto", metavar="auto|A",
                    help="weight of g in the guided key: auto (the planners' default, by map size: "
                         f"core/src/search/alpha.rs) or a number in [0, 1] ({ALPHA}: the training searches')")
    ap.add_argument("--cost-model", choices=COST_MODELS, default="octile",
                    help="octile (the project's: moves of length 1 and sqrt 2) or chebyshev (Neural A*'s: every one "
                         "of the 8 moves costs 1; Opt against the fewest moves, Exp against the Chebyshev A*'s "
                         "expansions, the guided search unchanged; the search's own paths, --shorten 0, its default "
                         "there) (default octile)")
    ap.add_argument("--shorten", type=int, default=None, metavar="K",
                    help="shorten every found path as the planners do at run time (lookahead K path cells, "
                         "core/src/path/shorten.rs; 0 = off); Opt, Hmean and the cost ratio are then those of the "
                         "shortened paths, and the search's own paths are scored beside them "
                         f"(default {SHORTEN_WINDOW}; 0 with --cost-model chebyshev)")
    ap.add_argument("--downsample", type=int, default=1, metavar="K",
                    help="run the networks on the maps coarsened K times per side, each cell taking its coarse "
                         "cell's guidance, as the planners' --guidance-downsample (default 1: full resolution)")
    ap.add_argument("--baseline", default=None, metavar="NAME",
                    help="a --model (or astar) to compare every other against: per group, each model's expansions "
                         "and mean cost ratio relative to it (e.g. wastar=const:0.5 and --baseline wastar)")
    ap.add_argument("--out", type=Path, help="write the results as JSON here")
    args = ap.parse_args(argv)
    if args.downsample < 1:
        ap.error(f"--downsample must be at least 1, got {args.downsample}")
    if args.shorten is None:
        args.shorten = 0 if args.cost_model == "chebyshev" else SHORTEN_WINDOW
    if args.cost_model == "chebyshev" and args.shorten != 0:
        ap.error("--cost-model chebyshev scores Neural A*'s protocol, the search's own paths: it takes no --shorten")
    torch.set_num_threads(1)
    models = {"astar": None}
    for spec in args.model:
        name, _, path = spec.partition("=")
        if not path:
            ap.error(f"--model wants NAME=PATH, got {spec!r}")
        models[name] = load_any(Path(path))
    if args.baseline is not None and args.baseline not in models:
        ap.error(f"--baseline {args.baseline!r} is not one of the models ({', '.join(models)})")
    results: dict = {"split": args.split, "data": str(args.data), "models": list(models), "groups": {},
                     "command": "python -m vitastar_train.evaluate " + " ".join(sys.argv[1:] if argv is None else argv)}
    sizes = None if args.sizes is None else [parse_shape(s) for s in args.sizes.split(",")]
    families = None if args.families is None else args.families.split(",")
    for f in families or []:
        if f not in FAMILIES:
            ap.error(f"unknown family {f!r} (known: {', '.join(FAMILIES)})")
    buckets = load_split(args.data, args.split, sizes=sizes, families=families, max_maps_per_file=args.max_maps)
    for part in filter(None, args.max_maps_per_size.split(",")):
        shape, _, n = part.partition(":")
        size, n = parse_shape(shape), int(n)
        if size in buckets:
            b = buckets[size]
            buckets[size] = b.take(np.flatnonzero((b.map_key % 1_000_000) < n))
    if args.cost_model == "chebyshev":
        for size in buckets:
            buckets[size] = chebyshev_truth(buckets[size], threads=args.threads)
    results["cost_model"] = args.cost_model
    results["max_maps_per_size"] = args.max_maps_per_size
    results["shorten"] = args.shorten
    results["downsample"] = args.downsample
    results["alpha"] = "auto" if args.alpha is None else args.alpha
    alphas = {size: alpha_for(args.alpha, size) for size in buckets}
    results["alpha_by_size"] = {size_name(size): a for size, a in alphas.items()}

    per = {}  # (model, size) -> arrays over the bucket
    for name, model in models.items():
        for size, b in buckets.items():
            t0 = time.time()
            e, c, f, c_raw = run_planner(model, b, batch=16, threads=args.threads, shorten=args.shorten,
                                         alpha=alphas[size], cost_model=args.cost_model,
                                         downsample=args.downsample)
            o, x, f = per_problem(b, np.arange(len(b)), e, c, f)
            o_raw, _, _ = per_problem(b, np.arange(len(b)), e, c_raw, f)
            ratio = np.where(f, c / np.maximum(b.opt_dist, 1e-12), np.nan)
            ratio_raw = np.where(f, c_raw / np.maximum(b.opt_dist, 1e-12), np.nan)
            per[(name, size)] = dict(exp_count=e, opt=o, exp=x, found=f, ratio=ratio, seconds=time.time() - t0,
                                     opt_raw=o_raw, ratio_raw=ratio_raw)
            print(f"{name} {size_name(size)}: {len(b)} problems in {time.time() - t0:.1f} s", file=sys.stderr,
                  flush=True)

    def group(label, size, mask_fn):
        b = buckets[size]
        m = mask_fn(b)
        if not m.any():
            return
        g = results["groups"].setdefault(label, {})
        for name in models:
            r = per[(name, size)]
            s = summary(b.map_key[m], r["opt"][m], r["exp"][m], r["found"][m])
            s["mean_expansions"] = round(float(r["exp_count"][m].mean()), 1)
            s["expansions_vs_astar"] = round(float(r["exp_count"][m].sum() / b.astar_exp[m].sum()), 4)
            s["mean_cost_ratio"] = round(float(np.nanmean(r["ratio"][m])), 5)
            s["seconds"] = round(r["seconds"], 1)
            # Neural A*'s own protocol: the search's paths, no shortening (with --shorten 0 the
            # same figures as above). Exp is the search's whatever the shortening.
            raw = summary(b.map_key[m], r["opt_raw"][m], r["exp"][m], r["found"][m])
            s["search_path"] = {"opt": raw["opt"], "opt_ci": raw["opt_ci"], "exp": raw["exp"],
                                "exp_ci": raw["exp_ci"], "hmean": raw["hmean"], "hmean_ci": raw["hmean_ci"],
                                "mean_cost_ratio": round(float(np.nanmean(r["ratio_raw"][m])), 5)}
            g[name] = s
        if args.baseline is not None:
            base = per[(args.baseline, size)]
            for name in models:
                r = per[(name, size)]
                both = m & r["found"] & base["found"]
                g[name]["vs_baseline"] = {
                    "baseline": args.baseline,
                    "expansions": round(float(r["exp_count"][both].sum() / max(base["exp_count"][both].sum(), 1)), 4),
                    "mean_cost_ratio": round(float(np.nanmean(r["ratio"][both]) / np.nanmean(base["ratio"][both])), 5),
                    "search_path_mean_cost_ratio": round(
                        float(np.nanmean(r["ratio_raw"][both]) / np.nanmean(base["ratio_raw"][both])), 5),
                    "problems": int(both.sum()),
                }

    for size, b in buckets.items():
        if size == 32:
            group("mp_032", size, lambda b: np.isin(b.family, [FAMILIES.index(f) for f in MP_FAMILIES]))
        label = shape_label(size)
        group(f"all_{label}", size, lambda b: np.ones(len(b), bool))
        for fam in FAMILIES:
            group(f"{fam}_{label}", size, lambda b, fam=fam: b.family == FAMILIES.index(fam))

    print(f"{'group':28s} " + " ".join(f"{n:>33s}" for n in models))
    for label, g in results["groups"].items():
        cells = [f"{g[n]['opt']:6.1f} {g[n]['exp']:6.1f} {g[n]['hmean']:6.1f} {g[n]['mean_expansions']:6.0f} "
                 f"{g[n]['mean_cost_ratio']:6.3f}" for n in models]
        print(f"{label:28s} " + " ".join(f"{c:>33s}" for c in cells))
    if args.cost_model == "chebyshev":
        print("(Neural A*'s cost model: every move costs 1; Opt against the fewest moves, Exp against the "
              "Chebyshev A*, cost in moves)")
    print("(each cell: Opt Exp Hmean mean-expansions mean-cost/optimal"
          + (f"; paths shortened, lookahead {args.shorten} path cells)" if args.shorten > 0 else
             "; the search's own paths)"))
    if args.shorten > 0:
        print()
        print("Neural A*'s protocol, the search's own paths, beside the shortened ones "
              "(Exp is the search's either way):")
        print(f"{'group':28s} " + " ".join(f"{n:>40s}" for n in models))
        for label, g in results["groups"].items():
            cells = [f"{g[n]['search_path']['opt']:5.1f} {g[n]['search_path']['exp']:5.1f} "
                     f"{g[n]['search_path']['hmean']:5.1f} {g[n]['search_path']['mean_cost_ratio']:6.3f} | "
                     f"{g[n]['opt']:5.1f} {g[n]['hmean']:5.1f} {g[n]['mean_cost_ratio']:6.3f}" for n in models]
            print(f"{label:28s} " + " ".join(f"{c:>40s}" for c in cells))
        print("(each cell: search path Opt Exp Hmean mean-cost/optimal | shortened Opt Hmean mean-cost/optimal)")
    if args.baseline is not None:
        print()
        print(f"against {args.baseline} (problems both solved): expansions ratio (sums), mean cost ratio "
              f"(shortened, search path), success % of each:")
        print(f"{'group':28s} " + " ".join(f"{n:>26s}" for n in models))
        for label, g in results["groups"].items():
            cells = [f"{g[n]['vs_baseline']['expansions']:6.3f} {g[n]['vs_baseline']['mean_cost_ratio']:6.3f} "
                     f"{g[n]['vs_baseline']['search_path_mean_cost_ratio']:6.3f} {g[n]['success']:5.1f}"
                     for n in models]
            print(f"{label:28s} " + " ".join(f"{c:>26s}" for c in cells))
    if args.out:
        args.out.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
