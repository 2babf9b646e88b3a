//! Bar charts of per-query times as PNG images, drawn with a small built-in bitmap font so that
//! no font files are needed.
//!
//! [`log_bar_chart`] draws groups of up to three bars (one group per map, one bar per planner):
//! each bar is a mean time in ms on a log scale from 0.1 ms to 10⁵ ms, with a tick at the median
//! and the mean written above it; a legend names the bars.

/// The colours of the first, second and third bar of every group.
pub const PALETTE: [[u8; 3]; 5] = [
    [90, 90, 90],
    [60, 160, 90],
    [170, 110, 190],
    [230, 140, 20],
    [30, 110, 220],
];

const BLACK: [u8; 3] = [0, 0, 0];
const GRID_LINE: [u8; 3] = [215, 215, 215];

/// One bar: a sample's mean (the bar) and median (the tick), in ms.
#[derive(Debug, Clone, Copy)]
pub struct Bar {
    pub mean: f64,
    pub median: f64,
}

/// The bars of one group and the name written below them.
#[derive(Debug, Clone)]
pub struct Group {
    pub label: String,
    pub bars: Vec<Bar>,
}

/// The chart as PNG bytes: `title` on top, one group per entry of `groups` (a bar whose mean is
/// not finite is left out), and `legend` naming the bars of a group in order.
pub fn log_bar_chart(title: &str, groups: &[Group], legend: &[&str]) -> Vec<u8> {
    // Each group: room for one 50-pixel bar every 60 pixels (at least three), and a 50-pixel gap.
    let bars = groups
        .iter()
        .map(|g| g.bars.len())
        .chain([legend.len(), 3])
        .max();
    let group_w = 60 * bars.unwrap_or(3) as i64 + 50;
    let (w, h) = (200 + group_w as usize * groups.len().max(1), 520);
    let mut cv = Canvas::new(w, h);
    let (left, top, bottom) = (110i64, 60i64, 440i64);
    let right = w as i64 - 30;
    // Log scale from 0.1 ms to 10^5 ms.
    let (lo, hi) = (-1.0f64, 5.0f64);
    let y_of = |ms: f64| -> i64 {
        let l = ms.max(1e-3).log10().clamp(lo, hi);
        bottom - ((l - lo) / (hi - lo) * (bottom - top) as f64) as i64
    };
    cv.text(left, 15, title, 2, BLACK);
    for e in -1..=5 {
        let y = y_of(10f64.powi(e));
        cv.rect(left, y, right, y + 1, GRID_LINE);
        let label = if e < 0 {
            "0.1".to_string()
        } else {
            format!("{}", 10u64.pow(e as u32))
        };
        cv.text(left - 10 - 12 * label.len() as i64, y - 7, &label, 2, BLACK);
    }
    cv.rect(left, top, left + 2, bottom, BLACK);
    cv.rect(left, bottom, right, bottom + 2, BLACK);
    for (i, g) in groups.iter().enumerate() {
        let x0 = left + 30 + i as i64 * group_w;
        for (k, (bar, color)) in g.bars.iter().zip(PALETTE).enumerate() {
            let x = x0 + k as i64 * 60;
            let m = bar.mean;
            if m.is_finite() {
                cv.rect(x, y_of(m), x + 50, bottom, color);
                let md = y_of(bar.median);
                cv.rect(x - 4, md - 1, x + 54, md + 2, BLACK);
                let label = if m >= 100.0 {
                    format!("{m:.0}")
                } else {
                    format!("{m:.1}")
                };
                cv.text(
                    x + 25 - 6 * label.len() as i64,
                    y_of(m) - 20,
                    &label,
                    2,
                    BLACK,
                );
            }
        }
        cv.text(x0 + 10, bottom + 15, &g.label.to_uppercase(), 3, BLACK);
    }
    for (k, (name, color)) in legend.iter().zip(PALETTE).enumerate() {
        let x = left + 20 + k as i64 * 200;
        cv.rect(x, h as i64 - 35, x + 24, h as i64 - 15, color);
        cv.text(x + 32, h as i64 - 32, &name.to_uppercase(), 2, BLACK);
    }
    cv.png()
}

/// An RGB image, white at first; drawing outside it is clipped.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Fills the rectangle between the corners (x0, y0) and (x1, y1), the far edges excluded.
    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..y0.max(y1) {
            for x in x0.min(x1)..x0.max(x1) {
                self.set(x, y, c);
            }
        }
    }

    /// Writes `s` from its top-left corner (x, y), each font pixel `scale` pixels a side.
    fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
        let mut cx = x;
        for ch in s.chars() {
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.rect(
                            cx + col * scale,
                            y + row as i64 * scale,
                            cx + (col + 1) * scale,
                            y + (row as i64 + 1) * scale,
                            c,
                        );
                    }
                }
            }
            cx += 6 * scale;
        }
    }

    fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().expect("png header");
            wr.write_image_data(&self.px).expect("png data");
        }
        out
    }
}

/// A 5×7 bitmap font for the characters the charts use (upper case, digits, a few signs): one
/// byte per row, the low five bits the columns, left to right. Other characters are blank.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '*' => [0, 0x04, 0x15, 0x0E, 0x15, 0x04, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10],
        _ => [0; 7],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixels(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn group(label: &str, means: &[f64]) -> Group {
        Group {
            label: label.into(),
            bars: means.iter().map(|&m| Bar { mean: m, median: m }).collect(),
        }
    }

    #[test]
    fn the_chart_is_wider_by_one_column_per_group() {
        let one = pixels(&log_bar_chart("T", &[group("a", &[1.0])], &["x"]));
        let two = pixels(&log_bar_chart(
            "T",
            &[group("a", &[1.0]), group("b", &[1.0])],
            &["x"],
        ));
        assert_eq!((one.0, one.1), (430, 520));
        assert_eq!((two.0, two.1), (660, 520));
    }

    #[test]
    fn a_bar_is_drawn_in_its_planners_colour_and_a_missing_one_is_not() {
        let (w, _, px) = pixels(&log_bar_chart(
            "",
            &[group("", &[10.0, f64::NAN, 1000.0])],
            &[],
        ));
        // A pixel near the foot of each bar (x0 = 110 + 30, bars 60 apart, 50 wide).
        let at = |x: usize, y: usize| -> [u8; 3] {
            let i = (y * w as usize + x) * 3;
            [px[i], px[i + 1], px[i + 2]]
        };
        assert_eq!(at(140 + 25, 430), PALETTE[0]);
        assert_eq!(at(200 + 25, 430), [255, 255, 255]);
        assert_eq!(at(260 + 25, 430), PALETTE[2]);
    }

    #[test]
    fn unknown_characters_are_blank() {
        assert_eq!(glyph('~'), [0; 7]);
        assert_eq!(glyph('a'), glyph('A'));
    }
}
