//! Jump point search (Harabor & Grastien, AAAI 2011), on the search's own grid: the same moves,
//! corner rule and octile lengths as [`Mode::AStar`](super::Mode::AStar), and the same optimal
//! path lengths; only which of several equally short paths it returns may differ.
//!
//! # Definition
//! JPS is A* over *jump points* instead of over every cell. From an expanded point it scans
//! along each direction that the pruning rules keep, and stops the scan only where a shortest
//! path may have to turn:
//!
//! - **Straight scans** (east, west, north, south) stop at the goal, or at a cell with a *forced
//!   neighbour*: for a move `(dc, 0)` onto cell `x`, a side `s` (the rows above and below) where
//!   `x + s` is free and `x − dc + s` is blocked (and symmetrically for vertical moves). They end
//!   without a point at a blocked cell.
//! - **Diagonal scans** `(dc, dr)` take each step only when the target and both orthogonal cells
//!   are free (no corner cutting), and stop at the goal or at a cell from which a straight scan
//!   along `(dc, 0)` or `(0, dr)` finds a jump point.
//! - **Pruning** at an expanded point reached in direction `(dc, dr)`: after a diagonal move, the
//!   scans `(dc, 0)`, `(0, dr)` and `(dc, dr)`; after a straight move `(dc, 0)`, the scans
//!   `(dc, 0)`, `(0, ±1)` and `(dc, ±1)` on the sides that are free (symmetrically for vertical
//!   moves). The start scans all 8 directions.
//!
//! With corner cutting forbidden, turns can only be forced next to obstacles beside a straight
//! scan, which is why diagonal scans need no forced-neighbour test of their own.
//!
//! The scans read the grid as bit lines (one per row and one per column, built on a searcher's
//! first jump point search), so a straight scan tests 64 cells a step; the jump points, and so
//! the search, are those of the cell-by-cell definition above.
//!
//! Keys are A*'s: `g` and the octile heuristic kept as exact counts of straight and diagonal
//! steps, ties to the smaller `h`, then to the lowest flat index. `expansions` counts expanded
//! jump points (the goal included), [`SearchOutput::scanned`] the cells the scans stepped onto.
//! The returned path lists every cell (the jumps filled in), so it is a path of the search's
//! moves; its `cost` is its octile length as for every mode.

use std::time::Instant;

use super::open::{entry, entry_node};
use super::{SearchOutput, SearchParams, Searcher};
use crate::geometry::{MOVES, Steps, octile_steps, steps_len};
use crate::map::Cell;

/// The padded grid's free flags as bits, one line of 64-bit words per row and per column, so a
/// straight scan tests 64 cells at a time. Bit `k` of word `j` of a line is cell `64·j + k`
/// along it.
#[derive(Default)]
struct Lines {
    words: usize,
    bits: Vec<u64>,
}

impl Lines {
    /// `count` lines of `len` cells; `free(line, pos)` says whether a cell is free.
    fn new(count: usize, len: usize, free: impl Fn(usize, usize) -> bool) -> Self {
        let words = len.div_ceil(64);
        let mut bits = vec![0u64; count * words];
        for line in 0..count {
            for pos in 0..len {
                if free(line, pos) {
                    bits[line * words + pos / 64] |= 1 << (pos % 64);
                }
            }
        }
        Lines { words, bits }
    }

    #[inline(always)]
    fn line(&self, i: usize) -> &[u64] {
        &self.bits[i * self.words..(i + 1) * self.words]
    }
}

