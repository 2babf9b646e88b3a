"""Neural A*'s cost model (every one of the 8 moves costs 1) through the extension and
``evaluate --cost-model chebyshev``."""

import json
import subprocess
import sys

import numpy as np
from test_smoke import TRAINING, run, tiny_data  # noqa: F401  (the module-scoped data fixture)

import vitastar_search
from vitastar_train.metrics import path_moves


def test_chebyshev_modes_count_moves():
    free = np.ones((2, 12, 20), np.uint8)
    free[1, 2:12, 8] = 0  # a wall with a gap at the top: the path must climb to row 0 or 1
    starts = np.array([[10, 1], [10, 1]], np.int64)
    goals = np.array([[3, 17], [3, 17]], np.int64)
    a = vitastar_search.search(free, starts, goals, "chebyshev-astar")
    d = vitastar_search.search(free, starts, goals, "chebyshev-dijkstra")
    o = vitastar_search.search(free, starts, goals, "astar")
    assert a[3].all() and d[3].all()
    moves = {k: path_moves(r) for k, r in (("a", a), ("d", d), ("o", o))}
    # Open map: max(|dr|, |dc|) moves; both searches agree and A* expands no more than Dijkstra.
    assert moves["a"][0] == max(7, 16) and (moves["d"] == moves["a"]).all()
    assert moves["a"][1] > moves["a"][0]
    assert (a[2] <= d[2]).all()
    # The Chebyshev modes report the cost of their path in moves.
    assert (a[4] == moves["a"]).all() and (d[4] == moves["d"]).all()
    # An octile-optimal path is never shorter in moves.
    assert (moves["o"] >= moves["a"]).all()
    try:
        vitastar_search.search(free, starts, goals, "manhattan")
    except ValueError as e:
        assert "chebyshev-astar or chebyshev-dijkstra" in str(e)
    else:
        raise AssertionError("an unknown mode is an error")


def test_evaluate_under_the_chebyshev_cost_model(tiny_data, tmp_path):  # noqa: F811
    out = tmp_path / "cheb.json"
    p = run(["vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val", "--model", "w=const:0.5",
             "--cost-model", "chebyshev", "--threads", "1", "--out", str(out)])
    res = json.loads(out.read_text())
    assert res["cost_model"] == "chebyshev" and res["shorten"] == 0
    a, w = res["groups"]["all_032"]["astar"], res["groups"]["all_032"]["w"]
    assert (a["opt"], a["exp"], a["mean_cost_ratio"]) == (100.0, 0.0, 1.0)
    assert w["mean_cost_ratio"] >= 1.0 and 0.0 <= w["opt"] <= 100.0
    assert (w["search_path"]["opt"], w["search_path"]["hmean"]) == (w["opt"], w["hmean"])
    assert "Neural A*'s cost model: every move costs 1" in p.stdout
    # The same planner scored in the octile metric without shortening: the same searches.
    out2 = tmp_path / "oct.json"
    run(["vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val", "--model", "w=const:0.5",
         "--shorten", "0", "--threads", "1", "--out", str(out2)])
    o = json.loads(out2.read_text())["groups"]["all_032"]["w"]
    assert o["mean_expansions"] == w["mean_expansions"]
    q = subprocess.run([sys.executable, "-m", "vitastar_train.evaluate", "--data", str(tiny_data), "--split", "val",
                        "--cost-model", "chebyshev", "--shorten", "64"], cwd=TRAINING, capture_output=True,
                       text=True, timeout=600)
    assert q.returncode == 2 and "it takes no --shorten" in q.stderr, q.stderr
