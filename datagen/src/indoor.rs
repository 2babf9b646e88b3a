//! Indoor floor plans in the spirit of office/mall maps: an outer wall (sometimes with a corner
//! of the building cut away), rooms from a binary space partition, corridors between rows of
//! rooms, doors in every partition wall, and clutter (furniture blocks, pillars) in the rooms.
//!
//! Walls are 1–2 cells thick below 64 cells, 1–3 below 128 and 2–4 from 128 up. Every
//! partition wall gets at least one door placed away from the walls that meet it, and clutter
//! never covers a doorway, so the rooms are connected unless clutter closes a room off (the
//! problem sampler then keeps the largest component).

use crate::canvas::Canvas;
use crate::rng::Rng;

#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
}

impl Rect {
    fn w(&self) -> i64 {
        self.x1 - self.x0
    }
    fn h(&self) -> i64 {
        self.y1 - self.y0
    }
    fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    /// The part before `p` across a cut: left of x = `p` for a vertical cut, above y = `p`
    /// otherwise.
    fn before(self, vertical: bool, p: i64) -> Rect {
        if vertical {
            Rect { x1: p, ..self }
        } else {
            Rect { y1: p, ..self }
        }
    }
    /// The part from `p` on across a cut (see [`Rect::before`]).
    fn after(self, vertical: bool, p: i64) -> Rect {
        if vertical {
            Rect { x0: p, ..self }
        } else {
            Rect { y0: p, ..self }
        }
    }
    fn grow(&self, d: i64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }
}

/// A partition wall: `vertical` walls span y in `[a0, a1)` at x in `[p, p + t)`.
#[derive(Clone, Copy, Debug)]
struct Wall {
    vertical: bool,
    p: i64,
    t: i64,
    a0: i64,
    a1: i64,
    doors: u32,
}

impl Wall {
    fn rect(&self) -> Rect {
        if self.vertical {
            Rect {
                x0: self.p,
                y0: self.a0,
                x1: self.p + self.t,
                y1: self.a1,
            }
        } else {
            Rect {
                x0: self.a0,
                y0: self.p,
                x1: self.a1,
                y1: self.p + self.t,
            }
        }
    }
}

struct Plan<'r> {
    rng: &'r mut Rng,
    size: i64,
    t: i64,
    min_room: i64,
    walls: Vec<Wall>,
    rooms: Vec<Rect>,
}

impl Plan<'_> {
    fn split(&mut self, r: Rect, depth: u32) {
        let (t, m) = (self.t, self.min_room);
        let can_v = r.w() >= 2 * m + t;
        let can_h = r.h() >= 2 * m + t;
        if !(can_v || can_h) || (depth >= 2 && self.rng.chance(0.25)) {
            self.rooms.push(r);
            return;
        }
        let vertical = if can_v && can_h {
            // Prefer cutting the longer side.
            let pv = r.w() as f64 / (r.w() + r.h()) as f64;
            self.rng
                .chance(pv * pv / (pv * pv + (1.0 - pv) * (1.0 - pv)))
        } else {
            can_v
        };
        let (lo, hi, a0, a1) = if vertical {
            (r.x0, r.x1, r.y0, r.y1)
        } else {
            (r.y0, r.y1, r.x0, r.x1)
        };
        let len = a1 - a0;
        let cw = ((self.size as f64 * self.rng.range_f(0.05, 0.09)).round() as i64).max(2);
        let doors = 1 + (len as f64 > 0.6 * self.size as f64 && self.rng.chance(0.5)) as u32;
        let wall = |p| Wall {
            vertical,
            p,
            t,
            a0,
            a1,
            doors,
        };
        // Where the part before the cut ends and the part after it starts.
        let (first_end, second_start) = if hi - lo >= 2 * m + 2 * t + cw && self.rng.chance(0.3) {
            // A corridor: two walls with a free strip between them, which stays empty.
            let p = self.rng.range_i(lo + m, hi - m - 2 * t - cw);
            self.walls.push(wall(p));
            self.walls.push(wall(p + t + cw));
            (p, p + 2 * t + cw)
        } else {
            let p = self.rng.range_i(lo + m, hi - m - t);
            self.walls.push(wall(p));
            (p, p + t)
        };
        self.split(r.before(vertical, first_end), depth + 1);
        self.split(r.after(vertical, second_start), depth + 1);
    }
}