/// The straight scan along one line from position `i`, forwards or backwards, with the two
/// neighbouring lines `a` and `b`: the first position that is blocked (`None`), the goal, or
/// has a forced neighbour (a side cell free whose predecessor along the side line is blocked),
/// as in the module docs, found a word at a time. Returns the jump point and how many cells
/// the scan stepped onto.
#[inline]
fn scan_line(
    l: &[u64],
    a: &[u64],
    b: &[u64],
    i: usize,
    forward: bool,
    goal: Option<usize>,
) -> (Option<usize>, usize) {
    let n = l.len();
    let goal_bit = |k: usize| match goal {
        Some(g) if g / 64 == k => 1u64 << (g % 64),
        _ => 0,
    };
    let hit = |x: usize| {
        let free = l[x / 64] >> (x % 64) & 1 != 0;
        let stepped = x.abs_diff(i) - usize::from(!free);
        (free.then_some(x), stepped)
    };
    if forward {
        let mut k = (i + 1) / 64;
        let mut mask = !0u64 << ((i + 1) % 64);
        loop {
            // Bit x of the shifted side lines holds the cell before x along the line.
            let carry = |v: &[u64]| if k > 0 { v[k - 1] >> 63 } else { 0 };
            let (sa, sb) = ((a[k] << 1) | carry(a), (b[k] << 1) | carry(b));
            let forced = (a[k] & !sa) | (b[k] & !sb);
            let cand = (!l[k] | forced | goal_bit(k)) & mask;
            if cand != 0 {
                return hit(k * 64 + cand.trailing_zeros() as usize);
            }
            k += 1;
            mask = !0;
            if k == n {
                // Unreachable: the padded border is blocked.
                return (None, 0);
            }
        }
    } else {
        let mut k = (i - 1) / 64;
        let mut mask = !0u64 >> (63 - (i - 1) % 64);
        loop {
            // Bit x of the shifted side lines holds the cell after x along the line.
            let carry = |v: &[u64]| if k + 1 < n { v[k + 1] << 63 } else { 0 };
            let (sa, sb) = ((a[k] >> 1) | carry(a), (b[k] >> 1) | carry(b));
            let forced = (a[k] & !sa) | (b[k] & !sb);
            let cand = (!l[k] | forced | goal_bit(k)) & mask;
            if cand != 0 {
                return hit(k * 64 + 63 - cand.leading_zeros() as usize);
            }
            if k == 0 {
                return (None, 0);
            }
            k -= 1;
            mask = !0;
        }
    }
}

/// Per-query state of a jump point search, kept by the [`Searcher`] and reset lazily with a
/// generation stamp like the other modes' node states; the bit lines are built on the first
/// jump point search of a searcher.
#[derive(Default)]
pub(super) struct JpsState {
    rows: Lines,
    cols: Lines,
    /// Generation of each padded cell's entry; the entry belongs to this query when it matches.
    stamp: Vec<u32>,
    closed: Vec<bool>,
    g: Vec<Steps>,
    parent: Vec<u32>,
    generation: u32,
}

impl JpsState {
    fn reset(&mut self, free: &[u8], pw: usize) {
        let cells = free.len();
        if self.stamp.len() != cells {
            let ph = cells / pw;
            *self = JpsState {
                rows: Lines::new(ph, pw, |r, c| free[r * pw + c] != 0),
                cols: Lines::new(pw, ph, |c, r| free[r * pw + c] != 0),
                stamp: vec![0; cells],
                closed: vec![false; cells],
                g: vec![(0, 0); cells],
                parent: vec![0; cells],
                generation: 0,
            };
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
    }

    #[inline(always)]
    fn seen(&self, p: usize) -> bool {
        self.stamp[p] == self.generation
    }
}

/// The grid as the scans read it: the padded free flags (blocked border) and the padded width,
/// and the same flags as bit lines for the straight scans.
struct Scan<'a> {
    free: &'a [u8],
    rows: &'a Lines,
    cols: &'a Lines,
    pw: isize,
    goal: usize,
    scanned: usize,
}

