//! Procedural map families: the eight classes of the motion-planning (MP) dataset that Neural A*
//! trains on, re-created from their descriptions, and indoor floor plans (the classic families,
//! square maps without a physical scale), and the places robots are run in, drawn in metres at a
//! resolution and on square or rectangular maps ([`crate::sites`]).
//!
//! Every generator draws an obstacle layout on a square canvas of side `size` from its own
//! random stream; all lengths are proportions of the side (`u = size / 32` is one "MP pixel"), so
//! the same design appears at every size, with thin walls of `u` to `2u` cells. The MP classes
//! are finally turned by one of the 8 symmetries of the square. Whether a map is usable (large
//! enough free component, all start bands populated) is decided by [`crate::problems`]; a
//! rejected map is redrawn from the same stream.

use crate::canvas::Canvas;
use crate::rng::Rng;
use crate::shape::Shape;
use crate::sites;

/// A map family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Parallel walls, each with one gap; the gaps alternate between the two ends.
    AlternatingGaps,
    /// One bug trap (a U-shaped enclosure) in a forest of blobs.
    BugtrapForest,
    /// Scattered disks and rectangles.
    Forest,
    /// One to three walls with a gap each, plus a sparse forest.
    GapsAndForest,
    /// A maze of corridors (randomised depth-first search, a few loops).
    Mazes,
    /// Several small bug traps, each opening in its own direction.
    MultipleBugtraps,
    /// Parallel walls whose gaps shift from wall to wall.
    ShiftingGaps,
    /// One large bug trap, often with inward lips at its mouth.
    SingleBugtrap,
    /// Indoor floor plans: rooms, corridors, doors, clutter, thick walls.
    Indoor,
    /// Warehouses: rows of shelf racks with aisles, cross-aisles and a main aisle.
    Warehouse,
    /// Open halls: pillars, scattered obstacles, a few partitions.
    OpenHall,
    /// Long corridors with branches, dead ends and rooms through doors.
    Corridors,
    /// Small walled arenas with a few large obstacles.
    Arena,
    /// One of the four above with scan artefacts: speckle, broken walls, unknown borders.
    Scanned,
}

/// `a` then `b` (`C` = `A + B`, checked when the constant is built).
const fn join<const A: usize, const B: usize, const C: usize>(
    a: [Family; A],
    b: [Family; B],
) -> [Family; C] {
    assert!(A + B == C, "join: C must be A + B");
    let mut out = [Family::Indoor; C];
    let mut i = 0;
    while i < C {
        out[i] = if i < A { a[i] } else { b[i - A] };
        i += 1;
    }
    out
}

impl Family {
    /// The eight MP classes.
    pub const MP: [Family; 8] = [
        Family::AlternatingGaps,
        Family::BugtrapForest,
        Family::Forest,
        Family::GapsAndForest,
        Family::Mazes,
        Family::MultipleBugtraps,
        Family::ShiftingGaps,
        Family::SingleBugtrap,
    ];

    /// The classic families: the MP classes, then indoor plans (square maps, no physical scale).
    pub const CLASSIC: [Family; 9] = join(Family::MP, [Family::Indoor]);

    /// The places robots are run in ([`crate::sites`]): drawn in metres at 0.025–0.1 m a cell,
    /// on square or rectangular maps.
    pub const SITES: [Family; 5] = [
        Family::Warehouse,
        Family::OpenHall,
        Family::Corridors,
        Family::Arena,
        Family::Scanned,
    ];

    /// Every family: the classic ones, then the sites (a family's position here is its id).
    pub const ALL: [Family; 14] = join(Family::CLASSIC, Family::SITES);

