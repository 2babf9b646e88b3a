//! ROS map_server semantics (golden values derived by hand from image_loader.cpp's rules), bad
//! input, and property tests that feed the parsers arbitrary bytes.

use std::path::Path;

use proptest::prelude::*;
use vitastar_core::mapio;
use vitastar_core::{Cell, Grid, GridOptions, MapError, MapInfo, OccupancyMap, Pose2};

fn yaml(mode: Option<&str>, negate: u8) -> String {
    let mut y = format!(
        "image: map.img\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\nnegate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    );
    if let Some(m) = mode {
        y.push_str(&format!("mode: {m}\n"));
    }
    y
}

/// 3 x 2 P5 image, row 0 = top: [0 205 254; 100 128 255].
fn pgm_p5() -> Vec<u8> {
    let mut b = b"P5\n# comment line\n3 2\n255\n".to_vec();
    b.extend([0u8, 205, 254, 100, 128, 255]);
    b
}

/// Colour types and bit depths of the test PNGs.
type Format = (png::ColorType, png::BitDepth);
const GREY8: Format = (png::ColorType::Grayscale, png::BitDepth::Eight);
const GREY16: Format = (png::ColorType::Grayscale, png::BitDepth::Sixteen);
const GREY_ALPHA8: Format = (png::ColorType::GrayscaleAlpha, png::BitDepth::Eight);
const RGB8: Format = (png::ColorType::Rgb, png::BitDepth::Eight);
const RGBA8: Format = (png::ColorType::Rgba, png::BitDepth::Eight);
/// Indexed colour with the palette: index 0 black, 1 white.
const INDEXED8: Format = (png::ColorType::Indexed, png::BitDepth::Eight);

/// A `w x h` PNG of `format` holding `data`.
fn png_bytes(w: u32, h: u32, (color, depth): Format, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(color);
        e.set_depth(depth);
        if color == png::ColorType::Indexed {
            e.set_palette(vec![0, 0, 0, 255, 255, 255]);
        }
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(data).unwrap();
    }
    out
}

fn load(yaml_text: &str, image: &[u8]) -> Result<OccupancyMap, MapError> {
    mapio::load_map_bytes(yaml_text, image, "test image")
}

#[test]
fn trinary_scale_raw_and_negate() {
    let img = pgm_p5();
    assert_eq!(
        load(&yaml(None, 0), &img).unwrap().data,
        vec![100, -1, 0, -1, -1, 0]
    );
    assert_eq!(
        load(&yaml(Some("trinary"), 0), &img).unwrap().data,
        vec![100, -1, 0, -1, -1, 0]
    );
    assert_eq!(
        load(&yaml(Some("scale"), 0), &img).unwrap().data,
        vec![100, 1, 0, 89, 66, 0]
    );
    assert_eq!(
        load(&yaml(None, 1), &img).unwrap().data,
        vec![0, 100, 100, -1, -1, 100]
    );
    // Raw: the mean value itself, as a signed byte (255 reads as -1, unknown).
    assert_eq!(
        load(&yaml(Some("raw"), 0), &img).unwrap().data,
        vec![0, -51, -2, 100, -128, -1]
    );
}

#[test]
fn thresholds_move_the_bands() {
    let y = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.4\nfree_thresh: 0.1\n";
    // means 0 205 254 100 128 255 -> occ 1.0 0.196 0.004 0.608 0.498 0.0
    assert_eq!(
        load(y, &pgm_p5()).unwrap().data,
        vec![100, -1, 0, 100, 100, 0]
    );
}

