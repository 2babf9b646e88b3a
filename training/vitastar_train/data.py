"""Loading the generated datasets (``vitastar-datagen``, layout in datagen/README.md).

Files ``<family>_<shape>_<split>.npz``, the shape ``032`` for a square map and ``064x192``
(height x width) otherwise; one row per problem. Starts and goals are stored as [col, row]; here
they are turned into (row, col) once, which is what the search binding and the features take.

Problems are bucketed by map shape (a batch holds maps of one shape): the key of a bucket is the
side (int) of a square shape and the pair (height, width) of any other (:func:`shape_key`), so
square data is keyed as it always was.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MP_FAMILIES = [
    "alternating_gaps",
    "bugtrap_forest",
    "forest",
    "gaps_and_forest",
    "mazes",
    "multiple_bugtraps",
    "shifting_gaps",
    "single_bugtrap",
]
# The sites (datagen/src/sites.rs): drawn in metres, square or rectangular.
SITE_FAMILIES = ["warehouse", "open_hall", "corridors", "arena", "scanned"]
# In the order of vitastar_datagen::Family::ALL (a family's index is its id there too).
FAMILIES = MP_FAMILIES + ["indoor"] + SITE_FAMILIES
_NAME = re.compile(
    r"^(?P<family>[a-z_]+)_(?P<h>\d{3})(?:x(?P<w>\d{3}))?_(?P<split>train|val|test)\.npz$"
)


def shape_key(height: int, width: int):
    """The bucket key of a map shape: the side of a square, else (height, width)."""
    return height if height == width else (height, width)


def shape_of(key) -> tuple[int, int]:
    """(height, width) of a bucket key."""
    return (key, key) if isinstance(key, int) else (int(key[0]), int(key[1]))


def shape_label(key) -> str:
    """A key as the file names write it: ``032``, ``064x192``."""
    h, w = shape_of(key)
    return f"{h:03d}" if h == w else f"{h:03d}x{w:03d}"


def parse_shape(s: str):
    """``64`` or ``64x192`` (height x width) to a bucket key."""
    h, _, w = s.strip().partition("x")
    return shape_key(int(h), int(w or h))


def _order(key):
    h, w = shape_of(key)
    return (h * w, h, w)


@dataclass
class Bucket:
    """All problems of one map size (any families)."""

    size: int | tuple  # the bucket key: the side of a square, (height, width) otherwise
    free: np.ndarray  # uint8 (N, H, W)
    starts: np.ndarray  # int64 (N, 2) (row, col)
    goals: np.ndarray  # int64 (N, 2) (row, col)
    paths: np.ndarray  # uint8 (N, H, W)
    opt_dist: np.ndarray  # float64 (N,)
    astar_exp: np.ndarray  # int64 (N,)
    family: np.ndarray  # int64 (N,) index into FAMILIES
    map_key: np.ndarray  # int64 (N,) unique per (family, map) within the bucket

    def __len__(self) -> int:
        return len(self.free)

    @property
    def height(self) -> int:
        return shape_of(self.size)[0]

    @property
    def width(self) -> int:
        return shape_of(self.size)[1]

    def take(self, idx: np.ndarray) -> Bucket:
        return Bucket(
            self.size,
            self.free[idx],
            self.starts[idx],
            self.goals[idx],
            self.paths[idx],
            self.opt_dist[idx],
            self.astar_exp[idx],
            self.family[idx],
            self.map_key[idx],
        )


def list_files(data_dir: Path, split: str):
    out = []
    for p in sorted(Path(data_dir).glob(f"*_{split}.npz")):
        m = _NAME.match(p.name)
        if m and m["family"] in FAMILIES:
            out.append((m["family"], shape_key(int(m["h"]), int(m["w"] or m["h"])), p))
    return out


def load_split(
    data_dir: Path, split: str, sizes=None, families=None, max_maps_per_file: int | None = None
) -> dict[int, Bucket]:
    """Buckets by shape of every file of `split` (optionally only some shapes, as bucket keys, or
    families, and only the first `max_maps_per_file` maps of each file)."""
    parts: dict[int, list] = {}
    files = list_files(data_dir, split)
    if not files:
        raise FileNotFoundError(f"no *_{split}.npz files in {data_dir} (run vitastar-datagen first)")
    for family, size, path in files:
        if sizes is not None and size not in sizes:
            continue
        if families is not None and family not in families:
            continue
        d = np.load(path)
        keep = np.ones(len(d["maps"]), dtype=bool)
        if max_maps_per_file is not None:
            keep = d["map_id"] < max_maps_per_file
        fam = FAMILIES.index(family)
        parts.setdefault(size, []).append(
            dict(
                free=d["maps"][keep],
                starts=d["starts"][keep][:, ::-1].astype(np.int64),
                goals=d["goals"][keep][:, ::-1].astype(np.int64),
                paths=d["path_maps"][keep],
                opt_dist=d["opt_dist"][keep],
                astar_exp=d["astar_expansions"][keep].astype(np.int64),
                family=np.full(keep.sum(), fam, dtype=np.int64),
                map_key=fam * 1_000_000 + d["map_id"][keep].astype(np.int64),
            )
        )
    out = {}
    for size, ps in sorted(parts.items(), key=lambda kv: _order(kv[0])):
        cat = {k: np.concatenate([p[k] for p in ps]) for k in ps[0]}
        out[size] = Bucket(size=size, **{k: np.ascontiguousarray(v) for k, v in cat.items()})
    return out
