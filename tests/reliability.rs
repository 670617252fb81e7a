//! Reliability of the C ABI (issue 5), through C programs in `ffi_tests/reliability/` built
//! against the freshly built `libkps.so`:
//!
//! * **Sanitizers**: `ffi_tests/test_api.c` and `ffi_tests/test_solve.c` built with
//!   `gcc -fsanitize=address,undefined -fno-omit-frame-pointer -g` and run with
//!   `ASAN_OPTIONS=detect_leaks=1:abort_on_error=1`, `UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1`
//!   (LeakSanitizer included). Every sanitized executable is checked to really carry the
//!   runtimes (`ldd` shows libasan/libubsan, the binary references `__asan_init`), and canary
//!   programs prove ASan, UBSan and valgrind do report a planted bug with these options.
//! * **valgrind memcheck** (`--error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite`):
//!   `test_api` in full, and bounded runs of both fuzzers (valgrind also sees memory errors
//!   inside the uninstrumented Rust library). A missing valgrind is a test failure.
//! * **Fuzzing** (seeded, time-bounded; `KPS_FUZZ_SECONDS` sets a longer budget per fuzzer):
//!   `fuzz_design.c` (structure-aware mutations of `designs/*.json` through
//!   `kps_design_from_json`) and `fuzz_api.c` (random call sequences with live, freed, foreign,
//!   NULL and garbage handles, wrong lengths, NaN parameters, re-entrant callbacks), both under
//!   ASan + UBSan with a per-case hang limit.
//! * **Concurrency** (`test_threads.c`, pthreads, under ASan + UBSan), **state safety**
//!   (`test_state.c`) and **determinism across processes** (`solve_hash.c`, run as separate
//!   processes with different environments and heap layouts, with and without ASan).
//!
//! The library is rebuilt first (`cargo build --lib`, as in `tests/ffi_harness.rs`: `cargo test`
//! leaves the cdylib stale) and then **copied** into a private directory
//! `target/ffi_tests/<profile>/reliability/lib` (as `libkps.so` and the soname `libkps.so.0`), so
//! that a concurrent rebuild by someone else cannot swap the library between the processes this
//! test compares. Run with `cargo test --release --test reliability -- --nocapture` to see the
//! counts and timings. `KPS_STRICT=0` turns checks for known library bugs (and fuzzer hangs) into
//! printed findings.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;
use common::cdylib;
use common::process::{show, tail};

struct Setup {
    /// Private copy of the library: `libkps.so` and `libkps.so.MAJOR`.
    lib_dir: PathBuf,
    /// Compiled programs and fuzzer work files.
    out_dir: PathBuf,
}

fn setup() -> &'static Setup {
    static SETUP: OnceLock<Setup> = OnceLock::new();
    SETUP.get_or_init(|| {
        let (profile_dir, lib) = cdylib::fresh_library();
        let profile = profile_dir
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let out_dir = profile_dir
            .parent()
            .expect("profile dir has a parent")
            .join("ffi_tests")
            .join(&profile)
            .join("reliability");
        let lib_dir = out_dir.join("lib");
        std::fs::create_dir_all(&lib_dir)
            .expect("create target/ffi_tests/<profile>/reliability/lib");
        let soname = format!("libkps.so.{}", env!("CARGO_PKG_VERSION_MAJOR"));
        // A snapshot of the library for the whole run (written under a temporary name, then renamed).
        let tmp = lib_dir.join(format!(".libkps.so.{}", std::process::id()));
        std::fs::copy(&lib, &tmp)
            .unwrap_or_else(|e| panic!("copy {} -> {}: {e}", lib.display(), tmp.display()));
        std::fs::rename(&tmp, lib_dir.join("libkps.so")).expect("rename the library copy");
        // The soname link, replaced atomically (another run of this test may share the directory).
        let link = lib_dir.join(&soname);
        let tmp_link = lib_dir.join(format!(".{soname}.{}", std::process::id()));
        let _ = std::fs::remove_file(&tmp_link);
        std::os::unix::fs::symlink("libkps.so", &tmp_link)
            .unwrap_or_else(|e| panic!("symlink {} -> libkps.so: {e}", tmp_link.display()));
        std::fs::rename(&tmp_link, &link).expect("rename the soname link");
        Setup { lib_dir, out_dir }
    })
}

