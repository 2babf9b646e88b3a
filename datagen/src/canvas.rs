//! A binary canvas (square or `width × height`) with the drawing primitives the map generators
//! use. Cells are `(x, y)` = `(col, row)`, row 0 at the top; `1` = free, `0` = blocked.
//! Every primitive clips to the canvas, so generators may draw partly outside it.

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub cells: Vec<u8>,
    /// Number of free cells, kept up to date by every primitive.
    free: usize,
}

impl Canvas {
    /// A square canvas filled with `free` (1) or blocked (0) cells.
    pub fn new(size: u32, free: bool) -> Self {
        Self::with_shape(size, size, free)
    }

    /// A `width × height` canvas filled with `free` (1) or blocked (0) cells.
    pub fn with_shape(width: u32, height: u32, free: bool) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            cells: vec![free as u8; n],
            free: if free { n } else { 0 },
        }
    }

    /// The side of a square canvas (the width).
    pub fn size(&self) -> u32 {
        self.width
    }

    #[inline]
    pub fn get(&self, x: i64, y: i64) -> bool {
        let (w, h) = (self.width as i64, self.height as i64);
        x >= 0 && y >= 0 && x < w && y < h && self.cells[(y * w + x) as usize] != 0
    }

    #[inline]
    fn put(&mut self, i: usize, free: bool) {
        let old = self.cells[i];
        self.cells[i] = free as u8;
        self.free = self.free + free as usize - old as usize;
    }

    #[inline]
    pub fn set(&mut self, x: i64, y: i64, free: bool) {
        let (w, h) = (self.width as i64, self.height as i64);
        if x >= 0 && y >= 0 && x < w && y < h {
            self.put((y * w + x) as usize, free);
        }
    }

    /// Sets the half-open rectangle `[x0, x1) × [y0, y1)`.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, free: bool) {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x0, x1) = (x0.max(0), x1.min(w));
        let (y0, y1) = (y0.max(0), y1.min(h));
        for y in y0..y1 {
            for x in x0..x1 {
                self.put((y * w + x) as usize, free);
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
    /// mirror when `k & 4`). An odd number of quarter turns swaps the width and the height.
    pub fn dihedral(&self, k: u8) -> Canvas {
        let (w, h) = (self.width as usize, self.height as usize);
        let turns = k & 3;
        let (ow, oh) = if turns % 2 == 1 { (h, w) } else { (w, h) };
        let mut out = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                // One quarter turn maps (x, y) on a cw × ch canvas to (ch - 1 - y, x).
                let (mut nx, mut ny, mut dims) = (x, y, (w, h));
                for _ in 0..turns {
                    (nx, ny) = (dims.1 - 1 - ny, nx);
                    dims = (dims.1, dims.0);
                }
                if k & 4 != 0 {
                    nx = ow - 1 - nx;
                }
                out[ny * ow + nx] = self.cells[y * w + x];
            }
        }
        Canvas {
            width: ow as u32,
            height: oh as u32,
            cells: out,
            free: self.free,
        }
    }

    /// One of the symmetries that keep the canvas's shape, drawn from `k` in 0..8: any of the
    /// 8 on a square canvas, else the identity, the half turn and the two mirrors.
    pub fn same_shape_symmetry(&self, k: u8) -> Canvas {
        if self.width == self.height {
            self.dihedral(k)
        } else {
            self.dihedral(k & 6)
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

    #[test]
    fn rectangular_symmetries() {
        let mut c = Canvas::with_shape(6, 3, true);
        c.set(0, 0, false);
        c.set(5, 1, false);
        assert!(!c.get(5, 1) && c.get(5, 2) && !c.get(6, 0) && !c.get(0, 3));
        let t = c.dihedral(1);
        assert_eq!((t.width, t.height), (3, 6));
        assert_eq!(t.dihedral(1).dihedral(1).dihedral(1), c);
        // A quarter turn takes (x, y) to (h - 1 - y, x).
        assert!(!t.get(2, 0) && !t.get(1, 5));
        let mut images = Vec::new();
        for k in 0..8 {
            let s = c.same_shape_symmetry(k);
            assert_eq!((s.width, s.height), (6, 3), "k {k}");
            assert_eq!(s.free_fraction(), c.free_fraction());
            if !images.contains(&s) {
                images.push(s);
            }
        }
        assert_eq!(images.len(), 4, "identity, half turn and two mirrors");
    }
}
