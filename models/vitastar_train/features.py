"""The guidance-model input tensor, mirrored exactly from ``core/src/features.rs`` (the one
definition; read its module docs for the layout). A test compares the two element by element
through the ``vitastar_search.features`` binding.
"""

from __future__ import annotations

import math

import numpy as np

SPECS = {"nastar-v1": 2, "vitastar-v1": 7}
SQRT2 = math.sqrt(2.0)


def round_up(n: int, m: int) -> int:
    return -(-n // m) * m


def _octile(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    lo = np.minimum(dx, dy)
    hi = np.maximum(dx, dy)
    return (hi - lo) + SQRT2 * lo


def build_input(spec: str, free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], multiple: int) -> np.ndarray:
    """(C, H', W') float32 input for a map `free` (H, W; non-zero = free), start and goal given as
    (row, col), padded at the bottom/right to multiples of `multiple`."""
    if spec not in SPECS:
        raise ValueError(f"unknown feature spec {spec!r} (known: {', '.join(SPECS)})")
    if multiple < 1:
        raise ValueError(f"the size multiple must be at least 1, got {multiple}")
    h, w = free.shape
    for which, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"{which} cell (row {r}, col {c}) is outside the {w}x{h} map")
    ph, pw = round_up(h, multiple), round_up(w, multiple)
    x = np.zeros((SPECS[spec], ph, pw), dtype=np.float32)
    x[0, :h, :w] = (free != 0).astype(np.float32)
    (sr, sc), (gr, gc) = start, goal
    if spec == "nastar-v1":
        x[1, sr, sc] = 1.0
        x[1, gr, gc] = 1.0
        return x
    x[1, sr, sc] = 1.0
    x[2, gr, gc] = 1.0
    rows = np.arange(ph, dtype=np.float64)[:, None]
    cols = np.arange(pw, dtype=np.float64)[None, :]
    dsg = float(_octile(np.float64(abs(sc - gc)), np.float64(abs(sr - gr))))
    d = dsg + 1.0
    dvs = _octile(np.abs(cols - sc), np.abs(rows - sr))
    dvg = _octile(np.abs(cols - gc), np.abs(rows - gr))
    x[3] = np.maximum(1.0 - (dvs + dvg - dsg) / d, 0.0)
    ex = np.broadcast_to(gc - cols, (ph, pw))
    ey = np.broadcast_to(gr - rows, (ph, pw))
    norm = np.maximum(np.sqrt(ex * ex + ey * ey), 1.0)
    x[4] = ex / norm
    x[5] = ey / norm
    x[6] = np.minimum(dvg / d, 2.0) / 2.0
    return x


def build_batch(spec: str, free: np.ndarray, starts: np.ndarray, goals: np.ndarray, multiple: int) -> np.ndarray:
    """(B, C, H', W') inputs for a batch of maps (B, H, W) with starts/goals (B, 2) as (row, col)."""
    return np.stack([build_input(spec, free[i], tuple(starts[i]), tuple(goals[i]), multiple) for i in range(len(free))])
