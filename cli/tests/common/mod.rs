//! Helpers shared by the `vitastar` command's test binaries.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `vitastar ARGS` (inference threads and alpha at their defaults) and returns what it did.
pub fn vitastar(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vitastar"))
        .args(args)
        .env_remove("VITASTAR_INFERENCE_THREADS")
        .env_remove("VITASTAR_ALPHA")
        .output()
        .expect("running vitastar")
}

/// Checks that a run succeeded (its stderr in the message when not) and returns it.
pub fn succeeded(out: Output) -> Output {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Checks that a run exited with `code` and returns its stderr.
pub fn failed_with(out: &Output, code: i32) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "stderr: {stderr}");
    stderr
}

/// The JSON objects printed on stdout, one per line.
pub fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l:?}: {e}")))
        .collect()
}

/// A path in this test process's scratch folder.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vitastar-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}
