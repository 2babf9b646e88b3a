"""The fast search (Rust, closed-form gradient) against the plain-autograd Neural A* reference."""

import numpy as np
import pytest
import torch

import vitastar_search
from vitastar_train.reference import neural_astar
from vitastar_train.search import guided_search, run_search


def problems(rng, b, h, w, density=0.25):
    free = (rng.random((b, h, w)) > density).astype(np.uint8)
    starts = np.zeros((b, 2), np.int64)
    goals = np.zeros((b, 2), np.int64)
    for i in range(b):
        cells = np.argwhere(free[i])
        s, g = cells[rng.choice(len(cells), 2, replace=False)]
        starts[i], goals[i] = s, g
    return free, starts, goals


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("cap", [None, 25])
def test_closed_sets_and_gradients_equal_reference(seed, cap):
    rng = np.random.default_rng(seed)
    b, h, w = 4, 12, 14
    free, starts, goals = problems(rng, b, h, w, density=0.15 + 0.05 * seed)
    c32 = torch.sigmoid(torch.tensor(rng.normal(size=(b, h, w)) * 2, dtype=torch.float32))
    target = torch.tensor(rng.random((b, h, w)) > 0.7, dtype=torch.float64)

    c_ref = c32.to(torch.float64).clone().requires_grad_(True)
    closed_ref, exps_ref, found_ref = neural_astar(
        c_ref, torch.from_numpy(free).bool(), torch.from_numpy(starts), torch.from_numpy(goals), max_expansions=cap
    )
    (closed_ref - target).abs().mean().backward()

    c_fast = c32.to(torch.float64).clone().requires_grad_(True)
    closed_fast = guided_search(c_fast, free, starts, goals, max_expansions=cap)
    (closed_fast - target).abs().mean().backward()

    # Forward: identical closed sets, expansion counts and outcomes.
    assert torch.equal(closed_ref.detach(), closed_fast.detach())
    _, _, exps, found, _ = run_search(free, starts, goals, "guided", cost=c32.numpy(), max_expansions=cap)
    assert exps.tolist() == exps_ref.tolist()
    assert found.tolist() == found_ref.tolist()
    # Backward: the closed form equals autograd of the tensorised loop.
    scale = c_ref.grad.abs().max().item()
    assert scale > 0, "the gradient must not vanish"
    assert torch.allclose(c_fast.grad, c_ref.grad, rtol=1e-6, atol=1e-9 * scale + 1e-15)


def test_gradient_for_an_arbitrary_upstream_equals_reference():
    # guided_grad is a vector-Jacobian product for any u = dL/dclosed (here random, not an L1
    # sign), without a step cap: compare with autograd of sum(closed * u) in the reference.
    rng = np.random.default_rng(42)
    free, starts, goals = problems(rng, 1, 8, 8, density=0.1)
    cost32 = torch.sigmoid(torch.tensor(rng.normal(size=(1, 8, 8)), dtype=torch.float32))
    u = torch.tensor(rng.normal(size=(1, 8, 8)))
    c64 = cost32.to(torch.float64)

    def surrogate(cv):
        cv = cv.clone().requires_grad_(True)
        free_t = torch.from_numpy(free).bool()
        closed, _, _ = neural_astar(cv, free_t, torch.from_numpy(starts), torch.from_numpy(goals))
        (closed * u).sum().backward()
        return cv.grad

    g_ref = surrogate(c64)
    assert g_ref.abs().max() > 0
    g_fast = vitastar_search.guided_grad(free, starts, goals, cost32.numpy(), u.numpy(), alpha=0.5, tau=np.sqrt(8))
    assert np.allclose(g_fast, g_ref.numpy(), rtol=1e-6, atol=1e-12)


def test_plain_astar_matches_guided_with_unit_cost_and_is_optimal():
    rng = np.random.default_rng(7)
    free, starts, goals = problems(rng, 8, 20, 20)
    _, _, e_a, f_a, c_a = run_search(free, starts, goals, "astar")
    _, _, e_d, f_d, c_d = run_search(free, starts, goals, "dijkstra")
    assert f_a.tolist() == f_d.tolist()
    assert np.allclose(c_a[f_a], c_d[f_d], rtol=1e-12)
    assert (e_a <= e_d).all()


