//! The `vitastar` command as a user runs it: real processes, real map files, parsed outputs.

mod common;

use std::process::Output;

use serde_json::Value;

use common::{failed_with, json_lines, root, succeeded, tmp, vitastar as run};

fn map(id: &str) -> String {
    root()
        .join("maps/mrpb")
        .join(id)
        .join("map.yaml")
        .display()
        .to_string()
}

/// `vitastar plan --map <bundled map ID> QUERY... --json EXTRA...`.
fn plan_json(id: &str, query: &[&str], extra: &[&str]) -> Output {
    let map = map(id);
    let mut args = vec!["plan", "--map", &map];
    args.extend_from_slice(query);
    args.push("--json");
    args.extend_from_slice(extra);
    run(&args)
}

/// The `error` of the first JSON line.
fn json_error(out: &Output) -> String {
    json_lines(out)[0]["error"].as_str().unwrap().to_string()
}

/// A query in image pixels on office01.
const OFFICE01_CELLS: [&str; 4] = ["--cells", "--start", "27,264", "--goal"];

#[test]
fn plan_on_the_embedded_map_prints_a_consistent_json_plan() {
    let out = succeeded(run(&["plan", "--json"]));
    let v = &json_lines(&out)[0];
    let cells = v["path_cells"].as_array().unwrap();
    let path = v["path"].as_array().unwrap();
    assert_eq!(cells.len(), path.len());
    assert_eq!(cells[0], v["start_cell"]);
    assert_eq!(cells[cells.len() - 1], v["goal_cell"]);
    // The cost is the octile length of the cell path; the metric length follows at 0.05 m/cell.
    let mut cost = 0.0;
    for w in cells.windows(2) {
        let dc = (w[1][0].as_i64().unwrap() - w[0][0].as_i64().unwrap()).abs();
        let dr = (w[1][1].as_i64().unwrap() - w[0][1].as_i64().unwrap()).abs();
        assert!(dc <= 1 && dr <= 1 && dc + dr > 0);
        cost += if dc + dr == 2 {
            std::f64::consts::SQRT_2
        } else {
            1.0
        };
    }
    assert!((v["cost"].as_f64().unwrap() - cost).abs() < 1e-9);
    assert!((v["length_m"].as_f64().unwrap() - 0.05 * cost).abs() < 0.05);
    assert!(v["expansions"].as_u64().unwrap() >= cells.len() as u64);
    assert!(v["time_ms"].as_f64().unwrap() >= 0.0);
}

#[test]
fn plan_in_world_coordinates_keeps_the_goal_pose_and_faces_along_the_path() {
    // maze: origin (-15, -15), 0.05 m; free cells near both points.
    let query = ["--start", "-13.5,-13.5", "--goal", "13,12.5,1.25"];
    let out = succeeded(plan_json("maze", &query, &[]));
    let v = &json_lines(&out)[0];
    let path = v["path"].as_array().unwrap();
    let last = &path[path.len() - 1];
    assert_eq!(last[0].as_f64().unwrap(), 13.0);
    assert_eq!(last[1].as_f64().unwrap(), 12.5);
    assert_eq!(last[2].as_f64().unwrap(), 1.25);
    for w in path.windows(2) {
        let (x0, y0, yaw) = (
            w[0][0].as_f64().unwrap(),
            w[0][1].as_f64().unwrap(),
            w[0][2].as_f64().unwrap(),
        );
        let (x1, y1) = (w[1][0].as_f64().unwrap(), w[1][1].as_f64().unwrap());
        assert!(
            ((y1 - y0).atan2(x1 - x0) - yaw).abs() < 1e-9,
            "pose faces the next one"
        );
    }
}

