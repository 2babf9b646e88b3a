# Checks generated .npz files with numpy only: dtypes, shapes and the documented invariants.
import math
import sys

import numpy as np

EXPECTED = {
    "maps": "|u1", "starts": "<i4", "goals": "<i4", "opt_dist": "<f8", "path_maps": "|u1",
    "opt_steps": "<i4", "path_len": "<i4", "astar_expansions": "<i4", "max_dist": "<f8",
    "band": "|u1", "map_id": "<i4", "map_seed": "<u8", "resolution": "<f8",
}
BANDS = [(0.55, 0.70), (0.70, 0.85), (0.85, 1.00)]

for path in sys.argv[1:]:
    d = np.load(path)
    assert sorted(d.files) == sorted(EXPECTED), d.files
    for k, t in EXPECTED.items():
        assert d[k].dtype.str == t, (k, d[k].dtype.str)
    maps, paths = d["maps"], d["path_maps"]
    n, h, w = maps.shape
    assert paths.shape == (n, h, w)
    s, g = d["starts"], d["goals"]
    i = np.arange(n)
    assert (maps[i, s[:, 1], s[:, 0]] == 1).all() and (maps[i, g[:, 1], g[:, 0]] == 1).all()
    assert (paths[i, s[:, 1], s[:, 0]] == 1).all() and (paths[i, g[:, 1], g[:, 0]] == 1).all()
    assert ((paths == 1) <= (maps == 1)).all(), "path on a blocked cell"
    assert (paths.reshape(n, -1).sum(1) == d["path_len"]).all()
    steps = d["opt_steps"]
    assert (steps.sum(1) + 1 == d["path_len"]).all()
    assert np.array_equal(steps[:, 0] + steps[:, 1] * math.sqrt(2), d["opt_dist"])
    r = d["opt_dist"] / d["max_dist"]
    for k, (lo, hi) in enumerate(BANDS):
        sel = d["band"] == k
        assert (r[sel] >= lo).all() and ((r[sel] < hi).all() or (k == 2 and (r[sel] <= hi).all())), k
    assert (d["astar_expansions"] >= d["path_len"]).all()
    res = d["resolution"]
    assert np.isnan(res).all() or ((res >= 0.025) & (res <= 0.1)).all(), res
    print(path.split("/")[-1], "ok", n)
