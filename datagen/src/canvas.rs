//! A square binary canvas with the drawing primitives the map generators use.
//! Cells are `(x, y)` = `(col, row)`, row 0 at the top; `1` = free, `0` = blocked.
//! Every primitive clips to the canvas, so generators may draw partly outside it.

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    pub size: u32,
    pub cells: Vec<u8>,
    /// Number of free cells, kept up to date by every primitive.
    free: usize,
}

impl Canvas {
    /// A canvas filled with `free` (1) or blocked (0) cells.
    pub fn new(size: u32, free: bool) -> Self {
        let n = size as usize * size as usize;
        Self {
            size,
            cells: vec![free as u8; n],
            free: if free { n } else { 0 },
        }
    }

    #[inline]
    pub fn get(&self, x: i64, y: i64) -> bool {
        let s = self.size as i64;
        x >= 0 && y >= 0 && x < s && y < s && self.cells[(y * s + x) as usize] != 0
    }

    #[inline]
    fn put(&mut self, i: usize, free: bool) {
        let old = self.cells[i];
        self.cells[i] = free as u8;
        self.free = self.free + free as usize - old as usize;
    }

    #[inline]
    pub fn set(&mut self, x: i64, y: i64, free: bool) {
        let s = self.size as i64;
        if x >= 0 && y >= 0 && x < s && y < s {
            self.put((y * s + x) as usize, free);
        }
    }

    /// Sets the half-open rectangle `[x0, x1) × [y0, y1)`.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, free: bool) {
        let s = self.size as i64;
        let (x0, x1) = (x0.max(0), x1.min(s));
        let (y0, y1) = (y0.max(0), y1.min(s));
        for y in y0..y1 {
            for x in x0..x1 {
                self.put((y * s + x) as usize, free);
            }
        }
    }

    /// Blocks the half-open rectangle.
    pub fn block(&mut self, x0: i64, y0: i64, x1: i64, y1: i64) {
        self.rect(x0, y0, x1, y1, false);
    }

    /// Frees the half-open rectangle.
    pub fn clear(&mut self, x0: i64, y0: i64, x1: i64, y1: i64) {
        self.rect(x0, y0, x1, y1, true);
    }

    /// Sets every cell whose centre lies within `r` of `(cx, cy)` (cell centres at `x + 0.5`).
    pub fn disk(&mut self, cx: f64, cy: f64, r: f64, free: bool) {
        let (x0, x1) = ((cx - r).floor() as i64 - 1, (cx + r).ceil() as i64 + 1);
        let (y0, y1) = ((cy - r).floor() as i64 - 1, (cy + r).ceil() as i64 + 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, free);
                }
            }
        }
    }

    /// Fraction of free cells.
    pub fn free_fraction(&self) -> f64 {
        self.free as f64 / self.cells.len() as f64
    }

    /// Applies one of the 8 symmetries of the square (`k` in 0..8: `k & 3` quarter turns, then a
    /// mirror when `k & 4`).
    pub fn dihedral(&self, k: u8) -> Canvas {
        let s = self.size as usize;
        let mut out = vec![0u8; s * s];
        for y in 0..s {
            for x in 0..s {
                let (mut nx, mut ny) = (x, y);
                for _ in 0..(k & 3) {
                    (nx, ny) = (s - 1 - ny, nx);
                }
                if k & 4 != 0 {
                    nx = s - 1 - nx;
                }
                out[ny * s + nx] = self.cells[y * s + x];
            }
        }
        Canvas {
            size: self.size,
            cells: out,
            free: self.free,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_clip_and_count() {
        let mut c = Canvas::new(8, true);
        c.block(-3, -3, 2, 2);
        assert_eq!(c.free_fraction(), 60.0 / 64.0);
        c.disk(4.0, 4.0, 1.0, false);
        // centres within 1.0 of (4,4): (3,3),(4,3),(3,4),(4,4)
        assert_eq!(c.cells.iter().filter(|&&v| v == 0).count(), 8);
        assert!(!c.get(-1, 0) && !c.get(0, 8));
    }

    #[test]
    fn dihedral_group() {
        let mut c = Canvas::new(5, true);
        c.block(0, 0, 2, 1);
        c.set(4, 3, false);
        let all: Vec<Canvas> = (0..8).map(|k| c.dihedral(k)).collect();
        for (i, a) in all.iter().enumerate() {
            assert_eq!(a.free_fraction(), c.free_fraction());
            for b in &all[i + 1..] {
                assert_ne!(a, b, "an asymmetric pattern has 8 distinct images");
            }
        }
        assert_eq!(c.dihedral(1).dihedral(1).dihedral(1).dihedral(1), c);
        assert_eq!(c.dihedral(4).dihedral(4), c);
    }
}