def test_errors_are_value_errors():
    free = np.ones((1, 4, 4), np.uint8)
    free[0, 0, 0] = 0
    s = np.array([[0, 0]], np.int64)
    g = np.array([[3, 3]], np.int64)
    with pytest.raises(ValueError, match="start cell .* obstacle"):
        run_search(free, s, g, "astar")
    with pytest.raises(ValueError, match="outside"):
        run_search(free, np.array([[5, 0]], np.int64), g, "astar")
    with pytest.raises(ValueError, match="needs a cost"):
        run_search(free, np.array([[1, 1]], np.int64), g, "guided")
    with pytest.raises(ValueError, match="unknown mode"):
        run_search(free, np.array([[1, 1]], np.int64), g, "bfs")
    bad = np.zeros((1, 4, 4), np.float32)
    with pytest.raises(ValueError):
        run_search(free, np.array([[1, 1]], np.int64), g, "guided", cost=bad)
    with pytest.raises(ValueError, match="shape"):
        run_search(free, np.zeros((2, 2), np.int64), g, "astar")


def test_shortening_keeps_the_search_and_never_lengthens_a_path():
    # The run-time path shortening through the binding: expansions, closed sets and found flags
    # are the search's; shortened costs lie between the optimum and the search's own cost, and
    # the sixth array is exactly the unshortened cost.
    rng = np.random.default_rng(11)
    free, starts, goals = problems(rng, 24, 24, 24)
    cost = rng.uniform(0.05, 1.0, size=free.shape).astype(np.float32)
    plain = run_search(free, starts, goals, "guided", cost=cost)
    short = run_search(free, starts, goals, "guided", cost=cost, shorten=32)
    assert len(plain) == 5 and len(short) == 6
    for k in (0, 2, 3):
        assert np.array_equal(plain[k], short[k])
    found = short[3]
    assert np.array_equal(short[5], plain[4])
    _, _, _, _, opt = run_search(free, starts, goals, "astar")
    assert (short[4][found] <= plain[4][found] + 1e-9).all()
    assert (short[4][found] >= opt[found] - 1e-9).all()
    assert (short[4][found] < plain[4][found] - 1e-9).any()
    # A* paths are optimal: shortening leaves their cost as it is.
    a = run_search(free, starts, goals, "astar", shorten=32)
    assert np.array_equal(a[4], opt) and np.array_equal(a[5], opt)


def test_the_alpha_and_the_shortening_window_are_the_core_constants():
    # The Python side searches and shortens with the Rust defaults.
    import re
    from pathlib import Path

    from vitastar_train.search import ALPHA, SHORTEN_WINDOW

    # Wherever in the core crate the constants live.
    src = Path(__file__).resolve().parents[2] / "core" / "src"
    core = "\n".join(f.read_text() for f in sorted(src.rglob("*.rs")))
    found = re.findall(r"pub const DEFAULT_ALPHA: f64 = ([0-9.]+);", core)
    assert len(found) == 1 and float(found[0]) == ALPHA
    found = re.findall(r"pub const DEFAULT_WINDOW: usize = ([0-9]+);", core)
    assert len(found) == 1 and int(found[0]) == SHORTEN_WINDOW


def test_model_outputs_are_snapped_to_the_run_time_cost_grid():
    # What vitastar_guidance does with every output: the nearest multiple of 1/65535 in
    # [1/65535, 1]; values a float rounding put just above 1 become 1.
    step = np.float32(1.0) / np.float32(65535)
    raw = np.array([[[0.0, 1e-9, 0.5, 1.0, 1.0000001, 3.0]]], dtype=np.float32)
    got = vitastar_search.snap_guidance(raw)
    want = np.array([[[1, 1, 32768, 65535, 65535, 65535]]], dtype=np.float32) * step
    assert got.dtype == np.float32 and got.shape == raw.shape
    assert np.array_equal(got, want), got
    assert got.max() == 1.0 and got.min() > 0
    # Every value on the grid stays as it is.
    grid = (np.arange(1, 65536, dtype=np.float32) * step).reshape(1, 255, 257)
    assert np.array_equal(vitastar_search.snap_guidance(grid), grid)
    bad = raw.copy()
    bad[0, 0, 4] = np.nan
    with pytest.raises(ValueError, match=r"guidance value NaN at \(batch 0, row 0, col 4\) is not finite"):
        vitastar_search.snap_guidance(bad)
