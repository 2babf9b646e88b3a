//! Map families of the places legged robots are run in, drawn in metres at a resolution of
//! 0.025–0.1 m per cell, on square or rectangular maps (aspect ratio up to 1:3):
//!
//! - [`warehouse`]: an outer wall, rows of shelf racks (single or back to back) along one axis
//!   with aisles between them, cross-aisles through long rows, a main aisle at one or both
//!   ends, pallets in the open floor.
//! - [`open_hall`]: an outer wall round one large open floor, often a grid of pillars,
//!   scattered obstacles (boxes, tables, round bins) and a few free-standing partitions.
//! - [`corridors`]: long corridors along the map's long axis (one or two, joined by
//!   cross-corridors), side branches and dead ends, rooms off the corridors through doors.
//! - [`arena`]: a small walled arena (3–10 m) with a few large obstacles and low walls.
//! - [`scanned`]: one of the four above as a laser scan maps it: speckle (isolated occupied
//!   cells in free space, ragged wall edges), broken walls (short runs of a wall missing) and an
//!   unknown border (an irregular band round the map that the scan never saw, an obstacle
//!   as unknown cells are to the planners).
//!
//! Each draw picks its resolution first: log-uniform in [0.025, 0.1] m, narrowed so that the
//! map's long side spans the family's usual extent in metres (clamped to the nearer bound when
//! the map is too small or too large for it); every length is then a number of metres turned
//! into cells (at least one). The layouts are drawn with the long axis horizontal and then
//! turned to the requested shape, then mirrored or turned half-way at random.

use crate::canvas::Canvas;
use crate::rng::Rng;
use crate::shape::Shape;

/// The finest and coarsest resolutions drawn, metres per cell.
pub const RESOLUTION: (f64, f64) = (0.025, 0.1);

/// A drawn map and the resolution it was drawn at.
pub struct Site {
    pub canvas: Canvas,
    /// Metres per cell.
    pub resolution: f64,
}

/// A landscape canvas (`w` ≥ `h`) in metres.
struct Metric {
    c: Canvas,
    res: f64,
    w: i64,
    h: i64,
}

impl Metric {
    /// A canvas of `shape`'s sides laid landscape, at a resolution drawn for an extent of
    /// `extent` metres (the long side) as the module docs say.
    fn new(shape: Shape, extent: (f64, f64), free: bool, rng: &mut Rng) -> Metric {
        let (w, h) = (shape.long_side(), shape.short_side());
        let res = draw_resolution(w, extent, rng);
        Metric {
            c: Canvas::with_shape(w, h, free),
            res,
            w: w as i64,
            h: h as i64,
        }
    }

    /// `m` metres in cells, at least one.
    fn cells(&self, m: f64) -> i64 {
        ((m / self.res).round() as i64).max(1)
    }

    /// A length drawn uniformly in `lo..hi` metres, in cells (at least one).
    fn draw(&self, rng: &mut Rng, lo: f64, hi: f64) -> i64 {
        self.cells(rng.range_f(lo, hi))
    }

    /// An outer wall `t` cells thick along the canvas's border.
    fn outer_wall(&mut self, t: i64) {
        let (w, h) = (self.w, self.h);
        self.c.block(0, 0, w, t);
        self.c.block(0, h - t, w, h);
        self.c.block(0, 0, t, h);
        self.c.block(w - t, 0, w, h);
    }

    /// The canvas turned to `shape` (a quarter turn when it is portrait), then one of the
    /// symmetries that keep its shape.
    fn finish(self, shape: Shape, rng: &mut Rng) -> Site {
        let c = if shape.height > shape.width {
            self.c.dihedral(1)
        } else {
            self.c
        };
        let k = rng.below(8) as u8;
        Site {
            canvas: c.same_shape_symmetry(k),
            resolution: self.res,
        }
    }
}

/// The resolution of a map whose long side is `long` cells and should span `extent` metres:
/// log-uniform over [0.025, 0.1] ∩ [extent.0 / long, extent.1 / long], rounded to 1 mm; the
/// nearer bound of [0.025, 0.1] when the two do not meet.
pub fn draw_resolution(long: u32, extent: (f64, f64), rng: &mut Rng) -> f64 {
    let n = long as f64;
    let lo = (extent.0 / n).max(RESOLUTION.0);
    let hi = (extent.1 / n).min(RESOLUTION.1);
    let r = if lo > hi {
        if extent.0 / n > RESOLUTION.1 {
            RESOLUTION.1
        } else {
            RESOLUTION.0
        }
    } else {
        (lo.ln() + (hi.ln() - lo.ln()) * rng.unit()).exp()
    };
    ((r * 1000.0).round() / 1000.0).clamp(RESOLUTION.0, RESOLUTION.1)
}