/// Draws one floor plan of side `size`.
pub fn floor_plan(size: u32, rng: &mut Rng) -> Canvas {
    let s = size as i64;
    let (tlo, thi) = if size < 64 {
        (1, 2)
    } else if size < 128 {
        (1, 3)
    } else {
        (2, 4)
    };
    let t = rng.range_i(tlo, thi);
    let t_out = (t + rng.range_i(0, 1)).min(thi);
    let margin = (s as f64 * rng.range_f(0.0, 0.05)).round() as i64;
    let mut c = Canvas::new(size, false);
    let inner = Rect {
        x0: margin + t_out,
        y0: margin + t_out,
        x1: s - margin - t_out,
        y1: s - margin - t_out,
    };
    c.clear(inner.x0, inner.y0, inner.x1, inner.y1);
    let min_room = ((s as f64 * rng.range_f(0.13, 0.22)).round() as i64).max(3);
    let mut plan = Plan {
        rng,
        size: s,
        t,
        min_room,
        walls: Vec::new(),
        rooms: Vec::new(),
    };
    plan.split(inner, 0);
    let Plan {
        rng, walls, rooms, ..
    } = plan;
    for w in &walls {
        let r = w.rect();
        c.block(r.x0, r.y0, r.x1, r.y1);
    }
    // Doors: placed where no perpendicular wall meets this one (with a one-cell clearance).
    let dw_base = (s as f64 * rng.range_f(0.03, 0.06)).round() as i64;
    let mut doorways = Vec::new();
    for (i, w) in walls.iter().enumerate() {
        let dw = (dw_base + rng.range_i(0, 1)).max(2);
        let wr = w.rect().grow(1);
        let mut forbidden: Vec<(i64, i64)> = walls
            .iter()
            .enumerate()
            .filter(|&(j, o)| j != i && o.vertical != w.vertical && o.rect().overlaps(&wr))
            .map(|(_, o)| (o.p - 1, o.p + o.t + 1))
            .collect();
        forbidden.sort_unstable();
        let allowed: Vec<i64> = (w.a0..=w.a1 - dw)
            .filter(|&a| forbidden.iter().all(|&(f0, f1)| a + dw <= f0 || a >= f1))
            .collect();
        for _ in 0..w.doors {
            let a = if allowed.is_empty() {
                rng.range_i(w.a0, (w.a1 - dw).max(w.a0))
            } else {
                *rng.pick(&allowed)
            };
            let d = if w.vertical {
                Rect {
                    x0: w.p,
                    y0: a,
                    x1: w.p + w.t,
                    y1: a + dw,
                }
            } else {
                Rect {
                    x0: a,
                    y0: w.p,
                    x1: a + dw,
                    y1: w.p + w.t,
                }
            };
            c.clear(d.x0, d.y0, d.x1, d.y1);
            doorways.push(d.grow(dw.max(2)));
        }
    }
    // A corner of the building cut away (L-shaped outline), as outside space.
    if rng.chance(0.3) {
        let cw = (s as f64 * rng.range_f(0.2, 0.4)).round() as i64;
        let ch = (s as f64 * rng.range_f(0.2, 0.4)).round() as i64;
        let (x0, y0) = (
            if rng.chance(0.5) { 0 } else { s - cw },
            if rng.chance(0.5) { 0 } else { s - ch },
        );
        c.block(x0, y0, x0 + cw, y0 + ch);
    }
    // Clutter: furniture blocks (often against a wall) and pillars in the larger rooms.
    for room in &rooms {
        let area = room.w() * room.h();
        let items = rng.range_i(
            0,
            2 + (area as f64 / (0.02 * (s * s) as f64)).min(4.0) as i64,
        );
        for _ in 0..items {
            let fw = ((s as f64 * rng.range_f(0.03, 0.12)).round() as i64)
                .clamp(1, (room.w() - 2).max(1));
            let fh = ((s as f64 * rng.range_f(0.03, 0.12)).round() as i64)
                .clamp(1, (room.h() - 2).max(1));
            let (mut x0, mut y0) = (
                rng.range_i(room.x0, (room.x1 - fw).max(room.x0)),
                rng.range_i(room.y0, (room.y1 - fh).max(room.y0)),
            );
            if rng.chance(0.5) {
                // Push against the nearest wall along one axis.
                if rng.chance(0.5) {
                    x0 = if x0 - room.x0 < room.x1 - fw - x0 {
                        room.x0
                    } else {
                        room.x1 - fw
                    };
                } else {
                    y0 = if y0 - room.y0 < room.y1 - fh - y0 {
                        room.y0
                    } else {
                        room.y1 - fh
                    };
                }
            }
            let f = Rect {
                x0,
                y0,
                x1: x0 + fw,
                y1: y0 + fh,
            };
            if doorways.iter().any(|d| d.overlaps(&f)) {
                continue;
            }
            c.block(f.x0, f.y0, f.x1, f.y1);
        }
        if area as f64 > 0.06 * (s * s) as f64 && rng.chance(0.4) {
            // A row of pillars through the middle of a hall.
            let pw = t.max(1);
            let n = rng.range_i(2, 4);
            let horizontal = room.w() >= room.h();
            for k in 0..n {
                let frac = (k + 1) as f64 / (n + 1) as f64;
                let (px, py) = if horizontal {
                    (
                        room.x0 + (room.w() as f64 * frac) as i64,
                        room.y0 + room.h() / 2,
                    )
                } else {
                    (
                        room.x0 + room.w() / 2,
                        room.y0 + (room.h() as f64 * frac) as i64,
                    )
                };
                let f = Rect {
                    x0: px,
                    y0: py,
                    x1: px + pw,
                    y1: py + pw,
                };
                if !doorways.iter().any(|d| d.overlaps(&f)) {
                    c.block(f.x0, f.y0, f.x1, f.y1);
                }
            }
        }
    }
    let k = rng.below(8) as u8;
    c.dihedral(k)
}