    /// The name used in file names and on the command line (the MP class names).
    pub fn name(self) -> &'static str {
        match self {
            Family::AlternatingGaps => "alternating_gaps",
            Family::BugtrapForest => "bugtrap_forest",
            Family::Forest => "forest",
            Family::GapsAndForest => "gaps_and_forest",
            Family::Mazes => "mazes",
            Family::MultipleBugtraps => "multiple_bugtraps",
            Family::ShiftingGaps => "shifting_gaps",
            Family::SingleBugtrap => "single_bugtrap",
            Family::Indoor => "indoor",
            Family::Warehouse => "warehouse",
            Family::OpenHall => "open_hall",
            Family::Corridors => "corridors",
            Family::Arena => "arena",
            Family::Scanned => "scanned",
        }
    }

    /// True for the families that draw square maps only (the classic ones).
    pub fn square_only(self) -> bool {
        !Family::SITES.contains(&self)
    }

    /// A stable number of the family (part of every map's seed stream).
    pub fn id(self) -> u64 {
        Family::ALL.iter().position(|&f| f == self).unwrap() as u64
    }

    pub fn from_name(s: &str) -> Option<Family> {
        Family::ALL.iter().copied().find(|f| f.name() == s)
    }

    /// Draws one map of `shape` (square for a [`Family::square_only`] family, sides ≥ 16) and
    /// its resolution in metres per cell (none for the classic families).
    pub fn generate(self, shape: Shape, rng: &mut Rng) -> (Canvas, Option<f64>) {
        let size = shape.width;
        let site = |s: sites::Site| (s.canvas, Some(s.resolution));
        let c = match self {
            Family::AlternatingGaps => gaps(size, rng, GapStyle::Alternating),
            Family::ShiftingGaps => gaps(size, rng, GapStyle::Shifting),
            Family::Forest => {
                let mut c = Canvas::new(size, true);
                let d = rng.range_f(0.15, 0.32);
                forest(&mut c, rng, d);
                c
            }
            Family::GapsAndForest => gaps_and_forest(size, rng),
            Family::Mazes => maze(size, rng),
            Family::SingleBugtrap => single_bugtrap(size, rng),
            Family::MultipleBugtraps => multiple_bugtraps(size, rng),
            Family::BugtrapForest => bugtrap_forest(size, rng),
            Family::Indoor => return (crate::indoor::floor_plan(size, rng), None),
            Family::Warehouse => return site(sites::warehouse(shape, rng)),
            Family::OpenHall => return site(sites::open_hall(shape, rng)),
            Family::Corridors => return site(sites::corridors(shape, rng)),
            Family::Arena => return site(sites::arena(shape, rng)),
            Family::Scanned => return site(sites::scanned(shape, rng)),
        };
        let k = rng.below(8) as u8;
        (c.dihedral(k), None)
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One MP pixel in cells.
fn unit(size: u32) -> f64 {
    size as f64 / 32.0
}

/// A wall thickness of `lo..hi` MP pixels, at least one cell.
fn thickness(size: u32, rng: &mut Rng, lo: f64, hi: f64) -> i64 {
    ((unit(size) * rng.range_f(lo, hi)).round() as i64).max(1)
}

#[derive(Clone, Copy, PartialEq)]
enum GapStyle {
    Alternating,
    Shifting,
}

/// Vertical walls across the whole map at roughly even spacing, one gap each.
fn gaps(size: u32, rng: &mut Rng, style: GapStyle) -> Canvas {
    let s = size as i64;
    let mut c = Canvas::new(size, true);
    let k = rng.range_i(2, if size >= 64 { 5 } else { 4 });
    let t = thickness(size, rng, 0.8, 2.0);
    let g = ((s as f64 * rng.range_f(0.12, 0.25)).round() as i64).max(2);
    let spacing = s as f64 / (k + 1) as f64;
    let margin = (s as f64 * rng.range_f(0.0, 0.1)).round() as i64;
    let staircase = rng.chance(0.5);
    let y_first = rng.range_i(0, s - g);
    let step = rng.range_f(0.5, 1.2) * (s - g) as f64 / k as f64
        * if rng.chance(0.5) { 1.0 } else { -1.0 };
    for i in 0..k {
        let jitter = rng.range_f(-0.15, 0.15) * spacing;
        let x = ((i + 1) as f64 * spacing + jitter - t as f64 / 2.0).round() as i64;
        c.block(x, 0, x + t, s);
        let y0 = match style {
            GapStyle::Alternating => {
                if i % 2 == 0 {
                    margin
                } else {
                    s - margin - g
                }
            }
            GapStyle::Shifting if staircase => {
                let y = y_first as f64 + step * i as f64 + rng.range_f(-0.05, 0.05) * s as f64;
                (y.round() as i64).rem_euclid(s - g + 1)
            }
            GapStyle::Shifting => rng.range_i(0, s - g),
        };
        c.clear(x, y0, x + t, y0 + g);
    }
    c
}

/// Scatters disks and rectangles of 1 to 6 MP pixels until about `density` of the map is blocked.
fn forest(c: &mut Canvas, rng: &mut Rng, density: f64) {
    let s = c.size() as f64;
    let u = unit(c.size());
    let start_blocked = 1.0 - c.free_fraction();
    let target = (start_blocked + density).min(0.95);
    for _ in 0..10_000 {
        if 1.0 - c.free_fraction() >= target {
            break;
        }
        let (x, y) = (rng.range_f(0.0, s), rng.range_f(0.0, s));
        if rng.chance(0.5) {
            let r = (u * rng.range_f(0.8, 2.6)).max(0.75);
            c.disk(x, y, r, false);
        } else {
            let w = ((u * rng.range_f(1.5, 5.0)).round() as i64).max(1);
            let h = ((u * rng.range_f(1.5, 5.0)).round() as i64).max(1);
            let (x0, y0) = (x as i64 - w / 2, y as i64 - h / 2);
            c.block(x0, y0, x0 + w, y0 + h);
        }
    }
}

fn gaps_and_forest(size: u32, rng: &mut Rng) -> Canvas {
    let s = size as i64;
    let mut c = Canvas::new(size, true);
    let k = rng.range_i(1, 3);
    let t = thickness(size, rng, 0.8, 2.0);
    let spacing = s as f64 / (k + 1) as f64;
    let mut gaps = Vec::new();
    for i in 0..k {
        let x = ((i + 1) as f64 * spacing + rng.range_f(-0.2, 0.2) * spacing).round() as i64;
        let g = ((s as f64 * rng.range_f(0.12, 0.28)).round() as i64).max(2);
        let y0 = rng.range_i(0, s - g);
        c.block(x, 0, x + t, s);
        gaps.push((x, y0, g));
    }
    let d = rng.range_f(0.06, 0.16);
    forest(&mut c, rng, d);
    // The gaps stay open (a blob may narrow the approach, not close the gap itself).
    for (x, y0, g) in gaps {
        c.clear(x, y0, x + t, y0 + g);
    }
    c
}

/// A perfect maze by randomised depth-first search on a lattice of `cw`-wide corridors separated
/// by `ww`-thick walls, then ~4% of the remaining inner walls knocked out (a few loops).
fn maze(size: u32, rng: &mut Rng) -> Canvas {
    let s = size as i64;
    let u = unit(size);
    let cw = ((u * rng.range_f(2.0, 3.6)).round() as i64).max(1);
    let ww = ((u * rng.range_f(0.8, 1.5)).round() as i64).max(1);
    let p = cw + ww;
    let n = ((s - ww) / p).max(2);
    let off = ((s - (n * p + ww)) / 2).max(0);
    let mut c = Canvas::new(size, false);
    let origin = |i: i64| off + ww + i * p;
    for j in 0..n {
        for i in 0..n {
            c.clear(origin(i), origin(j), origin(i) + cw, origin(j) + cw);
        }
    }
    let idx = |i: i64, j: i64| (j * n + i) as usize;
    let mut seen = vec![false; (n * n) as usize];
    let mut stack = vec![(rng.range_i(0, n - 1), rng.range_i(0, n - 1))];
    seen[idx(stack[0].0, stack[0].1)] = true;
    let open_between = |c: &mut Canvas, (i, j): (i64, i64), (a, b): (i64, i64)| {
        let (x0, y0) = (origin(i.min(a)), origin(j.min(b)));
        if i != a {
            c.clear(x0 + cw, y0, x0 + cw + ww, y0 + cw);
        } else {
            c.clear(x0, y0 + cw, x0 + cw, y0 + cw + ww);
        }
    };
    while let Some(&(i, j)) = stack.last() {
        let mut nbrs = Vec::with_capacity(4);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (a, b) = (i + di, j + dj);
            if a >= 0 && b >= 0 && a < n && b < n && !seen[idx(a, b)] {
                nbrs.push((a, b));
            }
        }
        if nbrs.is_empty() {
            stack.pop();
            continue;
        }
        let next = *rng.pick(&nbrs);
        open_between(&mut c, (i, j), next);
        seen[idx(next.0, next.1)] = true;
        stack.push(next);
    }
    for j in 0..n {
        for i in 0..n {
            if i + 1 < n && rng.chance(0.04) {
                open_between(&mut c, (i, j), (i + 1, j));
            }
            if j + 1 < n && rng.chance(0.04) {
                open_between(&mut c, (i, j), (i, j + 1));
            }
        }
    }
    c
}