/// A warehouse: racks in rows with aisles between them.
pub fn warehouse(shape: Shape, rng: &mut Rng) -> Site {
    let mut m = Metric::new(shape, (12.0, 60.0), true, rng);
    let t = m.draw(rng, 0.15, 0.35);
    m.outer_wall(t);
    let (w, h) = (m.w, m.h);
    // Racks run along x (the long axis) or along y.
    let along_x = rng.chance(0.6);
    let (len_axis, across_axis) = if along_x { (w, h) } else { (h, w) };
    let depth = if rng.chance(0.5) {
        m.draw(rng, 0.8, 1.2)
    } else {
        m.draw(rng, 1.6, 2.4)
    };
    // On a map too small for the drawn sizes the aisles narrow so that racks still fit.
    let aisle = m
        .draw(rng, 1.2, 3.0)
        .clamp(2, ((across_axis - 2 * t - depth) / 2).max(2));
    let main_aisle = m.draw(rng, 2.0, 4.5).clamp(3, (len_axis / 5).max(3));
    let both_ends = rng.chance(0.5);
    let cross_every = m.draw(rng, 6.0, 20.0).max(depth + 2);
    let cross_w = m.draw(rng, 1.5, 3.0).max(2);
    // Along the racks: [r0, r1) between the main aisle(s); across: rows from one side.
    let r0 = t + main_aisle;
    let r1 = len_axis
        - t
        - if both_ends {
            main_aisle
        } else {
            aisle.min(len_axis / 6)
        };
    // As many rows as fit with an aisle before each and after the last (at least one), the
    // spare space put before the first.
    let room = across_axis - 2 * t - aisle;
    let n_rows = (room / (depth + aisle)).max(1);
    let spare = (room - n_rows * (depth + aisle)).max(0);
    let first = t + aisle + rng.range_i(0, spare);
    let rows: Vec<i64> = (0..n_rows).map(|k| first + k * (depth + aisle)).collect();
    for &a in &rows {
        // Rows end a little apart, as racks of different lengths do.
        let mut s = r0 + rng.range_i(0, depth);
        let r1 = r1 - rng.range_i(0, depth);
        while s < r1 {
            let e = (s + cross_every + rng.range_i(-cross_every / 4, cross_every / 4)).min(r1);
            if e - s >= 2 {
                if along_x {
                    m.c.block(s, a, e, a + depth);
                } else {
                    m.c.block(a, s, a + depth, e);
                }
            }
            s = e + cross_w;
        }
    }
    // Pallets and boxes on the open floor (the main aisle and the space past the last row).
    let pallets = rng.range_i(0, 2 + (w * h) / (m.cells(6.0) * m.cells(6.0)).max(1));
    for _ in 0..pallets.min(12) {
        let (pw, ph) = (m.draw(rng, 0.8, 1.3), m.draw(rng, 0.8, 1.3));
        let (x, y) = (rng.range_i(t, w - t - pw), rng.range_i(t, h - t - ph));
        // Only where it leaves the racks' aisles open: at least an aisle from every rack.
        let clear = |c: &Canvas| {
            let g = aisle.min(3);
            (y - g..y + ph + g)
                .all(|yy| (x - g..x + pw + g).all(|xx| c.get(xx, yy) || !in_box(xx, yy, t, w, h)))
        };
        if clear(&m.c) {
            m.c.block(x, y, x + pw, y + ph);
        }
    }
    m.finish(shape, rng)
}

/// True when `(x, y)` lies inside the outer wall of a `w × h` canvas with walls `t` thick.
fn in_box(x: i64, y: i64, t: i64, w: i64, h: i64) -> bool {
    x >= t && y >= t && x < w - t && y < h - t
}

