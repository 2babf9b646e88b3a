//! Coarse geodesic distances: shortest paths over a graph of `B × B` blocks of the grid.
//!
//! The exact geodesic distance fields from the start and the goal would tell the search the
//! answer, at the price of two full Dijkstras over the map. The coarse fields are a cheap
//! approximation of them (`B² = 16` times fewer nodes at `B = 4`) that still sees walls, rooms
//! and dead ends, which the straight-line channels of `vitastar-v1` cannot. The guidance model
//! refines them with the map itself.
//!
//! # Definition
//! - Block `(bi, bj)` covers rows `bi·B .. min((bi+1)·B, H)` and columns `bj·B .. min((bj+1)·B,
//!   W)` of the map (the last row and column of blocks may be partial).
//! - A block is a node of the coarse graph when at least one of its cells is free. Inside a block
//!   every free cell is taken as reachable from every other (the approximation).
//! - Two blocks side by side (left/right or above/below) are joined by an edge of length `B`
//!   when some free cell of one is next to (4-adjacent, across their shared border) a free cell
//!   of the other.
//! - Two blocks corner to corner are joined by an edge of length `B·√2` when the search's
//!   diagonal move between their two touching corner cells is allowed: both corner cells free and
//!   both cells it passes between free (the no-corner-cutting rule of the search).
//! - `Ds(b)`, `Dg(b)`: shortest-path lengths over this graph from the block of the start and from
//!   the block of the goal (Dijkstra; lengths kept as exact counts of straight and diagonal edges,
//!   so they do not depend on the order in which blocks of equal length are taken). Unreachable
//!   blocks have no length. A source block without a free cell has no edges.

use crate::geometry::{MOVES, add_move, steps_len};
use crate::grid::Grid;
use crate::map::Cell;

/// The block side `B` of spec `vitastar-v2`, in cells.
pub const BLOCK: u32 = 4;

/// From this many blocks on (a 256² map at `B = 4`), the two searches run on two threads.
const PARALLEL_BLOCKS: usize = 4096;

/// Buckets in the ring of [`dijkstra`]'s queue: more than the 3 that can hold blocks at once.
const DIAL_RING: usize = 4;

/// The coarse distance fields of one problem (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseFields {
    /// The block side B, in cells.
    pub block: u32,
    /// Blocks per row, `⌈W / B⌉`.
    pub blocks_wide: u32,
    /// Blocks per column, `⌈H / B⌉`.
    pub blocks_high: u32,
    /// `Ds(b)` in cells, row-major over the blocks; `None` when unreachable.
    pub from_start: Vec<Option<f64>>,
    /// `Dg(b)` in cells, row-major over the blocks; `None` when unreachable.
    pub from_goal: Vec<Option<f64>>,
    /// Index of the start's block.
    pub start_block: usize,
    /// Index of the goal's block.
    pub goal_block: usize,
}

impl CoarseFields {
    /// The block index of a map cell.
    #[inline]
    pub fn block_of(&self, cell: Cell) -> usize {
        block_index(cell, self.block, self.blocks_wide as usize)
    }

    /// `Ds` of the goal's block: the coarse start → goal length, `None` if disconnected.
    pub fn start_to_goal(&self) -> Option<f64> {
        self.from_start[self.goal_block]
    }
}

/// The row-major index of the block of `cell`, with `blocks_wide` blocks of `block` cells a row.
#[inline]
fn block_index(cell: Cell, block: u32, blocks_wide: usize) -> usize {
    (cell.row / block) as usize * blocks_wide + (cell.col / block) as usize
}

/// The coarse graph: for every block, its free flag and its 8 edges (`true` = present), in the
/// order of [`MOVES`].
struct Graph {
    bw: usize,
    bh: usize,
    edges: Vec<[bool; 8]>,
}

