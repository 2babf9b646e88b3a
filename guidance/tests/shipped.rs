//! The shipped models (`models/vit.onnx`, `models/cnn.onnx`): they load against their manifests,
//! run on an MRPB map, feed the guided search, and equal onnxruntime's output on the same input.
//!
//! The onnxruntime side runs `bench/ort_parity.py` with the python that `scripts/install-train.sh`
//! sets up (`$VITASTAR_TRAIN_VENV/bin/python`, default `~/.cache/vitastar/train-venv/bin/python`,
//! or `$VITASTAR_PYTHON`). Without it the test fails and says how to install it.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{guided_search, on_cost_grid, read_f32};
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::query_pairs::random_pairs;
use vitastar_core::{GridOptions, PlanningMap};
use vitastar_guidance::{GuidanceModel, GuidanceOptions};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `$VITASTAR_PYTHON`, else `bin/python` of `$VITASTAR_TRAIN_VENV`, else of the default venv.
fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("VITASTAR_PYTHON") {
        return PathBuf::from(p);
    }
    match std::env::var_os("VITASTAR_TRAIN_VENV") {
        Some(venv) => PathBuf::from(venv).join("bin/python"),
        None => Path::new(&std::env::var_os("HOME").unwrap_or_default())
            .join(".cache/vitastar/train-venv/bin/python"),
    }
}

fn office01() -> PlanningMap {
    let occ = load_map_yaml(root().join("maps/mrpb/office01/map.yaml")).unwrap();
    PlanningMap::from_occupancy(&occ, &GridOptions::default()).unwrap()
}

#[test]
fn shipped_models_run_and_guide_the_search() {
    let map = office01();
    let pair = random_pairs(&map.grid, 1, 3, 0.25).unwrap()[0];
    for (name, kind) in [("vit", "vit"), ("cnn", "cnn")] {
        let model = GuidanceModel::load(
            &root().join(format!("models/{name}.onnx")),
            &GuidanceOptions::default(),
        )
        .unwrap();
        assert_eq!(model.kind(), kind);
        let cost = model.infer(&map.grid, pair.start, pair.goal).unwrap();
        assert_eq!(cost.len(), 280 * 280);
        assert!(cost.iter().all(|&v| on_cost_grid(v)));
        let out = guided_search(&map.grid, pair.start, pair.goal, &cost);
        assert!(out.found, "{name}: guided search found no path");
    }
}

#[test]
fn shipped_models_equal_onnxruntime() {
    let py = python();
    assert!(
        py.exists(),
        "{} not found: run scripts/install-train.sh (it installs numpy and onnxruntime), or set VITASTAR_PYTHON",
        py.display()
    );
    let map = office01();
    let pair = random_pairs(&map.grid, 1, 5, 0.25).unwrap()[0];
    let dir = std::env::temp_dir().join(format!("vitastar-guidance-ort-{}", std::process::id()));
    for name in ["vit", "cnn"] {
        let path = root().join(format!("models/{name}.onnx"));
        let model = GuidanceModel::load(&path, &GuidanceOptions::default()).unwrap();
        let (input, (pw, ph)) = model
            .input_tensor(&map.grid, pair.start, pair.goal)
            .unwrap();
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let bytes: Vec<u8> = input.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(d.join("in.f32"), bytes).unwrap();
        let listing = serde_json::json!([{"name": "q", "shape": [1, model.manifest().in_channels(), ph, pw], "file": "in.f32"}]);
        std::fs::write(d.join("inputs.json"), listing.to_string()).unwrap();
        let out = Command::new(&py)
            .arg(root().join("bench/ort_parity.py"))
            .args([
                "--model",
                path.to_str().unwrap(),
                "--dir",
                d.to_str().unwrap(),
                "--repeats",
                "1",
                "--warmup",
                "0",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "onnxruntime side failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let theirs = read_f32(&d.join("ort_q.f32"));
        let ours = model.run_padded(input, pw, ph).unwrap();
        assert_eq!(ours.len(), theirs.len());
        let diff = ours
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(diff <= 1e-4, "{name}: max |tract - onnxruntime| = {diff}");
        let spread = theirs.iter().cloned().fold(f32::MIN, f32::max)
            - theirs.iter().cloned().fold(f32::MAX, f32::min);
        assert!(
            spread > 1e-3,
            "{name}: onnxruntime output is constant, the comparison would mean nothing"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped ViT runs on a 1024 × 1024 map (not a multiple of its size multiple on purpose:
/// padded to 1024, nothing to crop; and 1000 × 1000, padded to 1024 and cropped back), and its
/// guidance finds a path there.
#[test]
fn shipped_vit_runs_on_large_maps() {
    let model =
        GuidanceModel::load(&root().join("models/vit.onnx"), &GuidanceOptions::default()).unwrap();
    for side in [1024u32, 1000] {
        let n = side as usize;
        // Free space with a wall across the middle that leaves a gap at the right end.
        let mut free = vec![1u8; n * n];
        for c in 0..n - 40 {
            free[(n / 2) * n + c] = 0;
        }
        let grid = vitastar_core::Grid::from_free(side, side, free).unwrap();
        let (start, goal) = (
            vitastar_core::Cell::new(10, 10),
            vitastar_core::Cell::new(side - 10, side - 10),
        );
        let cost = model.infer(&grid, start, goal).unwrap();
        assert_eq!(cost.len(), n * n, "{side}: output not cropped to the map");
        assert!(
            cost.iter().all(|&v| on_cost_grid(v)),
            "{side}: guidance off the cost grid [1/65535, 1]"
        );
        let out = guided_search(&grid, start, goal, &cost);
        assert!(out.found, "{side}: no path through the gap");
    }
}
