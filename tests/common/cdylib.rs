//! The freshly built `libkps.so` for the tests that load it from C or Python
//! (tests/ffi_harness.rs, tests/reliability.rs).

use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>` of this test executable, after `cargo build --lib` for the same profile
/// made `libkps.so` current (`cargo test` links the rlib and leaves the cdylib stale).
/// Returns (profile directory, path of `libkps.so`).
pub fn fresh_library() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().expect("current_exe");
    let deps = exe
        .parent()
        .expect("test executable has a parent directory");
    assert_eq!(
        deps.file_name().and_then(|n| n.to_str()),
        Some("deps"),
        "expected the test executable {} to live in target/<profile>/deps",
        exe.display()
    );
    let profile_dir = deps.parent().expect("deps has a parent").to_path_buf();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = Command::new(&cargo);
    build
        .current_dir(super::root())
        .args(["build", "--lib", "--quiet"]);
    if profile_dir.file_name().and_then(|n| n.to_str()) == Some("release") {
        build.arg("--release");
    }
    let status = build.status().expect("run cargo build --lib");
    assert!(status.success(), "cargo build --lib failed");
    let lib = profile_dir.join("libkps.so");
    assert!(
        lib.is_file(),
        "the shared library {} does not exist after `cargo build --lib` (crate-type cdylib)",
        lib.display()
    );
    (profile_dir, lib)
}

/// Fail clearly (never skip) when a tool the test needs is missing; `install` says how to get
/// it (`.ci/run` installs all of them).
pub fn require_tool(tool: &str, purpose: &str, install: &str) {
    match Command::new(tool).arg("--version").output() {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "`{tool} --version` failed ({}): {tool} is required to {purpose}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!(
            "{tool} is not available ({e}); it is required to {purpose}. Install it ({install}; \
             .ci/run does) — this test does not skip"
        ),
    }
}
