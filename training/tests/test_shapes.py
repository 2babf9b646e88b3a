"""Rectangular maps and the sites families end to end: the generator's files load as buckets
keyed by shape, a model trains on a rectangular bucket, and evaluate scores them per family with
the search paths beside the shortened ones and the comparison with a baseline."""

import json
import subprocess
import sys

import numpy as np
import pytest
from test_smoke import ROOT, TRAINING, datagen_cmd, run


@pytest.fixture(scope="module")
def site_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("sites")
    cmd = datagen_cmd() + ["--out", str(out), "--families", "arena,corridors,forest", "--sizes", "32,32x64",
                           "--counts", "32=3/2/0,32x64=4/2/0", "--splits", "train,val", "--threads", "1"]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr
    assert "forest: draws square maps only, skipped for 32x64" in p.stdout, p.stdout
    return out


def test_buckets_are_keyed_by_shape(site_data):
    from vitastar_train.data import FAMILIES, load_split, parse_shape, shape_label

    val = load_split(site_data, "val")
    assert list(val) == [32, (32, 64)]
    b = val[(32, 64)]
    assert (b.height, b.width) == (32, 64) and b.free.shape[1:] == (32, 64)
    assert sorted({FAMILIES[f] for f in b.family}) == ["arena", "corridors"]
    assert len(b) == 2 * 2 * 15
    assert sorted({FAMILIES[f] for f in val[32].family}) == ["arena", "corridors", "forest"]
    rows, cols = b.starts[:, 0], b.starts[:, 1]
    assert (b.free[np.arange(len(b)), rows, cols] == 1).all()
    assert parse_shape("64x192") == (64, 192) and parse_shape("64") == 64 and parse_shape("64x64") == 64
    assert shape_label((64, 192)) == "064x192" and shape_label(32) == "032"
    only = load_split(site_data, "val", sizes=[(32, 64)], families=["arena"])
    assert list(only) == [(32, 64)] and len(only[(32, 64)]) == 2 * 15


