//! The shape of a dataset's maps: square (`64`) or `height × width` (`64x192`), rows × columns
//! as in the arrays' `(N, H, W)`.

use crate::error::DataError;

/// The longest side may be at most this many times the shortest.
pub const MAX_ASPECT: u32 = 3;
/// The shortest side a map may have.
pub const MIN_SIDE: u32 = 16;

/// Map height (rows) and width (columns), in cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shape {
    pub height: u32,
    pub width: u32,
}

impl Shape {
    pub fn square(size: u32) -> Self {
        Self {
            height: size,
            width: size,
        }
    }

    pub fn new(height: u32, width: u32) -> Self {
        Self { height, width }
    }

    pub fn is_square(self) -> bool {
        self.height == self.width
    }

    pub fn long_side(self) -> u32 {
        self.height.max(self.width)
    }

    pub fn short_side(self) -> u32 {
        self.height.min(self.width)
    }

    pub fn cells(self) -> usize {
        self.height as usize * self.width as usize
    }

    /// `"64"` or `"64x192"` (height x width); both sides at least [`MIN_SIDE`] and the
    /// aspect ratio at most [`MAX_ASPECT`] (checked by [`Shape::check`]).
    pub fn parse(s: &str) -> Result<Shape, DataError> {
        let bad = || {
            DataError::BadParameter(format!(
                "map shape {s:?} is not SIDE or HEIGHTxWIDTH (cells, e.g. 64 or 64x192)"
            ))
        };
        let num = |t: &str| t.trim().parse::<u32>().map_err(|_| bad());
        let shape = match s.trim().split_once('x') {
            None => Shape::square(num(s)?),
            Some((h, w)) => Shape::new(num(h)?, num(w)?),
        };
        shape.check()?;
        Ok(shape)
    }

    /// Both sides at least [`MIN_SIDE`], the aspect ratio at most [`MAX_ASPECT`].
    pub fn check(self) -> Result<(), DataError> {
        if self.short_side() < MIN_SIDE {
            return Err(DataError::BadParameter(format!(
                "map sides must be at least {MIN_SIDE} cells, got {}",
                self.label()
            )));
        }
        if self.long_side() > MAX_ASPECT * self.short_side() {
            return Err(DataError::BadParameter(format!(
                "map {} has an aspect ratio above 1:{MAX_ASPECT}",
                self.label()
            )));
        }
        Ok(())
    }

    /// The shape in file names: `064` for a square, `064x192` (height x width) otherwise.
    pub fn label(self) -> String {
        if self.is_square() {
            format!("{:03}", self.width)
        } else {
            format!("{:03}x{:03}", self.height, self.width)
        }
    }

    /// The word of the shape in every map's seed stream: the side of a square (as before
    /// rectangular maps existed), `height << 32 | width` otherwise (never a square's word).
    pub fn seed_word(self) -> u64 {
        if self.is_square() {
            self.width as u64
        } else {
            ((self.height as u64) << 32) | self.width as u64
        }
    }
}

impl std::fmt::Display for Shape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_square() {
            write!(f, "{}", self.width)
        } else {
            write!(f, "{}x{}", self.height, self.width)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_label_and_limits() {
        assert_eq!(Shape::parse("64").unwrap(), Shape::square(64));
        let r = Shape::parse("64x192").unwrap();
        assert_eq!((r.height, r.width), (64, 192));
        assert_eq!(r.label(), "064x192");
        assert_eq!(Shape::square(32).label(), "032");
        assert_eq!(Shape::square(32).seed_word(), 32);
        assert_ne!(r.seed_word(), Shape::new(192, 64).seed_word());
        let e = Shape::parse("64x200").unwrap_err().to_string();
        assert!(e.contains("aspect ratio above 1:3"), "{e}");
        let e = Shape::parse("8").unwrap_err().to_string();
        assert!(e.contains("at least 16 cells"), "{e}");
        let e = Shape::parse("64by32").unwrap_err().to_string();
        assert!(e.contains("is not SIDE or HEIGHTxWIDTH"), "{e}");
    }
}
