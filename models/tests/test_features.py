"""The Python features mirror against the Rust definition (core/src/features.rs)."""

import numpy as np
import pytest

import vitastar_search
from vitastar_train.features import SPECS, build_input


@pytest.mark.parametrize("spec", sorted(SPECS))
@pytest.mark.parametrize("h,w,multiple", [(5, 7, 1), (32, 32, 128), (33, 70, 16), (100, 64, 128)])
def test_python_features_equal_rust(spec, h, w, multiple):
    rng = np.random.default_rng(h * 1000 + w)
    for _ in range(3):
        free = (rng.random((h, w)) > 0.3).astype(np.uint8)
        s = (int(rng.integers(h)), int(rng.integers(w)))
        g = (int(rng.integers(h)), int(rng.integers(w)))
        py = build_input(spec, free, s, g, multiple)
        rs = vitastar_search.features(free, s, g, spec, multiple)
        assert py.shape == rs.shape == (SPECS[spec], -(-h // multiple) * multiple, -(-w // multiple) * multiple)
        assert py.dtype == rs.dtype == np.float32
        assert np.array_equal(py, rs), np.abs(py - rs).max()


def test_errors():
    free = np.ones((4, 4), np.uint8)
    with pytest.raises(ValueError, match="unknown feature spec"):
        build_input("rgb", free, (0, 0), (1, 1), 1)
    with pytest.raises(ValueError, match="unknown feature spec"):
        vitastar_search.features(free, (0, 0), (1, 1), "rgb", 1)
    with pytest.raises(ValueError, match="outside"):
        build_input("vitastar-v1", free, (4, 0), (1, 1), 1)
    with pytest.raises(ValueError, match="outside"):
        vitastar_search.features(free, (4, 0), (1, 1), "vitastar-v1", 1)
    with pytest.raises(ValueError, match="multiple"):
        vitastar_search.features(free, (0, 0), (1, 1), "vitastar-v1", 0)
