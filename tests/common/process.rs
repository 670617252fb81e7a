//! Running the programs the integration tests build (compilers, C harnesses, Python, CMake):
//! one way to show a command's outcome and to require its success
//! (tests/ffi_harness.rs, tests/reliability.rs, tests/packaging.rs).

use std::process::{Command, Output};
use std::time::Instant;

/// The last `max` bytes of `s` (at a character boundary): long logs keep their end, where the
/// failure is.
pub fn tail(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut i = s.len() - max;
    while !s.is_char_boundary(i) {
        i += 1;
    }
    &s[i..]
}

/// The command, its exit status and the tails of its output.
pub fn show(cmd: &Command, o: &Output) -> String {
    format!(
        "command: {:?}\nstatus: {}\n--- stdout (tail) ---\n{}\n--- stderr (tail) ---\n{}",
        cmd,
        o.status,
        tail(&String::from_utf8_lossy(&o.stdout), 12000),
        tail(&String::from_utf8_lossy(&o.stderr), 20000)
    )
}

/// Run `cmd`; panic with `show` unless it succeeds; echo what ran and its output (visible with
/// --nocapture, including findings on stderr).
pub fn run(mut cmd: Command, what: &str) -> Output {
    let t = Instant::now();
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    assert!(o.status.success(), "{what} failed\n{}", show(&cmd, &o));
    println!(
        "=== {what}: ok ({:.1} s)\n{}",
        t.elapsed().as_secs_f64(),
        tail(&String::from_utf8_lossy(&o.stdout), 12000)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !stderr.trim().is_empty() {
        println!("--- {what}: stderr ---\n{}", tail(&stderr, 12000));
    }
    o
}
