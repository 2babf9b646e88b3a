//! ROS `map_server` map files: a YAML description plus a PGM or PNG image.
//!
//! Semantics follow ROS 1 `map_server` (`image_loader.cpp`) exactly:
//! - YAML keys: `image` (path, relative to the YAML's folder unless absolute), `resolution`
//!   (m/cell), `origin` (`[x, y, yaw]`, m and rad), `negate` (0/1), `occupied_thresh`,
//!   `free_thresh` (both in [0, 1]) are required; `mode` is optional (`trinary` by default,
//!   or `scale` or `raw`).
//! - Per pixel, the mean of the colour channels is taken (alpha is left out of the mean unless
//!   the mode is trinary, as in ROS), `negate` replaces it by `255 − mean`, then
//!   `occ = (255 − mean) / 255`:
//!   `occ > occupied_thresh` → 100, `occ < free_thresh` → 0, otherwise −1 (trinary, or a fully
//!   transparent pixel) or `1 + 98 · (occ − free_thresh) / (occupied_thresh − free_thresh)`
//!   truncated (scale). In `raw` mode the mean itself is stored (as a signed byte, so 255 reads
//!   as −1, unknown).
//! - Image row 0 is the top of the map; the origin is the bottom-left corner.
//!
//! Images: PGM (`P5` binary and `P2` ASCII, maxval up to 65535; samples are scaled to 0..255 as
//! `v · 255 / maxval`) and PNG (grey, grey+alpha, RGB, RGBA, palette; 16-bit samples keep their
//! high byte, as libpng's strip-16 does for `map_server`). Sizes are checked against
//! [`crate::map::MAX_SIDE`] / [`crate::map::MAX_CELLS`] from the header, before any allocation.

use std::path::{Path, PathBuf};

use crate::error::MapError;
use crate::map::{MapInfo, OccupancyMap, Pose2, UNKNOWN, check_size};

/// How pixel values become occupancy values (`mode` in the YAML).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapMode {
    Trinary,
    Scale,
    Raw,
}

/// The parsed YAML of a map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapYaml {
    /// Image path as resolved against the YAML's folder.
    pub image: PathBuf,
    pub resolution: f64,
    pub origin: Pose2,
    pub negate: bool,
    pub occupied_thresh: f64,
    pub free_thresh: f64,
    pub mode: MapMode,
}

/// An image reduced to what map_server uses: per pixel the colour mean and alpha (0..=255).
#[derive(Clone, Debug, PartialEq)]
pub struct MapImage {
    pub width: u32,
    pub height: u32,
    /// Number of colour channels (1 grey, 3 RGB), not counting alpha.
    pub channels: u8,
    pub has_alpha: bool,
    /// Interleaved samples, 8 bit, `channels + has_alpha` per pixel, row 0 = top.
    pub samples: Vec<u8>,
    /// For PGM files with a maxval other than 255, the samples at full precision in 0..=255.
    pub exact_grey: Option<Vec<f64>>,
}

/// Loads a map from its YAML file.
pub fn load_map_yaml(path: impl AsRef<Path>) -> Result<OccupancyMap, MapError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let yaml = parse_map_yaml(&text, dir, &path.display().to_string())?;
    let bytes = std::fs::read(&yaml.image).map_err(|source| MapError::Io {
        path: yaml.image.display().to_string(),
        source,
    })?;
    let image = decode_image(&bytes, &yaml.image.display().to_string())?;
    occupancy_from_image(&image, &yaml)
}

/// Loads a map from YAML text and the image bytes (for maps that travel over the network or are
/// embedded in a binary). `image_name` is used in error messages only.
pub fn load_map_bytes(
    yaml_text: &str,
    image_bytes: &[u8],
    image_name: &str,
) -> Result<OccupancyMap, MapError> {
    let yaml = parse_map_yaml(yaml_text, Path::new(""), "<yaml>")?;
    let image = decode_image(image_bytes, image_name)?;
    occupancy_from_image(&image, &yaml)
}

fn field<'a>(
    map: &'a serde_yaml::Mapping,
    name: &'static str,
    path: &str,
) -> Result<&'a serde_yaml::Value, MapError> {
    map.get(name).ok_or(MapError::MissingField {
        path: path.to_string(),
        field: name,
    })
}

