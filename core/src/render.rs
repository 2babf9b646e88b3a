//! PNG pictures of searches, as in the paper's Fig. 4: the map (free white, blocked black), the
//! explored cells in green, the path in red, the start in blue and the goal in magenta. Several
//! panels (one per planner) can be placed side by side.

use std::io::Write;

use crate::grid::Grid;
use crate::map::Cell;

pub const FREE: [u8; 3] = [255, 255, 255];
pub const BLOCKED: [u8; 3] = [40, 40, 40];
pub const EXPLORED: [u8; 3] = [51, 204, 0];
pub const PATH: [u8; 3] = [255, 0, 0];
pub const START: [u8; 3] = [0, 90, 255];
pub const GOAL: [u8; 3] = [230, 0, 230];
const GAP: [u8; 3] = [200, 200, 200];

/// What one panel shows.
pub struct Panel<'a> {
    pub grid: &'a Grid,
    /// Explored cells (flat image-order indices).
    pub explored: &'a [u32],
    /// Path cells (flat indices), start first.
    pub path: &'a [u32],
    pub start: Cell,
    pub goal: Cell,
    /// Optional guidance map (values in (0,1]) shown as a faint tint under the search area.
    pub guidance: Option<&'a [f32]>,
    /// Optional costmap (`costmap_2d` values, image order) drawn as shades: traversable costs
    /// 1..=252 from white to dark grey, inscribed (253) a steel blue, lethal and unknown as
    /// blocked cells.
    pub costs: Option<&'a [u8]>,
}

/// The shade of a costmap value ([`Panel::costs`]).
fn cost_shade(cost: u8) -> [u8; 3] {
    match cost {
        0 => FREE,
        1..=252 => {
            let v = 235 - (cost as u32 * 135 / 252) as u8;
            [v, v, v.saturating_add(10)]
        }
        253 => [110, 130, 170],
        _ => BLOCKED,
    }
}

/// An RGB picture.
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Picture {
    fn new(width: u32, height: u32, fill: [u8; 3]) -> Self {
        let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
        for _ in 0..width as usize * height as usize {
            rgb.extend_from_slice(&fill);
        }
        Self { width, height, rgb }
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < self.width as i64 && y < self.height as i64 {
            let i = (y as usize * self.width as usize + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Encodes as PNG.
    pub fn to_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().expect("in-memory PNG header");
            w.write_image_data(&self.rgb).expect("in-memory PNG data");
        }
        out
    }

    /// Writes a PNG file.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> std::io::Result<()> {
        let mut f = std::fs::File::create(path)?;
        f.write_all(&self.to_png())
    }

    /// Colour of a pixel.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// Renders one panel at one pixel per cell.
pub fn render(panel: &Panel<'_>) -> Picture {
    render_side_by_side(&[panel])
}

/// Renders panels side by side (same height expected; smaller panels are top-aligned), with a
/// 4-pixel grey gap between them.
pub fn render_side_by_side(panels: &[&Panel<'_>]) -> Picture {
    const SEP: u32 = 4;
    let width = panels.iter().map(|p| p.grid.width).sum::<u32>()
        + SEP * panels.len().saturating_sub(1) as u32;
    let height = panels.iter().map(|p| p.grid.height).max().unwrap_or(1);
    let mut pic = Picture::new(width.max(1), height.max(1), GAP);
    let mut x0 = 0i64;
    for panel in panels {
        let g = panel.grid;
        let w = g.width as usize;
        for (i, &f) in g.free_cells().iter().enumerate() {
            let mut c = match panel.costs {
                Some(costs) => cost_shade(costs[i]),
                None if f != 0 => FREE,
                None => BLOCKED,
            };
            if f != 0
                && let Some(gd) = panel.guidance
            {
                // Low guidance cost = likely path: tint towards orange.
                let t = (1.0 - gd[i].clamp(0.0, 1.0)) * 0.6;
                c = [
                    255,
                    (255.0 * (1.0 - 0.35 * t)) as u8,
                    (255.0 * (1.0 - t)) as u8,
                ];
            }
            pic.put(x0 + (i % w) as i64, (i / w) as i64, c);
        }
        for &i in panel.explored {
            let i = i as usize;
            pic.put(x0 + (i % w) as i64, (i / w) as i64, EXPLORED);
        }
        for &i in panel.path {
            let i = i as usize;
            pic.put(x0 + (i % w) as i64, (i / w) as i64, PATH);
        }
        let r = ((g.width.max(g.height) as f64) / 150.0).ceil().max(1.0) as i64;
        for (cell, colour) in [(panel.start, START), (panel.goal, GOAL)] {
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx * dx + dy * dy <= r * r {
                        pic.put(x0 + cell.col as i64 + dx, cell.row as i64 + dy, colour);
                    }
                }
            }
        }
        x0 += g.width as i64 + SEP as i64;
    }
    pic
}