#[test]
fn rows_flip_for_ros_order_and_world_coordinates() {
    let m = load(&yaml(None, 0), &pgm_p5()).unwrap();
    // Image row 0 is the top; ROS data starts with the bottom row.
    assert_eq!(m.to_ros_grid(), vec![-1, -1, 0, 100, -1, 0]);
    let back = OccupancyMap::from_ros_grid(m.info, &m.to_ros_grid()).unwrap();
    assert_eq!(back, m);
    // Origin (1, 2) is the bottom-left corner; resolution 0.1.
    assert_eq!(m.info.cell_to_world(Cell::new(0, 1)), (1.05, 2.05));
    assert_eq!(m.info.world_to_cell(1.05, 2.05), Some(Cell::new(0, 1)));
    assert_eq!(m.info.world_to_cell(1.25, 2.15), Some(Cell::new(2, 0)));
    assert_eq!(m.info.world_to_cell(0.99, 2.05), None);
    assert_eq!(m.info.world_to_cell(1.31, 2.05), None);
    assert_eq!(m.info.world_to_cell(f64::NAN, 2.05), None);
}

#[test]
fn rotated_origin_round_trips() {
    let info = MapInfo::new(
        10,
        8,
        0.5,
        Pose2::new(-1.0, 3.0, std::f64::consts::FRAC_PI_2),
    )
    .unwrap();
    for row in 0..8 {
        for col in 0..10 {
            let c = Cell::new(col, row);
            let (x, y) = info.cell_to_world(c);
            assert_eq!(info.world_to_cell(x, y), Some(c));
        }
    }
    // Rotated by +90°: map +x (columns) points along world +y.
    let (x0, y0) = info.cell_to_world(Cell::new(0, 7));
    let (x1, y1) = info.cell_to_world(Cell::new(1, 7));
    assert!((x1 - x0).abs() < 1e-12 && (y1 - y0 - 0.5).abs() < 1e-12);
    assert!(
        (info.step_yaw(Cell::new(0, 7), Cell::new(1, 7)) - std::f64::consts::FRAC_PI_2).abs()
            < 1e-12
    );
}

#[test]
fn ascii_and_16_bit_pgm() {
    let p2 = b"P2\n3 2\n# mid comment\n255\n0 205 254\n100 128 255\n";
    assert_eq!(
        load(&yaml(None, 0), p2).unwrap().data,
        vec![100, -1, 0, -1, -1, 0]
    );
    // 16-bit: samples scaled by 255 / maxval.
    let mut p16 = b"P5 3 2 65535\n".to_vec();
    for v in [0u16, 65535, 13107, 52428, 40000, 65000] {
        p16.extend(v.to_be_bytes());
    }
    assert_eq!(
        load(&yaml(None, 0), &p16).unwrap().data,
        vec![100, 0, 100, -1, -1, 0]
    );
    let mut scale = load(&yaml(Some("scale"), 0), &p16).unwrap().data;
    assert_eq!(scale.remove(4), 42);
    // maxval 15 (4-bit grey in 8-bit samples).
    let p4 = b"P5 2 1 15\n\x00\x0f";
    assert_eq!(load(&yaml(None, 0), p4).unwrap().data, vec![100, 0]);
}

#[test]
fn png_grey_rgb_alpha_palette_16bit() {
    // The cells read with the map's YAML in `mode` (negate 0).
    let data = |mode: Option<&str>, image: &[u8]| load(&yaml(mode, 0), image).unwrap().data;
    let grey = png_bytes(3, 2, GREY8, &[0, 205, 254, 100, 128, 255]);
    assert_eq!(data(None, &grey), vec![100, -1, 0, -1, -1, 0]);
    // RGB: the mean of the three channels: (0,0,255) -> 85 -> occ 0.667 -> occupied.
    let rgb = png_bytes(2, 1, RGB8, &[0, 0, 255, 254, 254, 254]);
    assert_eq!(data(None, &rgb), vec![100, 0]);
    // RGBA: trinary averages alpha in (ROS quirk), scale leaves it out and a fully transparent
    // pixel between the thresholds is unknown.
    let pixels = [
        255, 255, 255, 0, 128, 128, 128, 0, 128, 128, 128, 255, 0, 0, 0, 255,
    ];
    let rgba = png_bytes(4, 1, RGBA8, &pixels);
    assert_eq!(data(None, &rgba), vec![-1, -1, -1, 100]);
    assert_eq!(data(Some("scale"), &rgba), vec![0, -1, 66, 100]);
    let ga = png_bytes(2, 1, GREY_ALPHA8, &[128, 0, 128, 255]);
    assert_eq!(data(Some("scale"), &ga), vec![-1, 66]);
    // 16-bit grey keeps its high byte: 0x80xx -> 128.
    let g16 = png_bytes(2, 1, GREY16, &[0x80, 0x12, 0xff, 0xff]);
    assert_eq!(data(Some("scale"), &g16), vec![66, 0]);
    // Palette: index 0 black, 1 white.
    let pal = png_bytes(2, 1, INDEXED8, &[0, 1]);
    assert_eq!(data(None, &pal), vec![100, 0]);
}