fn number(v: &serde_yaml::Value, name: &'static str, path: &str) -> Result<f64, MapError> {
    let x = match v {
        serde_yaml::Value::Number(n) => n.as_f64(),
        serde_yaml::Value::String(s) => s.trim().parse::<f64>().ok(),
        _ => None,
    };
    x.ok_or_else(|| MapError::BadField {
        path: path.to_string(),
        field: name,
        message: format!("expected a number, got {}", describe(v)),
    })
}

fn describe(v: &serde_yaml::Value) -> String {
    serde_yaml::to_string(v)
        .map(|s| s.trim().chars().take(60).collect())
        .unwrap_or_else(|_| "?".into())
}

/// Parses map YAML text. `dir` resolves a relative `image`; `path` names the file in errors.
pub fn parse_map_yaml(text: &str, dir: &Path, path: &str) -> Result<MapYaml, MapError> {
    let value: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| MapError::Yaml {
        path: path.to_string(),
        message: e.to_string(),
    })?;
    let map = value.as_mapping().ok_or_else(|| MapError::Yaml {
        path: path.to_string(),
        message: "expected a mapping of keys to values".into(),
    })?;
    let image = match field(map, "image", path)? {
        serde_yaml::Value::String(s) if !s.trim().is_empty() => s.trim().to_string(),
        other => {
            return Err(MapError::BadField {
                path: path.into(),
                field: "image",
                message: format!("expected a file name, got {}", describe(other)),
            });
        }
    };
    let resolution = number(field(map, "resolution", path)?, "resolution", path)?;
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(MapError::BadResolution(resolution));
    }
    let origin = match field(map, "origin", path)? {
        serde_yaml::Value::Sequence(seq) if seq.len() == 3 => {
            let o: Result<Vec<f64>, _> = seq.iter().map(|v| number(v, "origin", path)).collect();
            let o = o?;
            Pose2::new(o[0], o[1], o[2])
        }
        other => {
            return Err(MapError::BadField {
                path: path.into(),
                field: "origin",
                message: format!("expected [x, y, yaw], got {}", describe(other)),
            });
        }
    };
    if !(origin.x.is_finite() && origin.y.is_finite() && origin.yaw.is_finite()) {
        return Err(MapError::BadOrigin(format!("{origin:?}")));
    }
    let negate = match field(map, "negate", path)? {
        serde_yaml::Value::Bool(b) => *b,
        v => {
            let n = number(v, "negate", path)?;
            if n == 0.0 {
                false
            } else if n == 1.0 {
                true
            } else {
                return Err(MapError::BadField {
                    path: path.into(),
                    field: "negate",
                    message: format!("expected 0 or 1, got {n}"),
                });
            }
        }
    };
    let occupied_thresh = number(
        field(map, "occupied_thresh", path)?,
        "occupied_thresh",
        path,
    )?;
    let free_thresh = number(field(map, "free_thresh", path)?, "free_thresh", path)?;
    for (name, t) in [
        ("occupied_thresh", occupied_thresh),
        ("free_thresh", free_thresh),
    ] {
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(MapError::BadField {
                path: path.into(),
                field: if name == "free_thresh" {
                    "free_thresh"
                } else {
                    "occupied_thresh"
                },
                message: format!("expected a number in [0, 1], got {t}"),
            });
        }
    }
    if free_thresh > occupied_thresh {
        return Err(MapError::BadField {
            path: path.into(),
            field: "free_thresh",
            message: format!(
                "free_thresh {free_thresh} is above occupied_thresh {occupied_thresh}"
            ),
        });
    }
    let mode = match map.get("mode") {
        None => MapMode::Trinary,
        Some(serde_yaml::Value::String(s)) => match s.trim() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            other => {
                return Err(MapError::BadField {
                    path: path.into(),
                    field: "mode",
                    message: format!("expected trinary, scale or raw, got {other:?}"),
                });
            }
        },
        Some(other) => {
            return Err(MapError::BadField {
                path: path.into(),
                field: "mode",
                message: format!("expected trinary, scale or raw, got {}", describe(other)),
            });
        }
    };
    let image_path = Path::new(&image);
    let image = if image_path.is_absolute() {
        image_path.to_path_buf()
    } else {
        dir.join(image_path)
    };
    Ok(MapYaml {
        image,
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// Decodes a PGM or PNG image (recognised by its magic bytes).
pub fn decode_image(bytes: &[u8], name: &str) -> Result<MapImage, MapError> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes, name)
    } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        decode_pgm(bytes, name)
    } else {
        Err(MapError::UnsupportedImage {
            path: name.into(),
            message: "expected a PGM (P5/P2) or PNG image".into(),
        })
    }
}