use cdylib::require_tool;

/// cargo test puts target/<profile> on LD_LIBRARY_PATH; the programs must load the private copy of
/// the library from their rpath instead, so every command runs without it.
fn output(cmd: &mut Command, what: &str) -> Output {
    cmd.env_remove("LD_LIBRARY_PATH");
    cmd.output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {:?}: {e}", cmd))
}

/// Run without LD_LIBRARY_PATH (see `output`); require success; print what ran.
fn run_ok(mut cmd: Command, what: &str) -> Output {
    cmd.env_remove("LD_LIBRARY_PATH");
    common::process::run(cmd, what)
}

#[derive(Clone, Copy, PartialEq)]
enum Build {
    /// -fsanitize=address,undefined
    Sanitized,
    /// plain (for valgrind and the cross-process determinism runs)
    Plain,
}

/// Compile `source` (relative to the repository root) into `name`.
fn compile(source: &str, name: &str, build: Build) -> PathBuf {
    require_tool("gcc", &format!("compile {source}"), "apt-get install gcc");
    let s = setup();
    let root = common::root();
    let exe = s.out_dir.join(name);
    // Built under a private name and renamed into place: a concurrent run of this test in the
    // same tree never sees a half-written executable.
    let tmp = s.out_dir.join(format!(".{name}.{}", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let mut cc = Command::new("gcc");
    cc.current_dir(&root)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pthread", "-g"]);
    match build {
        Build::Sanitized => {
            cc.args([
                "-fsanitize=address,undefined",
                "-fno-omit-frame-pointer",
                "-O1",
            ]);
        }
        Build::Plain => {
            cc.arg("-O1");
        }
    }
    cc.arg("-I")
        .arg(root.join("include"))
        .arg(root.join(source))
        .arg(format!("-L{}", s.lib_dir.display()))
        .arg("-lkps")
        .arg("-lm")
        .arg(format!("-Wl,-rpath,{}", s.lib_dir.display()))
        // DT_RPATH, not DT_RUNPATH: the private copy wins even where LD_LIBRARY_PATH is set.
        .arg("-Wl,--disable-new-dtags")
        .arg("-o")
        .arg(&tmp);
    let o = output(&mut cc, &format!("compiling {source}"));
    assert!(
        o.status.success(),
        "compiling {source} failed\n{}",
        show(&cc, &o)
    );
    assert!(
        tmp.is_file(),
        "gcc produced no executable {}",
        tmp.display()
    );
    std::fs::rename(&tmp, &exe)
        .unwrap_or_else(|e| panic!("rename {} -> {}: {e}", tmp.display(), exe.display()));
    assert_private_lib(&exe);
    if build == Build::Sanitized {
        assert_sanitized(&exe);
    }
    exe
}

/// The executable loads the private copy of libkps (checked with `ldd` in the environment the
/// programs run in).
fn assert_private_lib(exe: &Path) {
    if let Ok(o) = Command::new("ldd")
        .arg(exe)
        .env_remove("LD_LIBRARY_PATH")
        .output()
    {
        let text = String::from_utf8_lossy(&o.stdout);
        let lib_dir = setup().lib_dir.display().to_string();
        assert!(
            text.lines()
                .any(|l| l.contains("libkps.so") && l.contains(&lib_dir)),
            "ldd {} does not resolve libkps from {lib_dir}:\n{text}",
            exe.display()
        );
    }
}

/// The executable really carries ASan and UBSan: it references their runtimes and `ldd` resolves
/// libasan and libubsan.
fn assert_sanitized(exe: &Path) {
    let bytes = std::fs::read(exe).expect("read the executable");
    let has = |needle: &[u8]| bytes.windows(needle.len()).any(|w| w == needle);
    assert!(
        has(b"__asan_init"),
        "{} does not reference __asan_init: AddressSanitizer is not linked",
        exe.display()
    );
    assert!(
        has(b"__ubsan_handle_"),
        "{} references no __ubsan_handle_*: UndefinedBehaviorSanitizer is not linked",
        exe.display()
    );
    let o = Command::new("ldd")
        .arg(exe)
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .unwrap_or_else(|e| panic!("ldd is needed to check that the sanitizers are linked: {e}"));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("libasan.so"),
        "ldd {} shows no libasan:\n{text}",
        exe.display()
    );
    assert!(
        text.contains("libubsan.so"),
        "ldd {} shows no libubsan:\n{text}",
        exe.display()
    );
}

/// A command running a sanitized program with the sanitizer options (and the LeakSanitizer
/// suppressions file, if there is one).
fn sanitized_cmd(exe: &Path) -> Command {
    let mut cmd = Command::new(exe);
    let supp = common::root().join("ffi_tests/reliability/lsan.supp");
    if supp.is_file() {
        cmd.env(
            "LSAN_OPTIONS",
            format!("suppressions={}:print_suppressions=1", supp.display()),
        );
    }
    cmd.env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1")
        .env("UBSAN_OPTIONS", "halt_on_error=1:print_stacktrace=1")
        .current_dir(&setup().out_dir);
    cmd
}

fn valgrind_cmd(exe: &Path) -> Command {
    require_tool(
        "valgrind",
        "run the C harness under valgrind memcheck",
        "apt-get install valgrind",
    );
    let mut cmd = Command::new("valgrind");
    cmd.args([
        "--error-exitcode=1",
        "--leak-check=full",
        "--errors-for-leak-kinds=definite",
    ])
    .arg(exe)
    .current_dir(&setup().out_dir);
    cmd
}

fn stdout_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Assert that a harness printed its summary with zero failures.
fn assert_summary(what: &str, o: &Output, pattern: &str) {
    let out = stdout_of(o);
    assert!(
        out.lines().any(|l| l.contains(pattern)),
        "{what}: no summary line containing {pattern:?}:\n{}",
        tail(&out, 8000)
    );
}

/// Fuzzer work directory.
fn work_dir() -> String {
    let d = setup().out_dir.join("fuzz");
    std::fs::create_dir_all(&d).expect("create the fuzz work directory");
    d.display().to_string()
}

// ------------------------------------------------------------------------------------------------
// 1. Sanitizers
// ------------------------------------------------------------------------------------------------

#[test]
fn sanitizers_catch_planted_bugs() {
    let asan = compile(
        "ffi_tests/reliability/canary_asan.c",
        "canary_asan",
        Build::Sanitized,
    );
    let mut cmd = sanitized_cmd(&asan);
    let o = output(&mut cmd, "canary_asan");
    let err = stderr_of(&o);
    assert!(
        !o.status.success() && err.contains("AddressSanitizer: heap-buffer-overflow"),
        "AddressSanitizer did not report the planted heap overflow\n{}",
        show(&cmd, &o)
    );
    let ubsan = compile(
        "ffi_tests/reliability/canary_ubsan.c",
        "canary_ubsan",
        Build::Sanitized,
    );
    let mut cmd = sanitized_cmd(&ubsan);
    let o = output(&mut cmd, "canary_ubsan");
    let err = stderr_of(&o);
    assert!(
        !o.status.success() && err.contains("signed integer overflow"),
        "UndefinedBehaviorSanitizer did not stop on the planted signed overflow\n{}",
        show(&cmd, &o)
    );
    println!(
        "ASan reported the planted heap overflow, UBSan stopped on the planted signed overflow"
    );
}

#[test]
fn asan_ubsan_test_api() {
    let exe = compile("ffi_tests/test_api.c", "test_api_asan", Build::Sanitized);
    let mut cmd = sanitized_cmd(&exe);
    cmd.arg(common::root());
    let o = run_ok(cmd, "test_api under ASan + UBSan + LSan");
    assert_summary("test_api (ASan)", &o, " checks, 0 failures");
}

#[test]
fn asan_ubsan_test_solve() {
    let exe = compile(
        "ffi_tests/test_solve.c",
        "test_solve_asan",
        Build::Sanitized,
    );
    let mut cmd = sanitized_cmd(&exe);
    cmd.arg(common::root());
    let o = run_ok(cmd, "test_solve under ASan + UBSan + LSan");
    assert_summary("test_solve (ASan)", &o, " checks, 0 failures");
}

/// The sensitivity (a sample of S's columns), inverse-design, forward-edit and fabrication
/// harnesses under the sanitizers.
#[test]
fn asan_ubsan_test_sensitivity_and_inverse() {
    for (src, name) in [
        ("ffi_tests/test_sensitivity.c", "test_sensitivity_asan"),
        ("ffi_tests/test_inverse.c", "test_inverse_asan"),
        ("ffi_tests/test_edit.c", "test_edit_asan"),
        ("ffi_tests/test_fabrication.c", "test_fabrication_asan"),
    ] {
        let exe = compile(src, name, Build::Sanitized);
        let mut cmd = sanitized_cmd(&exe);
        cmd.arg(common::root()).env("KPS_QUICK", "1");
        let o = run_ok(cmd, &format!("{src} under ASan + UBSan + LSan"));
        assert_summary(name, &o, " checks, 0 failures");
    }
}

#[test]
fn valgrind_test_api() {
    // The canary first: these options do turn an invalid read and a definite leak into a failure.
    let canary = compile(
        "ffi_tests/reliability/canary_valgrind.c",
        "canary_valgrind",
        Build::Plain,
    );
    let mut cmd = valgrind_cmd(&canary);
    let o = output(&mut cmd, "valgrind canary");
    let err = stderr_of(&o);
    assert!(
        o.status.code() == Some(1)
            && err.contains("Invalid read")
            && err.contains("definitely lost: 100 bytes"),
        "valgrind did not fail on the planted invalid read and definite leak\n{}",
        show(&cmd, &o)
    );
    let exe = compile("ffi_tests/test_api.c", "test_api_plain", Build::Plain);
    let mut cmd = valgrind_cmd(&exe);
    cmd.arg(common::root());
    let o = run_ok(cmd, "test_api under valgrind memcheck");
    assert_summary("test_api (valgrind)", &o, " checks, 0 failures");
    let err = stderr_of(&o);
    assert!(
        err.contains("ERROR SUMMARY: 0 errors"),
        "valgrind reported errors:\n{}",
        tail(&err, 20000)
    );
    assert!(
        err.contains("definitely lost: 0 bytes") || err.contains("no leaks are possible"),
        "valgrind reported definite leaks:\n{}",
        tail(&err, 20000)
    );
}

/// Bounded runs of both fuzzers under valgrind (forked children run under valgrind too; a memory
/// error or definite leak in a child fails the run). Hangs are left to the ASan fuzz tests.
#[test]
fn valgrind_fuzzers() {
    let dir = work_dir();
    for (src, name, secs) in [
        ("ffi_tests/reliability/fuzz_api.c", "fuzz_api_plain", "15"),
        (
            "ffi_tests/reliability/fuzz_design.c",
            "fuzz_design_plain",
            "15",
        ),
    ] {
        let exe = compile(src, name, Build::Plain);
        let mut cmd = valgrind_cmd(&exe);
        cmd.arg(common::root())
            .arg(&dir)
            .env("KPS_FUZZ_SECONDS", secs)
            .env("KPS_FUZZ_TIME_SCALE", "40")
            .env("KPS_STRICT", "0");
        let o = run_ok(
            cmd,
            &format!("{name} under valgrind memcheck ({secs} s budget)"),
        );
        let err = stderr_of(&o);
        assert!(
            !err.contains("ERROR SUMMARY: ")
                || err
                    .lines()
                    .filter(|l| l.contains("ERROR SUMMARY: "))
                    .all(|l| l.contains("ERROR SUMMARY: 0 errors")),
            "valgrind reported errors in {name}:\n{}",
            tail(&err, 20000)
        );
        assert_summary(name, &o, " 0 failures");
    }
}

// ------------------------------------------------------------------------------------------------
// 2. Fuzzing
// ------------------------------------------------------------------------------------------------

fn fuzz(src: &str, name: &str, default_secs: &str) {
    let exe = compile(src, name, Build::Sanitized);
    let mut cmd = sanitized_cmd(&exe);
    cmd.arg(common::root()).arg(work_dir());
    let secs = std::env::var("KPS_FUZZ_SECONDS").unwrap_or_else(|_| default_secs.to_string());
    cmd.env("KPS_FUZZ_SECONDS", &secs);
    for var in ["KPS_FUZZ_SEED", "KPS_STRICT", "KPS_FUZZ_LOAD_LIMIT"] {
        if let Ok(v) = std::env::var(var) {
            cmd.env(var, v);
        }
    }
    let o = run_ok(cmd, &format!("{name} (ASan + UBSan, {secs} s budget)"));
    let strict = std::env::var("KPS_STRICT")
        .map(|v| v != "0")
        .unwrap_or(true);
    assert_summary(
        name,
        &o,
        if strict {
            " 0 failures, 0 hangs, 0 crashes, 0 exit failures"
        } else {
            " 0 failures, "
        },
    );
}

#[test]
fn fuzz_design_loader() {
    fuzz("ffi_tests/reliability/fuzz_design.c", "fuzz_design", "40");
}

#[test]
fn fuzz_api_sequences() {
    fuzz("ffi_tests/reliability/fuzz_api.c", "fuzz_api", "30");
}

// ------------------------------------------------------------------------------------------------
// 3-5. Concurrency, state safety, determinism
// ------------------------------------------------------------------------------------------------

#[test]
fn concurrency_pthreads() {
    let exe = compile(
        "ffi_tests/reliability/test_threads.c",
        "test_threads_asan",
        Build::Sanitized,
    );
    let mut cmd = sanitized_cmd(&exe);
    cmd.arg(common::root());
    let o = run_ok(cmd, "test_threads (pthreads, ASan + UBSan)");
    assert_summary("test_threads", &o, " checks, 0 failures");
}

#[test]
fn state_safety() {
    let exe = compile(
        "ffi_tests/reliability/test_state.c",
        "test_state_asan",
        Build::Sanitized,
    );
    let mut cmd = sanitized_cmd(&exe);
    cmd.arg(common::root());
    if let Ok(v) = std::env::var("KPS_STRICT") {
        cmd.env("KPS_STRICT", v);
    }
    let o = run_ok(cmd, "test_state (ASan + UBSan)");
    assert_summary("test_state", &o, " checks, 0 failures");
}

#[test]
fn determinism_across_processes() {
    let plain = compile(
        "ffi_tests/reliability/solve_hash.c",
        "solve_hash",
        Build::Plain,
    );
    let asan = compile(
        "ffi_tests/reliability/solve_hash.c",
        "solve_hash_asan",
        Build::Sanitized,
    );
    let line = |o: &Output| -> String {
        stdout_of(o)
            .lines()
            .find(|l| l.starts_with("solve_hash "))
            .unwrap_or_else(|| panic!("no solve_hash line in:\n{}", stdout_of(o)))
            .to_string()
    };
    // 1: plain, solving twice in the process
    let mut a = Command::new(&plain);
    a.arg(common::root())
        .arg("disk-cross.json")
        .arg("twice")
        .current_dir(&setup().out_dir);
    let oa = run_ok(a, "solve_hash run 1 (two solves in one process)");
    assert!(stdout_of(&oa).contains("in-process repeat: identical"));
    // 2: plain, another process with a different environment, heap perturbation and stack offset
    let mut b = Command::new(&plain);
    b.arg(common::root())
        .arg("disk-cross.json")
        .current_dir(&setup().out_dir)
        .env("MALLOC_PERTURB_", "165")
        .env("MALLOC_ARENA_MAX", "1")
        .env("KPS_PADDING", "x".repeat(4097));
    let ob = run_ok(b, "solve_hash run 2 (separate process, perturbed heap)");
    // 3: ASan build (different allocator and memory layout)
    let mut c = sanitized_cmd(&asan);
    c.arg(common::root()).arg("disk-cross.json");
    let oc = run_ok(c, "solve_hash run 3 (separate process, ASan allocator)");
    let (la, lb, lc) = (line(&oa), line(&ob), line(&oc));
    println!("run 1: {la}\nrun 2: {lb}\nrun 3: {lc}");
    assert_eq!(la, lb, "two processes solving disk-cross differ");
    assert_eq!(
        la, lc,
        "the ASan-built process solving disk-cross differs from the plain one"
    );
}