#[test]
fn unknown_cells_and_thresholding_to_a_grid() {
    let m = load(&yaml(Some("scale"), 0), &pgm_p5()).unwrap(); // [100, 1, 0, 89, 66, 0]
    let g = Grid::from_occupancy(&m, &GridOptions::default()).unwrap();
    assert_eq!(g.free_cells(), &[0, 1, 1, 0, 0, 1]);
    let strict = GridOptions {
        threshold: 90.0,
        ..Default::default()
    };
    let g = Grid::from_occupancy(&m, &strict).unwrap();
    assert_eq!(g.free_cells(), &[0, 1, 1, 1, 1, 1]);
    let t = load(&yaml(None, 0), &pgm_p5()).unwrap(); // [100, -1, 0, -1, -1, 0]
    assert_eq!(
        Grid::from_occupancy(&t, &GridOptions::default())
            .unwrap()
            .free_cells(),
        &[0, 0, 1, 0, 0, 1]
    );
    let allow = GridOptions {
        allow_unknown: true,
        ..Default::default()
    };
    assert_eq!(
        Grid::from_occupancy(&t, &allow).unwrap().free_cells(),
        &[0, 1, 1, 1, 1, 1]
    );
    let bad = GridOptions {
        threshold: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        Grid::from_occupancy(&t, &bad),
        Err(MapError::BadThreshold(_))
    ));
    let bad = GridOptions {
        inflation_radius_m: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        Grid::from_occupancy(&t, &bad),
        Err(MapError::BadInflation(_))
    ));
}

#[test]
fn inflation_grows_obstacles_by_the_radius() {
    let info = MapInfo::new(11, 11, 0.1, Pose2::default()).unwrap();
    let mut data = vec![0i8; 121];
    data[5 * 11 + 5] = 100;
    let m = OccupancyMap::new(info, data).unwrap();
    let inflated = GridOptions {
        inflation_radius_m: 0.2,
        ..Default::default()
    };
    let g = Grid::from_occupancy(&m, &inflated).unwrap();
    // Cells whose centre lies within 2 cells of the obstacle's centre: 13 cells.
    assert_eq!(g.len() - g.count_free(), 13);
    assert!(
        !g.is_free(Cell::new(7, 5)) && !g.is_free(Cell::new(6, 6)) && g.is_free(Cell::new(7, 6))
    );
    // A free cell near the obstacle within the tolerance.
    assert_eq!(g.nearest_free(Cell::new(5, 5), 3.0), Some(Cell::new(4, 3)));
    assert_eq!(g.nearest_free(Cell::new(5, 5), 2.0), None);
}

