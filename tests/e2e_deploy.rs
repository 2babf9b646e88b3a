//! The deployment files are valid: every Zenoh JSON5 config under deploy/zenoh loads, and
//! deploy/docker-compose.yml passes `docker-compose config` with each profile (docker-compose
//! from scripts/install-zenoh.sh; the test fails if it is missing).

use std::process::Command;

use vitastar_e2e::{run_ok, workspace_root};

#[test]
fn zenoh_configs_load() {
    let dir = workspace_root().join("deploy/zenoh");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "json5") {
            let cfg = vitastar_e2e::zenoh::Config::from_file(&p)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let mode = cfg.get_json("mode").unwrap();
            let name = p.file_name().unwrap().to_str().unwrap();
            assert_eq!(
                mode,
                if name.starts_with("router") {
                    "\"router\""
                } else if name.starts_with("peer") {
                    "\"peer\""
                } else {
                    "\"client\""
                },
                "{name}"
            );
            assert_eq!(
                cfg.get_json("scouting/multicast/enabled").unwrap(),
                "false",
                "{name}: multicast must be off"
            );
            n += 1;
        }
    }
    assert!(
        n >= 6,
        "expected the router, client, peer, ACL and TLS configs, found {n}"
    );
}

#[test]
fn compose_file_is_valid_and_has_the_profiles() {
    let compose = workspace_root().join("deploy/docker-compose.yml");
    let out = run_ok(
        Command::new("docker-compose")
            .arg("-f")
            .arg(&compose)
            .arg("config"),
        "docker-compose missing: run scripts/install-zenoh.sh",
        "docker-compose config failed",
    );
    let cfg: serde_yaml::Value = serde_yaml::from_slice(&out.stdout).unwrap();
    let services = cfg["services"].as_mapping().unwrap();
    let profiles = |name: &str| -> Vec<String> {
        cfg["services"][name]["profiles"]
            .as_sequence()
            .map(|v| v.iter().map(|p| p.as_str().unwrap().to_string()).collect())
            .unwrap_or_default()
    };
    assert!(
        profiles("router").is_empty(),
        "the router runs in every profile"
    );
    for s in ["map-ingest", "astar-search", "guidance-cpu", "mock-robot"] {
        assert_eq!(profiles(s), ["onboard"], "{s}");
    }
    assert_eq!(profiles("guidance-gpu"), ["gpu-box"]);
    assert_eq!(services.len(), 6);
    for (name, svc) in services {
        let name = name.as_str().unwrap();
        assert!(
            svc["healthcheck"]["test"].is_sequence(),
            "{name} has no healthcheck"
        );
        let cmd: Vec<&str> = svc["command"]
            .as_sequence()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap())
            .collect();
        let conf = match name {
            "router" => "/etc/vitastar/zenoh/router.json5",
            // The guidance hot path on the robot: a direct peer link.
            "astar-search" | "guidance-cpu" => "/etc/vitastar/zenoh/peer.json5",
            _ => "/etc/vitastar/zenoh/client.json5",
        };
        assert!(
            cmd.windows(2).any(|w| w == ["-c", conf]),
            "{name}: {cmd:?} does not use {conf}"
        );
    }
    // The guidance hot path shares one IPC namespace (/dev/shm) for Zenoh's shared memory.
    assert_eq!(
        cfg["services"]["astar-search"]["ipc"].as_str(),
        Some("shareable")
    );
    assert_eq!(
        cfg["services"]["guidance-cpu"]["ipc"].as_str(),
        Some("service:astar-search")
    );
    // The client config connects to the router explicitly.
    let client =
        vitastar_e2e::zenoh::Config::from_file(workspace_root().join("deploy/zenoh/client.json5"))
            .unwrap();
    assert_eq!(
        client.get_json("connect/endpoints").unwrap(),
        r#"["tcp/router:7447"]"#
    );
    // So does the peer config, which also listens for the other peer of the hot path.
    let peer =
        vitastar_e2e::zenoh::Config::from_file(workspace_root().join("deploy/zenoh/peer.json5"))
            .unwrap();
    assert_eq!(peer.get_json("mode").unwrap(), r#""peer""#);
    assert_eq!(
        peer.get_json("connect/endpoints").unwrap(),
        r#"["tcp/router:7447"]"#
    );
    assert_eq!(
        peer.get_json("listen/endpoints").unwrap(),
        r#"["tcp/0.0.0.0:7448"]"#
    );
    assert_eq!(
        peer.get_json("transport/shared_memory/enabled").unwrap(),
        "true"
    );
}