/// An open hall: pillars, scattered obstacles, a few partitions.
pub fn open_hall(shape: Shape, rng: &mut Rng) -> Site {
    let mut m = Metric::new(shape, (10.0, 50.0), true, rng);
    let t = m.draw(rng, 0.15, 0.35);
    m.outer_wall(t);
    let (w, h) = (m.w, m.h);
    if rng.chance(0.7) {
        let spacing = m.draw(rng, 4.0, 9.0).max(4);
        let p = m.draw(rng, 0.3, 0.8);
        let (ox, oy) = (
            rng.range_i(t + 1, t + spacing),
            rng.range_i(t + 1, t + spacing),
        );
        let mut y = oy;
        while y + p < h - t {
            let mut x = ox;
            while x + p < w - t {
                m.c.block(x, y, x + p, y + p);
                x += spacing;
            }
            y += spacing;
        }
    }
    for _ in 0..rng.range_i(0, 3) {
        let len = m.draw(rng, 2.0, 6.0);
        let th = m.draw(rng, 0.1, 0.25);
        let (x, y) = (rng.range_i(t, w - t), rng.range_i(t, h - t));
        if rng.chance(0.5) {
            m.c.block(x, y, x + len, y + th);
        } else {
            m.c.block(x, y, x + th, y + len);
        }
    }
    let target = rng.range_f(0.04, 0.14);
    let interior = ((w - 2 * t) * (h - 2 * t)) as f64;
    let start_free = m.c.free_fraction() * (w * h) as f64;
    for _ in 0..5_000 {
        let now_free = m.c.free_fraction() * (w * h) as f64;
        if start_free - now_free >= target * interior {
            break;
        }
        let (x, y) = (
            rng.range_f(t as f64, (w - t) as f64),
            rng.range_f(t as f64, (h - t) as f64),
        );
        if rng.chance(0.35) {
            let r = rng.range_f(0.2, 0.7) / m.res;
            m.c.disk(x, y, r.max(0.75), false);
        } else {
            let (bw, bh) = (m.draw(rng, 0.4, 2.0), m.draw(rng, 0.4, 2.0));
            let (x0, y0) = (x as i64 - bw / 2, y as i64 - bh / 2);
            m.c.block(x0, y0, x0 + bw, y0 + bh);
        }
    }
    m.finish(shape, rng)
}

/// Long corridors with branches and rooms.
pub fn corridors(shape: Shape, rng: &mut Rng) -> Site {
    let mut m = Metric::new(shape, (15.0, 60.0), false, rng);
    let (w, h) = (m.w, m.h);
    let wall = m.draw(rng, 0.1, 0.3);
    let cw = m.draw(rng, 1.2, 2.5).max(2);
    let margin = wall + m.draw(rng, 0.0, 1.0) - 1;
    let (x0, x1) = (margin.max(1), w - margin.max(1));
    // One or two long corridors along x.
    let two = h >= 4 * cw + 6 * wall && rng.chance(0.5);
    let spines: Vec<i64> = if two {
        let a = rng.range_i(wall + 1, (h / 3 - cw).max(wall + 1));
        let b = rng.range_i((2 * h / 3).min(h - wall - cw - 1), h - wall - cw - 1);
        vec![a, b.max(a + cw + 2 * wall + 1)]
    } else {
        vec![rng.range_i(h / 4, (3 * h / 4 - cw).max(h / 4))]
    };
    for &y in &spines {
        m.c.clear(x0, y, x1, y + cw);
    }
    // Cross-corridors between two spines; side branches (some dead ends) off every spine.
    if two {
        for _ in 0..rng.range_i(1, 3) {
            let x = rng.range_i(x0, x1 - cw);
            m.c.clear(x, spines[0], x + cw, spines[1] + cw);
        }
    }
    let gap = m.draw(rng, 5.0, 15.0).max(2 * cw);
    let mut x = x0 + rng.range_i(0, gap);
    while x + cw < x1 {
        let bw = (cw as f64 * rng.range_f(0.6, 1.0)).round().max(2.0) as i64;
        let y = *rng.pick(&spines);
        let up = rng.chance(0.5);
        let len = (h as f64 * rng.range_f(0.15, 0.5)) as i64;
        let (ya, yb) = if up {
            (y - len, y)
        } else {
            (y + cw, y + cw + len)
        };
        m.c.clear(x, ya.max(wall), x + bw, yb.min(h - wall));
        x += gap + rng.range_i(0, gap);
    }
    // Rooms beside the corridors, each with one door onto the corridor next to it.
    let room_w = m.draw(rng, 2.5, 6.0).max(3);
    let room_d = m.draw(rng, 2.5, 5.0).max(3);
    let door = m.draw(rng, 0.8, 1.2).max(2);
    for &y in &spines {
        for side in [-1i64, 1] {
            let mut x = x0 + rng.range_i(0, room_w);
            while x + room_w < x1 {
                let rw = room_w + rng.range_i(-room_w / 4, room_w / 4);
                if rng.chance(0.6) {
                    let (ra, rb) = if side < 0 {
                        (y - wall - room_d, y - wall)
                    } else {
                        (y + cw + wall, y + cw + wall + room_d)
                    };
                    let (ra, rb) = (ra.max(wall), rb.min(h - wall));
                    if rb - ra >= 2 {
                        m.c.clear(x, ra, x + rw, rb);
                        let dx = x + rng.range_i(0, (rw - door).max(0));
                        let (da, db) = if side < 0 {
                            (y - wall, y)
                        } else {
                            (y + cw, y + cw + wall)
                        };
                        m.c.clear(dx, da, dx + door, db);
                    }
                }
                x += rw + wall;
            }
        }
    }
    m.finish(shape, rng)
}

