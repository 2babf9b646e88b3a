//! The deployment files are valid: every Zenoh JSON5 config under deploy/zenoh loads, and
//! deploy/docker-compose.yml (alone and with the TLS override) passes `docker-compose config`
//! (docker-compose from scripts/install-zenoh.sh; the test fails if it is missing), secure by
//! default: the router runs the access-control file and every service its own identity.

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
        n >= 3,
        "expected the open router, its client and the ACL router, found {n}"
    );
}

/// `docker-compose config` of the compose file with `overrides`, parsed.
fn compose_config(overrides: &[&str]) -> serde_yaml::Value {
    let mut cmd = Command::new("docker-compose");
    cmd.arg("-f")
        .arg(workspace_root().join("deploy/docker-compose.yml"));
    for o in overrides {
        cmd.arg("-f").arg(workspace_root().join("deploy").join(o));
    }
    let out = run_ok(
        cmd.arg("config"),
        "docker-compose missing: run scripts/install-zenoh.sh",
        "docker-compose config failed",
    );
    serde_yaml::from_slice(&out.stdout).unwrap()
}

fn command_of(cfg: &serde_yaml::Value, service: &str) -> Vec<String> {
    cfg["services"][service]["command"]
        .as_sequence()
        .unwrap_or_else(|| panic!("{service} has no command"))
        .iter()
        .map(|c| c.as_str().unwrap().to_string())
        .collect()
}

/// The identity each compose service connects as.
const IDENTITIES: [(&str, &str); 5] = [
    ("map-ingest", "map-ingest"),
    ("astar-search", "astar-search"),
    ("guidance-cpu", "guidance-inference"),
    ("guidance-gpu", "guidance-inference"),
    ("mock-robot", "mock"),
];

#[test]
fn compose_file_is_secure_by_default_and_has_the_profiles() {
    let cfg = compose_config(&[]);
    let services = cfg["services"].as_mapping().unwrap();
    let profiles = |name: &str| -> Vec<String> {
        cfg["services"][name]["profiles"]
            .as_sequence()
            .map(|v| v.iter().map(|p| p.as_str().unwrap().to_string()).collect())
            .unwrap_or_default()
    };
    for (s, want) in [
        ("router", &["router", "standalone"][..]),
        ("map-ingest", &["gpu-box", "standalone"]),
        ("astar-search", &["gpu-box", "standalone"]),
        ("guidance-cpu", &["standalone"]),
        ("guidance-gpu", &["gpu-box"]),
        ("mock-robot", &["onboard", "standalone"]),
    ] {
        assert_eq!(profiles(s), want, "{s}");
    }
    // Nothing waits for a service of another profile (another host): every service retries
    // its router itself.
    for (name, svc) in services {
        assert!(
            svc["depends_on"].is_null()
                || svc["depends_on"].as_mapping().is_some_and(|m| m.is_empty())
                || svc["depends_on"]
                    .as_sequence()
                    .is_some_and(|m| m.is_empty()),
            "{name:?} depends on {:?}",
            svc["depends_on"]
        );
    }
    // The services of the hosts without the router connect to VITASTAR_ROUTER.
    for s in [
        "map-ingest",
        "astar-search",
        "guidance-cpu",
        "guidance-gpu",
        "mock-robot",
    ] {
        let cmd = command_of(&cfg, s);
        assert!(
            cmd.windows(2).any(|w| w == ["-e", "tcp/router:7447"]),
            "{s}: {cmd:?} does not connect to the router of VITASTAR_ROUTER"
        );
    }
    assert_eq!(services.len(), 6);
    // The router runs the access-control file, which authenticates everyone and denies by
    // default.
    assert_eq!(
        command_of(&cfg, "router"),
        [
            "vitastar-router",
            "-c",
            "/etc/vitastar/zenoh/router-acl.json5"
        ]
    );
    let acl = workspace_root().join("deploy/zenoh/router-acl.json5");
    let router = vitastar_e2e::zenoh::Config::from_file(&acl).unwrap();
    assert_eq!(router.get_json("access_control/enabled").unwrap(), "true");
    assert_eq!(
        router
            .get_json("access_control/default_permission")
            .unwrap(),
        r#""deny""#
    );
    assert_eq!(
        router
            .get_json("transport/auth/usrpwd/dictionary_file")
            .unwrap(),
        r#""/etc/vitastar/credentials/users.txt""#
    );
    let identities = vitastar_svc::credentials::identities(&acl).unwrap();
    for (service, identity) in IDENTITIES {
        assert!(identities.iter().any(|i| i == identity), "{identity}");
        let cmd = command_of(&cfg, service);
        let conf = format!("/etc/vitastar/credentials/{identity}.json5");
        assert!(
            cmd.windows(2).any(|w| w == ["-c", conf.as_str()]),
            "{service}: {cmd:?} does not connect as {identity}"
        );
    }
    for (name, svc) in services {
        let name = name.as_str().unwrap();
        let test: Vec<&str> = svc["healthcheck"]["test"]
            .as_sequence()
            .unwrap_or_else(|| panic!("{name} has no healthcheck"))
            .iter()
            .map(|c| c.as_str().unwrap())
            .collect();
        assert!(
            test.windows(2)
                .any(|w| w == ["-c", "/etc/vitastar/credentials/user.json5"]),
            "{name}'s healthcheck does not authenticate: {test:?}"
        );
    }
}