def test_train_on_a_rectangular_bucket(site_data, tmp_path):
    run_dir = tmp_path / "run"
    run(["vitastar_train.train", "--kind", "vit", "--data", str(site_data), "--out", str(run_dir), "--max-steps", "3",
         "--sizes", "32x64", "--size-weights", "32x64:1", "--batch", "32x64:4", "--val-every", "1e9",
         "--val-maps", "1", "--loss", "excess", "--seed", "3"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["steps"] == 3 and summary["samples"] == 12
    assert summary["steps_per_size"] == {"032x064": 3}


def test_evaluate_per_family_with_a_baseline(site_data, tmp_path):
    out = tmp_path / "eval.json"
    p = run(["vitastar_train.evaluate", "--data", str(site_data), "--split", "val", "--model", "wastar=const:0.5",
             "--model", "half=const:0.25", "--baseline", "wastar", "--families", "arena,corridors",
             "--threads", "1", "--out", str(out)])
    res = json.loads(out.read_text())
    assert res["alpha_by_size"] == {"32": 0.2, "032x064": 0.2}
    assert {"arena_032", "corridors_032x064", "all_032x064"} <= set(res["groups"])
    assert "forest_032" not in res["groups"]
    g = res["groups"]["arena_032x064"]
    assert g["wastar"]["vs_baseline"]["expansions"] == 1.0
    assert g["wastar"]["vs_baseline"]["mean_cost_ratio"] == 1.0
    assert g["astar"]["vs_baseline"]["expansions"] > 1.0, "plain A* expands more than the weighted one"
    assert g["astar"]["search_path"]["opt"] == 100.0 and g["astar"]["search_path"]["exp"] == 0.0
    for name in ("wastar", "half"):
        sp = g[name]["search_path"]
        assert sp["exp"] == g[name]["exp"], "the shortening expands nothing"
        assert sp["opt"] <= g[name]["opt"] and sp["mean_cost_ratio"] >= g[name]["mean_cost_ratio"]
    assert "Neural A*'s protocol, the search's own paths, beside the shortened ones" in p.stdout
    assert "against wastar (problems both solved)" in p.stdout
    # The per-family table: A* never meets the target against the weighted A* (it expands more).
    table = tmp_path / "t.txt"
    t = run(["vitastar_train.family_report", str(out), "--model", "astar", "--baseline", "wastar",
             "--data-command", "datagen X", "--out", str(table)])
    text = table.read_text()
    assert text == t.stdout and text.startswith("Data: `datagen X`\nEvaluation: `python -m vitastar_train.evaluate")
    row = next(line for line in text.splitlines() if line.startswith("| arena_032x064 |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[1:3] == ["2", "30"] and cells[-1] == "no"
    assert cells[5] == f"{g['astar']['vs_baseline']['expansions']:.3f}"
    assert "astar meets the target on 0 of 4 groups." in text
    assert "| all_032x064 |" in text and "| corridors_032 |" in text
    bad = subprocess.run([sys.executable, "-m", "vitastar_train.family_report", str(out), "--baseline", "half"],
                         cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert bad.returncode == 1 and "'vit' is not a model of" in bad.stderr, bad.stderr
    # The sweep: the pooled groups of two runs side by side, the numbers of their JSON.
    out5 = tmp_path / "eval5.json"
    run(["vitastar_train.evaluate", "--data", str(site_data), "--split", "val", "--model", "wastar=const:0.5",
         "--model", "half=const:0.25", "--baseline", "wastar", "--families", "arena,corridors",
         "--threads", "1", "--alpha", "0.5", "--out", str(out5)])
    sw = run(["vitastar_train.family_report", "--sweep", f"auto={out}", "--sweep", f"a0.5={out5}",
              "--model", "half"]).stdout
    h5 = json.loads(out5.read_text())["groups"]["all_032x064"]["half"]["hmean"]
    hmean = sw[:sw.index("half expansions / A*'s:")]
    header = next(line for line in hmean.splitlines() if line.startswith("| run |"))
    col = [c.strip() for c in header.split("|")[1:-1]].index("all_032x064")
    row = next(line for line in hmean.splitlines() if line.startswith("| a0.5 |"))
    assert [c.strip() for c in row.split("|")[1:-1]][col] == f"{h5:.1f}"
    assert "| auto |" in hmean and "half expansions / the baseline's:" in sw
    no_eq = subprocess.run([sys.executable, "-m", "vitastar_train.family_report", "--sweep", str(out)],
                           cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert no_eq.returncode == 1 and "--sweep takes LABEL=FILE" in no_eq.stderr, no_eq.stderr
    # Without shortening the search's paths are the reported ones.
    out0 = tmp_path / "eval0.json"
    run(["vitastar_train.evaluate", "--data", str(site_data), "--split", "val", "--model", "wastar=const:0.5",
         "--sizes", "32x64", "--shorten", "0", "--threads", "1", "--out", str(out0)])
    g0 = json.loads(out0.read_text())["groups"]["all_032x064"]["wastar"]
    assert (g0["search_path"]["opt"], g0["search_path"]["hmean"]) == (g0["opt"], g0["hmean"])
    for bad, msg in ((["--baseline", "nope"], "--baseline 'nope' is not one of the models"),
                     (["--families", "jungle"], "unknown family 'jungle'")):
        q = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(site_data), "--split", "val",
                            *bad], cwd=TRAINING, capture_output=True, text=True, timeout=600)
        assert q.returncode == 2 and msg in q.stderr, q.stderr


def test_features_of_a_rectangular_map_match_the_rust_definition():
    import vitastar_search
    from vitastar_train.features import build_input

    rng = np.random.default_rng(0)
    free = (rng.random((40, 100)) > 0.2).astype(np.uint8)
    free[3, 5] = free[35, 90] = 1
    for spec in ("vitastar-v2", "nastar-v1"):
        native = vitastar_search.features(free, (3, 5), (35, 90), spec, 64)
        mirror = build_input(spec, free, (3, 5), (35, 90), 64)
        assert native.shape[1:] == (64, 128), "each side padded to the size multiple on its own"
        assert np.array_equal(native, mirror), spec


def test_evaluate_downsampled_guidance_runs_the_network_on_the_coarse_map(site_data, tmp_path):
    """evaluate --downsample K: the network sees the map K times coarser (features.coarsen), the
    search the full map; K is recorded, and the guidance each cell gets is its coarse cell's."""
    from vitastar_train.data import load_split
    from vitastar_train.evaluate import OnnxModel
    from vitastar_train.metrics import predict

    vit = ROOT / "models" / "vit.onnx"
    out = tmp_path / "ds2.json"
    run(["vitastar_train.evaluate", "--data", str(site_data), "--split", "val", "--model", f"vit={vit}",
         "--sizes", "32x64", "--downsample", "2", "--threads", "1", "--out", str(out)])
    res = json.loads(out.read_text())
    assert res["downsample"] == 2 and res["groups"]["all_032x064"]["vit"]["success"] == 100.0
    b = load_split(site_data, "val", sizes=[(32, 64)])[(32, 64)]
    g = predict(OnnxModel(vit), b, np.arange(2), downsample=2)
    assert g.shape == (2, 32, 64)
    assert np.array_equal(g[:, 0::2, 0::2], g[:, 1::2, 1::2]), "one value per 2x2 block"
    bad = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(site_data), "--split", "val",
                          "--downsample", "0"], cwd=TRAINING, capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "--downsample must be at least 1, got 0" in bad.stderr, bad.stderr
