"""The shipped models: checksums, manifests, and that they run at any multiple up to 1024x1024."""

import hashlib
import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest

from vitastar_train.features import SPECS, build_input

MODELS = Path(__file__).resolve().parents[2] / "models"


def test_sha256sums_match():
    lines = (MODELS / "SHA256SUMS").read_text().split("\n")
    entries = [line.split() for line in lines if line.strip()]
    assert {name for _, name in entries} >= {"vit.onnx", "cnn.onnx", "vit.json", "cnn.json"}
    for digest, name in entries:
        assert hashlib.sha256((MODELS / name).read_bytes()).hexdigest() == digest, name


@pytest.mark.parametrize("name", ["vit", "cnn"])
def test_manifest_and_graph(name):
    m = json.loads((MODELS / f"{name}.json").read_text())
    path = MODELS / m["file"]
    assert hashlib.sha256(path.read_bytes()).hexdigest() == m["sha256"]
    g = onnx.load(str(path))
    onnx.checker.check_model(g)
    assert [i.name for i in g.graph.input] == [m["input_name"]]
    assert [o.name for o in g.graph.output] == [m["output_name"]]
    dims = g.graph.input[0].type.tensor_type.shape.dim
    assert dims[1].dim_value == m["channels"] == SPECS[m["features"]]
    assert dims[2].dim_param and dims[3].dim_param, "H and W must be symbolic"
    assert any(o.version == m["opset"] for o in g.opset_import)


@pytest.mark.parametrize("name", ["vit", "cnn"])
@pytest.mark.parametrize("h,w", [(32, 32), (280, 360), (1024, 1024)])
def test_runs_at_any_size(name, h, w):
    m = json.loads((MODELS / f"{name}.json").read_text())
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(MODELS / m["file"]), so, providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(h + w)
    free = (rng.random((h, w)) > 0.2).astype(np.uint8)
    x = build_input(m["features"], free, (0, 0), (h - 1, w - 1), m["size_multiple"])[None]
    (y,) = sess.run([m["output_name"]], {m["input_name"]: x})
    assert y.shape == (1, 1) + x.shape[2:]
    assert np.isfinite(y).all() and (y >= 1e-6).all() and (y <= 1).all()


@pytest.mark.parametrize("name", ["vit", "cnn"])
def test_golden_file_matches_onnxruntime(name):
    m = json.loads((MODELS / f"{name}.json").read_text())
    g = json.loads((MODELS / m["golden"]).read_text())
    h, w = g["height"], g["width"]
    free = np.array([[c == "1" for c in row] for row in g["free_rows"]], dtype=np.uint8)
    assert free.shape == (h, w)
    x = build_input(g["features"], free, (g["start"]["row"], g["start"]["col"]), (g["goal"]["row"], g["goal"]["col"]),
                    g["size_multiple"])[None]
    sess = ort.InferenceSession(str(MODELS / m["file"]), providers=["CPUExecutionProvider"])
    (y,) = sess.run([m["output_name"]], {m["input_name"]: x})
    expected = np.array(g["guidance"], dtype=np.float32).reshape(h, w)
    assert np.abs(y[0, 0, :h, :w] - expected).max() <= g["tolerance"]
