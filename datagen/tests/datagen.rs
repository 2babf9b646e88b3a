//! Dataset generator tests: determinism, problem validity against fresh searches, file format,
//! non-degenerate families, the command line.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use vitastar_core::search::{self, Mode, SearchParams, Searcher};
use vitastar_core::{Cell, Grid};
use vitastar_core::{geometry, path};
use vitastar_datagen::dataset::{self, MapRecord, SetSpec, Split};
use vitastar_datagen::npz::{self, Compression};
use vitastar_datagen::problems::{self, BANDS, ProblemSpec, StartRule};
use vitastar_datagen::{DataError, Family, Shape};

fn spec(family: Family, size: u32, split: Split, maps: usize) -> SetSpec {
    shaped(family, Shape::square(size), split, maps)
}

fn shaped(family: Family, shape: Shape, split: Split, maps: usize) -> SetSpec {
    SetSpec {
        family,
        shape,
        split,
        maps,
        problems: ProblemSpec {
            starts: dataset::start_rule(split, 3, 2),
            corner_frac: 0.25,
            min_component_frac: 0.15,
        },
        seed: 1993,
    }
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vitastar-datagen-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// FNV-1a of a byte slice (for pinning generated maps).
fn fnv(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[test]
fn same_seed_gives_identical_bytes_for_any_thread_count() {
    for family in [
        Family::Forest,
        Family::Mazes,
        Family::Indoor,
        Family::MultipleBugtraps,
    ] {
        for split in [Split::Train, Split::Test] {
            let s = spec(family, 32, split, 12);
            let a = dataset::generate_set(&s, 1).unwrap();
            let b = dataset::generate_set(&s, 2).unwrap();
            let c = dataset::generate_set(&s, 3).unwrap();
            assert_eq!(a, b);
            assert_eq!(a, c);
            let ba = npz::encode(&dataset::arrays(&s, &a), Compression::Deflate).unwrap();
            let bb = npz::encode(&dataset::arrays(&s, &b), Compression::Deflate).unwrap();
            assert_eq!(ba, bb, "{family} {split:?}: bytes differ between runs");
        }
    }
}

#[test]
fn splits_and_seeds_give_different_maps() {
    let a = dataset::generate_set(&spec(Family::Forest, 32, Split::Train, 20), 2).unwrap();
    let b = dataset::generate_set(&spec(Family::Forest, 32, Split::Test, 20), 2).unwrap();
    let mut other = spec(Family::Forest, 32, Split::Train, 20);
    other.seed = 1994;
    let c = dataset::generate_set(&other, 2).unwrap();
    let maps = |r: &[MapRecord]| {
        r.iter()
            .map(|m| m.grid.free_cells().to_vec())
            .collect::<HashSet<_>>()
    };
    let (ma, mb, mc) = (maps(&a), maps(&b), maps(&c));
    assert_eq!(ma.len(), 20, "maps within a split are distinct");
    assert!(ma.is_disjoint(&mb), "train and test share a map");
    assert!(ma.is_disjoint(&mc), "seeds 1993 and 1994 share a map");
}

/// The map generators are pinned: a change to them changes these hashes.
#[test]
fn generated_maps_are_pinned() {
    let mut got = Vec::new();
    for family in Family::ALL {
        let r = dataset::generate_map(&spec(family, 32, Split::Test, 1), 0).unwrap();
        got.push((
            family.name().to_string(),
            r.grid.count_free(),
            fnv(r.grid.free_cells()),
        ));
    }
    for family in Family::SITES {
        let s = shaped(family, Shape::new(32, 96), Split::Test, 1);
        let r = dataset::generate_map(&s, 0).unwrap();
        let name = format!("{}_032x096 {:.3}", family.name(), r.resolution.unwrap());
        got.push((name, r.grid.count_free(), fnv(r.grid.free_cells())));
    }
    let text: Vec<String> = got
        .iter()
        .map(|(n, c, h)| format!("{n} {c} {h:016x}"))
        .collect();
    let expected = include_str!("golden_maps.txt");
    assert_eq!(
        text.join("\n").trim(),
        expected.trim(),
        "generated maps changed:\n{}",
        text.join("\n")
    );
}

/// Checks every problem of a set against fresh searches and the protocol.
fn check_records(s: &SetSpec, records: &[MapRecord]) {
    let (w, h) = (s.shape.width as usize, s.shape.height as usize);
    let q = (0.25 * w.min(h) as f64).round() as usize;
    for (m, rec) in records.iter().enumerate() {
        let grid = &rec.grid;
        assert_eq!((grid.width as usize, grid.height as usize), (w, h));
        let (comp, comp_n) = problems::largest_component(grid.free_cells(), w, h);
        assert!(comp_n as f64 >= 0.15 * (w * h) as f64);
        let corner_exists = (0..w * h).any(|i| comp[i] && problems::in_corner(i, w, h, q));
        match s.problems.starts {
            StartRule::RandomBand { count } => assert_eq!(rec.problems.len(), count),
            StartRule::PerBand { per_band } => {
                assert_eq!(rec.problems.len(), 3 * per_band);
                for (k, p) in rec.problems.iter().enumerate() {
                    assert_eq!(
                        p.band as usize,
                        k / per_band,
                        "per-band problems are in band order"
                    );
                }
            }
        }
        let goal = rec.problems[0].goal;
        let field = problems::distance_field(&Searcher::new(grid), goal).unwrap();
        let dmax = field
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        for p in &rec.problems {
            assert_eq!(p.goal, goal, "one goal per map");
            let (si, gi) = (grid.index(p.start), grid.index(p.goal));
            assert!(grid.is_free(p.start) && grid.is_free(p.goal));
            assert!(
                comp[si] && comp[gi],
                "map {m}: start/goal outside the largest component"
            );
            if corner_exists {
                assert!(
                    problems::in_corner(gi, w, h, q),
                    "map {m}: goal {goal} not in a corner square"
                );
            }
            assert_eq!(p.max_dist, dmax);
            let f = field[si] / dmax;
            let (lo, hi) = BANDS[p.band as usize];
            assert!(
                f >= lo && (f < hi || (p.band == 2 && f <= hi)),
                "map {m}: start at {f} of dmax, band {}",
                p.band
            );
            assert_eq!(p.opt_dist, field[si]);
            // Fresh Dijkstra and A* from the core search.
            let dj = search::search(
                grid,
                p.start,
                p.goal,
                Mode::Dijkstra,
                &SearchParams::default(),
            )
            .unwrap();
            assert!(dj.found);
            assert_eq!(dj.path, p.path, "stored path differs from a fresh Dijkstra");
            path::validate_path(grid, &p.path, p.start, p.goal).unwrap();
            assert!((path::path_cost(grid.width, &p.path) - p.opt_dist).abs() < 1e-9);
            assert_eq!(
                geometry::path_steps(grid.width, &p.path),
                (p.straight.into(), p.diagonal.into())
            );
            let a = search::search(grid, p.start, p.goal, Mode::AStar, &SearchParams::default())
                .unwrap();
            assert_eq!(a.expansions as u32, p.astar_expansions);
            assert!((a.cost - p.opt_dist).abs() < 1e-9);
        }
    }
}

#[test]
fn problems_are_valid_for_every_family() {
    for family in Family::ALL {
        for (size, maps) in [(32, 10), (64, 4)] {
            for split in [Split::Train, Split::Test] {
                let s = spec(family, size, split, maps);
                let records = dataset::generate_set(&s, 2).unwrap();
                check_records(&s, &records);
            }
        }
    }
}

/// The sites families on square, landscape and portrait maps up to 1:3: the maps have the
/// requested shape, a resolution in [0.025, 0.1] m a cell, and valid problems whose start and
/// goal lie in one free component (`check_records`).
#[test]
fn sites_have_their_shapes_resolutions_and_valid_problems() {
    for family in Family::SITES {
        for shape in [Shape::square(32), Shape::new(32, 96), Shape::new(96, 64)] {
            for split in [Split::Train, Split::Test] {
                let s = shaped(family, shape, split, 3);
                let records = dataset::generate_set(&s, 2).unwrap();
                check_records(&s, &records);
                for r in &records {
                    let res = r.resolution.expect("a site has a resolution");
                    assert!((0.025..=0.1).contains(&res), "{family} {shape}: {res}");
                }
                let arrays = dataset::arrays(&s, &records);
                let get = |n: &str| &arrays.iter().find(|(k, _)| *k == n).unwrap().1;
                let n = records.iter().map(|r| r.problems.len()).sum::<usize>();
                let (h, w) = (shape.height as usize, shape.width as usize);
                assert_eq!(get("maps").shape, [n, h, w]);
                assert_eq!(get("path_maps").shape, [n, h, w]);
                let res = get("resolution").to_f64().unwrap();
                assert_eq!(res[0], records[0].resolution.unwrap());
            }
        }
    }
    // The classic families carry no physical scale.
    let s = spec(Family::Mazes, 32, Split::Test, 1);
    let records = dataset::generate_set(&s, 1).unwrap();
    assert_eq!(records[0].resolution, None);
    let arrays = dataset::arrays(&s, &records);
    let res = &arrays.iter().find(|(k, _)| *k == "resolution").unwrap().1;
    assert!(res.to_f64().unwrap().iter().all(|v| v.is_nan()));
}

/// The resolutions spread over the range on maps large enough for it, and a map too small
/// for a family's extent takes the coarsest one.
#[test]
fn resolutions_cover_the_range() {
    let s = shaped(Family::OpenHall, Shape::new(128, 256), Split::Train, 24);
    let res: Vec<f64> = dataset::generate_set(&s, 2)
        .unwrap()
        .iter()
        .map(|r| r.resolution.unwrap())
        .collect();
    let (lo, hi) = res
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    assert!(lo < 0.06 && hi > 0.08, "{lo} {hi}");
    let small = shaped(Family::Warehouse, Shape::square(32), Split::Train, 4);
    for r in dataset::generate_set(&small, 1).unwrap() {
        assert_eq!(r.resolution, Some(0.1), "32 cells are 3.2 m at most");
    }
}

/// Rectangular sets are deterministic too: identical bytes for any thread count and run.
#[test]
fn rectangular_sets_give_identical_bytes() {
    for family in [Family::Scanned, Family::Corridors] {
        let s = shaped(family, Shape::new(32, 96), Split::Val, 6);
        let a = dataset::generate_set(&s, 1).unwrap();
        let b = dataset::generate_set(&s, 2).unwrap();
        assert_eq!(a, b);
        let ba = npz::encode(&dataset::arrays(&s, &a), Compression::Deflate).unwrap();
        let bb = npz::encode(&dataset::arrays(&s, &b), Compression::Deflate).unwrap();
        assert_eq!(ba, bb, "{family}: bytes differ between runs");
        // Landscape and portrait are different streams, not one map turned.
        let p = shaped(family, Shape::new(96, 32), Split::Val, 6);
        let c = dataset::generate_set(&p, 2).unwrap();
        assert_eq!((c[0].grid.width, c[0].grid.height), (32, 96));
        assert_ne!(s.map_seed(0), p.map_seed(0));
    }
}

#[test]
fn larger_maps_are_valid() {
    for family in [Family::Indoor, Family::Mazes, Family::BugtrapForest] {
        let s = spec(family, 128, Split::Test, 2);
        check_records(&s, &dataset::generate_set(&s, 2).unwrap());
    }
    let s = spec(Family::Indoor, 256, Split::Train, 1);
    check_records(&s, &dataset::generate_set(&s, 2).unwrap());
}

#[test]
fn corner_rule_and_component_rule() {
    // 20x20 free map split by a wall: the left part (cols 0..12) is the largest component.
    let g = Grid::from_fn(20, 20, |c: Cell| c.col != 12).unwrap();
    let (comp, n) = problems::largest_component(g.free_cells(), 20, 20);
    assert_eq!(n, 12 * 20);
    assert!(comp[g.index(Cell::new(0, 0))] && !comp[g.index(Cell::new(15, 3))]);
    // Diagonal-only contact does not connect (no corner cutting).
    let d = Grid::from_fn(4, 4, |c: Cell| {
        (c.col < 2 && c.row < 2) || (c.col >= 2 && c.row >= 2)
    })
    .unwrap();
    assert_eq!(problems::largest_component(d.free_cells(), 4, 4).1, 4);
    assert!(problems::in_corner(0, 32, 32, 8));
    assert!(problems::in_corner(31 * 32 + 24, 32, 32, 8));
    assert!(!problems::in_corner(8, 32, 32, 8));
    assert!(!problems::in_corner(16 * 32, 32, 32, 8));
}

#[test]
fn files_round_trip_with_documented_arrays() {
    let dir = tmpdir("roundtrip");
    let s = spec(Family::SingleBugtrap, 32, Split::Test, 5);
    let records = dataset::generate_set(&s, 2).unwrap();
    let path = dir.join(s.file_name());
    assert_eq!(s.file_name(), "single_bugtrap_032_test.npz");
    npz::write_file(&path, &dataset::arrays(&s, &records), Compression::Deflate).unwrap();
    let back = npz::read_file(&path).unwrap();
    let names: Vec<&str> = back.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "maps",
            "starts",
            "goals",
            "opt_dist",
            "path_maps",
            "opt_steps",
            "path_len",
            "astar_expansions",
            "max_dist",
            "band",
            "map_id",
            "map_seed",
            "resolution"
        ]
    );
    let get = |n: &str| &back.iter().find(|(k, _)| k == n).unwrap().1;
    let n = 5 * 6;
    assert_eq!(get("maps").shape, [n, 32, 32]);
    assert_eq!(get("path_maps").shape, [n, 32, 32]);
    assert_eq!(get("starts").shape, [n, 2]);
    let maps = get("maps").to_u8().unwrap();
    let paths = get("path_maps").to_u8().unwrap();
    let starts = get("starts").to_i32().unwrap();
    let goals = get("goals").to_i32().unwrap();
    let opt = get("opt_dist").to_f64().unwrap();
    let len = get("path_len").to_i32().unwrap();
    let ids = get("map_id").to_i32().unwrap();
    let seeds = get("map_seed").to_u64().unwrap();
    let mut row = 0;
    for (m, rec) in records.iter().enumerate() {
        for p in &rec.problems {
            let img = &maps[row * 1024..(row + 1) * 1024];
            assert_eq!(img, rec.grid.free_cells());
            let pm = &paths[row * 1024..(row + 1) * 1024];
            let on: Vec<u32> = (0..1024)
                .filter(|&i| pm[i] == 1)
                .map(|i| i as u32)
                .collect();
            let mut expected = p.path.clone();
            expected.sort_unstable();
            assert_eq!(on, expected);
            assert_eq!(pm[rec.grid.index(p.start)], 1, "start is on the path map");
            assert_eq!(pm[rec.grid.index(p.goal)], 1, "goal is on the path map");
            assert_eq!(
                [starts[2 * row], starts[2 * row + 1]],
                [p.start.col as i32, p.start.row as i32]
            );
            assert_eq!(
                [goals[2 * row], goals[2 * row + 1]],
                [p.goal.col as i32, p.goal.row as i32]
            );
            assert_eq!(opt[row], p.opt_dist);
            assert_eq!(len[row] as usize, p.path.len());
            assert_eq!(ids[row] as usize, m);
            assert_eq!(seeds[row], rec.seed);
            row += 1;
        }
    }
    assert_eq!(row, n);
    // A map regenerates from its stored seed.
    let again = dataset::generate_map(&s, 3).unwrap();
    assert_eq!(again.seed, seeds[3 * 6]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn families_are_not_degenerate() {
    // (family, min mean free fraction, max mean free fraction) at 32 and 64 cells.
    let ranges = [
        (Family::AlternatingGaps, 0.80, 0.95),
        (Family::BugtrapForest, 0.70, 0.90),
        (Family::Forest, 0.65, 0.85),
        (Family::GapsAndForest, 0.70, 0.90),
        (Family::Mazes, 0.45, 0.70),
        (Family::MultipleBugtraps, 0.80, 0.97),
        (Family::ShiftingGaps, 0.80, 0.95),
        (Family::SingleBugtrap, 0.85, 0.98),
        (Family::Indoor, 0.40, 0.75),
        (Family::Warehouse, 0.55, 0.90),
        (Family::OpenHall, 0.50, 0.85),
        (Family::Corridors, 0.25, 0.60),
        (Family::Arena, 0.40, 0.85),
        (Family::Scanned, 0.40, 0.80),
    ];
    for (family, lo, hi) in ranges {
        for (size, maps) in [(32, 40), (64, 12)] {
            let r = dataset::generate_set(&spec(family, size, Split::Train, maps), 2).unwrap();
            let st = dataset::stats(&r);
            assert!(
                st.mean_free_fraction >= lo && st.mean_free_fraction <= hi,
                "{family} at {size}: mean free fraction {} outside [{lo}, {hi}]",
                st.mean_free_fraction
            );
            // Corridor maps are mostly wall by design, and the sites' walls and obstacles have
            // a size in metres, a large part of a 32-cell (3.2 m) map.
            let floor = if family.square_only() { 0.25 } else { 0.15 };
            assert!(
                st.min_free_fraction > floor && st.max_free_fraction < 0.995,
                "{family} at {size}: {st:?}"
            );
            // Problems are non-trivial: optimal paths are long compared with the map side.
            assert!(
                st.mean_opt_dist > if family.square_only() { 0.6 } else { 0.5 } * size as f64,
                "{family} at {size}: {st:?}"
            );
            let distinct: HashSet<Vec<u8>> =
                r.iter().map(|m| m.grid.free_cells().to_vec()).collect();
            // A 32-cell site is 3.2 m across: a warehouse that small has room for one rack and
            // repeats itself; the sites are meant for 64 cells and more.
            if family.square_only() || size >= 64 {
                assert_eq!(distinct.len(), maps, "{family} at {size}: repeated maps");
            }
        }
    }
}

#[test]
fn bad_parameters_are_errors() {
    let mut s = spec(Family::Forest, 8, Split::Train, 1);
    assert!(
        matches!(dataset::generate_set(&s, 1), Err(DataError::BadParameter(m)) if m.contains("at least 16"))
    );
    let square_only = shaped(Family::Forest, Shape::new(32, 64), Split::Train, 1);
    let err = dataset::generate_set(&square_only, 1)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("family forest draws square maps only, not 32x64"),
        "{err}"
    );
    let wide = shaped(Family::Warehouse, Shape::new(32, 100), Split::Train, 1);
    let err = dataset::generate_set(&wide, 1).unwrap_err().to_string();
    assert!(err.contains("aspect ratio above 1:3"), "{err}");
    s.shape = Shape::square(32);
    s.problems.corner_frac = 0.0;
    assert!(
        matches!(dataset::generate_set(&s, 1), Err(DataError::BadParameter(m)) if m.contains("corner fraction"))
    );
    s.problems.corner_frac = 0.25;
    s.problems.min_component_frac = 1.0; // no map can satisfy it
    let err = dataset::generate_set(&s, 1).unwrap_err();
    assert!(
        matches!(
            err,
            DataError::Degenerate {
                family: "forest",
                shape: Shape {
                    height: 32,
                    width: 32
                },
                ..
            }
        ),
        "{err}"
    );
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vitastar-datagen"))
}

/// Runs `vitastar-datagen --out DIR --sizes 32 --counts 32=3/1/2 EXTRA`; checks it succeeded.
fn generate_32(dir: &Path, extra: &[&str]) -> std::process::Output {
    let out = bin()
        .arg("--out")
        .arg(dir)
        .args(["--sizes", "32", "--counts", "32=3/1/2"])
        .args(extra)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{extra:?}: {stderr}");
    out
}

#[test]
fn cli_writes_the_files_and_manifest() {
    let dir = tmpdir("cli");
    let out = generate_32(&dir, &["--families", "forest,indoor", "--preview"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    let expected = [
        "forest_032_test.npz",
        "forest_032_train.npz",
        "forest_032_val.npz",
        "indoor_032_test.npz",
        "indoor_032_train.npz",
        "indoor_032_val.npz",
        "manifest.json",
        "preview",
    ];
    assert_eq!(files, expected);
    for f in &expected[..6] {
        assert!(stdout.contains(f), "stdout does not report {f}:\n{stdout}");
    }
    assert!(dir.join("preview/forest_032_train.png").is_file());
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let entries = manifest["files"].as_array().unwrap();
    assert_eq!(entries.len(), 6);
    let train = entries
        .iter()
        .find(|e| e["file"] == "forest_032_train.npz")
        .unwrap();
    assert_eq!(train["maps"], 3);
    assert_eq!(train["problems"], 3 * 4);
    let test = entries
        .iter()
        .find(|e| e["file"] == "indoor_032_test.npz")
        .unwrap();
    assert_eq!(test["problems"], 2 * 15);
    // Same command again: byte-identical files.
    let first = std::fs::read(dir.join("indoor_032_train.npz")).unwrap();
    let args = [
        "--families",
        "indoor",
        "--splits",
        "train",
        "--threads",
        "1",
    ];
    generate_32(&dir, &args);
    assert_eq!(
        std::fs::read(dir.join("indoor_032_train.npz")).unwrap(),
        first
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A rectangular shape on the command line: the classic families are skipped for it, the
/// sites are written as `<family>_<H>x<W>_<split>.npz` with their shape in the manifest.
#[test]
fn cli_writes_rectangular_sites() {
    let dir = tmpdir("cli-rect");
    let out = bin()
        .arg("--out")
        .arg(&dir)
        .args(["--families", "forest,arena", "--sizes", "32,32x64"])
        .args(["--counts", "32=2/1/1,32x64=2/1/1", "--splits", "val"])
        .args(["--manifest", "manifest-sites.json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("forest: draws square maps only, skipped for 32x64"),
        "{stdout}"
    );
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "arena_032_val.npz",
            "arena_032x064_val.npz",
            "forest_032_val.npz",
            "manifest-sites.json"
        ]
    );
    let back = npz::read_file(&dir.join("arena_032x064_val.npz")).unwrap();
    let maps = &back.iter().find(|(k, _)| k == "maps").unwrap().1;
    assert_eq!(maps.shape, [15, 32, 64]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest-sites.json")).unwrap())
            .unwrap();
    let e = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["file"] == "arena_032x064_val.npz")
        .unwrap()
        .clone();
    assert_eq!(
        (
            e["shape"].as_str(),
            e["height"].as_u64(),
            e["width"].as_u64()
        ),
        (Some("032x064"), Some(32), Some(64))
    );
    let res = e["mean_resolution"].as_f64().unwrap();
    assert!((0.025..=0.1).contains(&res), "{res}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn cli_rejects_bad_input_with_clear_errors() {
    let dir = tmpdir("clibad");
    let d = dir.to_str().unwrap();
    let cases: [(&[&str], i32, &str); 8] = [
        (
            &["--manifest", "../m.json"],
            1,
            "--manifest must be a file name ending in .json",
        ),
        (&["--sizes", "32x100"], 1, "aspect ratio above 1:3"),
        (&["--sizes", "32by64"], 1, "is not SIDE or HEIGHTxWIDTH"),
        (&["--families", "jungle"], 1, "unknown family `jungle`"),
        (&["--sizes", "48"], 1, "--counts has no entry for size 48"),
        (&["--counts", "32=1/2"], 1, "is not SIZE=TRAIN/VAL/TEST"),
        (&["--splits", "dev"], 1, "unknown split"),
        (&["--threads", "many"], 2, "invalid value"),
    ];
    for (args, code, msg) in cases {
        let out = bin().arg("--out").arg(d).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(msg), "{args:?}: {stderr}");
    }
    let help = bin().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    let documented = [
        "--out",
        "--seed",
        "[default: 1993]",
        "--families",
        "--sizes",
        "[default: 32,64,128,256]",
        "--counts",
        "--train-problems-per-map",
        "--eval-starts-per-band",
        "--corner-frac",
        "--min-component-frac",
        "--threads",
        "--compression",
        "--preview",
        "--manifest",
        "Exit codes",
    ];
    let missing: Vec<&str> = documented
        .into_iter()
        .filter(|flag| !text.contains(flag))
        .collect();
    assert!(missing.is_empty(), "--help lacks {missing:?}");
    let _ = std::fs::remove_dir_all(dir);
}

/// Loads a generated file with numpy and checks the documented invariants. Needs `python3`
/// with numpy (installed by the training install script); set VITASTAR_SKIP_NUMPY=1 to skip
/// explicitly on a machine without it.
#[test]
fn numpy_reads_the_files() {
    let python = std::env::var("VITASTAR_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_numpy = Command::new(&python)
        .args(["-c", "import numpy"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !has_numpy {
        if std::env::var("VITASTAR_SKIP_NUMPY").as_deref() == Ok("1") {
            eprintln!(
                "SKIPPED numpy_reads_the_files: VITASTAR_SKIP_NUMPY=1 and {python} has no numpy"
            );
            return;
        }
        panic!(
            "{python} cannot import numpy: install it (pip install numpy) or set VITASTAR_SKIP_NUMPY=1"
        );
    }
    let dir = tmpdir("numpy");
    let mut paths = Vec::new();
    for (family, shape, split, compression) in [
        (
            Family::Mazes,
            Shape::square(32),
            Split::Train,
            Compression::Deflate,
        ),
        (
            Family::Indoor,
            Shape::square(32),
            Split::Test,
            Compression::Stored,
        ),
        (
            Family::Scanned,
            Shape::new(32, 64),
            Split::Test,
            Compression::Deflate,
        ),
    ] {
        let s = shaped(family, shape, split, 4);
        let records = dataset::generate_set(&s, 2).unwrap();
        let path = dir.join(s.file_name());
        npz::write_file(&path, &dataset::arrays(&s, &records), compression).unwrap();
        paths.push(path);
    }
    let script = include_str!("check_npz.py");
    let out = Command::new(&python)
        .arg("-c")
        .arg(script)
        .args(paths.iter().map(|p: &PathBuf| p.as_os_str()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "numpy check failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("mazes_032_train.npz ok 12")
            && stdout.contains("indoor_032_test.npz ok 24")
            && stdout.contains("scanned_032x064_test.npz ok 24"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}
