"""The guidance-model input tensor, mirrored exactly from ``core/src/features.rs`` (the one
definition; read its module docs for the layout). A test compares the two element by element
through the ``vitastar_search.features`` binding.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

SPECS = {"nastar-v1": 2, "vitastar-v1": 7, "vitastar-v2": 9}
BLOCK = 4  # the coarse block side of vitastar-v2, in cells
SQRT2 = math.sqrt(2.0)


def round_up(n: int, m: int) -> int:
    return -(-n // m) * m


def _octile(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    lo = np.minimum(dx, dy)
    hi = np.maximum(dx, dy)
    return (hi - lo) + SQRT2 * lo


def build_input(
    spec: str, free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], multiple: int
) -> np.ndarray:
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
    if spec == "vitastar-v2":
        ds, dg, lsg = coarse_fields(free, start, goal, BLOCK)
        n = (lsg if lsg is not None else dsg) + BLOCK
        with np.errstate(invalid="ignore"):
            corridor = np.where(np.isfinite(ds + dg) & (lsg is not None),
                                np.maximum(1.0 - (ds + dg - (lsg or 0.0)) / n, 0.0), 0.0)
            rel = np.where(np.isfinite(dg), np.minimum(dg / n, 2.0) / 2.0, 1.0)
        x[7] = 0.0
        x[8] = 1.0
        x[7, :h, :w] = np.kron(corridor, np.ones((BLOCK, BLOCK)))[:h, :w]
        x[8, :h, :w] = np.kron(rel, np.ones((BLOCK, BLOCK)))[:h, :w]
    return x


def coarse_fields(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], block: int):
    """The coarse geodesic lengths of ``core/src/features/coarse.rs`` (its docs define them):
    (Ds, Dg) as float64 arrays over the blocks (inf = unreachable) and L = Ds at the goal's block
    (None when disconnected). Plain Python: the reference the Rust code is tested against."""
    f = free != 0
    h, w = f.shape
    bh, bw = -(-h // block), -(-w // block)
    has = np.zeros((bh, bw), dtype=bool)
    for bi in range(bh):
        for bj in range(bw):
            has[bi, bj] = f[bi * block:(bi + 1) * block, bj * block:(bj + 1) * block].any()
    edges: dict[tuple[int, int], list[tuple[tuple[int, int], int]]] = {(i, j): [] for i in range(bh) for j in range(bw)}

    def join(a, b, kind):
        edges[a].append((b, kind))
        edges[b].append((a, kind))

    for bi in range(bh):
        for bj in range(bw):
            if not has[bi, bj]:
                continue
            r0, r1 = bi * block, min((bi + 1) * block, h)
            c0, c1 = bj * block, min((bj + 1) * block, w)
            if bj + 1 < bw and (f[r0:r1, c1 - 1] & f[r0:r1, c1]).any():
                join((bi, bj), (bi, bj + 1), 0)
            if bi + 1 < bh and (f[r1 - 1, c0:c1] & f[r1, c0:c1]).any():
                join((bi, bj), (bi + 1, bj), 0)
            if bi + 1 < bh:
                r, n = r1 - 1, r1
                if bj + 1 < bw:
                    c, m = c1 - 1, c1
                    if f[r, c] and f[n, m] and f[r, m] and f[n, c]:
                        join((bi, bj), (bi + 1, bj + 1), 1)
                if bj > 0:
                    c, m = c0, c0 - 1
                    if f[r, c] and f[n, m] and f[r, m] and f[n, c]:
                        join((bi, bj), (bi + 1, bj - 1), 1)

    def dijkstra(src):
        dist = {src: (0, 0)}
        done = set()
        heap = [(0.0, src[0] * bw + src[1], (0, 0), src)]
        while heap:
            _, _, steps, node = heapq.heappop(heap)
            if node in done:
                continue
            done.add(node)
            for nb, kind in edges[node]:
                if nb in done:
                    continue
                nxt = (steps[0] + 1, steps[1]) if kind == 0 else (steps[0], steps[1] + 1)
                old = dist.get(nb)
                if old is None or nxt[0] + SQRT2 * nxt[1] < old[0] + SQRT2 * old[1]:
                    dist[nb] = nxt
                    heapq.heappush(heap, (nxt[0] + SQRT2 * nxt[1], nb[0] * bw + nb[1], nxt, nb))
        out = np.full((bh, bw), np.inf)
        for (i, j), (a, b) in dist.items():
            out[i, j] = (a + SQRT2 * b) * block
        return out

    sb = (start[0] // block, start[1] // block)
    gb = (goal[0] // block, goal[1] // block)
    ds, dg = dijkstra(sb), dijkstra(gb)
    lsg = float(ds[gb]) if np.isfinite(ds[gb]) else None
    return ds, dg, lsg


def coarsen(free: np.ndarray, factor: int) -> np.ndarray:
    """``vitastar_core::Grid::coarsen``: maps (..., H, W) (non-zero = free) ``factor`` times coarser
    per side, (..., ceil(H/factor), ceil(W/factor)) uint8, 1 where every cell of the block on the map
    is free. The guidance at a coarse input resolution (``GuidanceOptions::downsample``)."""
    if factor <= 1:
        return (free != 0).astype(np.uint8)
    h, w = free.shape[-2:]
    ph, pw = round_up(h, factor), round_up(w, factor)
    padded = np.ones(free.shape[:-2] + (ph, pw), dtype=np.uint8)
    padded[..., :h, :w] = free != 0
    blocks = padded.reshape(free.shape[:-2] + (ph // factor, factor, pw // factor, factor))
    return blocks.min(axis=(-3, -1))


def expand(coarse: np.ndarray, factor: int, height: int, width: int) -> np.ndarray:
    """Each cell of an (..., H, W) map takes the value of its cell in the ``factor`` times coarser
    (..., ceil(H/factor), ceil(W/factor)) map: how a coarse guidance reaches the search."""
    if factor <= 1:
        return coarse[..., :height, :width]
    out = np.repeat(np.repeat(coarse, factor, axis=-2), factor, axis=-1)
    return out[..., :height, :width]


def build_batch(spec: str, free: np.ndarray, starts: np.ndarray, goals: np.ndarray, multiple: int) -> np.ndarray:
    """(B, C, H', W') inputs for a batch of maps (B, H, W) with starts/goals (B, 2) as (row, col).
    Built by the Rust definition through the extension when it is installed (the same values:
    the tests compare the two), else by the Python mirror above."""
    native = _native()
    if native is not None:
        return np.stack([
            native.features(np.ascontiguousarray(free[i], dtype=np.uint8), (int(starts[i][0]), int(starts[i][1])),
                            (int(goals[i][0]), int(goals[i][1])), spec, multiple)
            for i in range(len(free))
        ])
    return np.stack([build_input(spec, free[i], tuple(starts[i]), tuple(goals[i]), multiple) for i in range(len(free))])


def _native():
    try:
        import vitastar_search
    except ImportError:
        return None
    return vitastar_search
