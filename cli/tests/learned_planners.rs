//! `vitastar plan` with the learned planners, on the guidance crate's tiny fixture models
//! (guidance/tests/fixtures): JSON fields, side-by-side pictures, kind checks, fallback.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{failed_with, json_lines, root, succeeded, tmp, vitastar};

fn fixture(name: &str) -> PathBuf {
    root().join("guidance/tests/fixtures").join(name)
}

/// `vitastar plan --planner PLANNER --model MODEL EXTRA...`.
fn plan(planner: &str, model: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "plan",
        "--planner",
        planner,
        "--model",
        model.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    vitastar(&args)
}

/// `vitastar plan --planner vit --model MODEL` fails with exit code 1 and says `why`.
fn vit_refuses(model: &Path, why: &str) {
    let err = failed_with(&plan("vit", model, &[]), 1);
    assert!(err.contains(why), "{err}");
}

/// [`vit_refuses`] `model` saying `why`, and yet `--planner PLANNERS --fallback-astar --json`
/// succeeds with a first plan whose `fallback` says `says`. Returns that run's JSON lines.
fn refused_unless_fallback(
    model: &Path,
    why: &str,
    planners: &str,
    says: &str,
) -> Vec<serde_json::Value> {
    vit_refuses(model, why);
    let out = succeeded(plan(planners, model, &["--fallback-astar", "--json"]));
    let lines = json_lines(&out);
    assert!(lines[0]["fallback"].as_str().unwrap().contains(says));
    lines
}

#[test]
fn cnn_planner_reports_inference_and_total_time_and_draws_side_by_side() {
    let model = fixture("tiny_cnn.onnx");
    let png = tmp("fig4.png");
    let extra = [
        "--json",
        "--png",
        png.to_str().unwrap(),
        "--inference-threads",
        "2",
    ];
    let out = succeeded(plan("astar,cnn", &model, &extra));
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 2);
    let (astar, cnn) = (&lines[0], &lines[1]);
    assert_eq!(astar["planner"], "astar");
    assert_eq!(cnn["planner"], "cnn");
    assert_eq!(astar["inference_ms"].as_f64().unwrap(), 0.0);
    let inf = cnn["inference_ms"].as_f64().unwrap();
    let total = cnn["total_ms"].as_f64().unwrap();
    let search = cnn["time_ms"].as_f64().unwrap();
    assert!(
        inf > 0.0 && total >= inf + search * 0.99,
        "inference {inf} search {search} total {total}"
    );
    assert!(cnn.get("fallback").is_none());
    // The guided path is valid and no shorter than the optimal one.
    assert!(cnn["cost"].as_f64().unwrap() >= astar["cost"].as_f64().unwrap() - 1e-9);
    assert_eq!(cnn["path_cells"][0], astar["path_cells"][0]);
    // Two 280-wide panels side by side.
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert!(
        info.width >= 2 * 280 && info.width < 3 * 280,
        "width {}",
        info.width
    );
    assert_eq!(info.height, 280);
}

#[test]
fn a_model_of_the_wrong_kind_is_refused() {
    let model = fixture("tiny_cnn.onnx");
    vit_refuses(
        &model,
        "is a \"cnn\" model, the vit planner needs a \"vit\" one",
    );
}

#[test]
fn a_missing_model_fails_unless_fallback_is_asked_for() {
    let missing = tmp("nope.onnx");
    let lines = refused_unless_fallback(&missing, "nope.onnx", "vit,astar", "nope.onnx");
    // The fallback is plain A*: the same path and expansions as the astar planner.
    assert_eq!(lines[0]["path_cells"], lines[1]["path_cells"]);
    assert_eq!(lines[0]["expansions"], lines[1]["expansions"]);
}

#[test]
fn a_map_over_the_model_bound_falls_back_only_when_asked() {
    // tiny_vit accepts at most 128x128; the embedded office01 map is 280x280.
    let model = fixture("tiny_vit.onnx");
    let why = "exceeds the model's bound of 128x128";
    refused_unless_fallback(&model, why, "vit", "bound");
}

/// `vitastar plan --planner cnn --model tiny_cnn.onnx --json EXTRA`: the plan's JSON object.
fn cnn_plan(extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--json"];
    args.extend_from_slice(extra);
    json_lines(&succeeded(plan("cnn", &fixture("tiny_cnn.onnx"), &args))).remove(0)
}

