//! The Python Zenoh client (`eclipse-zenoh` from PyPI, installed by scripts/install-zenoh.sh)
//! gets the same plan as a Rust client. Fails (does not skip) when the module is missing.

use std::process::Command;

use vitastar_e2e::*;
use vitastar_proto::Planner;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_client_gets_a_plan() {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    run_ok(
        Command::new(&python).args(["-c", "import zenoh, msgpack"]),
        "python3 must be installed",
        "the Python client test needs eclipse-zenoh and msgpack: run scripts/install-zenoh.sh",
    );
    let stack = Stack::start(StackOptions::default()).await.unwrap();
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 21)[0];
    let req = vitastar_proto::PlanRequest::new("office01", start, goal, Planner::Astar);
    let selector = format!("vitastar/plan?{}", req.to_params());
    let script = workspace_root().join("tests/python/plan_client.py");
    let out = run_ok(
        Command::new(&python)
            .arg(&script)
            .arg(&selector)
            .arg(stack.router.endpoint()),
        "python3 must be installed",
        "python client failed",
    );
    let stdout = String::from_utf8_lossy(&out.stdout);

    // The same query from Rust; compare the decoded fields the Python side printed.
    let s = stack.client().await.unwrap();
    let rust = office01_astar_plan(&s, start, goal).await;
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let plan = &v["plan"];
    assert_eq!(plan["map_id"], "office01");
    assert_eq!(plan["planner"], "astar");
    assert_eq!(plan["version"], vitastar_proto::PROTOCOL_VERSION);
    assert_eq!(plan["expansions"], rust.expansions);
    assert_eq!(plan["poses"].as_array().unwrap().len(), rust.poses.len());
    // The exact bytes Python received decode (strictly) to the plan Rust got, timings aside.
    let hex = plan_hex(&v);
    let mut got: vitastar_proto::Plan = vitastar_proto::decode(&hex).unwrap();
    got.timings = rust.timings;
    assert_eq!(got, rust);

    // An error reply reaches Python as a decodable ErrorReply.
    let out = Command::new(&python)
        .arg(&script)
        .arg("vitastar/plan?map=nowhere;start=0,0;goal=1,1;planner=astar")
        .arg(stack.router.endpoint())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert_eq!(v["error"]["code"], 251, "{v}");
    assert_eq!(v["error"]["message"], "no map `nowhere` is served", "{v}");
}

fn plan_hex(v: &serde_json::Value) -> Vec<u8> {
    from_hex(v["payload_hex"].as_str().unwrap())
}
