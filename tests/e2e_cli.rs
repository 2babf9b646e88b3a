//! The command line: `vitastar up` starts the whole stack as processes (router, services, mock
//! robot) with the bundled MRPB maps; `vitastar query maps|plan|alive` and `vitastar maps add`
//! talk to it; SIGTERM stops everything.

use std::process::{Command, Output};
use std::time::Duration;

use vitastar_e2e::*;

fn vitastar(args: &[&str]) -> Output {
    Command::new(bin_path("vitastar"))
        .args(args)
        .output()
        .unwrap()
}

/// [`vitastar`], checking that it succeeded.
fn vitastar_ok(args: &[&str]) -> Output {
    run_ok(
        Command::new(bin_path("vitastar")).args(args),
        "cannot run vitastar",
        &format!("vitastar {args:?} failed"),
    )
}

#[test]
fn vitastar_up_query_and_maps_add() {
    build_workspace().unwrap();
    let dir = TempDir::new("cli");
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut up = Proc::bin(
        "vitastar-up",
        "vitastar",
        &[
            "up".into(),
            "--listen".into(),
            ep.clone(),
            "--no-guidance".into(),
        ],
        dir.path(),
    )
    .unwrap();
    assert!(
        wait_until(Duration::from_secs(60), || up
            .log()
            .contains("vitastar up: ready")),
        "not ready:\n{}",
        up.log()
    );

    // The five bundled maps under their ids.
    let out = vitastar_ok(&["query", "maps", "-e", &ep, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ids: Vec<&str> = v["maps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["mall", "maze", "office01", "office02", "room02"]);

    // Every service is alive, the healthcheck form exits 0 / 1.
    let out = vitastar(&["query", "alive", "-e", &ep]);
    let alive = String::from_utf8_lossy(&out.stdout);
    for s in ["router/", "map-ingest/", "astar-search/", "mock-robot/"] {
        assert!(alive.contains(s), "{s} missing from:\n{alive}");
    }
    assert!(
        vitastar(&["query", "alive", "astar-search", "-e", &ep])
            .status
            .success()
    );
    assert_eq!(
        vitastar(&["query", "alive", "guidance-inference", "-e", &ep])
            .status
            .code(),
        Some(1)
    );

    // A plan, equal to the in-process one.
    let (_, pm) = load_mrpb("maze").unwrap();
    let (a, b) = world_pairs(&pm, 1, 1)[0];
    let (sa, sb) = (
        format!("{},{}", a.x, a.y),
        format!("{},{},{}", b.x, b.y, b.yaw.unwrap()),
    );
    // `vitastar query plan` on maze from `sa` to GOAL with `--planner astar`, run by `run`.
    let astar_query = |run: fn(&[&str]) -> Output, goal: &str, extra: &[&str]| {
        let args = [
            "query", "plan", "--map", "maze", "--start", &sa, "--goal", goal,
        ];
        run(&[&args[..], &["--planner", "astar", "-e", &ep], extra].concat())
    };
    let out = astar_query(vitastar_ok, &sb, &["--json"]);
    let p: vitastar_proto::Plan = serde_json::from_slice(&out.stdout).unwrap();
    let local = in_process_plan(&pm, a, b, None).unwrap();
    assert_eq!(p.expansions, local.expansions as u64);
    assert_eq!(p.poses.len(), local.poses.len());
    // Text output, and exit code 3 for "no plan".
    let out = astar_query(vitastar, "100,100", &[]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("GOAL_OUTSIDE_MAP (204)"));
    // vit without guidance-inference: a runtime failure (1) that says why.
    let out = vitastar(&[
        "query", "plan", "--map", "maze", "--start", &sa, "--goal", &sb, "-e", &ep,
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("SERVICE_UNAVAILABLE"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // maps add: a new id, then a new revision of it.
    let yaml = maps_dir().join("room02/map.yaml");
    let add_lab = [
        "maps",
        "add",
        "--id",
        "lab",
        yaml.to_str().unwrap(),
        "-e",
        &ep,
    ];
    // "map lab stored as revision R (360x360 cells), hash H": R and H.
    let stored = |out: &std::process::Output| -> (u64, String) {
        let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
        let rest = text
            .strip_prefix("map lab stored as revision ")
            .unwrap_or_else(|| panic!("{text}"));
        let (rev, rest) = rest.split_once(" (360x360 cells), hash ").unwrap();
        assert_eq!(rest.len(), 64, "{text}");
        (rev.parse().unwrap(), rest.to_string())
    };
    let (r1, h1) = stored(&vitastar_ok(&add_lab));
    let (r2, h2) = stored(&vitastar_ok(&add_lab));
    assert!(r2 > r1, "revisions {r1} then {r2}");
    assert_eq!(h1, h2, "the same content, the same hash");
    let out = vitastar(&["query", "maps", "-e", &ep]);
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .any(|l| l.starts_with("lab ") && l.contains(&format!(" {r2} "))),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );

    // SIGTERM stops everything, children included.
    let log = up.log();
    let pids: Vec<u32> = log
        .lines()
        .filter_map(|l| {
            l.strip_prefix("vitastar up: ")
                .and_then(|r| r.split(" pid ").nth(1))
                .and_then(|p| p.trim().parse().ok())
        })
        .collect();
    assert_eq!(pids.len(), 3, "{log}");
    assert_eq!(
        up.terminate(Duration::from_secs(15)),
        Some(0),
        "{}",
        up.log()
    );
    assert!(up.log().contains("vitastar up: stopped"));
    for pid in pids {
        assert!(
            !std::path::Path::new(&format!("/proc/{pid}")).exists() || is_zombie(pid),
            "child {pid} still runs"
        );
    }
}

fn is_zombie(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.contains(") Z "))
        .unwrap_or(true)
}