#[test]
fn inflation_reaches_the_radius_when_metres_over_resolution_round_below_it() {
    // 0.3 / 0.05 = 5.999999999999999, 0.35 / 0.05 = 6.999999999999999 in floating point: the
    // cells exactly 6 and 7 cells away along the axes are within the radius and get blocked.
    for (radius, cells) in [(0.3, 6u32), (0.35, 7), (0.15, 3)] {
        let info = MapInfo::new(21, 21, 0.05, Pose2::default()).unwrap();
        let mut data = vec![0i8; 21 * 21];
        data[10 * 21 + 10] = 100;
        let m = OccupancyMap::new(info, data).unwrap();
        let opts = GridOptions {
            inflation_radius_m: radius,
            ..Default::default()
        };
        let g = Grid::from_occupancy(&m, &opts).unwrap();
        for c in [
            Cell::new(10 + cells, 10),
            Cell::new(10 - cells, 10),
            Cell::new(10, 10 + cells),
            Cell::new(10, 10 - cells),
        ] {
            assert!(!g.is_free(c), "{radius} m: {c:?} is free");
        }
        assert!(g.is_free(Cell::new(10 + cells + 1, 10)), "{radius} m");
    }
}

#[test]
fn bad_yaml_is_a_clear_error() {
    let img = pgm_p5();
    let cases: &[(&str, &str)] = &[
        (
            "resolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "missing the required field `image`",
        ),
        (
            "image: a.pgm\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "missing the required field `resolution`",
        ),
        (
            "image: a.pgm\nresolution: 0.1\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "missing the required field `origin`",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0,0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "missing the required field `negate`",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\nfree_thresh: 0.196\n",
            "`occupied_thresh`",
        ),
        (
            "image: a.pgm\nresolution: .nan\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "resolution must be",
        ),
        (
            "image: a.pgm\nresolution: -0.05\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "resolution must be",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "expected [x, y, yaw]",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 2\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "expected 0 or 1",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 1.65\nfree_thresh: 0.196\n",
            "in [0, 1]",
        ),
        (
            "image: a.pgm\nresolution: 0.1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: fancy\n",
            "trinary, scale or raw",
        ),
        ("- just\n- a list\n", "mapping"),
        ("image: [unclosed\n", "invalid map yaml"),
    ];
    for (text, needle) in cases {
        let e = load(text, &img).unwrap_err().to_string();
        assert!(e.contains(needle), "{text:?}: {e}");
    }
}

#[test]
fn bad_images_are_clear_errors() {
    let y = yaml(None, 0);
    let check = |bytes: &[u8], needle: &str| {
        let e = load(&y, bytes).unwrap_err().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    };
    check(b"P5\n3 2\n255\n\x00\x01", "truncated");
    check(b"P5\n3 2\n", "file ends before the maxval");
    check(b"P5\n3", "file ends before the height");
    check(b"P5\n1000000 1000000\n255\n\x00", "too large");
    check(b"P5\n0 5\n255\n", "no cells");
    check(b"P5\n2 1\n0\n\x00\x00", "maxval");
    check(b"P5\n2 1\n70000\n\x00\x00", "maxval");
    check(b"P2\n2 1\n255\n3\n", "sample 1 of 2 missing");
    check(b"P2\n2 1\n10\n3 11\n", "above maxval");
    check(b"GIF89a", "expected a PGM (P5/P2) or PNG");
    check(b"", "expected a PGM");
    let mut png = png_bytes(4, 4, GREY8, &[7; 16]);
    let n = png.len();
    png.truncate(n - 20);
    check(&png, "invalid image");
    let mut png = png_bytes(4, 4, GREY8, &[7; 16]);
    png[40] ^= 0xff;
    assert!(load(&y, &png).is_err());
    // A PNG header claiming 10^6 x 10^6 pixels is refused from the header.
    let mut huge = png_bytes(1, 1, GREY8, &[0]);
    huge[16..20].copy_from_slice(&1_000_000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&1_000_000u32.to_be_bytes());
    let e = load(&y, &huge).unwrap_err().to_string();
    assert!(
        e.contains("too large") || e.contains("invalid image"),
        "{e}"
    );
}

