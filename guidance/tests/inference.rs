//! Inference against PyTorch references, error cases, plan caching and threads.
//!
//! Fixtures: `tests/fixtures/` (small files written by `make_fixtures.py` with PyTorch; see
//! there). The reference outputs are what PyTorch computes for the same query after the same
//! padding and cropping.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::{guided_search, on_cost_grid};

use vitastar_core::{Cell, Grid, Mode, SearchParams, search::search};
use vitastar_guidance::{GuidanceError, GuidanceModel, GuidanceOptions, MAX_COST, MIN_COST};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn read_f32(name: &str) -> Vec<f32> {
    common::read_f32(&fixtures().join(name))
}

struct Case {
    grid: Grid,
    start: Cell,
    goal: Cell,
    case: serde_json::Value,
}

fn case() -> Case {
    let text = std::fs::read_to_string(fixtures().join("case.json")).unwrap();
    let case: serde_json::Value = serde_json::from_str(&text).unwrap();
    let w = case["width"].as_u64().unwrap() as u32;
    let h = case["height"].as_u64().unwrap() as u32;
    let free = std::fs::read(fixtures().join(case["grid"].as_str().unwrap())).unwrap();
    let grid = Grid::from_free(w, h, free).unwrap();
    let cell = |k: &str| {
        Cell::new(
            case[k][0].as_u64().unwrap() as u32,
            case[k][1].as_u64().unwrap() as u32,
        )
    };
    Case {
        grid,
        start: cell("start"),
        goal: cell("goal"),
        case,
    }
}