impl Scan<'_> {
    #[inline(always)]
    fn free(&self, p: isize) -> bool {
        // SAFETY-free indexing: every probe is at most one cell from a cell of the padded grid
        // that is free (never the border), so it stays inside the padded buffer.
        self.free[p as usize] != 0
    }

    /// The straight scan from `p` along `d` (`±1` or `±pw`).
    fn straight(&mut self, p: isize, d: isize) -> Option<usize> {
        let pw = self.pw as usize;
        let (c, r) = (p as usize % pw, p as usize / pw);
        let (g_c, g_r) = (self.goal % pw, self.goal / pw);
        let (found, stepped) = if d == 1 || d == -1 {
            let goal = (g_r == r).then_some(g_c);
            let (l, a, b) = (
                self.rows.line(r),
                self.rows.line(r - 1),
                self.rows.line(r + 1),
            );
            let (x, n) = scan_line(l, a, b, c, d == 1, goal);
            (x.map(|x| r * pw + x), n)
        } else {
            let goal = (g_c == c).then_some(g_r);
            let (l, a, b) = (
                self.cols.line(c),
                self.cols.line(c - 1),
                self.cols.line(c + 1),
            );
            let (y, n) = scan_line(l, a, b, r, d > 0, goal);
            (y.map(|y| y * pw + c), n)
        };
        self.scanned += stepped;
        found
    }

    /// The diagonal scan from `p` along `dc` (`±1`) and `dr` (`±pw`).
    fn diagonal(&mut self, mut p: isize, dc: isize, dr: isize) -> Option<usize> {
        loop {
            if !(self.free(p + dc) && self.free(p + dr) && self.free(p + dc + dr)) {
                return None;
            }
            p += dc + dr;
            self.scanned += 1;
            if p as usize == self.goal
                || self.straight(p, dc).is_some()
                || self.straight(p, dr).is_some()
            {
                return Some(p as usize);
            }
        }
    }

    /// The scan from `p` in direction (`dc`, `dr`), each in -1..=1.
    fn jump(&mut self, p: usize, dc: isize, dr: isize) -> Option<usize> {
        let p = p as isize;
        match (dc, dr) {
            (0, _) => self.straight(p, dr * self.pw),
            (_, 0) => self.straight(p, dc),
            _ => self.diagonal(p, dc, dr * self.pw),
        }
    }
}

/// The sign of each coordinate difference from `from` to `to` (padded indices, width `pw`).
#[inline]
fn direction(from: usize, to: usize, pw: usize) -> (isize, isize) {
    let (fc, fr) = ((from % pw) as isize, (from / pw) as isize);
    let (tc, tr) = ((to % pw) as isize, (to / pw) as isize);
    ((tc - fc).signum(), (tr - fr).signum())
}

/// The directions a point reached in direction (`dc`, `dr`) scans (see the module docs);
/// `None` (the start) scans all eight. Returns how many of `out` it filled.
fn pruned(dir: Option<(isize, isize)>, out: &mut [(isize, isize); 8]) -> usize {
    let list: &[(isize, isize)] = match dir {
        None => {
            *out = MOVES.map(|(dc, dr)| (dc as isize, dr as isize));
            return 8;
        }
        Some((dc, 0)) => &[(dc, 0), (0, 1), (0, -1), (dc, 1), (dc, -1)],
        Some((0, dr)) => &[(0, dr), (1, 0), (-1, 0), (1, dr), (-1, dr)],
        Some((dc, dr)) => &[(dc, 0), (0, dr), (dc, dr)],
    };
    out[..list.len()].copy_from_slice(list);
    list.len()
}

