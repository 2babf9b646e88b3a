"""ONNX export of a guidance model, its manifest, and the onnxruntime-vs-PyTorch check.

    python -m vitastar_train.export --kind vit [--checkpoint ckpt.pt] --out models/vit.onnx

writes ``vit.onnx`` and ``vit.json`` (the manifest the Rust side reads) and checks onnxruntime's
output on the exported file against PyTorch's at several sizes (exit code 1 when the largest
absolute difference exceeds ``--tolerance``).

Export: TorchScript exporter, opset 17, input ``input`` (1, C, H, W) float32 with symbolic H and W
(already padded to the manifest's ``size_multiple``: pad=False semantics), output ``guidance``
(1, 1, H, W) float32 in [1e-6, 1). Works on torch 1.13 and 2.x.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from .features import SPECS, build_input
from .models import build_model, count_parameters

OPSET = 17
INPUT_NAME = "input"
OUTPUT_NAME = "guidance"
MAX_SIDE = 4096


def sha256_of(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_checkpoint(path: Path):
    ck = torch.load(path, map_location="cpu")
    model = build_model(ck["kind"], **ck["config"])
    model.load_state_dict(ck["state_dict"])
    model.eval()
    return model, ck


# Largest attention logit bound for which the export drops softmax's max subtraction: exp stays
# within f32's normal range (e^±87) with a wide margin.
SOFTMAX_BOUND_LIMIT = 60.0


def export(model: torch.nn.Module, out: Path, example_side: int | None = None) -> dict:
    """Writes the ONNX file; returns what the manifest records of the export (for the ViT: the
    attention logit bound, and whether the graph uses the softmax without max subtraction)."""
    if getattr(model, "kind", None) != "vit":
        _export(model, out, example_side)
        return {}
    bound = model.attention_logit_bound()
    bounded = bound <= SOFTMAX_BOUND_LIMIT
    # The graph is exported from a copy with the LayerNorms' affine parts folded into the
    # following linear layers (the same function; fewer operations in tract).
    graph = copy.deepcopy(model)
    graph.fold_layer_norms()
    graph.set_bounded_softmax(bounded)
    _export(graph, out, example_side)
    return {
        "attention_logit_bound": round(bound, 3),
        "softmax": "exp/matmul (no max: |logit| bounded)" if bounded else "Softmax",
        "export_form": "block LayerNorm affine folded into the following linear layers",
    }


def _export(model: torch.nn.Module, out: Path, example_side: int | None) -> None:
    model.eval()
    m = model.size_multiple
    side = example_side or max(m, 128 if m == 1 else m)
    side = -(-side // m) * m
    x = torch.zeros(1, model.config["in_channels"], side, side + m if m > 1 else side + 8)
    options = dict(
        input_names=[INPUT_NAME],
        output_names=[OUTPUT_NAME],
        dynamic_axes={INPUT_NAME: {2: "H", 3: "W"}, OUTPUT_NAME: {2: "H", 3: "W"}},
        opset_version=OPSET,
        do_constant_folding=True,
    )
    # The TorchScript exporter (the default before torch 2.9); a torch 2 without the `dynamo`
    # keyword refuses it with a TypeError and has no other exporter.
    extra = {"dynamo": False} if int(torch.__version__.split(".")[0]) >= 2 else {}
    with torch.no_grad():
        try:
            torch.onnx.export(model, (x,), str(out), **options, **extra)
        except TypeError:
            if not extra:
                raise
            torch.onnx.export(model, (x,), str(out), **options)


def random_problem(rng: np.random.Generator, h: int, w: int):
    free = (rng.random((h, w)) > 0.3).astype(np.uint8)
    cells = np.argwhere(free)
    s, g = cells[rng.choice(len(cells), 2, replace=False)]
    return free, (int(s[0]), int(s[1])), (int(g[0]), int(g[1]))


def check_onnx(model: torch.nn.Module, path: Path, sides=((32, 32), (100, 132), (280, 280)), seed: int = 0) -> float:
    """Largest |onnxruntime − PyTorch| over random problems at the given map sizes (padded to the
    model's multiple with the features layout)."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    spec = model.features
    rng = np.random.default_rng(seed)
    worst = 0.0
    model.eval()
    for h, w in sides:
        free, s, g = random_problem(rng, h, w)
        x = build_input(spec, free, s, g, model.size_multiple)[None]
        (y_ort,) = sess.run([OUTPUT_NAME], {INPUT_NAME: x})
        with torch.no_grad():
            y_pt = model(torch.from_numpy(x)).numpy()
        if y_ort.shape != y_pt.shape:
            raise RuntimeError(f"shape mismatch at {h}x{w}: onnxruntime {y_ort.shape}, torch {y_pt.shape}")
        worst = max(worst, float(np.abs(y_ort - y_pt).max()))
    return worst


GOLDEN_SHAPE = (70, 100)


def write_golden(model: torch.nn.Module, onnx_path: Path, seed: int = 7) -> Path:
    """`<name>.golden.json`: one problem on a 70x100 map (not a multiple, so padding and cropping
    are exercised) and PyTorch's cropped guidance output, for checking another runtime (tract)
    end to end: build the input with core/src/features.rs, run, crop, compare (|diff| <= 1e-5)."""
    rng = np.random.default_rng(seed)
    h, w = GOLDEN_SHAPE
    free, s, g = random_problem(rng, h, w)
    x = build_input(model.features, free, s, g, model.size_multiple)[None]
    with torch.no_grad():
        y = model(torch.from_numpy(x))[0, 0, :h, :w].numpy()
    golden = {
        "model": onnx_path.name,
        "features": model.features,
        "size_multiple": model.size_multiple,
        "height": h,
        "width": w,
        "start": {"row": s[0], "col": s[1]},
        "goal": {"row": g[0], "col": g[1]},
        "free_rows": ["".join("1" if v else "0" for v in row) for row in free],
        "guidance": [float(f"{v:.8g}") for v in y.reshape(-1)],
        "tolerance": 1e-5,
    }
    path = onnx_path.with_suffix(".golden.json")
    path.write_text(json.dumps(golden) + "\n")
    return path


def write_manifest(model: torch.nn.Module, onnx_path: Path, extra: dict | None = None) -> Path:
    spec = model.features
    manifest = {
        "name": onnx_path.stem,
        "kind": model.kind,
        "file": onnx_path.name,
        "sha256": sha256_of(onnx_path),
        "opset": OPSET,
        "input_name": INPUT_NAME,
        "input_shape": ["1", str(SPECS[spec]), "H", "W"],
        "channels": SPECS[spec],
        "features": spec,
        "feature_layout": "core/src/features.rs",
        "pad": "bottom/right to size_multiple; values as documented per channel in core/src/features.rs",
        "size_multiple": model.size_multiple,
        "max_side": MAX_SIDE,
        "positional": "convolutional (no table)" if model.kind == "vit" else "none (fully convolutional)",
        "output_name": OUTPUT_NAME,
        "output_shape": ["1", "1", "H", "W"],
        "output_range": "[1e-6, 1)",
        "alpha": 0.5,
        "architecture": model.config,
        "parameters": count_parameters(model),
        "trained": False,
    }
    if extra:
        manifest.update(extra)
    path = onnx_path.with_suffix(".json")
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=["vit", "cnn"], help="model kind (untrained weights when no --checkpoint)")
    ap.add_argument("--checkpoint", type=Path, help="a training checkpoint (.pt) to export")
    ap.add_argument("--config", default="{}",
                    help="model config as JSON, for untrained weights (--kind; default: the model's defaults)")
    ap.add_argument("--out", type=Path, required=True, help="output .onnx path; the manifest goes beside it (.json)")
    ap.add_argument("--seed", type=int, default=0, help="seed of untrained weights and of the check inputs (default 0)")
    ap.add_argument("--tolerance", type=float, default=1e-4,
                    help="largest allowed |onnxruntime − torch| (default 1e-4)")
    ap.add_argument("--manifest-extra", type=Path, help="JSON object merged into the manifest (training summary)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    extra = {}
    if args.checkpoint:
        model, ck = load_checkpoint(args.checkpoint)
        extra["trained"] = True
        extra["training"] = ck.get("summary", {})
    elif args.kind:
        model = build_model(args.kind, **json.loads(args.config))
        model.eval()
    else:
        ap.error("give --kind or --checkpoint")
    if args.manifest_extra:
        extra.update(json.loads(args.manifest_extra.read_text()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    extra.update(export(model, args.out))
    # Against the training-time forward (plain softmax): the exported graph must be the same
    # function whichever form it took.
    diff = check_onnx(model, args.out, seed=args.seed)
    extra["onnxruntime_max_abs_diff"] = diff
    gpath = write_golden(model, args.out)
    extra["golden"] = gpath.name
    mpath = write_manifest(model, args.out, extra)
    print(f"exported {args.out} ({args.out.stat().st_size} bytes) and {mpath} in {time.time() - t0:.1f} s; "
          f"max |onnxruntime - torch| = {diff:.3g}")
    if not diff <= args.tolerance:
        print(f"error: onnxruntime differs from torch by {diff} > {args.tolerance}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