/// Direction a bug trap opens to.
#[derive(Clone, Copy)]
enum Dir {
    East,
    West,
    South,
    North,
}

/// Draws a U-shaped trap of outer size `w × h` centred at `(cx, cy)`, walls `t` thick, open
/// towards `dir`; `lip` (a fraction of the mouth) grows inward lips from both ends of the mouth.
fn bugtrap(c: &mut Canvas, cx: i64, cy: i64, w: i64, h: i64, t: i64, dir: Dir, lip: f64) {
    // Draw opening East in local coordinates, then map each rectangle.
    let (x0, y0) = (cx - w / 2, cy - h / 2);
    let (x1, y1) = (x0 + w, y0 + h);
    let mut rects = vec![
        (x0, y0, x1, y0 + t), // top arm
        (x0, y1 - t, x1, y1), // bottom arm
        (x0, y0, x0 + t, y1), // back
    ];
    if lip > 0.0 {
        let l = ((h as f64 * lip).round() as i64).max(t);
        rects.push((x1 - t, y0, x1, y0 + l));
        rects.push((x1 - t, y1 - l, x1, y1));
    }
    for (a0, b0, a1, b1) in rects {
        // Local coordinates relative to the centre, mapped by the direction.
        let (lx0, ly0, lx1, ly1) = (a0 - cx, b0 - cy, a1 - cx, b1 - cy);
        let (gx0, gy0, gx1, gy1) = match dir {
            Dir::East => (lx0, ly0, lx1, ly1),
            Dir::West => (-lx1, ly0, -lx0, ly1),
            Dir::South => (ly0, lx0, ly1, lx1),
            Dir::North => (ly0, -lx1, ly1, -lx0),
        };
        c.block(cx + gx0, cy + gy0, cx + gx1, cy + gy1);
    }
}

