//! The secure deploy tried as an attacker would: `vitastar up --secure` (the deploy's
//! access-control file, one identity per service and robot, the credentials it writes), and a
//! router on mutual TLS with certificates from `deploy/make-certs.sh`. Third-party sessions with
//! no credentials, wrong ones, or a role's own try what the roles forbid; each attempt must be
//! refused or have no effect, and the allowed actions still work (the same checks with the right
//! identity), so every refusal is known to come from the access control.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{
    MapAck, MapList, MapMsg, Plan, PlanRequest, PlanStatus, Planner, PoseSpec, RobotGoal,
    RobotPlan, encode, keys,
};

/// A session with a Zenoh configuration file (as a user would open one: the file alone).
async fn open_with(config: &Path, endpoint: Option<&str>) -> anyhow::Result<zenoh::Session> {
    let mut cfg = zenoh::Config::from_file(config).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(ep) = endpoint {
        cfg.insert_json5("connect/endpoints", &format!("[{ep:?}]"))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    // Fail fast instead of retrying for Zenoh's default 10 s.
    cfg.insert_json5("connect/timeout_ms", "3000")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    zenoh::open(cfg).await.map_err(|e| anyhow::anyhow!("{e}"))
}

/// The map list's (id, revision) pairs.
async fn map_revisions(s: &zenoh::Session) -> Vec<(String, u64)> {
    let list: MapList = get_one(s, keys::MAPS, None, Duration::from_secs(5))
        .await
        .unwrap()
        .unwrap();
    list.maps
        .iter()
        .map(|m| (m.id.clone(), m.revision))
        .collect()
}

/// A forged map: `like`'s size and placement, every cell free.
fn forged(like: &MapMsg) -> MapMsg {
    let mut m = like.clone();
    m.data.iter_mut().for_each(|c| *c = 0);
    m.revision = 0;
    m
}

/// A get on `map`'s update key with a forged copy of it, from a session the ACL forbids it:
/// the router drops the query, so no reply comes at all.
async fn assert_update_unanswered(s: &zenoh::Session, map: &MapMsg) {
    let got = get_one::<MapAck>(
        s,
        &keys::map_update(&map.id).unwrap(),
        Some(encode(&forged(map)).unwrap()),
        Duration::from_secs(3),
    )
    .await
    .unwrap();
    assert!(
        matches!(got, Got::NoReply),
        "a forbidden map update got {got:?}"
    );
}

async fn fetch_map(s: &zenoh::Session, id: &str) -> MapMsg {
    get_one(s, &keys::map(id).unwrap(), None, Duration::from_secs(5))
        .await
        .unwrap()
        .unwrap()
}

/// An A* plan query and its reply.
async fn astar(s: &zenoh::Session, map: &str, start: PoseSpec, goal: PoseSpec) -> Got<Plan> {
    query_plan(s, map, start, goal, Planner::Astar, Duration::from_secs(20))
        .await
        .unwrap()
}

/// The in-process optimal A* cost of a query on a bundled map.
fn true_cost(map: &str, start: PoseSpec, goal: PoseSpec) -> f64 {
    let (_, pm) = load_mrpb(map).unwrap();
    in_process_plan(&pm, start, goal, None).unwrap().cost
}

/// A declared queryable answering every query on `key` with `reply`; counts the queries it got.
async fn impostor(
    s: &zenoh::Session,
    key: &str,
    reply: Vec<u8>,
) -> (
    zenoh::query::Queryable<()>,
    std::sync::Arc<std::sync::atomic::AtomicUsize>,
) {
    let n = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let seen = n.clone();
    let q = s
        .declare_queryable(key)
        .callback(move |q| {
            seen.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let reply = reply.clone();
            tokio::spawn(async move {
                let _ = q.reply(q.key_expr().clone(), reply).await;
            });
        })
        .await
        .unwrap();
    (q, n)
}

fn goal_for(robot: &str, id: u64, x: f64, y: f64) -> Vec<u8> {
    encode(&RobotGoal::new(
        robot,
        id,
        "office01",
        PoseSpec::new(x, y, None),
        Planner::Astar,
    ))
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn secure_stack_lets_each_identity_do_only_its_part() {
    build_workspace().unwrap();
    let dir = TempDir::new("acl-up");
    let state = dir.path().join("state");
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let up = Proc::bin(
        "up",
        "vitastar",
        &[
            "up".into(),
            "--secure".into(),
            "--state-dir".into(),
            state.display().to_string(),
            "--listen".into(),
            ep.clone(),
            "--no-guidance".into(),
            "--maps-dir".into(),
            maps_dir().display().to_string(),
            "--robot-start=-5.0,-5.0,0".into(),
        ],
        dir.path(),
    )
    .unwrap();
    assert!(
        wait_until(Duration::from_secs(90), || up
            .log()
            .contains("vitastar up: ready")),
        "the secure stack did not come up:\n{}",
        up.log()
    );
    let creds = state.join("credentials");
    let log = up.log();
    assert!(
        log.contains(&creds.display().to_string()),
        "up does not say where the credentials are:\n{log}"
    );

    // No credentials, a wrong password, an unknown user: refused at connect.
    assert!(
        client(&ep, &[]).await.is_err(),
        "an anonymous session was accepted"
    );
    let wrong = dir.path().join("wrong.json5");
    let text = std::fs::read_to_string(creds.join("user.json5")).unwrap();
    let pw_at = text.find("password: \"").unwrap() + "password: \"".len();
    let mut bad = text.clone();
    bad.replace_range(pw_at..pw_at + 4, "0000");
    std::fs::write(&wrong, bad).unwrap();
    assert!(
        open_with(&wrong, None).await.is_err(),
        "a wrong password was accepted"
    );
    let unknown = dir.path().join("unknown.json5");
    std::fs::write(&unknown, text.replace("user: \"user\"", "user: \"admin\"")).unwrap();
    assert!(
        open_with(&unknown, None).await.is_err(),
        "an unknown user was accepted"
    );

    let user = open_with(&creds.join("user.json5"), None).await.unwrap();
    let operator = open_with(&creds.join("operator.json5"), None)
        .await
        .unwrap();
    let go1 = open_with(&creds.join("go1.json5"), None).await.unwrap();

    // The user plans and reads maps.
    let (s, g) = (
        PoseSpec::new(-5.0, -5.0, None),
        PoseSpec::new(5.0, 5.0, Some(0.0)),
    );
    let plan = astar(&user, "office01", s, g).await.unwrap();
    assert_eq!(plan.cost, true_cost("office01", s, g));
    let before = map_revisions(&user).await;
    assert!(before.iter().any(|(id, _)| id == "room02"), "{before:?}");
    let room02 = fetch_map(&user, "room02").await;

    // The robot's status, as the operator sees it.
    let status =
        Inbox::<PlanStatus>::subscribe(&operator, &keys::robot_status("mock").unwrap()).await;
    tokio::time::sleep(Duration::from_millis(500)).await;

    // 1. The user replaces a map, by get and by put: no effect.
    let update = keys::map_update("room02").unwrap();
    assert_update_unanswered(&user, &room02).await;
    user.put(&update, encode(&forged(&room02)).unwrap())
        .await
        .unwrap();
    // 2. The user and another robot command the mock robot: a goal and a plan.
    let goal_key = keys::robot_goal("mock").unwrap();
    user.put(&goal_key, goal_for("mock", 9_000_000_000_001, 5.0, 5.0))
        .await
        .unwrap();
    go1.put(&goal_key, goal_for("mock", 9_000_000_000_002, 5.0, 5.0))
        .await
        .unwrap();
    let mut forged_plan = RobotPlan::ok("mock", 9_000_000_000_003, plan.clone());
    forged_plan.plan.as_mut().unwrap().poses.truncate(2);
    user.put(
        keys::robot_plan("mock").unwrap(),
        encode(&forged_plan).unwrap(),
    )
    .await
    .unwrap();
    // 3. The user and a robot impersonate map-ingest for a map nobody fetched yet, and
    //    astar-search's plan service.
    let maze = fetch_map(&user, "maze").await;
    let (_q1, asked1) = impostor(
        &user,
        &keys::map("maze").unwrap(),
        encode(&forged(&maze)).unwrap(),
    )
    .await;
    let (_q2, asked2) = impostor(
        &go1,
        &keys::map("maze").unwrap(),
        encode(&forged(&maze)).unwrap(),
    )
    .await;
    let (_q3, asked3) = impostor(&user, keys::PLAN, b"forged".to_vec()).await;
    tokio::time::sleep(Duration::from_millis(500)).await;

    let (_, pm) = load_mrpb("maze").unwrap();
    let (ms, mg) = world_pairs(&pm, 1, 7)[0];
    let maze_plan = astar(&operator, "maze", ms, mg).await.unwrap();
    assert_eq!(
        maze_plan.cost,
        true_cost("maze", ms, mg),
        "the plan was made on a forged maze"
    );
    // The plan query above went to astar-search only, and its map fetch to map-ingest only.
    for (who, n) in [
        ("user's map", &asked1),
        ("robot's map", &asked2),
        ("user's plan", &asked3),
    ] {
        assert_eq!(
            n.load(std::sync::atomic::Ordering::SeqCst),
            0,
            "the {who} queryable was asked"
        );
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert_eq!(map_revisions(&user).await, before, "a map was replaced");
    assert!(
        status.all().is_empty(),
        "the mock robot acted on a forbidden command: {:?}",
        status.all()
    );

    // The allowed counterparts work: the operator's goal drives the robot, the operator
    // adds a map.
    operator
        .put(&goal_key, goal_for("mock", 9_000_000_000_010, 5.0, 5.0))
        .await
        .unwrap();
    assert!(
        wait_until(Duration::from_secs(10), || status
            .all()
            .iter()
            .any(|s| s.goal_id == 9_000_000_000_010)),
        "the operator's goal did not reach the robot:\n{}",
        up.log()
    );
    assert!(
        status.all().iter().all(|s| s.goal_id == 9_000_000_000_010),
        "{:?}",
        status.all()
    );
    let mut lab = room02.clone();
    lab.id = "lab".into();
    let ack: MapAck = get_one(
        &operator,
        &keys::map_update("lab").unwrap(),
        Some(encode(&lab).unwrap()),
        Duration::from_secs(5),
    )
    .await
    .unwrap()
    .unwrap();
    assert_eq!(ack.id, "lab");
    assert!(map_revisions(&user).await.iter().any(|(id, _)| id == "lab"));
    let (_, room) = load_mrpb("room02").unwrap();
    let (ls, lg) = world_pairs(&room, 1, 5)[0];
    let lab_plan = astar(&user, "lab", ls, lg).await.unwrap();
    assert_eq!(lab_plan.cost, true_cost("room02", ls, lg));

    // Nothing lost: map-ingest killed (SIGKILL) while the operator uploads a second version of
    // the map; `up` restarts it on the same state directory.
    let pid_of = |log: &str| -> Vec<u32> {
        log.lines()
            .filter_map(|l| l.strip_prefix("vitastar up: map-ingest pid "))
            .map(|p| p.trim().parse().unwrap())
            .collect()
    };
    let pid = *pid_of(&up.log()).last().unwrap();
    let mut lab2 = lab.clone();
    lab2.data.iter_mut().take(1000).for_each(|c| *c = 100);
    let upload = {
        let operator = operator.clone();
        tokio::spawn(async move {
            get_one::<MapAck>(
                &operator,
                &keys::map_update("lab").unwrap(),
                Some(encode(&lab2).unwrap()),
                Duration::from_secs(5),
            )
            .await
        })
    };
    std::thread::sleep(Duration::from_millis(2));
    run_ok(
        Command::new("kill").args(["-KILL", &pid.to_string()]),
        "kill missing",
        "kill failed",
    );
    let _ = upload.await;
    assert!(
        wait_until(Duration::from_secs(30), || pid_of(&up.log()).len() == 2),
        "map-ingest was not restarted:\n{}",
        up.log()
    );
    let lab_after = wait_until_async(Duration::from_secs(30), || async {
        let list: MapList = match get_one(&user, keys::MAPS, None, Duration::from_secs(2)).await {
            Ok(Got::Ok(l)) => l,
            _ => return None,
        };
        list.maps.into_iter().find(|m| m.id == "lab")
    })
    .await
    .expect("the uploaded map was lost in the restart");
    // Either version, never the first revision with other content.
    if lab_after.revision == ack.revision {
        assert_eq!(
            lab_after.hash, ack.hash,
            "revision reused with other content"
        );
        assert_eq!(
            astar(&user, "lab", ls, lg).await.unwrap().poses,
            lab_plan.poses
        );
    } else {
        assert!(lab_after.revision > ack.revision);
        assert_ne!(lab_after.hash, ack.hash);
    }

    // Deleting a map: the user's attempt has no effect, the operator's works.
    let delete = keys::map_delete("lab").unwrap();
    let got = get_one::<MapAck>(&user, &delete, None, Duration::from_secs(3))
        .await
        .unwrap();
    assert!(matches!(got, Got::NoReply), "a user's delete got {got:?}");
    assert!(map_revisions(&user).await.iter().any(|(id, _)| id == "lab"));
    let gone: MapAck = get_one(&operator, &delete, None, Duration::from_secs(5))
        .await
        .unwrap()
        .unwrap();
    assert!(gone.deleted, "{gone:?}");
    assert!(!map_revisions(&user).await.iter().any(|(id, _)| id == "lab"));

    // A Python client with the user's file (as `vitastar up` wrote it) plans too.
    let py = python_plan(
        &creds.join("user.json5"),
        &PlanRequest::new("office01", s, g, Planner::Astar),
    );
    assert_eq!(py, plan.cost);
    for sess in [user, operator, go1] {
        let _ = sess.close().await;
    }
}

/// A plan query from Python's eclipse-zenoh (scripts/install-zenoh.sh) with a config file, as a
/// user would write it; the plan's cost.
fn python_plan(config: &Path, req: &PlanRequest) -> f64 {
    let script = r#"
import sys, zenoh
conf = zenoh.Config.from_file(sys.argv[1])
with zenoh.open(conf) as s:
    for r in s.get(sys.argv[2], timeout=20.0):
        if r.ok is not None:
            print("OK", r.ok.payload.to_bytes().hex())
        else:
            print("ERR", r.err.payload.to_string())
"#;
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let out = run_ok(
        Command::new(&python)
            .args(["-c", script])
            .arg(config)
            .arg(format!("{}?{}", keys::PLAN, req.to_params())),
        "python3 must be installed",
        "the Python client failed (eclipse-zenoh: scripts/install-zenoh.sh)",
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let hex = text
        .lines()
        .find_map(|l| l.strip_prefix("OK "))
        .unwrap_or_else(|| panic!("Python got no plan: {text}"));
    vitastar_proto::decode::<Plan>(&from_hex(hex)).unwrap().cost
}

/// `deploy/make-certs.sh DIR`, certificates for `localhost`.
fn make_certs(dir: &Path) -> PathBuf {
    run_ok(
        Command::new("bash")
            .arg(workspace_root().join("deploy/make-certs.sh"))
            .args(["--host", "localhost", "--endpoint", "tls/localhost:1"])
            .arg(dir),
        "bash missing",
        "deploy/make-certs.sh failed",
    );
    dir.to_path_buf()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tls_router_names_identities_by_certificate() {
    build_workspace().unwrap();
    let dir = TempDir::new("acl-tls");
    let certs = make_certs(&dir.path().join("tls"));
    let other_ca = make_certs(&dir.path().join("other"));
    let port = free_port();
    let ep = format!("tls/localhost:{port}");
    let tls = format!(
        "transport/link/tls:{{root_ca_certificate: {:?}, listen_private_key: {:?}, listen_certificate: {:?}, enable_mtls: true}}",
        certs.join("ca.pem").display().to_string(),
        certs.join("router.key").display().to_string(),
        certs.join("router.pem").display().to_string(),
    );
    let acl = workspace_root().join("deploy/zenoh/router-acl.json5");
    let _router = Proc::bin(
        "router",
        "vitastar-router",
        &[
            "-c".into(),
            acl.display().to_string(),
            "--listen".into(),
            ep.clone(),
            "--cfg".into(),
            "transport/auth/usrpwd/dictionary_file:null".into(),
            "--cfg".into(),
            tls,
        ],
        dir.path(),
    )
    .unwrap();
    assert!(wait_until(Duration::from_secs(20), || {
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
    }));
    let svc_args = |id: &str| -> Vec<String> {
        vec![
            "-c".into(),
            certs.join(format!("{id}.json5")).display().to_string(),
            "-e".into(),
            ep.clone(),
        ]
    };
    let mut mi = svc_args("map-ingest");
    for m in ["office01", "room02"] {
        mi.push("--map".into());
        mi.push(format!(
            "{m}={}",
            maps_dir().join(m).join("map.yaml").display()
        ));
    }
    let map_ingest = Proc::bin("map-ingest", "map-ingest", &mi, dir.path()).unwrap();
    let astar_search = Proc::bin(
        "astar-search",
        "astar-search",
        &svc_args("astar-search"),
        dir.path(),
    )
    .unwrap();

    let user = open_with(&certs.join("user.json5"), Some(&ep))
        .await
        .unwrap();
    for svc in [keys::service::MAP_INGEST, keys::service::ASTAR_SEARCH] {
        wait_alive(&user, svc, Duration::from_secs(30))
            .await
            .unwrap_or_else(|e| panic!("{e}\n{}\n{}", map_ingest.log(), astar_search.log()));
    }

    // No certificate, a plain TCP session, a certificate of another CA: refused.
    let no_cert = dir.path().join("no-cert.json5");
    std::fs::write(
        &no_cert,
        format!(
            "{{ mode: \"client\", scouting: {{ multicast: {{ enabled: false }} }}, transport: {{ link: {{ tls: {{ root_ca_certificate: {:?} }} }} }} }}",
            certs.join("ca.pem").display().to_string()
        ),
    )
    .unwrap();
    assert!(
        open_with(&no_cert, Some(&ep)).await.is_err(),
        "a session without a certificate was accepted"
    );
    assert!(
        client(&format!("tcp/127.0.0.1:{port}"), &[]).await.is_err(),
        "a plain TCP session was accepted"
    );
    let foreign = dir.path().join("foreign.json5");
    let text = std::fs::read_to_string(other_ca.join("operator.json5"))
        .unwrap()
        // Trust the router's CA, present the other CA's operator certificate.
        .replace(
            &other_ca.join("ca.pem").display().to_string(),
            &certs.join("ca.pem").display().to_string(),
        );
    std::fs::write(&foreign, text).unwrap();
    assert!(
        open_with(&foreign, Some(&ep)).await.is_err(),
        "a certificate of another CA was accepted"
    );

    // The user plans the true optimal path; its impostor map and its update do nothing.
    let operator = open_with(&certs.join("operator.json5"), Some(&ep))
        .await
        .unwrap();
    let before = map_revisions(&user).await;
    let room02 = fetch_map(&user, "room02").await;
    let (_q, asked) = impostor(
        &user,
        &keys::map("room02").unwrap(),
        encode(&forged(&room02)).unwrap(),
    )
    .await;
    assert_update_unanswered(&user, &room02).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let (_, pm) = load_mrpb("room02").unwrap();
    let (s, g) = world_pairs(&pm, 1, 3)[0];
    let plan = astar(&user, "room02", s, g).await.unwrap();
    assert_eq!(plan.cost, true_cost("room02", s, g));
    assert_eq!(asked.load(std::sync::atomic::Ordering::SeqCst), 0);
    assert_eq!(map_revisions(&user).await, before);

    // A robot's certificate commands only its own robot; the operator's any robot.
    let mock = open_with(&certs.join("mock.json5"), Some(&ep))
        .await
        .unwrap();
    let go1 = open_with(&certs.join("go1.json5"), Some(&ep))
        .await
        .unwrap();
    let goals = Inbox::<RobotGoal>::subscribe(&mock, &keys::robot_goal("mock").unwrap()).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let key = keys::robot_goal("mock").unwrap();
    go1.put(&key, goal_for("mock", 1, 1.0, 1.0)).await.unwrap();
    user.put(&key, goal_for("mock", 2, 1.0, 1.0)).await.unwrap();
    operator
        .put(&key, goal_for("mock", 3, 1.0, 1.0))
        .await
        .unwrap();
    assert!(wait_until(Duration::from_secs(5), || !goals
        .all()
        .is_empty()));
    tokio::time::sleep(Duration::from_millis(500)).await;
    let ids: Vec<u64> = goals.all().iter().map(|g| g.goal_id).collect();
    assert_eq!(ids, [3], "only the operator's goal may reach the robot");
    // Stops likewise: only the operator's reaches the robot.
    let stops = Inbox::<vitastar_proto::RobotCancel>::subscribe(
        &mock,
        &keys::robot_cancel("mock").unwrap(),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let key = keys::robot_cancel("mock").unwrap();
    for (who, sess) in [("go1", &go1), ("user", &user), ("operator", &operator)] {
        let stop = vitastar_proto::RobotCancel::new("mock", None, who);
        sess.put(&key, vitastar_proto::encode(&stop).unwrap())
            .await
            .unwrap();
    }
    assert!(wait_until(Duration::from_secs(5), || !stops
        .all()
        .is_empty()));
    tokio::time::sleep(Duration::from_millis(500)).await;
    let from: Vec<String> = stops.all().iter().map(|c| c.reason.clone()).collect();
    assert_eq!(from, ["operator"], "only the operator may stop the robot");
    for sess in [user, operator, mock, go1] {
        let _ = sess.close().await;
    }
}
