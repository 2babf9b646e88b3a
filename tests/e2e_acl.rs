//! Access control with the shipped router config (deploy/zenoh/router-acl.json5): a client
//! without the robot's credentials cannot publish a robot goal; the robot can; planners and
//! users still query plans.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{Planner, PoseSpec, RobotGoal, encode, keys};

fn creds(user: &str, pw: &str) -> [(String, String); 2] {
    [
        ("transport/auth/usrpwd/user".into(), format!("{user:?}")),
        ("transport/auth/usrpwd/password".into(), format!("{pw:?}")),
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_robot_may_publish_its_goals() {
    build_workspace().unwrap();
    let dir = TempDir::new("acl");
    let users = dir.path().join("users.txt");
    std::fs::write(&users, "router:rpw\nsvc:spw\ngo1:gpw\nspot:xpw\nuser:upw\n").unwrap();
    let port = free_port();
    let config = workspace_root().join("deploy/zenoh/router-acl.json5");
    let extra = vec![
        "--cfg".to_string(),
        format!(
            "transport/auth/usrpwd/dictionary_file:{:?}",
            users.display().to_string()
        ),
    ];
    let router = Router::start_with(dir.path(), Some(&config), port, &extra).unwrap();
    let ep = router.endpoint();

    let session = |user: &'static str, pw: &'static str| {
        let ep = ep.clone();
        async move {
            let c = creds(user, pw);
            let extra: Vec<(&str, &str)> =
                c.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
            client(&ep, &extra).await
        }
    };
    // Wrong password and no credentials: refused at connect.
    assert!(
        session("go1", "wrong").await.is_err(),
        "a wrong password was accepted"
    );
    assert!(
        client(&ep, &[]).await.is_err(),
        "a client without credentials was accepted"
    );

    let robot = session("go1", "gpw").await.unwrap();
    let other_robot = session("spot", "xpw").await.unwrap();
    let planner = session("svc", "spw").await.unwrap();
    let user = session("user", "upw").await.unwrap();

    // The robot's adapter listens to its goal key.
    let got = Inbox::<RobotGoal>::subscribe(&robot, &keys::robot_goal("go1").unwrap()).await;
    tokio::time::sleep(Duration::from_millis(300)).await;

    let key = keys::robot_goal("go1").unwrap();
    let goal = |id: u64| {
        encode(&RobotGoal::new(
            "go1",
            id,
            "office01",
            PoseSpec::new(1.0, 1.0, None),
            Planner::Astar,
        ))
        .unwrap()
    };
    // Goal 1 from a user, 2 from a planner, 3 from another robot: all must be dropped by the router.
    user.put(&key, goal(1)).await.unwrap();
    planner.put(&key, goal(2)).await.unwrap();
    other_robot.put(&key, goal(3)).await.unwrap();
    // Goal 4 from the robot itself (another session with its credentials): delivered.
    let robot2 = session("go1", "gpw").await.unwrap();
    robot2.put(&key, goal(4)).await.unwrap();
    let delivered = wait_until(Duration::from_secs(5), || !got.all().is_empty());
    assert!(
        delivered,
        "the robot's own goal was not delivered:\n{}",
        router.proc.log()
    );
    tokio::time::sleep(Duration::from_millis(500)).await;
    let ids: Vec<u64> = got.all().iter().map(|g| g.goal_id).collect();
    assert_eq!(ids, [4], "only the robot's own goal may arrive");

    // The planner may publish a robot's plan (received by the robot), and users may query.
    let plans: Arc<Mutex<usize>> = Arc::default();
    let p = plans.clone();
    let _sub2 = robot
        .declare_subscriber(keys::robot_plan("go1").unwrap())
        .callback(move |_| *p.lock().unwrap() += 1)
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let err = vitastar_proto::RobotPlan::err(
        "go1",
        4,
        vitastar_proto::ErrorReply::new(vitastar_proto::ErrorCode::NoValidPath, "x"),
    );
    planner
        .put(keys::robot_plan("go1").unwrap(), encode(&err).unwrap())
        .await
        .unwrap();
    assert!(
        wait_until(Duration::from_secs(5), || *plans.lock().unwrap() == 1),
        "the planner's plan did not reach the robot"
    );

    let q = planner.declare_queryable(keys::PLAN).await.unwrap();
    let server = tokio::spawn(async move {
        let query = q.recv_async().await.unwrap();
        query
            .reply(query.key_expr().clone(), b"pong".to_vec())
            .await
            .unwrap();
    });
    tokio::time::sleep(Duration::from_millis(300)).await;
    let replies = user
        .get(keys::PLAN)
        .timeout(Duration::from_secs(5))
        .await
        .unwrap();
    let r = replies.recv_async().await.expect("the user got no reply");
    assert_eq!(r.result().unwrap().payload().to_bytes().as_ref(), b"pong");
    server.await.unwrap();
}
