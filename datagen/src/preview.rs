//! PNG mosaics of generated maps, for looking at what a family produces.
//! Free cells white, blocked black, the optimal path red, the start green, the goal blue.

use std::path::Path;

use crate::dataset::MapRecord;
use crate::error::DataError;

/// Writes the first problem of up to `cols × cols` maps side by side, each cell `scale` pixels.
pub fn write_mosaic(
    path: &Path,
    records: &[MapRecord],
    cols: usize,
    scale: usize,
) -> Result<(), DataError> {
    let Some(first) = records.first() else {
        return Ok(());
    };
    let (mw, mh) = (first.grid.width as usize, first.grid.height as usize);
    let n = records.len().min(cols * cols);
    let rows = n.div_ceil(cols);
    let gap = 2;
    let (tw, th) = (mw * scale + gap, mh * scale + gap);
    let (iw, ih) = (cols * tw, rows * th);
    let mut img = vec![96u8; iw * ih * 3];
    for (k, rec) in records.iter().take(n).enumerate() {
        let (ox, oy) = ((k % cols) * tw, (k / cols) * th);
        let mut colour = vec![[0u8; 3]; mw * mh];
        for (i, &f) in rec.grid.free_cells().iter().enumerate() {
            colour[i] = if f != 0 { [255, 255, 255] } else { [0, 0, 0] };
        }
        if let Some(p) = rec.problems.first() {
            for &c in &p.path {
                colour[c as usize] = [230, 40, 40];
            }
            colour[rec.grid.index(p.start)] = [0, 180, 0];
            colour[rec.grid.index(p.goal)] = [30, 60, 255];
        }
        for y in 0..mh * scale {
            for x in 0..mw * scale {
                let c = colour[(y / scale) * mw + x / scale];
                let o = ((oy + y) * iw + ox + x) * 3;
                img[o..o + 3].copy_from_slice(&c);
            }
        }
    }
    let werr = |e: String| DataError::Write {
        path: path.display().to_string(),
        source: std::io::Error::other(e),
    };
    let file = std::fs::File::create(path).map_err(|source| DataError::Write {
        path: path.display().to_string(),
        source,
    })?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), iw as u32, ih as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| werr(e.to_string()))?;
    w.write_image_data(&img).map_err(|e| werr(e.to_string()))?;
    w.finish().map_err(|e| werr(e.to_string()))?;
    Ok(())
}
