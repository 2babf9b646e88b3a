"""Loading the generated datasets (``vitastar-datagen``, layout in datagen/README.md).

Files ``<family>_<size:03>_<split>.npz``; one row per problem. Starts and goals are stored as
[col, row]; here they are turned into (row, col) once, which is what the search binding and the
features take.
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
FAMILIES = MP_FAMILIES + ["indoor"]
_NAME = re.compile(r"^(?P<family>[a-z_]+)_(?P<size>\d{3})_(?P<split>train|val|test)\.npz$")


@dataclass
class Bucket:
    """All problems of one map size (any families)."""

    size: int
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
            out.append((m["family"], int(m["size"]), p))
    return out


def load_split(
    data_dir: Path, split: str, sizes=None, families=None, max_maps_per_file: int | None = None
) -> dict[int, Bucket]:
    """Buckets by size of every file of `split` (optionally only some sizes/families, and only the
    first `max_maps_per_file` maps of each file)."""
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
    for size, ps in sorted(parts.items()):
        cat = {k: np.concatenate([p[k] for p in ps]) for k in ps[0]}
        out[size] = Bucket(size=size, **{k: np.ascontiguousarray(v) for k, v in cat.items()})
    return out