fn random_dir(rng: &mut Rng) -> Dir {
    *rng.pick(&[Dir::East, Dir::West, Dir::South, Dir::North])
}

/// How a trap near the map's centre is drawn at random: its outer width and height and the
/// offset of its centre as fractions of the side, the chance of lips and their size.
struct CentredTrap {
    w: (f64, f64),
    h: (f64, f64),
    offset: f64,
    lip_chance: f64,
    lip: (f64, f64),
}

impl CentredTrap {
    /// Width range, height range, centre offset, lip chance, lip range.
    fn new(w: (f64, f64), h: (f64, f64), offset: f64, lip_chance: f64, lip: (f64, f64)) -> Self {
        Self {
            w,
            h,
            offset,
            lip_chance,
            lip,
        }
    }
}

/// A fresh canvas with one trap open East near its centre, drawn as `p` says.
fn centred_bugtrap(size: u32, rng: &mut Rng, p: CentredTrap) -> Canvas {
    let s = size as i64;
    let mut c = Canvas::new(size, true);
    let w = (s as f64 * rng.range_f(p.w.0, p.w.1)).round() as i64;
    let h = (s as f64 * rng.range_f(p.h.0, p.h.1)).round() as i64;
    let cx = s / 2 + (s as f64 * rng.range_f(-p.offset, p.offset)) as i64;
    let cy = s / 2 + (s as f64 * rng.range_f(-p.offset, p.offset)) as i64;
    let t = thickness(size, rng, 0.8, 2.0);
    let lip = random_lip(rng, p.lip_chance, p.lip);
    bugtrap(&mut c, cx, cy, w, h, t, Dir::East, lip);
    c
}

/// With probability `chance` a lip fraction drawn from `range`, else none (0).
fn random_lip(rng: &mut Rng, chance: f64, range: (f64, f64)) -> f64 {
    if rng.chance(chance) {
        rng.range_f(range.0, range.1)
    } else {
        0.0
    }
}

fn single_bugtrap(size: u32, rng: &mut Rng) -> Canvas {
    let trap = CentredTrap::new((0.3, 0.6), (0.35, 0.65), 0.12, 0.6, (0.1, 0.35));
    centred_bugtrap(size, rng, trap)
}

fn multiple_bugtraps(size: u32, rng: &mut Rng) -> Canvas {
    let s = size as i64;
    let mut c = Canvas::new(size, true);
    let n = rng.range_i(2, if size >= 64 { 6 } else { 4 });
    let t = thickness(size, rng, 0.8, 1.6);
    // Traps keep a clearance of about two MP pixels from each other (a few tries each).
    let clearance = (2.0 * unit(size)).round() as i64;
    let mut boxes: Vec<(i64, i64, i64, i64)> = Vec::new();
    for _ in 0..n {
        for _try in 0..20 {
            let w = ((s as f64 * rng.range_f(0.15, 0.35)).round() as i64).max(3 * t);
            let h = ((s as f64 * rng.range_f(0.15, 0.35)).round() as i64).max(3 * t);
            let m = w.max(h) / 2 + 1;
            let cx = rng.range_i(m.min(s / 2), (s - m).max(s / 2));
            let cy = rng.range_i(m.min(s / 2), (s - m).max(s / 2));
            let bx = (
                cx - m - clearance,
                cy - m - clearance,
                cx + m + clearance,
                cy + m + clearance,
            );
            if boxes
                .iter()
                .any(|b| bx.0 < b.2 && b.0 < bx.2 && bx.1 < b.3 && b.1 < bx.3)
            {
                continue;
            }
            boxes.push((cx - m, cy - m, cx + m, cy + m));
            let lip = random_lip(rng, 0.4, (0.1, 0.3));
            let dir = random_dir(rng);
            bugtrap(&mut c, cx, cy, w, h, t, dir, lip);
            break;
        }
    }
    c
}

fn bugtrap_forest(size: u32, rng: &mut Rng) -> Canvas {
    let trap = CentredTrap::new((0.3, 0.55), (0.3, 0.6), 0.15, 0.4, (0.1, 0.3));
    let mut c = centred_bugtrap(size, rng, trap);
    let d = rng.range_f(0.08, 0.2);
    forest(&mut c, rng, d);
    c
}
