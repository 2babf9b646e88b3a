"""End-to-end training smoke test: generate a few maps with the project's dataset generator,
train each model a few steps through the fast search, export it, and check onnxruntime against
PyTorch on the exported file."""

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

TRAINING = Path(__file__).resolve().parents[1]
ROOT = TRAINING.parent


def datagen_cmd():
    exe = os.environ.get("VITASTAR_DATAGEN")
    if exe:
        return shlex.split(exe)
    return ["cargo", "run", "-q", "-p", "vitastar-datagen", "--"]


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    cmd = datagen_cmd() + ["--out", str(out), "--sizes", "32", "--counts", "32=6/2/2",
                           "--families", "forest,mazes,indoor", "--threads", "1"]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr
    files = sorted(f.name for f in out.glob("*.npz"))
    assert "forest_032_train.npz" in files and "indoor_032_val.npz" in files, files
    return out


def run(args, **kw):
    p = subprocess.run([sys.executable, "-m", *args], cwd=TRAINING, capture_output=True, text=True, timeout=1200, **kw)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


@pytest.mark.parametrize("kind", ["vit", "cnn"])
def test_train_export_check(tiny_data, tmp_path, kind):
    from vitastar_train.export import load_checkpoint, sha256_of
    from vitastar_train.models import build_model

    run_dir = tmp_path / "run"
    run(["vitastar_train.train", "--kind", kind, "--data", str(tiny_data), "--out", str(run_dir),
         "--max-steps", "4", "--sizes", "32", "--batch", "32:6", "--val-every", "1e9", "--val-maps", "2",
         "--seed", "5"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["steps"] == 4 and summary["samples"] == 24
    # The untrained weights were scored once first, as the baseline, and never kept as best.pt.
    first = json.loads((run_dir / "log.jsonl").read_text().splitlines()[0])
    assert first["baseline"] is True and first["step"] == 0 and first["val"]["problems"] > 0
    assert summary["initial_val_hmean"] == first["val"]["hmean"]
    assert 0.0 <= summary["best_val_hmean"] <= 100.0
    log = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    assert np.isfinite(log[-1]["loss"]) and log[-1]["val"]["problems"] > 0

    # Training changed the weights (same seed, same initialisation).
    model, ck = load_checkpoint(run_dir / "best.pt")
    torch.manual_seed(5)
    init = build_model(kind, **ck["config"])
    changed = [k for k, v in init.state_dict().items()
               if v.dtype.is_floating_point and not torch.equal(v, ck["state_dict"][k])]
    assert changed, "no parameter moved after 4 steps"

    onnx_path = tmp_path / f"{kind}.onnx"
    run(["vitastar_train.export", "--checkpoint", str(run_dir / "best.pt"), "--out", str(onnx_path),
         "--tolerance", "1e-4"])
    manifest = json.loads(onnx_path.with_suffix(".json").read_text())
    assert manifest["sha256"] == sha256_of(onnx_path)
    assert manifest["trained"] is True and manifest["onnxruntime_max_abs_diff"] <= 1e-4
    assert manifest["size_multiple"] == model.size_multiple

    # Independent check here too: onnxruntime vs torch on a fresh non-square input.
    import onnxruntime as ort

    from vitastar_train.features import build_input
    from vitastar_train.models import FEATURES

    rng = np.random.default_rng(1)
    free = (rng.random((40, 70)) > 0.3).astype(np.uint8)
    x = build_input(FEATURES[kind], free, (1, 2), (38, 60), model.size_multiple)[None]
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    (y,) = sess.run([manifest["output_name"]], {manifest["input_name"]: x})
    with torch.no_grad():
        y_pt = model(torch.from_numpy(x)).numpy()
    assert y.shape == (1, 1) + x.shape[2:]
    assert np.abs(y - y_pt).max() <= 1e-4
    assert (y > 0).all() and (y <= 1).all()


def test_evaluate_scores_constant_guidance_as_weighted_astar(tiny_data, tmp_path):
    out = tmp_path / "eval.json"
    # alpha 0.5: with it a constant guidance is an A* (1) or a weighted A* (0.5).
    run(["vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val", "--model", "plain=const:1",
         "--model", "wastar=const:0.5", "--threads", "1", "--alpha", "0.5", "--out", str(out)])
    g = json.loads(out.read_text())["groups"]["all_032"]
    # Guidance 1 everywhere orders nodes as plain A* does (up to ties, which the guided search's
    # float keys and the exact A*'s step counts break apart differently): every path optimal.
    assert g["plain"]["opt"] == 100.0 and g["plain"]["mean_cost_ratio"] == 1.0
    # 0.5 is a weighted A* (weight 2 on the heuristic): fewer expansions, never a better path.
    assert g["wastar"]["mean_expansions"] < min(g["astar"]["mean_expansions"], g["plain"]["mean_expansions"])
    assert g["wastar"]["mean_cost_ratio"] >= 1.0
    p = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                        "--model", "bad=const:0"], cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert p.returncode != 0 and "a constant guidance must be in (0, 1], got 0.0" in p.stderr


@pytest.mark.parametrize("extra", [["--loss", "quantile", "--quantile", "0.7"], ["--dilate-gt", "--path-weight", "5"],
                                   ["--loss", "excess", "--excess-scale", "1.5"]])
def test_train_loss_options_train(tiny_data, tmp_path, extra):
    from vitastar_train.export import load_checkpoint
    from vitastar_train.models import build_model

    run_dir = tmp_path / "run"
    run(["vitastar_train.train", "--kind", "cnn", "--data", str(tiny_data), "--out", str(run_dir), "--max-steps", "3",
         "--sizes", "32", "--batch", "32:6", "--val-every", "1e9", "--val-maps", "2", "--seed", "5", *extra])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["steps"] == 3
    assert summary["args"]["loss"] == (extra[1] if extra[0] == "--loss" else "search")
    log = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    assert np.isfinite(log[-1]["loss"]) and log[-1]["loss"] > 0
    _, ck = load_checkpoint(run_dir / "best.pt")
    torch.manual_seed(5)
    init = build_model("cnn", **ck["config"])
    assert any(not torch.equal(v, ck["state_dict"][k]) for k, v in init.state_dict().items()
               if v.dtype.is_floating_point), "no parameter moved"


def test_cosine_schedule_decays_over_the_budget(tiny_data, tmp_path):
    lrs = {}
    for schedule in ("constant", "cosine"):
        run_dir = tmp_path / schedule
        run(["vitastar_train.train", "--kind", "cnn", "--data", str(tiny_data), "--out", str(run_dir),
             "--minutes", "0.08", "--sizes", "32", "--batch", "32:6", "--val-every", "1e9", "--val-maps", "2",
             "--lr", "1e-3", "--schedule", schedule])
        log = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
        lrs[schedule] = log[-1]["lr"]
    # The last record is written after the budget ran out: the cosine has reached (nearly) 0.
    assert lrs["constant"] == 1e-3
    assert 0.0 <= lrs["cosine"] < 1e-4, lrs


def test_vit_features_follow_the_checkpoint_config():
    from vitastar_train.models import build_model

    assert build_model("vit").features == "vitastar-v2" and build_model("vit").config["in_channels"] == 9
    assert build_model("vit", in_channels=7).features == "vitastar-v1"  # a checkpoint of the 7-channel layout
    with pytest.raises(ValueError, match="vitastar-v2 has 9 channels, the config says in_channels=7"):
        build_model("vit", in_channels=7, features="vitastar-v2")
    with pytest.raises(ValueError, match="the ViT takes vitastar-v1 or vitastar-v2 features, not 'nastar-v1'"):
        build_model("vit", features="nastar-v1")


def test_train_refuses_bad_loss_parameters(tiny_data, tmp_path):
    for extra, msg in ((["--loss", "quantile", "--quantile", "1.5"], "--quantile must be in (0, 1), got 1.5"),
                       (["--path-weight", "0"], "--path-weight must be positive, got 0.0"),
                       (["--loss", "quantile", "--dilate-gt"], "--loss quantile takes neither"),
                       (["--loss", "excess", "--excess-scale", "0"], "--excess-scale must be positive, got 0.0")):
        p = subprocess.run([sys.executable, "-m", "vitastar_train.train", "--kind", "cnn", "--data", str(tiny_data),
                            "--out", str(tmp_path / "r"), *extra], cwd=TRAINING, capture_output=True, text=True,
                           timeout=600)
        assert p.returncode == 2 and msg in p.stderr, p.stderr


def test_evaluate_takes_the_planners_alpha_by_map_size(tiny_data, tmp_path):
    import vitastar_search

    # The core's rule, through the extension: 0.2 up to 112 cells a side, 0.5 from 128.
    assert vitastar_search.alpha_for_size(32, 32) == 0.2
    assert vitastar_search.alpha_for_size(64, 40) == 0.2
    assert vitastar_search.alpha_for_size(128, 128) == 0.5
    assert vitastar_search.alpha_for_size(112, 96) == 0.2
    assert abs(vitastar_search.alpha_for_size(120, 120) - (0.2 + 0.3 * np.log2(120 / 112) / np.log2(128 / 112))) < 1e-12
    res = {}
    for name, extra in (("auto", []), ("fixed", ["--alpha", "0.2"]), ("half", ["--alpha", "0.5"])):
        out = tmp_path / f"{name}.json"
        run(["vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val", "--model", "w=const:0.5",
             "--threads", "1", "--out", str(out), *extra])
        res[name] = json.loads(out.read_text())
    assert res["auto"]["alpha"] == "auto" and res["auto"]["alpha_by_size"] == {"32": 0.2}
    assert res["fixed"]["alpha"] == 0.2 and res["half"]["alpha_by_size"] == {"32": 0.5}
    auto, fixed, half = ({m: v for m, v in res[k]["groups"]["all_032"]["w"].items() if m != "seconds"}
                         for k in ("auto", "fixed", "half"))
    assert auto == fixed
    assert auto["mean_expansions"] != half["mean_expansions"]
    for bad, msg in (("1.5", "alpha must be in [0, 1], got 1.5"), ("x", "alpha must be \"auto\" or a number")):
        p = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                            "--alpha", bad], cwd=TRAINING, capture_output=True, text=True, timeout=600)
        assert p.returncode == 2 and msg in p.stderr, p.stderr