#[test]
fn compose_tls_override_names_every_identity_by_its_certificate() {
    let cfg = compose_config(&["docker-compose.tls.yml"]);
    let router = command_of(&cfg, "router").join(" ");
    for part in [
        "-c /etc/vitastar/zenoh/router-acl.json5",
        r#"listen/endpoints:["tls/0.0.0.0:7447"]"#,
        "transport/auth/usrpwd/dictionary_file:null",
        "enable_mtls: true",
        "/etc/vitastar/tls/router.pem",
    ] {
        assert!(router.contains(part), "router: {router} lacks {part}");
    }
    for (service, identity) in IDENTITIES {
        let cmd = command_of(&cfg, service);
        let conf = format!("/etc/vitastar/tls/{identity}.json5");
        assert!(
            cmd.windows(2).any(|w| w == ["-c", conf.as_str()]),
            "{service}: {cmd:?} does not connect as {identity}"
        );
    }
    let mounts = serde_yaml::to_string(&cfg["services"]["astar-search"]["volumes"]).unwrap();
    assert!(mounts.contains("/etc/vitastar/tls"), "{mounts}");
}

/// `vitastar up --profile P` starts exactly the services of compose profile P (compose names
/// guidance-inference `guidance-cpu`/`guidance-gpu`), and the robot's profile holds no search.
#[test]
fn up_profiles_match_the_compose_profiles() {
    vitastar_e2e::build_workspace().unwrap();
    let cfg = compose_config(&[]);
    let services = cfg["services"].as_mapping().unwrap();
    for profile in ["standalone", "router", "gpu-box", "onboard"] {
        let mut compose: Vec<String> = services
            .iter()
            .filter(|(_, svc)| {
                svc["profiles"]
                    .as_sequence()
                    .is_some_and(|p| p.iter().any(|p| p.as_str() == Some(profile)))
            })
            .map(|(name, _)| {
                let name = name.as_str().unwrap();
                if name.starts_with("guidance-") {
                    "guidance-inference".to_string()
                } else {
                    name.to_string()
                }
            })
            .collect();
        compose.sort();
        let out = run_ok(
            Command::new(vitastar_e2e::bin_path("vitastar"))
                .args(["up", "--profile", profile, "--dry-run"])
                .arg("--model")
                .arg(vitastar_e2e::model_path("vit").unwrap()),
            "cannot run vitastar",
            "vitastar up --dry-run failed",
        );
        let mut up: Vec<String> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect();
        up.sort();
        assert_eq!(up, compose, "profile {profile}");
    }
    // The robot link carries no guidance: the search runs next to guidance-inference.
    let onboard = run_ok(
        Command::new(vitastar_e2e::bin_path("vitastar")).args([
            "up",
            "--profile",
            "onboard",
            "--dry-run",
        ]),
        "cannot run vitastar",
        "vitastar up --dry-run failed",
    );
    assert_eq!(
        String::from_utf8_lossy(&onboard.stdout).trim(),
        "mock-robot"
    );
}

/// The flags of one profile refused in another, with exit code 2 and the reason.
#[test]
fn up_profile_flag_errors_are_usage_errors() {
    vitastar_e2e::build_workspace().unwrap();
    for (args, says) in [
        (
            &["--profile", "router", "-e", "tcp/10.0.0.1:7447"][..],
            "-e/--connect is for the profiles without a router",
        ),
        (
            &["--profile", "gpu-box", "-l", "tcp/127.0.0.1:7447"],
            "runs no router",
        ),
        (
            &["--profile", "router", "-l", "tcp/0.0.0.0:7447"],
            "loopback only",
        ),
        (
            &["--profile", "onboard", "--no-mock-robot"],
            "nothing to start",
        ),
        (&["--profile", "laptop"], "invalid value"),
    ] {
        let out = Command::new(vitastar_e2e::bin_path("vitastar"))
            .arg("up")
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // --secure on a host without the router needs the router host's credentials.
    let dir = vitastar_e2e::TempDir::new("up-creds");
    let out = Command::new(vitastar_e2e::bin_path("vitastar"))
        .args([
            "up",
            "--profile",
            "onboard",
            "--secure",
            "-e",
            "tcp/127.0.0.1:9",
        ])
        .arg("--state-dir")
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no credentials for `mock`"), "{err}");
}