fn image_err(name: &str, message: impl Into<String>) -> MapError {
    MapError::Image {
        path: name.into(),
        message: message.into(),
    }
}

/// Reads whitespace-separated header tokens of a PNM file, skipping `#` comments.
struct PnmTokens<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> PnmTokens<'a> {
    fn skip_space(&mut self) {
        while self.pos < self.bytes.len() {
            let c = self.bytes[self.pos];
            if c == b'#' {
                while self.pos < self.bytes.len()
                    && self.bytes[self.pos] != b'\n'
                    && self.bytes[self.pos] != b'\r'
                {
                    self.pos += 1;
                }
            } else if c.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    fn number(&mut self, name: &str, what: &str) -> Result<u64, MapError> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_digit() {
            self.pos += 1;
            if self.pos - start > 12 {
                return Err(image_err(name, format!("{what} has too many digits")));
            }
        }
        if start == self.pos {
            return Err(image_err(
                name,
                if self.pos >= self.bytes.len() {
                    format!("file ends before the {what}")
                } else {
                    format!("expected a number for the {what}")
                },
            ));
        }
        let s = std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("0");
        s.parse::<u64>()
            .map_err(|_| image_err(name, format!("bad {what}")))
    }
}

fn decode_pgm(bytes: &[u8], name: &str) -> Result<MapImage, MapError> {
    let binary = bytes.starts_with(b"P5");
    let mut t = PnmTokens { bytes, pos: 2 };
    let width = t.number(name, "width")?;
    let height = t.number(name, "height")?;
    let maxval = t.number(name, "maxval")?;
    check_size(width, height)?;
    if maxval == 0 || maxval > 65535 {
        return Err(image_err(
            name,
            format!("maxval must be in 1..=65535, got {maxval}"),
        ));
    }
    let n = (width * height) as usize;
    let mut values: Vec<u32> = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates the header from the samples.
        if t.pos >= bytes.len() || !bytes[t.pos].is_ascii_whitespace() {
            return Err(image_err(name, "missing whitespace after the header"));
        }
        let data = &bytes[t.pos + 1..];
        let bps = if maxval > 255 { 2 } else { 1 };
        let need = n * bps;
        if data.len() < need {
            return Err(image_err(
                name,
                format!(
                    "truncated: {} bytes of samples, {need} expected for {width} x {height}",
                    data.len()
                ),
            ));
        }
        if bps == 1 {
            values.extend(data[..n].iter().map(|&v| v as u32));
        } else {
            values.extend(
                data[..need]
                    .chunks_exact(2)
                    .map(|c| u16::from_be_bytes([c[0], c[1]]) as u32),
            );
        }
    } else {
        for i in 0..n {
            let v = t.number(name, "sample").map_err(|_| {
                image_err(
                    name,
                    format!("truncated or corrupt: sample {i} of {n} missing"),
                )
            })?;
            values.push(v as u32);
        }
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| **v as u64 > maxval) {
        return Err(image_err(
            name,
            format!("sample {i} is {v}, above maxval {maxval}"),
        ));
    }
    let (samples, exact) = if maxval == 255 {
        (values.iter().map(|&v| v as u8).collect(), None)
    } else {
        let scale = 255.0 / maxval as f64;
        let exact: Vec<f64> = values.iter().map(|&v| v as f64 * scale).collect();
        (
            exact.iter().map(|&v| v.round() as u8).collect(),
            Some(exact),
        )
    };
    Ok(MapImage {
        width: width as u32,
        height: height as u32,
        channels: 1,
        has_alpha: false,
        samples,
        exact_grey: exact,
    })
}

