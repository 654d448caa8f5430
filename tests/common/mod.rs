//! Shared helpers of the command-line tests.

use std::path::PathBuf;
use std::process::Command;

/// Runs the built `gearbox-sim` with `args`: (exit status, stdout, stderr).
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A path in a per-process temporary folder (created).
pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gearbox-sim-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}