impl Searcher {
    /// Jump point search from `start` to `goal` (free cells): see the module docs.
    pub(super) fn jump_point_search(
        &mut self,
        start: Cell,
        goal: Cell,
        params: &SearchParams,
    ) -> SearchOutput {
        let t0 = Instant::now();
        let pw = self.pw;
        let w = self.width as usize;
        let (sp, gp) = (self.pad(start), self.pad(goal));
        let limit = params.max_expansions.unwrap_or(usize::MAX);
        let st = &mut self.jps;
        st.reset(&self.free, pw);
        let mut scan = Scan {
            free: &self.free,
            rows: &st.rows,
            cols: &st.cols,
            pw: pw as isize,
            goal: gp,
            scanned: 0,
        };
        let (gc, gr) = (gp % pw, gp / pw);
        let h_of =
            |p: usize| octile_steps((p % pw).abs_diff(gc) as u64, (p / pw).abs_diff(gr) as u64);
        let key = |g: Steps, h: Steps| (steps_len((g.0 + h.0, g.1 + h.1)), steps_len(h));
        let open = &mut self.open;
        let unpad = |p: usize| -> u32 { ((p / pw - 1) * w + p % pw - 1) as u32 };

        let mut out = SearchOutput::default();
        let h0 = h_of(sp);
        let (f0, hk0) = key((0, 0), h0);
        st.stamp[sp] = st.generation;
        st.closed[sp] = false;
        st.g[sp] = (0, 0);
        st.parent[sp] = sp as u32;
        open.reset(f0);
        open.push(entry(f0, hk0, sp as u32), f0);
        let mut dirs = [(0isize, 0isize); 8];
        while let Some(e) = open.pop(|p| st.seen(p) && st.closed[p]) {
            let u = entry_node(e);
            if st.closed[u] {
                continue;
            }
            st.closed[u] = true;
            out.expansions += 1;
            out.closed.push(unpad(u));
            if u == gp {
                out.found = true;
                break;
            }
            if out.expansions >= limit {
                break;
            }
            let from = (u != sp).then(|| direction(st.parent[u] as usize, u, pw));
            let gu = st.g[u];
            let n = pruned(from, &mut dirs);
            for &(dc, dr) in &dirs[..n] {
                let Some(v) = scan.jump(u, dc, dr) else {
                    continue;
                };
                let (vc, vr) = (v % pw, v / pw);
                let step = octile_steps(vc.abs_diff(u % pw) as u64, vr.abs_diff(u / pw) as u64);
                let gv = (gu.0 + step.0, gu.1 + step.1);
                if st.seen(v) && (st.closed[v] || steps_len(st.g[v]) <= steps_len(gv)) {
                    continue;
                }
                st.stamp[v] = st.generation;
                st.closed[v] = false;
                st.g[v] = gv;
                st.parent[v] = u as u32;
                let (f, h) = key(gv, h_of(v));
                open.push(entry(f, h, v as u32), f);
            }
        }
        out.scanned = scan.scanned;
        if out.found {
            // Parents are jump points; the cells between two are a straight or diagonal line.
            let mut path = vec![unpad(gp)];
            let mut p = gp;
            while p != sp {
                let q = st.parent[p] as usize;
                let (dc, dr) = direction(q, p, pw);
                let back = dc + dr * pw as isize;
                while p != q {
                    p = (p as isize - back) as usize;
                    path.push(unpad(p));
                }
            }
            path.reverse();
            out.cost = crate::path::path_cost(self.width, &path);
            out.path = path;
        }
        out.time = t0.elapsed();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The word-at-a-time scan finds what a cell-by-cell scan finds, across word boundaries, in
    /// both directions, with and without a goal on the line.
    #[test]
    fn bit_scans_equal_cell_by_cell_scans() {
        let mut rng = crate::rng::SplitMix64::new(5);
        for len in [3usize, 63, 64, 65, 130, 200] {
            for _ in 0..200 {
                let density = [0.05, 0.3, 0.6][rng.below(3) as usize];
                // Three lines with blocked ends, as the padded grid has.
                let cells: Vec<Vec<bool>> = (0..3)
                    .map(|_| {
                        (0..len)
                            .map(|x| x > 0 && x + 1 < len && !rng.chance(density))
                            .collect()
                    })
                    .collect();
                let lines = Lines::new(3, len, |l, x| cells[l][x]);
                let free = |l: usize, x: usize| cells[l][x];
                for i in 1..len - 1 {
                    if !free(1, i) {
                        continue;
                    }
                    let goal = rng.chance(0.3).then(|| rng.below(len as u64) as usize);
                    for forward in [true, false] {
                        let step = |x: usize| if forward { x + 1 } else { x - 1 };
                        let (mut x, mut stepped) = (i, 0);
                        let want = loop {
                            let prev = x;
                            x = step(x);
                            if !free(1, x) {
                                break None;
                            }
                            stepped += 1;
                            let forced =
                                (free(0, x) && !free(0, prev)) || (free(2, x) && !free(2, prev));
                            if Some(x) == goal || forced {
                                break Some(x);
                            }
                        };
                        let got = scan_line(
                            lines.line(1),
                            lines.line(0),
                            lines.line(2),
                            i,
                            forward,
                            goal,
                        );
                        assert_eq!(
                            got,
                            (want, stepped),
                            "len {len} from {i} forward {forward} goal {goal:?}"
                        );
                    }
                }
            }
        }
    }
}
