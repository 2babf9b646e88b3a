"""The training losses and target transforms of `vitastar_train.train`, on hand-made maps."""

import heapq
import math

import numpy as np
import pytest
import torch

import vitastar_search
from vitastar_train.search import run_search
from vitastar_train.train import dilate_path, excess_loss, excess_target, path_l1, quantile_loss


def test_path_l1_is_the_plain_mean_and_weights_path_cells():
    closed = torch.tensor([[[1.0, 1.0], [0.0, 0.0]]])
    target = torch.tensor([[[1.0, 0.0], [1.0, 0.0]]])
    # errors: 0, 1 (off-path, expanded), 1 (path cell not expanded), 0
    assert float(path_l1(closed, target)) == pytest.approx(0.5)
    # a path weight of 3 counts the missed path cell three times: (1 + 3) / 4
    assert float(path_l1(closed, target, 3.0)) == pytest.approx(1.0)


def test_quantile_loss_value_and_minimiser():
    path = torch.tensor([[[1.0, 0.0, 0.0]]])
    free = np.array([[[1, 1, 0]]], dtype=np.uint8)
    cost = torch.tensor([[[0.5, 0.5, 0.0]]], requires_grad=True)
    # targets 0.1 and 1 on the free cells; the obstacle cell is ignored.
    # cell 0: err = 0.1 - 0.5 = -0.4 -> (q - 1) * err = 0.8 * 0.4 = 0.32 at q = 0.2
    # cell 1: err = 1 - 0.5 = 0.5   -> q * err = 0.2 * 0.5 = 0.1
    loss = quantile_loss(cost, path, free, 0.2)
    assert float(loss) == pytest.approx((0.32 + 0.1) / 2)
    loss.backward()
    assert cost.grad[0, 0, 2] == 0.0  # obstacle cell: no gradient
    # The minimiser over a constant c of a cell that is on the path in a fraction p of the
    # samples is the q-quantile: low (0.1) when p > q, high (1) when p < q.
    path = torch.tensor([1.0, 1.0, 1.0, 0.0]).reshape(4, 1, 1)  # on the path in 3 of 4 samples
    free = np.ones((4, 1, 1), dtype=np.uint8)
    grid = torch.linspace(0.0, 1.0, 101)
    for q, best in ((0.5, 0.1), (0.9, 1.0)):
        losses = [float(quantile_loss(torch.full((4, 1, 1), float(c)), path, free, q)) for c in grid]
        assert float(grid[int(np.argmin(losses))]) == pytest.approx(best, abs=1e-6)
    with pytest.raises(ValueError, match=r"the quantile must be in \(0, 1\), got 1.0"):
        quantile_loss(cost, path[:1], free[:1], 1.0)


def test_dilate_path_grows_by_one_cell_on_free_cells_only():
    path = torch.zeros(1, 5, 5)
    path[0, 2, 2] = 1.0
    free = np.ones((1, 5, 5), dtype=np.uint8)
    free[0, 1, 1] = 0
    d = dilate_path(path, free)[0].numpy()
    want = np.zeros((5, 5))
    want[1:4, 1:4] = 1.0
    want[1, 1] = 0.0  # an obstacle stays out of the target
    assert (d == want).all()


def octile_dijkstra(free: np.ndarray, source: tuple) -> np.ndarray:
    """Plain Dijkstra of the search's moves (8-connected, lengths 1 and sqrt 2, no corner
    cutting) from `source` (row, col): the test's independent reference; inf where unreachable."""
    h, w = free.shape
    d = np.full((h, w), np.inf)
    d[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        dv, (r, c) = heapq.heappop(heap)
        if dv > d[r, c]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                nd = dv + (math.sqrt(2.0) if dr and dc else 1.0)
                if nd < d[rr, cc]:
                    d[rr, cc] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
    return d


def test_excess_field_matches_two_plain_dijkstras_and_is_zero_on_the_optimal_path():
    rng = np.random.default_rng(11)
    free = (rng.random((6, 14, 14)) > 0.2).astype(np.uint8)
    starts = np.array([[0, 0]] * 6, dtype=np.int64)
    goals = np.array([[13, 13]] * 6, dtype=np.int64)
    free[:, 0, 0] = free[:, 13, 13] = 1
    keep = []
    for i in range(6):
        d = octile_dijkstra(free[i], (0, 0))
        if np.isfinite(d[13, 13]):
            keep.append(i)
    assert len(keep) >= 2, "the seed gives too few connected maps"
    free, starts, goals = free[keep], starts[keep], goals[keep]
    delta = vitastar_search.excess(free, starts, goals, threads=2)
    _, paths, _, found, costs = run_search(free, starts, goals, "dijkstra")
    for i in range(len(free)):
        ds = octile_dijkstra(free[i], tuple(starts[i]))
        dg = octile_dijkstra(free[i], tuple(goals[i]))
        want = ds + dg - costs[i]
        fin = np.isfinite(want)
        assert (np.isfinite(delta[i]) == fin).all()
        np.testing.assert_allclose(delta[i][fin], np.maximum(want[fin], 0.0), atol=1e-4)
        assert found[i] and (delta[i][paths[i] > 0] == 0.0).all(), "a cell of the optimal path has an excess"
    with pytest.raises(ValueError, match="not reachable"):
        blocked = np.ones((1, 4, 4), dtype=np.uint8)
        blocked[0, :, 2] = 0
        vitastar_search.excess(blocked, np.array([[0, 0]]), np.array([[0, 3]]))


def test_excess_target_and_loss():
    free = np.ones((1, 3, 5), dtype=np.uint8)
    free[0, 0, 2] = 0
    s, g = np.array([[1, 0]]), np.array([[1, 4]])
    t = excess_target(free, s, g, scale=0.5)[0].numpy()
    # The middle row is the only optimal path: target 0 there, 1 on the obstacle.
    assert (t[1] == 0.0).all() and t[0, 2] == 1.0
    # (row 2, col 1): diagonally down from the start and back up costs 2(sqrt 2 - 1) more.
    assert t[2, 1] == pytest.approx(1 - np.exp(-2 * (np.sqrt(2) - 1) / 0.5), rel=1e-5)
    # (row 0, col 1): the corner rule forbids the diagonal past the obstacle: sqrt 2 + 4 - 4.
    assert t[0, 1] == pytest.approx(1 - np.exp(-np.sqrt(2) / 0.5), rel=1e-5)
    cost = torch.full((1, 3, 5), 0.5, requires_grad=True)
    loss = excess_loss(cost, torch.from_numpy(t)[None], free)
    loss.backward()
    # Gradient descent moves the cost towards the target: down on the path, up off it, and the
    # obstacle cell takes no part.
    assert (cost.grad[0, 1] > 0).all() and cost.grad[0, 0, 0] < 0 and cost.grad[0, 0, 2] == 0.0
    # At a cost of 0.5 every free cell's cross-entropy is log 2, whatever its target.
    assert float(loss) == pytest.approx(np.log(2.0), rel=1e-5)