#[test]
fn alpha_and_the_path_shortening_are_parameters() {
    let model = fixture("tiny_cnn.onnx");
    let short = cnn_plan(&[]);
    let raw = cnn_plan(&["--shorten-window", "0"]);
    // The same search; without the shortening the path is the search's own.
    assert_eq!(short["expansions"], raw["expansions"]);
    assert_eq!(short["search_cost"], raw["search_cost"]);
    assert_eq!(raw["cost"], raw["search_cost"]);
    assert!(short["cost"].as_f64().unwrap() <= short["search_cost"].as_f64().unwrap() + 1e-9);
    assert!(short["shorten_ms"].as_f64().unwrap() >= 0.0);
    // The embedded map (280 x 280 cells) is large: `auto` takes 0.5 there.
    assert_eq!(short["alpha"], 0.5);
    assert_eq!(
        cnn_plan(&["--alpha", "0.5"])["expansions"],
        short["expansions"]
    );
    // A greedier key is another search.
    let greedy = cnn_plan(&["--alpha", "0.1"]);
    assert_eq!(greedy["alpha"], 0.1);
    assert_ne!(greedy["expansions"], short["expansions"]);
    for bad in ["--alpha=1.5", "--alpha=-0.1", "--alpha=x"] {
        let err = failed_with(&plan("cnn", &model, &[bad]), 2);
        assert!(err.contains("alpha must be"), "{bad}: {err}");
    }
    // Classic planners run no guided search and report no alpha.
    let out = vitastar(&["plan", "--planner", "astar", "--json"]);
    assert!(json_lines(&out)[0].get("alpha").is_none());
}

/// Writes a `side` x `side` map_server map with a wall across its middle, open at the right.
fn small_map(side: usize) -> PathBuf {
    let mut data = Vec::with_capacity(side * side);
    for r in 0..side {
        for c in 0..side {
            let wall = r == side / 2 && c < side - 6;
            data.push(if wall { 100 } else { 0 });
        }
    }
    let info = vitastar_core::MapInfo::new(side as u32, side as u32, 0.05, Default::default());
    let map = vitastar_core::OccupancyMap::new(info.unwrap(), data).unwrap();
    let dir = tmp(&format!("small-{side}"));
    std::fs::create_dir_all(&dir).unwrap();
    vitastar_core::mapio::save_map(&map, dir.join("map.yaml")).unwrap();
    dir.join("map.yaml")
}

#[test]
fn auto_alpha_follows_the_map_size() {
    let plan_small = |map: &PathBuf, side: usize, extra: &[&str]| {
        let (s, g) = (format!("2,{}", side - 3), "3,2".to_string());
        let mut args = vec!["--map", map.to_str().unwrap(), "--cells"];
        args.extend(["--start", &s, "--goal", &g]);
        args.extend_from_slice(extra);
        cnn_plan(&args)
    };
    let between = 0.2 + 0.3 * (120f64 / 112.0).log2() / (128f64 / 112.0).log2();
    for (side, want) in [(40, 0.2), (120, between), (140, 0.5)] {
        let map = small_map(side);
        let auto = plan_small(&map, side, &[]);
        let a = auto["alpha"].as_f64().unwrap();
        assert!((a - want).abs() < 1e-12, "{side}: alpha {a}, want {want}");
        // The same search as that alpha given by hand.
        let fixed = plan_small(&map, side, &["--alpha", &a.to_string()]);
        assert_eq!(fixed["expansions"], auto["expansions"], "{side}");
        assert_eq!(fixed["path_cells"], auto["path_cells"], "{side}");
        if side == 40 {
            // ... and not the large maps' one.
            let large = plan_small(&map, side, &["--alpha", "0.5"]);
            assert_ne!(large["expansions"], auto["expansions"]);
        }
    }
}

/// The learned planners and wastar plan on costmaps (Spot's profile): the guided costmap search,
/// a path that costs no less than costmap A*'s optimum and whose shortened cost is never above
/// the search's, in the costmap's units (`cost_model` costmap).
#[test]
fn learned_planners_plan_on_costmaps() {
    let out = succeeded(plan(
        "astar,cnn,wastar",
        &fixture("tiny_cnn.onnx"),
        &[
            "--robot-profile",
            "spot",
            "--cells",
            "--start",
            "107,90",
            "--goal",
            "200,82",
            "--json",
        ],
    ));
    let v = json_lines(&out);
    let optimum = v[0]["cost"].as_f64().unwrap();
    for p in &v[1..] {
        assert_eq!(p["cost_model"], "costmap", "{p}");
        let (cost, search) = (
            p["cost"].as_f64().unwrap(),
            p["search_cost"].as_f64().unwrap(),
        );
        assert!(
            cost >= optimum - 1e-9,
            "{}: {cost} < optimum {optimum}",
            p["planner"]
        );
        assert!(
            cost <= search,
            "{}: shortened {cost} > search {search}",
            p["planner"]
        );
        assert!(p["expansions"].as_u64().unwrap() > 0);
    }
    // Under the Chebyshev model the guided search is refused.
    let err = failed_with(
        &plan(
            "wastar",
            &fixture("tiny_cnn.onnx"),
            &["--cost-model", "chebyshev"],
        ),
        2,
    );
    assert!(
        err.contains("cannot plan with --cost-model chebyshev"),
        "{err}"
    );
}
