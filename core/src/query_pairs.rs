//! The benchmark protocol of the paper: random start/goal pairs on free cells, separated by at
//! least a fraction of the map diagonal; or pairs read from a file.
//!
//! Pairs are drawn only within one connected free component (connectivity under the search's
//! move rule: 8-connected, no corner cutting), so every drawn query has a solution. Draws are
//! deterministic for a given seed.

use std::path::Path;

use crate::grid::Grid;
use crate::map::Cell;
use crate::rng::SplitMix64;

/// A start/goal pair in image pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pair {
    pub start: Cell,
    pub goal: Cell,
}

/// Errors of the protocol.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("cannot read pairs file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Parse {
        path: String,
        line: usize,
        message: String,
    },
    #[error("the map has no free cells")]
    NoFreeCells,
    #[error("min separation must be a finite fraction >= 0 of the diagonal, got {0}")]
    BadSeparation(f64),
    #[error(
        "could not draw {wanted} pairs separated by {min_cells:.1} cells after {attempts} attempts (got {got})"
    )]
    TooFewPairs {
        wanted: usize,
        got: usize,
        min_cells: f64,
        attempts: usize,
    },
}

/// Labels of the connected free components (under the search's move rule), `u32::MAX` for
/// blocked cells. Returns the labels and the size of each component.
pub fn components(grid: &Grid) -> (Vec<u32>, Vec<usize>) {
    let (w, h) = (grid.width as i64, grid.height as i64);
    let free = grid.free_cells();
    let mut label = vec![u32::MAX; grid.len()];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    let is_free =
        |c: i64, r: i64| c >= 0 && r >= 0 && c < w && r < h && free[(r * w + c) as usize] != 0;
    for s in 0..grid.len() {
        if free[s] == 0 || label[s] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        label[s] = id;
        stack.push(s);
        while let Some(u) = stack.pop() {
            size += 1;
            let (c, r) = ((u as i64) % w, (u as i64) / w);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    if dr == 0 && dc == 0 {
                        continue;
                    }
                    let (nc, nr) = (c + dc, r + dr);
                    if !is_free(nc, nr) {
                        continue;
                    }
                    if dr != 0 && dc != 0 && (!is_free(c + dc, r) || !is_free(c, r + dr)) {
                        continue;
                    }
                    let v = (nr * w + nc) as usize;
                    if label[v] == u32::MAX {
                        label[v] = id;
                        stack.push(v);
                    }
                }
            }
        }
        sizes.push(size);
    }
    (label, sizes)
}

/// Draws `n` pairs: start and goal uniformly among the free cells, kept when both lie in the same
/// component and their Euclidean distance is at least `min_separation` × the map diagonal.
pub fn random_pairs(
    grid: &Grid,
    n: usize,
    seed: u64,
    min_separation: f64,
) -> Result<Vec<Pair>, ProtocolError> {
    if !(min_separation.is_finite() && min_separation >= 0.0) {
        return Err(ProtocolError::BadSeparation(min_separation));
    }
    let free: Vec<u32> = (0..grid.len() as u32)
        .filter(|&i| grid.free_cells()[i as usize] != 0)
        .collect();
    if free.is_empty() {
        return Err(ProtocolError::NoFreeCells);
    }
    let (label, _) = components(grid);
    let diag = ((grid.width as f64).powi(2) + (grid.height as f64).powi(2)).sqrt();
    let min_cells = min_separation * diag;
    let mut rng = SplitMix64::new(seed);
    let mut pairs = Vec::with_capacity(n);
    let max_attempts = 10_000 + 2_000 * n;
    let mut attempts = 0;
    while pairs.len() < n {
        if attempts >= max_attempts {
            return Err(ProtocolError::TooFewPairs {
                wanted: n,
                got: pairs.len(),
                min_cells,
                attempts,
            });
        }
        attempts += 1;
        let s = free[rng.below(free.len() as u64) as usize];
        let g = free[rng.below(free.len() as u64) as usize];
        if s == g || label[s as usize] != label[g as usize] {
            continue;
        }
        let (a, b) = (grid.cell(s as usize), grid.cell(g as usize));
        let d =
            ((a.col as f64 - b.col as f64).powi(2) + (a.row as f64 - b.row as f64).powi(2)).sqrt();
        if d < min_cells {
            continue;
        }
        pairs.push(Pair { start: a, goal: b });
    }
    Ok(pairs)
}

/// Parses pairs: one `sx sy gx gy` per line (image pixel coordinates `col row`, row 0 = top),
/// separated by spaces, tabs or commas; blank lines and `#` comments are ignored.
pub fn parse_pairs(text: &str, path: &str) -> Result<Vec<Pair>, ProtocolError> {
    let mut pairs = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let nums: Result<Vec<u32>, _> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<u32>())
            .collect();
        let err = |message: String| ProtocolError::Parse {
            path: path.to_string(),
            line: i + 1,
            message,
        };
        let nums = nums.map_err(|e| {
            err(format!(
                "expected four non-negative integers `sx sy gx gy`: {e}"
            ))
        })?;
        if nums.len() != 4 {
            return Err(err(format!(
                "expected four numbers `sx sy gx gy`, got {}",
                nums.len()
            )));
        }
        pairs.push(Pair {
            start: Cell::new(nums[0], nums[1]),
            goal: Cell::new(nums[2], nums[3]),
        });
    }
    Ok(pairs)
}

/// Reads a pairs file (see [`parse_pairs`]).
pub fn read_pairs(path: impl AsRef<Path>) -> Result<Vec<Pair>, ProtocolError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ProtocolError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_pairs(&text, &path.display().to_string())
}

/// Writes pairs in the format [`parse_pairs`] reads.
pub fn format_pairs(pairs: &[Pair]) -> String {
    let mut s = String::from("# sx sy gx gy (image pixel col row, row 0 = top)\n");
    for p in pairs {
        s.push_str(&format!(
            "{} {} {} {}\n",
            p.start.col, p.start.row, p.goal.col, p.goal.row
        ));
    }
    s
}