fn decode_png(bytes: &[u8], name: &str) -> Result<MapImage, MapError> {
    let mut decoder = png::Decoder::new_with_limits(
        std::io::Cursor::new(bytes),
        png::Limits {
            bytes: (crate::map::MAX_CELLS as usize) * 8,
        },
    );
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let header = decoder
        .read_header_info()
        .map_err(|e| image_err(name, e.to_string()))?;
    check_size(header.width as u64, header.height as u64)?;
    let mut reader = decoder
        .read_info()
        .map_err(|e| image_err(name, e.to_string()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| image_err(name, e.to_string()))?;
    let (channels, has_alpha) = match frame.color_type {
        png::ColorType::Grayscale => (1, false),
        png::ColorType::GrayscaleAlpha => (1, true),
        png::ColorType::Rgb => (3, false),
        png::ColorType::Rgba => (3, true),
        png::ColorType::Indexed => return Err(image_err(name, "palette was not expanded")),
    };
    if frame.bit_depth != png::BitDepth::Eight {
        return Err(image_err(name, "unexpected bit depth after normalisation"));
    }
    let per = channels as usize + has_alpha as usize;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut samples = Vec::with_capacity(w * h * per);
    for row in 0..h {
        let start = row * frame.line_size;
        samples.extend_from_slice(&buf[start..start + w * per]);
    }
    Ok(MapImage {
        width: frame.width,
        height: frame.height,
        channels,
        has_alpha,
        samples,
        exact_grey: None,
    })
}

/// Applies map_server's per-pixel rule (see the module docs).
pub fn occupancy_from_image(image: &MapImage, yaml: &MapYaml) -> Result<OccupancyMap, MapError> {
    let info = MapInfo::new(image.width, image.height, yaml.resolution, yaml.origin)?;
    let per = image.channels as usize + image.has_alpha as usize;
    // ROS averages the alpha channel in too in trinary mode.
    let avg_channels = if yaml.mode == MapMode::Trinary || !image.has_alpha {
        per
    } else {
        image.channels as usize
    };
    let mut data = Vec::with_capacity(info.len());
    for (i, px) in image.samples.chunks_exact(per).enumerate() {
        let mean = match &image.exact_grey {
            Some(exact) => exact[i],
            None => px[..avg_channels].iter().map(|&v| v as f64).sum::<f64>() / avg_channels as f64,
        };
        let alpha = if image.has_alpha { px[per - 1] } else { 255 };
        let mean = if yaml.negate { 255.0 - mean } else { mean };
        let value: i8 = if yaml.mode == MapMode::Raw {
            (mean as i64) as u8 as i8
        } else {
            let occ = (255.0 - mean) / 255.0;
            if occ > yaml.occupied_thresh {
                100
            } else if occ < yaml.free_thresh {
                0
            } else if yaml.mode == MapMode::Trinary || alpha == 0 {
                UNKNOWN
            } else {
                let ratio = (occ - yaml.free_thresh) / (yaml.occupied_thresh - yaml.free_thresh);
                (1.0 + 98.0 * ratio) as i8
            }
        };
        data.push(value);
    }
    OccupancyMap::new(info, data)
}

/// Writes a map as map_saver does: a trinary PGM (P5; 254 free for occupancy 0..=25, 0 occupied
/// for ≥ 65, 205 otherwise) and a YAML next to it naming it. Returns the image path.
pub fn save_map(map: &OccupancyMap, yaml_path: impl AsRef<Path>) -> Result<PathBuf, MapError> {
    let yaml_path = yaml_path.as_ref();
    let io = |p: &Path| {
        let p = p.display().to_string();
        move |source| MapError::Io { path: p, source }
    };
    let stem = yaml_path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("map");
    let image_name = format!("{stem}.pgm");
    let image_path = yaml_path.with_file_name(&image_name);
    let mut pgm = format!(
        "P5\n# CREATOR: vitastar {:.3} m/pix\n{} {}\n255\n",
        map.info.resolution, map.info.width, map.info.height
    )
    .into_bytes();
    pgm.extend(map.data.iter().map(|&v| match v {
        0..=25 => 254u8,
        65..=100 => 0,
        _ => 205,
    }));
    std::fs::write(&image_path, pgm).map_err(io(&image_path))?;
    let o = map.info.origin;
    let yaml = format!(
        "image: {image_name}\nresolution: {:.6}\norigin: [{:.6}, {:.6}, {:.6}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        map.info.resolution, o.x, o.y, o.yaw
    );
    std::fs::write(yaml_path, yaml).map_err(io(yaml_path))?;
    Ok(image_path)
}