def test_evaluate_path_oracle_is_optimal_with_fewer_expansions(tiny_data, tmp_path):
    out = tmp_path / "eval.json"
    run(["vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val", "--model", "oracle=oracle:0.1",
         "--model", "band=oracle-band:0.1", "--model", "excess=oracle-excess:0.5",
         "--model", "blurred=oracle-excess-blur:0.5,3",
         "--threads", "1", "--alpha", "0.5", "--out", str(out)])
    g = json.loads(out.read_text())["groups"]["all_032"]
    # The blurred oracle still reaches every goal, never with a path better than optimal.
    assert g["band"]["success"] == 100.0 and g["band"]["mean_cost_ratio"] >= 1.0
    # A cost of 0.1 on the stored optimal path and 1 elsewhere leads the search along that path.
    assert g["oracle"]["opt"] == 100.0 and g["oracle"]["mean_cost_ratio"] == 1.0
    assert g["oracle"]["mean_expansions"] < 0.8 * g["astar"]["mean_expansions"]
    # The excess-length target (low on every optimal path) keeps almost every path optimal with
    # fewer expansions still than the single stored path.
    assert g["excess"]["opt"] >= 95.0 and g["excess"]["mean_cost_ratio"] < 1.001
    assert g["excess"]["mean_expansions"] < g["oracle"]["mean_expansions"]
    assert g["blurred"]["success"] == 100.0 and g["blurred"]["mean_cost_ratio"] >= 1.0
    assert g["blurred"]["opt"] < g["excess"]["opt"] or g["blurred"]["mean_expansions"] > g["excess"]["mean_expansions"]
    p = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                        "--model", "bad=oracle:2"], cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert p.returncode != 0 and "the oracle's path value must be in (0, 1], got 2.0" in p.stderr
    p = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                        "--model", "bad=oracle-excess:-1"], cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert p.returncode != 0 and "the excess oracle's length scale must be positive, got -1.0" in p.stderr
    p = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                        "--model", "bad=oracle-excess-blur:0.5,2"], cwd=TRAINING, capture_output=True, text=True,
                       timeout=600)
    assert p.returncode != 0 and "the excess oracle's blur must be an odd number of cells, got 2" in p.stderr