#[test]
fn cells_flag_takes_image_pixels() {
    let query = [&OFFICE01_CELLS[..], &["136,166"]].concat();
    let out = succeeded(plan_json("office01", &query, &[]));
    let v = &json_lines(&out)[0];
    assert_eq!(v["start_cell"], serde_json::json!([27, 264]));
    assert_eq!(v["goal_cell"], serde_json::json!([136, 166]));
    let dijkstra = plan_json("office01", &query, &["--planner", "dijkstra"]);
    let d = &json_lines(&dijkstra)[0];
    assert!((v["cost"].as_f64().unwrap() - d["cost"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn jps_plans_as_short_as_astar_over_jump_points() {
    let query = [&OFFICE01_CELLS[..], &["136,166"]].concat();
    let out = succeeded(plan_json("office01", &query, &["--planner", "astar,jps"]));
    let lines = json_lines(&out);
    let (a, j) = (&lines[0], &lines[1]);
    assert_eq!(
        (a["planner"].as_str(), j["planner"].as_str()),
        (Some("astar"), Some("jps"))
    );
    assert!((a["cost"].as_f64().unwrap() - j["cost"].as_f64().unwrap()).abs() < 1e-9);
    assert_eq!(j["path_cells"][0], serde_json::json!([27, 264]));
    assert_eq!(j["goal_cell"], serde_json::json!([136, 166]));
    let (ae, je) = (
        a["expansions"].as_u64().unwrap(),
        j["expansions"].as_u64().unwrap(),
    );
    assert!(je * 10 < ae, "JPS expanded {je} jump points, A* {ae} cells");
    assert!(j["scanned"].as_u64().unwrap() > je);
    assert_eq!(a["scanned"], 0);
}

#[test]
fn wastar_is_the_guided_search_with_a_constant_guidance() {
    let query = [&OFFICE01_CELLS[..], &["136,166"]].concat();
    let out = succeeded(plan_json(
        "office01",
        &query,
        &["--planner", "astar,wastar"],
    ));
    let lines = json_lines(&out);
    let (a, w) = (&lines[0], &lines[1]);
    assert_eq!(w["planner"], "wastar");
    // A weighted A*: never shorter than the optimum, and fewer expansions on this query.
    assert!(w["cost"].as_f64().unwrap() >= a["cost"].as_f64().unwrap() - 1e-9);
    assert!(w["expansions"].as_u64() < a["expansions"].as_u64());
    // office01 is 280 cells a side: the guided key's α by size is the training searches' 0.5.
    assert_eq!(w["alpha"], 0.5);
    // Another constant is another search.
    let low = succeeded(plan_json(
        "office01",
        &query,
        &["--planner", "wastar", "--wastar-guidance", "0.05"],
    ));
    assert_ne!(json_lines(&low)[0]["expansions"], w["expansions"]);
    for bad in ["0", "1.5", "nan"] {
        let out = plan_json(
            "office01",
            &query,
            &["--planner", "wastar", "--wastar-guidance", bad],
        );
        let err = failed_with(&out, 2);
        assert!(err.contains("(0, 1]"), "{bad}: {err}");
    }
}

#[test]
fn blocked_and_off_map_queries_exit_with_code_3() {
    // Image pixel (33, 27) of office01 is a wall pixel (value 0).
    let out = run(&["plan", "--cells", "--start", "27,264", "--goal", "33,27"]);
    let err = failed_with(&out, 3);
    assert!(
        err.contains("goal cell (33, 27) is inside an obstacle"),
        "{err}"
    );
    let out = run(&["plan", "--start", "100,100", "--goal", "0,0", "--json"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(json_error(&out).contains("start (100.000, 100.000) m is outside the map"));
    let out = run(&["plan", "--cells", "--start", "27,264", "--goal", "999,5"]);
    assert_eq!(out.status.code(), Some(3));
}

#[test]
fn tolerance_snaps_a_blocked_goal() {
    // office01 pixel (34, 250) lies inside a wall (unknown pixels between two occupied ones); the
    // free pixel (32, 250) is 2 cells = 0.1 m away.
    let query = [&OFFICE01_CELLS[..], &["34,250"]].concat();
    let plain = plan_json("office01", &query, &[]);
    assert_eq!(plain.status.code(), Some(3));
    assert!(json_error(&plain).contains("inside an obstacle"));
    let out = succeeded(plan_json("office01", &query, &["--tolerance", "0.2"]));
    let v = &json_lines(&out)[0];
    assert_eq!(v["goal_snapped"], Value::Bool(true));
    assert_eq!(v["goal_cell"], serde_json::json!([32, 250]));
    let out = plan_json("office01", &query, &["--tolerance", "0.05"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(json_error(&out).contains("no free cell lies within the tolerance of 0.05 m"));
}

#[test]
fn usage_and_runtime_errors_have_their_codes() {
    assert_eq!(run(&["plan", "--planner", "bogus"]).status.code(), Some(2));
    assert_eq!(run(&["plan", "--start", "1,2"]).status.code(), Some(1));
    let out = run(&["plan", "--map", "/nonexistent/map.yaml"]);
    assert!(failed_with(&out, 1).contains("/nonexistent/map.yaml"));
    let help = run(&["plan", "--help"]);
    let h = String::from_utf8_lossy(&help.stdout);
    for flag in [
        "--inflation-radius",
        "--allow-unknown",
        "--cells",
        "--png",
        "--json",
        "--tolerance",
        "METRES",
    ] {
        assert!(h.contains(flag), "help lacks {flag}");
    }
}

#[test]
fn png_shows_the_path_and_the_search() {
    let png = tmp("plan.png");
    let out = succeeded(run(&["plan", "--json", "--png", png.to_str().unwrap()]));
    let v = &json_lines(&out)[0];
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (280, 280));
    let px = |c: &Value| {
        let (x, y) = (
            c[0].as_u64().unwrap() as usize,
            c[1].as_u64().unwrap() as usize,
        );
        let i = (y * 280 + x) * 3;
        [buf[i], buf[i + 1], buf[i + 2]]
    };
    let cells = v["path_cells"].as_array().unwrap();
    assert_eq!(
        px(&cells[cells.len() / 2]),
        [255, 0, 0],
        "path pixels are red"
    );
    let green = buf.chunks_exact(3).filter(|p| *p == [51, 204, 0]).count();
    assert!(green > 0, "explored cells are green");
}

#[test]
fn bench_prints_queries_then_summaries() {
    let out = succeeded(run(&[
        "bench",
        "--planner",
        "astar,dijkstra",
        "--pairs",
        "3",
        "--seed",
        "7",
        "--json",
    ]));
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 3 * 2 + 2);
    let astar: Vec<&Value> = lines
        .iter()
        .filter(|l| l["planner"] == "astar" && l.get("summary").is_none())
        .collect();
    let dijk: Vec<&Value> = lines
        .iter()
        .filter(|l| l["planner"] == "dijkstra" && l.get("summary").is_none())
        .collect();
    for (a, d) in astar.iter().zip(&dijk) {
        assert_eq!(a["pair"], d["pair"]);
        assert!((a["cost"].as_f64().unwrap() - d["cost"].as_f64().unwrap()).abs() < 1e-9);
        assert!(a["expansions"].as_u64().unwrap() <= d["expansions"].as_u64().unwrap());
    }
    let summary = lines
        .iter()
        .find(|l| l["summary"] == true && l["planner"] == "astar")
        .unwrap();
    assert_eq!(summary["succeeded"], 3);
    assert!((summary["mean_cost_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn bench_reads_and_writes_pairs_files() {
    let saved = tmp("pairs.txt");
    let saved = saved.to_str().unwrap();
    let out = succeeded(run(&[
        "bench",
        "--pairs",
        "4",
        "--seed",
        "3",
        "--save-pairs",
        saved,
        "--json",
    ]));
    let first = json_lines(&out);
    let again = succeeded(run(&["bench", "--pairs-file", saved, "--json"]));
    let second = json_lines(&again);
    for (a, b) in first.iter().zip(&second).take(4) {
        assert_eq!(a["path_cells"], b["path_cells"]);
    }
    let bad = tmp("bad-pairs.txt");
    std::fs::write(&bad, "1 2 3\n").unwrap();
    let out = run(&["bench", "--pairs-file", bad.to_str().unwrap()]);
    assert!(failed_with(&out, 1).contains(":1: expected four numbers"));
    // The table mode prints a header and one row per planner.
    let table = run(&["bench", "--pairs", "2"]);
    let t = String::from_utf8_lossy(&table.stdout);
    assert!(t.contains("planner") && t.contains("astar"), "{t}");
}

#[test]
fn the_open_stack_refuses_to_listen_beyond_loopback() {
    // Refused before anything starts: no router, no service.
    for ep in [
        "tcp/0.0.0.0:17447",
        "tcp/192.168.1.10:7447",
        "tcp/[::]:7447",
    ] {
        let out = run(&["up", "--listen", ep, "--no-guidance", "--no-mock-robot"]);
        let err = failed_with(&out, 2);
        assert!(
            err.contains("loopback only") && err.contains("--secure"),
            "{err}"
        );
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("router listening"),
            "{ep}: a router was started"
        );
    }
    // --secure and a router config of one's own are two ways to run one's own access control.
    let out = run(&["up", "--secure", "--router-config", "x.json5"]);
    assert!(failed_with(&out, 2).contains("cannot be used with"));
}

/// Office01's top-left and top-right rooms, whose doors the binary grid grown by Spot's 0.70 m
/// closes.
const OFFICE01_ROOMS: [&str; 5] = ["--cells", "--start", "107,90", "--goal", "200,82"];

/// The octile length in cells of a JSON `path_cells`.
fn octile_length(v: &Value) -> f64 {
    v["path_cells"]
        .as_array()
        .unwrap()
        .windows(2)
        .map(|w| {
            let d = |k: usize| (w[1][k].as_i64().unwrap() - w[0][k].as_i64().unwrap()).abs();
            if d(0) + d(1) == 2 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            }
        })
        .sum()
}

#[test]
fn spot_profile_plans_between_office01_rooms_through_doors_that_binary_inflation_closes() {
    let binary = plan_json("office01", &OFFICE01_ROOMS, &["--inflation-radius", "0.7"]);
    failed_with(&binary, 3);
    assert!(
        json_error(&binary).contains("not reachable"),
        "{}",
        json_error(&binary)
    );
    let out = succeeded(plan_json(
        "office01",
        &OFFICE01_ROOMS,
        &["--robot-profile", "spot"],
    ));
    let v = &json_lines(&out)[0];
    assert_eq!(v["cost_model"], "costmap");
    assert_eq!(v["ok"], true);
    // The cost is in neutral-cost cells: at least the octile length, more near walls; the
    // metric length is the geometric one.
    let (cost, octile) = (v["cost"].as_f64().unwrap(), octile_length(v));
    assert!(cost > octile, "cost {cost} octile {octile}");
    assert!((v["length_m"].as_f64().unwrap() - 0.05 * octile).abs() < 0.05);
    // The explicit flags give the same plan.
    let flags = [
        "--cost-model",
        "costmap",
        "--inscribed-radius",
        "0.25",
        "--inflation-radius",
        "0.7",
    ];
    let same = succeeded(plan_json("office01", &OFFICE01_ROOMS, &flags));
    let w = &json_lines(&same)[0];
    assert_eq!(
        (&w["cost"], &w["path_cells"]),
        (&v["cost"], &v["path_cells"])
    );
    // Go1 is narrower: its costmap path costs no more.
    let go1 = succeeded(plan_json(
        "office01",
        &OFFICE01_ROOMS,
        &["--robot-profile", "go1"],
    ));
    assert!(json_lines(&go1)[0]["cost"].as_f64().unwrap() <= cost);
}

#[test]
fn costmap_astar_and_dijkstra_agree_and_binary_output_is_unchanged() {
    let out = succeeded(plan_json(
        "office01",
        &OFFICE01_ROOMS,
        &["--robot-profile", "spot", "--planner", "astar,dijkstra"],
    ));
    let v = json_lines(&out);
    assert_eq!(v[0]["cost"], v[1]["cost"]);
    assert!(v[0]["expansions"].as_u64() < v[1]["expansions"].as_u64());
    let plain = succeeded(plan_json("office01", &OFFICE01_ROOMS, &[]));
    let p = &json_lines(&plain)[0];
    assert!(
        p.get("cost_model").is_none(),
        "binary JSON keeps its fields"
    );
    assert!((p["cost"].as_f64().unwrap() - octile_length(p)).abs() < 1e-9);
}

#[test]
fn chebyshev_cost_is_the_number_of_moves() {
    let out = succeeded(plan_json(
        "office01",
        &OFFICE01_ROOMS,
        &["--cost-model", "chebyshev", "--planner", "astar,dijkstra"],
    ));
    let v = json_lines(&out);
    let moves = v[0]["path_cells"].as_array().unwrap().len() - 1;
    assert_eq!(v[0]["cost"].as_f64(), Some(moves as f64));
    assert_eq!(v[0]["cost"], v[1]["cost"]);
    assert_eq!(v[0]["cost_model"], "chebyshev");
}

#[test]
fn bad_cost_flags_are_usage_errors_with_clear_messages() {
    let cases: [(&[&str], &str); 9] = [
        (
            &[
                "--cost-model",
                "costmap",
                "--inscribed-radius",
                "0.8",
                "--inflation-radius",
                "0.7",
            ],
            "--inscribed-radius (0.8 m) must not be larger than --inflation-radius (0.7 m)",
        ),
        (
            &["--cost-model", "costmap", "--inscribed-radius=-0.1"],
            "--inscribed-radius must be a finite number of metres >= 0, got -0.1",
        ),
        (
            &["--robot-profile", "spot", "--inscribed-radius", "NaN"],
            "--inscribed-radius must be a finite number of metres >= 0, got NaN",
        ),
        (
            &["--robot-profile", "spot", "--cost-scaling-factor", "0"],
            "--cost-scaling-factor must be a finite number > 0 (per metre), got 0",
        ),
        (
            &["--robot-profile", "spot", "--neutral-cost", "0"],
            "--neutral-cost must be an integer in 1..=255, got 0",
        ),
        (
            &["--robot-profile", "spot", "--cost-factor", "0.0001"],
            "--cost-factor must be a multiple of 0.001, got 0.0001",
        ),
        (
            &["--inscribed-radius", "0.25"],
            "--inscribed-radius needs --cost-model costmap (the cost model is binary)",
        ),
        (
            &["--cost-model", "chebyshev", "--planner", "vit"],
            "vit runs the guided search of binary grids and costmaps and cannot plan with --cost-model chebyshev",
        ),
        (
            &["--cost-model", "chebyshev", "--planner", "astar,jps"],
            "jps needs uniform octile step costs and cannot plan with --cost-model chebyshev",
        ),
    ];
    for (flags, want) in cases {
        let out = plan_json("office01", &OFFICE01_ROOMS, flags);
        let err = failed_with(&out, 2);
        assert!(err.contains(want), "{flags:?}: {err}");
    }
    let out = run(&["plan", "--robot-profile", "spot", "--cost-model", "binary"]);
    assert!(failed_with(&out, 2).contains("--robot-profile gives costmap radii"));
}

#[test]
fn costmap_png_draws_the_cost_layer_and_bench_reports_the_model() {
    let png = tmp("costmap.png");
    let map = map("office01");
    succeeded(run(&[
        "plan",
        "--map",
        &map,
        "--robot-profile",
        "spot",
        "--png",
        png.to_str().unwrap(),
    ]));
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    r.next_frame(&mut buf).unwrap();
    let count = |c: [u8; 3]| buf.chunks_exact(3).filter(|p| *p == c).count();
    assert!(count([110, 130, 170]) > 1000, "the inscribed band is drawn");
    let greys = buf
        .chunks_exact(3)
        .filter(|p| p[0] == p[1] && u16::from(p[2]) == u16::from(p[0]) + 10 && p[0] < 235)
        .count();
    assert!(greys > 1000, "the decaying costs are drawn as shades");
    let out = succeeded(run(&[
        "bench",
        "--map",
        &map,
        "--robot-profile",
        "spot",
        "--planner",
        "astar,dijkstra",
        "--pairs",
        "3",
        "--json",
    ]));
    let v = json_lines(&out);
    let summaries: Vec<&Value> = v.iter().filter(|l| l["summary"] == true).collect();
    assert_eq!(summaries.len(), 2);
    for s in summaries {
        assert_eq!(s["cost_model"], "costmap");
        assert_eq!(s["succeeded"], 3);
        assert_eq!(s["mean_cost_ratio"], 1.0);
    }
}