fn graph(grid: &Grid, block: u32) -> Graph {
    let (w, h) = (grid.width as usize, grid.height as usize);
    let b = block as usize;
    let (bw, bh) = (w.div_ceil(b), h.div_ceil(b));
    let free = grid.free_cells();
    let at = |col: usize, row: usize| free[row * w + col] != 0;
    let mut edges = vec![[false; 8]; bw * bh];
    let mut has_free = vec![false; bw * bh];
    for (row, cells) in free.chunks_exact(w).enumerate() {
        let flags = &mut has_free[(row / b) * bw..(row / b + 1) * bw];
        for (flag, chunk) in flags.iter_mut().zip(cells.chunks(b)) {
            *flag |= chunk.iter().any(|&v| v != 0);
        }
    }
    for bi in 0..bh {
        for bj in 0..bw {
            let i = bi * bw + bj;
            if !has_free[i] {
                continue;
            }
            let (r0, r1) = (bi * b, ((bi + 1) * b).min(h));
            let (c0, c1) = (bj * b, ((bj + 1) * b).min(w));
            // Right neighbour: the last column of this block against the first of the next.
            if bj + 1 < bw {
                let (c, n) = (c1 - 1, c1);
                if (r0..r1).any(|r| at(c, r) && at(n, r)) {
                    edges[i][0] = true;
                    edges[i + 1][2] = true;
                }
            }
            // Neighbour below.
            if bi + 1 < bh {
                let (r, n) = (r1 - 1, r1);
                if (c0..c1).any(|c| at(c, r) && at(c, n)) {
                    edges[i][1] = true;
                    edges[i + bw][3] = true;
                }
            }
            // Corner neighbours below: down-right and down-left.
            if bi + 1 < bh {
                let (r, n) = (r1 - 1, r1);
                if bj + 1 < bw {
                    let (c, m) = (c1 - 1, c1);
                    if at(c, r) && at(m, n) && at(m, r) && at(c, n) {
                        edges[i][4] = true;
                        edges[i + bw + 1][6] = true;
                    }
                }
                if bj > 0 {
                    let (c, m) = (c0, c0 - 1);
                    if at(c, r) && at(m, n) && at(m, r) && at(c, n) {
                        edges[i][5] = true;
                        edges[i + bw - 1][7] = true;
                    }
                }
            }
        }
    }
    Graph { bw, bh, edges }
}

/// Dijkstra over the blocks: the length of every block from `source` in edges of length 1 and
/// √2 (`None` when unreachable), evaluated once as `a + b·√2` from exact edge counts (a, b).
///
/// The open set is a bucket queue (Dial's): bucket `k` holds the blocks whose tentative length
/// lies in `[k, k + 1)`. Every edge is at least 1 long, so expanding a block of bucket `k` only
/// reaches buckets after `k`, and the blocks of the current bucket are final in whatever order
/// they are taken: the lengths are those of any exact Dijkstra (distinct edge counts never give
/// the same length, √2 being irrational and the counts small). No edge is longer than √2 < 2, so
/// three buckets are ever live: a ring of [`DIAL_RING`].
fn dijkstra(g: &Graph, source: usize) -> Vec<Option<f64>> {
    let n = g.edges.len();
    let mut steps = vec![(0u64, 0u64); n];
    let mut key = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    let mut ring: [Vec<u32>; DIAL_RING] = Default::default();
    let mut live = 1usize; // blocks in the ring, stale entries included
    key[source] = 0.0;
    ring[0].push(source as u32);
    let mut cur = 0usize;
    while live > 0 {
        let Some(node) = ring[cur % DIAL_RING].pop() else {
            cur += 1;
            continue;
        };
        live -= 1;
        let node = node as usize;
        if done[node] {
            continue;
        }
        done[node] = true;
        let here = steps[node];
        let (col, row) = ((node % g.bw) as i32, (node / g.bw) as i32);
        for (k, &(dc, dr)) in MOVES.iter().enumerate() {
            if !g.edges[node][k] {
                continue;
            }
            let m = ((row + dr) as usize) * g.bw + (col + dc) as usize;
            if done[m] {
                continue;
            }
            let next = add_move(here, k);
            let l = steps_len(next);
            if l < key[m] {
                key[m] = l;
                steps[m] = next;
                // floor(l) is cur + 1 or cur + 2: a later bucket of the ring.
                ring[(l as usize) % DIAL_RING].push(m as u32);
                live += 1;
            }
        }
    }
    debug_assert_eq!(n, g.bw * g.bh);
    key.into_iter()
        .map(|l| l.is_finite().then_some(l))
        .collect()
}

