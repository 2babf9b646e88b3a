"""The Python features mirror against the Rust definition (core/src/features.rs)."""

import numpy as np
import pytest

import vitastar_search
from vitastar_train.features import SPECS, build_input


@pytest.mark.parametrize("spec", sorted(SPECS))
# The last two are large enough for the Rust side to fill the geometric channels on two threads
# (one with an odd number of rows).
@pytest.mark.parametrize("h,w,multiple",
                         [(5, 7, 1), (32, 32, 128), (33, 70, 16), (100, 64, 128), (300, 260, 64), (257, 300, 1)])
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


def _walled(rng, h, w):
    """Rooms-like maps: walls 2-4 cells thick with one door each, so that the coarse graph of
    vitastar-v2 has detours and disconnected parts."""
    free = np.ones((h, w), np.uint8)
    for _ in range(4):
        t = int(rng.integers(2, 5))
        if rng.random() < 0.5:
            c = int(rng.integers(0, w - t))
            free[:, c:c + t] = 0
            if rng.random() < 0.9:
                d = int(rng.integers(0, h - 2))
                free[d:d + 2, c:c + t] = 1
        else:
            r = int(rng.integers(0, h - t))
            free[r:r + t, :] = 0
            if rng.random() < 0.9:
                d = int(rng.integers(0, w - 2))
                free[r:r + t, d:d + 2] = 1
    return free


def test_coarse_channels_on_walled_maps_equal_rust():
    from vitastar_train.features import build_batch, coarse_fields

    rng = np.random.default_rng(7)
    detours = disconnected = 0
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(20, 90, 2))
        free = _walled(rng, h, w)
        s = (int(rng.integers(h)), int(rng.integers(w)))
        g = (int(rng.integers(h)), int(rng.integers(w)))
        py = build_input("vitastar-v2", free, s, g, 16)
        rs = vitastar_search.features(free, s, g, "vitastar-v2", 16)
        assert np.array_equal(py, rs), np.abs(py - rs).max()
        assert np.array_equal(build_batch("vitastar-v2", free[None], np.array([s]), np.array([g]), 16)[0], rs)
        ds, _, lsg = coarse_fields(free, s, g, 4)
        if lsg is None:
            disconnected += 1
        else:
            # The coarse length is never shorter than the octile distance between the blocks.
            (sr, sc), (gr, gc) = (s[0] // 4, s[1] // 4), (g[0] // 4, g[1] // 4)
            dy, dx = abs(sr - gr), abs(sc - gc)
            octile = 4 * ((max(dx, dy) - min(dx, dy)) + np.sqrt(2) * min(dx, dy))
            assert lsg >= octile - 1e-9
            detours += lsg > octile + 1e-9
    # The maps exercise both cases the channels distinguish.
    assert detours >= 5 and disconnected >= 2, (detours, disconnected)


@pytest.mark.parametrize("h,w", [(5, 7), (32, 32), (33, 70), (257, 300)])
@pytest.mark.parametrize("factor", [1, 2, 3, 4])
def test_coarsen_equals_rust(h, w, factor):
    from vitastar_train.features import coarsen

    rng = np.random.default_rng(h * 31 + w + factor)
    free = (rng.random((h, w)) > 0.1).astype(np.uint8)
    rs = vitastar_search.coarsen(free, factor)
    py = coarsen(free, factor)
    assert rs.shape == py.shape == (-(-h // factor), -(-w // factor))
    assert np.array_equal(py, rs)
    # Batched maps coarsen each map alone.
    assert np.array_equal(coarsen(np.stack([free, free]), factor)[1], rs)


def test_expand_gives_every_cell_its_coarse_value():
    from vitastar_train.features import expand

    coarse = np.arange(6, dtype=np.float32).reshape(2, 3)
    out = expand(coarse, 2, 3, 5)
    assert out.shape == (3, 5)
    for r in range(3):
        for c in range(5):
            assert out[r, c] == coarse[r // 2, c // 2]