#[test]
fn missing_image_file_names_the_path() {
    let dir = std::env::temp_dir().join(format!("vitastar-mapio-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let yaml_path = dir.join("m.yaml");
    std::fs::write(&yaml_path, yaml(None, 0).replace("map.img", "nothere.pgm")).unwrap();
    let e = mapio::load_map_yaml(&yaml_path).unwrap_err().to_string();
    assert!(e.contains("nothere.pgm"), "{e}");
    let e = mapio::load_map_yaml(dir.join("absent.yaml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.yaml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn save_and_reload_round_trip() {
    let dir = std::env::temp_dir().join(format!("vitastar-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let info = MapInfo::new(4, 3, 0.05, Pose2::new(-1.0, -2.0, 0.0)).unwrap();
    let m = OccupancyMap::new(info, vec![0, 100, -1, 0, 0, 0, 100, 100, -1, -1, 0, 100]).unwrap();
    let p = dir.join("saved.yaml");
    mapio::save_map(&m, &p).unwrap();
    let back = mapio::load_map_yaml(&p).unwrap();
    assert_eq!(back.data, m.data);
    assert_eq!(back.info, m.info);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn occupancy_grid_data_length_must_match() {
    let info = MapInfo::new(4, 3, 0.05, Pose2::default()).unwrap();
    let e = OccupancyMap::from_ros_grid(info, &[0; 11]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "occupancy data has 11 cells but the map is 12 cells"
    );
    let m = OccupancyMap::new(info, vec![101; 12]).unwrap();
    assert!(matches!(
        Grid::from_occupancy(&m, &GridOptions::default()),
        Err(MapError::BadOccupancy {
            index: 0,
            value: 101
        })
    ));
}

#[test]
fn bundled_map_loads_from_disk() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/mrpb/office01/map.yaml");
    let m = mapio::load_map_yaml(p).unwrap();
    assert_eq!((m.info.width, m.info.height), (280, 280));
    assert_eq!(m.info.origin, Pose2::new(-7.0, -7.0, 0.0));
    let unknown = m.data.iter().filter(|&&v| v == -1).count() as f64 / m.data.len() as f64;
    assert!((unknown - 0.048).abs() < 0.005, "{unknown}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Arbitrary bytes after a PGM or PNG magic never panic (errors are fine).
    #[test]
    fn image_parsers_never_panic(magic in 0usize..4, body in proptest::collection::vec(any::<u8>(), 0..200)) {
        let prefix: &[u8] = match magic {
            0 => b"P5",
            1 => b"P2",
            2 => b"\x89PNG\r\n\x1a\n",
            _ => b"",
        };
        let mut bytes = prefix.to_vec();
        bytes.extend(body);
        let _ = mapio::decode_image(&bytes, "fuzz");
    }

    /// Headers with arbitrary numbers and truncated bodies never panic or over-allocate.
    #[test]
    fn pgm_headers_never_panic(w in any::<u32>(), h in any::<u32>(), max in any::<u32>(), n in 0usize..64, ascii in any::<bool>()) {
        let mut bytes = format!("{} {w} {h} {max}\n", if ascii { "P2" } else { "P5" }).into_bytes();
        bytes.extend(std::iter::repeat_n(b'7', n));
        if let Ok(img) = mapio::decode_image(&bytes, "fuzz") {
            prop_assert!(img.width as u64 * img.height as u64 <= n as u64);
        }
    }

    /// Arbitrary YAML text never panics.
    #[test]
    fn yaml_parser_never_panics(text in "[a-z_:\\[\\], 0-9.\\n-]{0,120}") {
        let _ = mapio::parse_map_yaml(&text, Path::new("."), "fuzz");
    }

    /// Mutated valid YAML files never panic.
    #[test]
    fn mutated_yaml_never_panics(pos in 0usize..200, byte in any::<u8>()) {
        let mut y = yaml(Some("scale"), 0).into_bytes();
        let p = pos % y.len();
        y[p] = byte;
        if let Ok(text) = String::from_utf8(y) {
            let _ = load(&text, &pgm_p5());
        }
    }
}