/// The coarse fields of `start` and `goal` on `grid` with blocks of `block` cells (≥ 1). Start
/// and goal must be on the map (checked by the caller).
pub fn coarse_fields(grid: &Grid, start: Cell, goal: Cell, block: u32) -> CoarseFields {
    let block = block.max(1);
    let g = graph(grid, block);
    let bw = g.bw as u32;
    let index = |c: Cell| block_index(c, block, g.bw);
    let (start_block, goal_block) = (index(start), index(goal));
    let scale = block as f64;
    let to_cells = |d: Vec<Option<f64>>| -> Vec<Option<f64>> {
        d.into_iter().map(|l| l.map(|l| l * scale)).collect()
    };
    // The two searches are independent: on large maps the one from the start runs on a second
    // thread (the result is the same either way).
    let (from_start, from_goal) = if g.edges.len() >= PARALLEL_BLOCKS {
        std::thread::scope(|scope| {
            let s = scope.spawn(|| dijkstra(&g, start_block));
            let d = dijkstra(&g, goal_block);
            let s = s.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
            (s, d)
        })
    } else {
        (dijkstra(&g, start_block), dijkstra(&g, goal_block))
    };
    CoarseFields {
        block,
        blocks_wide: bw,
        blocks_high: g.bh as u32,
        from_start: to_cells(from_start),
        from_goal: to_cells(from_goal),
        start_block,
        goal_block,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::SQRT2;

    /// A 12 × 8 map (3 × 2 blocks of 4) with a wall down column 5 (inside the middle blocks) and
    /// a gap at `gap_row`, if any.
    fn walled(gap_row: Option<u32>) -> Grid {
        Grid::from_fn(12, 8, |c| c.col != 5 || Some(c.row) == gap_row).unwrap()
    }

    #[test]
    fn blocks_joined_inside_are_one_node_and_walls_on_borders_cut_edges() {
        // The wall at column 5 lies inside blocks (1, *): they stay nodes and join both sides.
        let f = coarse_fields(&walled(None), Cell::new(0, 0), Cell::new(11, 0), 4);
        assert_eq!((f.blocks_wide, f.blocks_high), (3, 2));
        assert_eq!(f.start_to_goal(), Some(8.0));
        // A wall on the border between block columns 0 and 1 (column 3 and 4 both blocked)
        // separates the halves completely.
        let g = Grid::from_fn(12, 8, |c| c.col != 3 && c.col != 4).unwrap();
        let f = coarse_fields(&g, Cell::new(0, 0), Cell::new(11, 7), 4);
        assert_eq!(f.start_to_goal(), None);
        assert_eq!(f.from_start[1], None);
        assert_eq!(f.from_goal[f.goal_block], Some(0.0));
        assert_eq!(f.from_goal[2], Some(4.0));
        assert_eq!(f.from_goal[4], Some(4.0));
        assert_eq!(f.from_goal[1], Some(4.0 * SQRT2));
    }

    #[test]
    fn a_gap_in_a_border_wall_is_the_only_way_through() {
        // Columns 3 and 4 blocked except in row 6: the halves join only through blocks (0, 1)
        // and (1, 1) of the lower row.
        let g = Grid::from_fn(12, 8, |c| (c.col != 3 && c.col != 4) || c.row == 6).unwrap();
        let f = coarse_fields(&g, Cell::new(0, 0), Cell::new(11, 0), 4);
        // (0,0) -> down (1,0) -> right (1,1) -> up-right (0,2): 4 + 4 + 4·√2.
        assert_eq!(f.start_to_goal(), Some(8.0 + 4.0 * SQRT2));
        assert_eq!(f.from_start[1], Some(12.0));
    }

    #[test]
    fn corner_edges_follow_the_no_corner_cutting_rule() {
        // 8 × 8, blocks of 4: only the four cells around the centre corner matter for the
        // corner edge (0,0)-(1,1). Block the off-diagonal cell (4, 3): the diagonal move
        // (3,3)->(4,4) would cut it, so the corner edge is gone, but (3,3)->(3,4)->(4,4) still
        // joins them through block (1,0) with two side-by-side edges.
        let g = Grid::from_fn(8, 8, |c| c != Cell::new(4, 3)).unwrap();
        let f = coarse_fields(&g, Cell::new(0, 0), Cell::new(7, 7), 4);
        assert_eq!(f.start_to_goal(), Some(8.0));
        let open = Grid::from_fn(8, 8, |_| true).unwrap();
        let f = coarse_fields(&open, Cell::new(0, 0), Cell::new(7, 7), 4);
        assert_eq!(f.start_to_goal(), Some(4.0 * SQRT2));
    }

    #[test]
    fn large_maps_search_on_two_threads_with_the_same_result() {
        // 300 × 260 cells: 75 × 65 = 4875 blocks, above the parallel threshold; walls with gaps.
        let grid = Grid::from_fn(300, 260, |c| c.col % 37 != 5 || c.row % 50 == 7).unwrap();
        let (s, goal) = (Cell::new(1, 2), Cell::new(290, 250));
        let f = coarse_fields(&grid, s, goal, 4);
        assert!(f.from_start.len() >= PARALLEL_BLOCKS);
        let g = graph(&grid, 4);
        let serial = |src| {
            dijkstra(&g, src)
                .into_iter()
                .map(|d| d.map(|l| l * 4.0))
                .collect::<Vec<_>>()
        };
        assert_eq!(f.from_start, serial(f.start_block));
        assert_eq!(f.from_goal, serial(f.goal_block));
        assert!(f.start_to_goal().unwrap() > 4.0 * (72.0 - 62.0 + 62.0 * SQRT2));
    }

    #[test]
    fn partial_blocks_and_a_blocked_source() {
        // 10 × 5: blocks 3 wide (4, 4, 2 cells) and 2 high (4, 1 cells).
        let open = Grid::from_fn(10, 5, |_| true).unwrap();
        let f = coarse_fields(&open, Cell::new(9, 4), Cell::new(0, 0), 4);
        assert_eq!((f.blocks_wide, f.blocks_high), (3, 2));
        assert_eq!((f.start_block, f.goal_block), (5, 0));
        assert_eq!(f.block_of(Cell::new(9, 4)), 5);
        assert_eq!(f.block_of(Cell::new(4, 3)), 1);
        assert_eq!(f.start_to_goal(), Some(4.0 + 4.0 * SQRT2));
        // A start whose whole block is blocked reaches nothing but itself.
        let g = Grid::from_fn(8, 4, |c| c.col >= 4).unwrap();
        let f = coarse_fields(&g, Cell::new(0, 0), Cell::new(7, 0), 4);
        assert_eq!(f.from_start, vec![Some(0.0), None]);
        assert_eq!(f.from_goal, vec![None, Some(0.0)]);
    }

    /// The bucketed Dijkstra gives exactly the lengths of a textbook binary-heap Dijkstra over
    /// the same block graph (random maps of several densities and shapes, every source kind).
    #[test]
    fn bucketed_dijkstra_equals_a_heap_dijkstra() {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let reference = |g: &Graph, source: usize| -> Vec<Option<f64>> {
            let mut key = vec![f64::INFINITY; g.edges.len()];
            let mut steps = vec![(0u64, 0u64); g.edges.len()];
            let mut heap = BinaryHeap::new();
            key[source] = 0.0;
            heap.push(Reverse((0u64, source)));
            while let Some(Reverse((bits, u))) = heap.pop() {
                if f64::from_bits(bits) > key[u] {
                    continue;
                }
                let (col, row) = ((u % g.bw) as i32, (u / g.bw) as i32);
                for (k, &(dc, dr)) in MOVES.iter().enumerate() {
                    if g.edges[u][k] {
                        let m = ((row + dr) as usize) * g.bw + (col + dc) as usize;
                        let next = add_move(steps[u], k);
                        let l = steps_len(next);
                        if l < key[m] {
                            key[m] = l;
                            steps[m] = next;
                            heap.push(Reverse((l.to_bits(), m)));
                        }
                    }
                }
            }
            key.into_iter()
                .map(|l| l.is_finite().then_some(l))
                .collect()
        };
        let mut rng = crate::rng::SplitMix64::new(11);
        for case in 0..40 {
            let (w, h) = (8 + rng.below(120) as u32, 8 + rng.below(90) as u32);
            let density = [0.1, 0.3, 0.45, 0.6][case % 4];
            let grid = Grid::from_fn(w, h, |_| !rng.chance(density)).unwrap();
            let g = graph(&grid, 4);
            for _ in 0..3 {
                let source = rng.below(g.edges.len() as u64) as usize;
                assert_eq!(dijkstra(&g, source), reference(&g, source), "case {case}");
            }
        }
    }
}