/// A small walled arena with a few large obstacles.
pub fn arena(shape: Shape, rng: &mut Rng) -> Site {
    let mut m = Metric::new(shape, (3.0, 10.0), true, rng);
    let t = m.draw(rng, 0.1, 0.3);
    m.outer_wall(t);
    let (w, h) = (m.w, m.h);
    for _ in 0..rng.range_i(2, 6) {
        let (bw, bh) = (m.draw(rng, 0.4, 1.5), m.draw(rng, 0.4, 1.5));
        let (x, y) = (
            rng.range_i(t, (w - t - bw).max(t)),
            rng.range_i(t, (h - t - bh).max(t)),
        );
        m.c.block(x, y, x + bw, y + bh);
    }
    for _ in 0..rng.range_i(0, 2) {
        let len = (rng.range_f(0.25, 0.6) * h as f64) as i64;
        let th = m.draw(rng, 0.1, 0.3);
        let x = rng.range_i(t, w - t);
        // A low wall from the border inwards or standing free.
        let y = if rng.chance(0.5) {
            t
        } else {
            rng.range_i(t, (h - t - len).max(t))
        };
        m.c.block(x, y, x + th, y + len);
    }
    m.finish(shape, rng)
}

/// One of the four families above with the artefacts of a scanned map.
pub fn scanned(shape: Shape, rng: &mut Rng) -> Site {
    let base = match rng.below(4) {
        0 => warehouse(shape, rng),
        1 => open_hall(shape, rng),
        2 => corridors(shape, rng),
        _ => arena(shape, rng),
    };
    let res = base.resolution;
    let mut c = base.canvas;
    let cells = |m: f64| ((m / res).round() as i64).max(1);
    let (w, h) = (c.width as i64, c.height as i64);
    if rng.chance(0.8) {
        let deep = (0.04 + 0.08 * rng.unit()) * w.min(h) as f64;
        unknown_border(&mut c, rng, deep);
    }
    let walls: Vec<(i64, i64)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            !c.get(x, y)
                && [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|&(dx, dy)| c.get(x + dx, y + dy))
        })
        .collect();
    if rng.chance(0.8) && !walls.is_empty() {
        // Broken walls: short runs of a wall's cells missing.
        let n = (walls.len() as f64 * rng.range_f(0.002, 0.01)).ceil() as usize;
        for _ in 0..n {
            let (x, y) = *rng.pick(&walls);
            let r = cells(rng.range_f(0.1, 0.4));
            c.clear(x - r / 2, y - r / 2, x - r / 2 + r, y - r / 2 + r);
        }
    }
    if rng.chance(0.7) && !walls.is_empty() {
        // Ragged edges: wall cells grow by one cell into the free space here and there.
        let p = rng.range_f(0.05, 0.25);
        for &(x, y) in &walls {
            if rng.chance(p) {
                let (dx, dy) = *rng.pick(&[(1, 0), (-1, 0), (0, 1), (0, -1)]);
                c.set(x + dx, y + dy, false);
            }
        }
    }
    if rng.chance(0.9) {
        // Speckle: isolated occupied cells (and pairs) in free space.
        let n = (c.free_fraction() * (w * h) as f64 * rng.range_f(0.001, 0.008)) as usize;
        for _ in 0..n {
            let (x, y) = (rng.range_i(0, w - 1), rng.range_i(0, h - 1));
            c.set(x, y, false);
            if rng.chance(0.3) {
                c.set(x + 1, y, false);
            }
        }
    }
    Site {
        canvas: c,
        resolution: res,
    }
}

/// Blocks an irregular band along every border: on each side a random walk of depth between 0
/// and `deep` cells (a smoothed profile), the part of the map a scan did not reach.
fn unknown_border(c: &mut Canvas, rng: &mut Rng, deep: f64) {
    let (w, h) = (c.width as i64, c.height as i64);
    for side in 0..4 {
        let n = if side < 2 { w } else { h };
        let mut d = rng.range_f(0.0, deep);
        let mut v = 0.0f64;
        for i in 0..n {
            v = 0.8 * v + rng.range_f(-1.0, 1.0);
            d = (d + v).clamp(0.0, deep);
            let k = d.round() as i64;
            match side {
                0 => c.block(i, 0, i + 1, k),
                1 => c.block(i, h - k, i + 1, h),
                2 => c.block(0, i, k, i + 1),
                _ => c.block(w - k, i, w, i + 1),
            }
        }
    }
}
