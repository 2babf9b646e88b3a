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
    for s in [
        "router",
        "map-ingest",
        "astar-search",
        "guidance-cpu",
        "mock-robot",
    ] {
        assert_eq!(profiles(s), ["onboard"], "{s}");
    }
    assert_eq!(profiles("guidance-gpu"), ["gpu-box"]);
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