fn load(name: &str, threads: usize) -> Result<GuidanceModel, GuidanceError> {
    let opts = GuidanceOptions {
        threads,
        ..Default::default()
    };
    GuidanceModel::load(&fixtures().join(format!("{name}.onnx")), &opts)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

fn check_against_torch(name: &str, threads: usize) {
    let c = case();
    let model = load(name, threads).unwrap();
    let expected = read_f32(c.case["outputs"][name].as_str().unwrap());
    let got = model.infer(&c.grid, c.start, c.goal).unwrap();
    assert_eq!(got.len(), (c.grid.width * c.grid.height) as usize);
    // Every value is on the cost grid, so it travels exactly as a 16-bit step.
    assert!(
        got.iter()
            .all(|&v| vitastar_core::cost::snap(v).to_bits() == v.to_bits()),
        "{name}: guidance off the cost grid"
    );
    // The reference is raw sigmoid output; ours is snapped to the grid in [MIN_COST, MAX_COST].
    let expected: Vec<f32> = expected
        .iter()
        .map(|v| v.clamp(MIN_COST, MAX_COST))
        .collect();
    let d = max_abs_diff(&got, &expected);
    assert!(d <= 1e-4, "{name}: max |tract - torch| = {d}");
    // The reference is not constant: the comparison means something.
    let (lo, hi) = expected
        .iter()
        .fold((1.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(
        hi - lo > 0.05,
        "{name}: reference output is nearly constant ({lo}..{hi})"
    );
}

#[test]
fn steps_are_the_values_on_the_cost_grid() {
    // What guidance-inference sends (steps) decodes to exactly what the CLI plans with (values),
    // for both kinds of model; and the NaN model fails the same way through either call.
    let c = case();
    for name in ["tiny_vit", "tiny_cnn"] {
        let model = load(name, 1).unwrap();
        let values = model.infer(&c.grid, c.start, c.goal).unwrap();
        let (steps, stats) = model
            .infer_steps_with_stats(&c.grid, c.start, c.goal)
            .unwrap();
        assert_eq!(stats.padded, (64, 48));
        assert_eq!(steps.len(), values.len());
        for (i, (&k, &v)) in steps.iter().zip(&values).enumerate() {
            assert!(k >= 1, "{name}: step 0 at {i}");
            assert_eq!(
                vitastar_core::cost::from_u16(k).to_bits(),
                v.to_bits(),
                "{name}: cell {i}"
            );
        }
        assert!(
            steps.iter().any(|&k| k != steps[0]),
            "{name}: constant output"
        );
    }
    let nan = load("nan", 1).unwrap();
    match nan.infer_steps_with_stats(&c.grid, c.start, c.goal) {
        Err(GuidanceError::NonFinite {
            index: 0, value, ..
        }) => assert!(value.is_nan()),
        other => panic!("expected NonFinite at 0, got {:?}", other.err()),
    }
}

#[test]
fn vit_output_equals_torch() {
    check_against_torch("tiny_vit", 1);
}

#[test]
fn cnn_output_equals_torch() {
    check_against_torch("tiny_cnn", 1);
}

#[test]
fn two_threads_give_the_same_output() {
    check_against_torch("tiny_vit", 2);
    check_against_torch("tiny_cnn", 2);
}

#[test]
fn kind_and_manifest() {
    assert_eq!(load("tiny_vit", 1).unwrap().kind(), "vit");
    assert_eq!(load("tiny_cnn", 1).unwrap().kind(), "cnn");
}

#[test]
fn one_plan_per_size_is_cached_and_reused() {
    let c = case();
    let model = load("tiny_cnn", 1).unwrap();
    assert_eq!(model.cached_sizes(), 0);
    let (a, s1) = model.infer_with_stats(&c.grid, c.start, c.goal).unwrap();
    assert_eq!(model.cached_sizes(), 1);
    assert!(s1.prepare > std::time::Duration::ZERO);
    assert_eq!(s1.padded, (64, 48));
    let (b, s2) = model
        .infer_with_stats(&c.grid, c.start, Cell::new(30, 5))
        .unwrap();
    assert_eq!(model.cached_sizes(), 1);
    assert_eq!(s2.prepare, std::time::Duration::ZERO);
    assert!(a != b, "another goal changes the input, so the output");
    // A map whose padded size is the same reuses the plan; another size adds one.
    let g2 = Grid::from_fn(62, 46, |_| true).unwrap();
    model.infer(&g2, Cell::new(0, 0), Cell::new(5, 5)).unwrap();
    assert_eq!(model.cached_sizes(), 1);
    let g3 = Grid::from_fn(20, 20, |_| true).unwrap();
    model.infer(&g3, Cell::new(0, 0), Cell::new(5, 5)).unwrap();
    assert_eq!(model.cached_sizes(), 2);
}

#[test]
fn cache_is_bounded() {
    let opts = GuidanceOptions {
        max_cached_sizes: 2,
        ..Default::default()
    };
    let model = GuidanceModel::load(&fixtures().join("tiny_cnn.onnx"), &opts).unwrap();
    for s in [8u32, 12, 16, 20] {
        let g = Grid::from_fn(s, s, |_| true).unwrap();
        let out = model
            .infer(&g, Cell::new(0, 0), Cell::new(s - 1, s - 1))
            .unwrap();
        assert_eq!(out.len(), (s * s) as usize);
    }
    assert_eq!(model.cached_sizes(), 2);
}

#[test]
fn shared_between_threads() {
    let c = Arc::new(case());
    let model = Arc::new(load("tiny_vit", 1).unwrap());
    let expected = model.infer(&c.grid, c.start, c.goal).unwrap();
    let handles: Vec<_> = (0..3)
        .map(|_| {
            let (m, c) = (model.clone(), c.clone());
            std::thread::spawn(move || m.infer(&c.grid, c.start, c.goal).unwrap())
        })
        .collect();
    for h in handles {
        assert!(h.join().unwrap() == expected, "a thread got another output");
    }
}

#[test]
fn from_bytes_equals_load() {
    let c = case();
    let bytes = std::fs::read(fixtures().join("tiny_vit.onnx")).unwrap();
    let json = std::fs::read_to_string(fixtures().join("tiny_vit.json")).unwrap();
    let a = GuidanceModel::from_bytes(&bytes, &json, &GuidanceOptions::default()).unwrap();
    let b = load("tiny_vit", 1).unwrap();
    assert!(
        a.infer(&c.grid, c.start, c.goal).unwrap() == b.infer(&c.grid, c.start, c.goal).unwrap()
    );
}

#[test]
fn guided_search_runs_on_the_output() {
    let c = case();
    let model = load("tiny_vit", 1).unwrap();
    let cost = model.infer(&c.grid, c.start, c.goal).unwrap();
    assert!(cost.iter().all(|&v| on_cost_grid(v)));
    let guided = guided_search(&c.grid, c.start, c.goal, &cost);
    let exact = search(
        &c.grid,
        c.start,
        c.goal,
        Mode::AStar,
        &SearchParams::default(),
    )
    .unwrap();
    assert!(guided.found && exact.found);
    assert!(guided.cost >= exact.cost - 1e-9);
}

#[test]
fn missing_model_is_an_io_error() {
    match load("no_such_model", 1) {
        Err(GuidanceError::Io { path, .. }) => assert!(path.ends_with("no_such_model.onnx")),
        other => panic!("expected Io error, got {:?}", other.err()),
    }
}

#[test]
fn missing_manifest_is_an_io_error() {
    let dir = tempdir();
    std::fs::copy(fixtures().join("tiny_vit.onnx"), dir.join("m.onnx")).unwrap();
    match GuidanceModel::load(&dir.join("m.onnx"), &GuidanceOptions::default()) {
        Err(GuidanceError::Io { path, .. }) => assert!(path.ends_with("m.json")),
        other => panic!("expected Io error for the manifest, got {:?}", other.err()),
    }
}

#[test]
fn corrupt_model_is_refused() {
    let json = std::fs::read_to_string(fixtures().join("tiny_vit.json")).unwrap();
    let mut bytes = std::fs::read(fixtures().join("tiny_vit.onnx")).unwrap();
    bytes.truncate(bytes.len() / 3);
    match GuidanceModel::from_bytes(&bytes, &json, &GuidanceOptions::default()) {
        Err(GuidanceError::Corrupt { reason, .. }) => assert!(!reason.is_empty()),
        other => panic!("expected Corrupt, got {:?}", other.err()),
    }
    match GuidanceModel::from_bytes(
        b"definitely not protobuf \xff\xff\xff",
        &json,
        &GuidanceOptions::default(),
    ) {
        Err(GuidanceError::Corrupt { .. }) => {}
        other => panic!("expected Corrupt, got {:?}", other.err()),
    }
}

#[test]
fn bad_manifest_is_refused() {
    let bytes = std::fs::read(fixtures().join("tiny_vit.onnx")).unwrap();
    for (json, needle) in [
        ("{", "EOF"),
        (
            r#"{"kind":"vit","features":"vitastar-v1","size_multiple":0}"#,
            "size_multiple",
        ),
        (
            r#"{"kind":"vit","features":"vitastar-v1","size_multiple":8,"max_height":4}"#,
            "max_height",
        ),
        (
            r#"{"kind":"vit","features":"vitastar-v1","size_multiple":8,"channels":3}"#,
            "7 channels",
        ),
        (
            r#"{"kind":"vit","features":"rgb","size_multiple":8}"#,
            "rgb",
        ),
        (r#"{"kind":"vit","size_multiple":8}"#, "features"),
    ] {
        match GuidanceModel::from_bytes(&bytes, json, &GuidanceOptions::default()) {
            Err(GuidanceError::Manifest { reason, .. }) => {
                assert!(reason.contains(needle), "{reason}")
            }
            other => panic!("expected Manifest error, got {:?}", other.err()),
        }
    }
}

fn manifest_with(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let text = std::fs::read_to_string(fixtures().join(format!("{name}.json"))).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    v.to_string()
}

#[test]
fn mismatched_model_is_refused() {
    let opts = GuidanceOptions::default();
    // A model with 3 input channels under a manifest whose features have 2.
    let wide = std::fs::read(fixtures().join("wide.onnx")).unwrap();
    let json = std::fs::read_to_string(fixtures().join("wide.json")).unwrap();
    match GuidanceModel::from_bytes(&wide, &json, &opts) {
        Err(GuidanceError::Mismatch { reason, .. }) => {
            assert!(
                reason.contains("3 channels, the manifest says 2"),
                "{reason}"
            )
        }
        other => panic!("expected Mismatch, got {:?}", other.err()),
    }
    // Wrong input name.
    let vit = std::fs::read(fixtures().join("tiny_vit.onnx")).unwrap();
    let json = manifest_with("tiny_vit", |v| v["input_name"] = "image".into());
    match GuidanceModel::from_bytes(&vit, &json, &opts) {
        Err(GuidanceError::Mismatch { reason, .. }) => {
            assert!(reason.contains("\"image\""), "{reason}")
        }
        other => panic!("expected Mismatch, got {:?}", other.err()),
    }
    // A patch-8 ViT cannot take multiples of 4: its reshapes do not type-check.
    let json = manifest_with("tiny_vit", |v| {
        v["size_multiple"] = 4.into();
        v["max_height"] = 128.into();
        v["max_width"] = 128.into();
    });
    match GuidanceModel::from_bytes(&vit, &json, &opts) {
        Err(GuidanceError::Mismatch { .. }) => {}
        other => panic!("expected Mismatch, got {:?}", other.err()),
    }
}

#[test]
fn map_over_the_positional_bound_is_refused() {
    let model = load("tiny_vit", 1).unwrap();
    let g = Grid::from_fn(20, 130, |_| true).unwrap();
    match model.infer(&g, Cell::new(0, 0), Cell::new(3, 3)) {
        Err(GuidanceError::MapTooLarge {
            padded_height,
            max_height,
            ..
        }) => {
            assert_eq!(padded_height, 136);
            assert_eq!(max_height, 128);
        }
        other => panic!("expected MapTooLarge, got {:?}", other.err()),
    }
    // The bound itself is fine.
    let g = Grid::from_fn(128, 121, |_| true).unwrap();
    assert_eq!(
        model
            .infer(&g, Cell::new(0, 0), Cell::new(3, 3))
            .unwrap()
            .len(),
        128 * 121
    );
}

#[test]
fn nan_output_is_an_error() {
    let c = case();
    let model = load("nan", 1).unwrap();
    match model.infer(&c.grid, c.start, c.goal) {
        Err(GuidanceError::NonFinite { index, value, .. }) => {
            assert_eq!(index, 0);
            assert!(value.is_nan());
        }
        other => panic!("expected NonFinite, got {:?}", other.err()),
    }
}

#[test]
fn endpoints_outside_the_map_are_refused() {
    let c = case();
    let model = load("tiny_cnn", 1).unwrap();
    match model.infer(&c.grid, Cell::new(61, 0), c.goal) {
        Err(GuidanceError::OutsideMap { which, .. }) => assert_eq!(which, "start"),
        other => panic!("expected OutsideMap, got {:?}", other.err()),
    }
}

#[test]
fn bad_options_are_refused() {
    let opts = GuidanceOptions {
        threads: 0,
        ..Default::default()
    };
    assert!(matches!(
        GuidanceModel::load(&fixtures().join("tiny_cnn.onnx"), &opts),
        Err(GuidanceError::BadOption(_))
    ));
}

#[cfg(not(feature = "cuda"))]
#[test]
fn cuda_without_the_feature_is_a_clear_error() {
    let opts = GuidanceOptions {
        device: vitastar_guidance::Device::Cuda,
        ..Default::default()
    };
    match GuidanceModel::load(&fixtures().join("tiny_cnn.onnx"), &opts) {
        Err(GuidanceError::Device { reason, .. }) => assert!(reason.contains("cuda"), "{reason}"),
        other => panic!("expected Device error, got {:?}", other.err()),
    }
}

fn tempdir() -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let d = std::env::temp_dir().join(format!(
        "vitastar-guidance-test-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn input_tensor_equals_the_python_preprocessing() {
    // The fixtures' inputs were built by training/vitastar_train/features.py (the training code).
    let c = case();
    for name in ["tiny_vit", "tiny_cnn"] {
        let model = load(name, 1).unwrap();
        let (input, (pw, ph)) = model.input_tensor(&c.grid, c.start, c.goal).unwrap();
        let item = &c.case["inputs"][name];
        let shape: Vec<usize> = item["shape"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(
            shape,
            [1, model.manifest().in_channels(), ph as usize, pw as usize]
        );
        let expected = read_f32(item["file"].as_str().unwrap());
        assert_eq!(input.len(), expected.len());
        let d = max_abs_diff(&input, &expected);
        assert!(
            d <= 1e-6,
            "{name}: max |rust - python| input difference {d}"
        );
        assert!(input.iter().filter(|&&v| v != 0.0).count() > 1000);
    }
}

/// With a downsampling factor, the guidance is the model's output on the coarsened map (start
/// and goal in their coarse cells), every map cell taking its coarse cell's value.
#[test]
fn downsampled_guidance_is_the_coarse_map_guidance_spread_over_each_block() {
    use vitastar_guidance::Downsample;
    let c = case();
    let full = load("tiny_vit", 1).unwrap();
    for k in [2u32, 3] {
        let opts = GuidanceOptions {
            downsample: Downsample::Factor(k),
            ..Default::default()
        };
        let model = GuidanceModel::load(&fixtures().join("tiny_vit.onnx"), &opts).unwrap();
        let (cost, stats) = model.infer_with_stats(&c.grid, c.start, c.goal).unwrap();
        assert_eq!(stats.downsample, k);
        let coarse = c.grid.coarsen(k);
        let down = |p: Cell| Cell::new(p.col / k, p.row / k);
        let want = full.infer(&coarse, down(c.start), down(c.goal)).unwrap();
        assert_eq!(cost.len(), c.grid.len());
        for (i, &v) in cost.iter().enumerate() {
            let p = c.grid.cell(i);
            assert_eq!(v, want[coarse.index(down(p))], "cell {p:?}, factor {k}");
        }
        // The plan is prepared for the coarse size.
        assert_eq!(
            stats.padded,
            full.padded_size(coarse.width, coarse.height).unwrap()
        );
        // A guided search on it still finds a path of the full grid.
        let guided = guided_search(&c.grid, c.start, c.goal, &cost);
        assert!(guided.found);
    }
}
