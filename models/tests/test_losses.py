"""The training losses and target transforms of `vitastar_train.train`, on hand-made maps."""

import numpy as np
import pytest
import torch

from vitastar_train.train import dilate_path, path_l1, quantile_loss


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
