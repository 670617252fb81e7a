//! Runs the C-ABI harnesses against the freshly built shared library:
//!
//! * `ffi_tests/test_api.c` (handles, designs, scene queries) and `ffi_tests/test_solve.c`
//!   (solve, step, cancel, forward edits, OBJ/PLY export, the elastica), `ffi_tests/test_fabrication.c`
//!   (print paths, print sheet), each compiled as C11 with
//!   gcc and as C++17 with g++, then run with the repository root as its argument;
//! * `ffi_tests/test_cpp.cpp`, the C++17 wrapper `include/kps.hpp` (g++ -Wpedantic);
//! * `ffi_tests/test_ctypes.py`, run with python3 (ctypes, dlopen of `libkps.so`).
//!
//! The library is `libkps.so` next to this test executable (the parent of its `deps`
//! directory). `cargo test` builds the library target as an rlib only, so the setup first runs
//! `cargo build --lib` for the same profile to make the cdylib current. Missing gcc, g++ or python3 is a test FAILURE, not a skip: the C ABI is
//! the product. Run with `cargo test --release --test ffi_harness`.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

mod common;
use common::cdylib;
use common::process::run;

/// Where the compiled harnesses go and the library they load.
struct Setup {
    /// `target/<profile>`: holds the freshly built `libkps.so`.
    profile_dir: PathBuf,
    /// `target/<profile>/libkps.so`.
    lib: PathBuf,
    /// `target/ffi_tests/<profile>`: compiled harnesses.
    out_dir: PathBuf,
    /// `target/ffi_tests/<profile>/lib`: `libkps.so.MAJOR` → the fresh library (the soname the
    /// executables record as NEEDED; cargo does not create it).
    rpath_dir: PathBuf,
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
        let target_dir = profile_dir.parent().expect("profile dir has a parent");
        let out_dir = target_dir.join("ffi_tests").join(&profile);
        let rpath_dir = out_dir.join("lib");
        std::fs::create_dir_all(&rpath_dir).expect("create target/ffi_tests");
        let soname = format!("libkps.so.{}", env!("CARGO_PKG_VERSION_MAJOR"));
        let link = rpath_dir.join(&soname);
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&lib, &link)
            .unwrap_or_else(|e| panic!("symlink {} -> {}: {e}", link.display(), lib.display()));
        Setup {
            profile_dir,
            lib,
            out_dir,
            rpath_dir,
        }
    })
}

/// Fail clearly when a compiler or python3 is not installed.
fn require_tool(tool: &str, purpose: &str) {
    cdylib::require_tool(tool, purpose, "e.g. apt-get install gcc g++ python3");
}

/// Compile `ffi_tests/<source>` with `compiler` and `lang_flags` into `name`, then run it.
fn build_and_run_c(compiler: &str, lang_flags: &[&str], source: &str, name: &str) {
    build_and_run_c_env(compiler, lang_flags, source, name, &[]);
}

/// As `build_and_run_c`, with extra environment variables for the run.
fn build_and_run_c_env(
    compiler: &str,
    lang_flags: &[&str],
    source: &str,
    name: &str,
    env: &[(&str, &str)],
) {
    require_tool(compiler, &format!("compile ffi_tests/{source}"));
    let s = setup();
    let root = common::root();
    let exe = s.out_dir.join(name);
    let _ = std::fs::remove_file(&exe);
    let mut cc = Command::new(compiler);
    cc.current_dir(&root)
        .args(lang_flags)
        .args(["-Wall", "-Wextra", "-Werror"])
        .arg("-I")
        .arg(root.join("include"))
        .arg(root.join("ffi_tests").join(source))
        .arg("-x")
        .arg("none")
        .arg(format!("-L{}", s.profile_dir.display()))
        .arg("-lkps")
        .arg("-lm")
        .arg(format!("-Wl,-rpath,{}", s.rpath_dir.display()))
        .arg(format!("-Wl,-rpath,{}", s.profile_dir.display()))
        .arg("-o")
        .arg(&exe);
    run(cc, &format!("compiling {source} with {compiler}"));
    assert!(
        exe.is_file(),
        "{compiler} produced no executable {}",
        exe.display()
    );

    let mut t = Command::new(&exe);
    t.arg(&root)
        .current_dir(&s.out_dir)
        .envs(env.iter().copied());
    let o = run(t, &format!("{name} ({source} built with {compiler})"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(" checks, 0 failures"),
        "{name}: no summary line with 0 failures in its output:\n{stdout}"
    );
}

#[test]
fn cpp_wrapper_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-std=c++17", "-Wpedantic"],
        "test_cpp.cpp",
        "test_cpp_cxx17",
    );
}

#[test]
fn c_api_harness_gcc_c11() {
    build_and_run_c("gcc", &["-std=c11"], "test_api.c", "test_api_c11");
}

#[test]
fn c_api_harness_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_api.c",
        "test_api_cxx17",
    );
}

#[test]
fn c_solve_harness_gcc_c11() {
    build_and_run_c("gcc", &["-std=c11"], "test_solve.c", "test_solve_c11");
}

#[test]
fn c_solve_harness_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_solve.c",
        "test_solve_cxx17",
    );
}

#[test]
fn c_sensitivity_harness_gcc_c11() {
    build_and_run_c(
        "gcc",
        &["-std=c11"],
        "test_sensitivity.c",
        "test_sensitivity_c11",
    );
}

#[test]
fn c_inverse_harness_gcc_c11() {
    build_and_run_c("gcc", &["-std=c11"], "test_inverse.c", "test_inverse_c11");
}

#[test]
fn c_inverse_harness_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_inverse.c",
        "test_inverse_cxx17",
    );
}

#[test]
fn c_fabrication_harness_gcc_c11() {
    build_and_run_c(
        "gcc",
        &["-std=c11"],
        "test_fabrication.c",
        "test_fabrication_c11",
    );
}

#[test]
fn c_fabrication_harness_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_fabrication.c",
        "test_fabrication_cxx17",
    );
}

#[test]
fn c_edit_harness_gcc_c11() {
    build_and_run_c("gcc", &["-std=c11"], "test_edit.c", "test_edit_c11");
}

#[test]
fn c_edit_harness_gxx_cxx17() {
    build_and_run_c(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_edit.c",
        "test_edit_cxx17",
    );
}

/// The C++17 build runs a sample of the S columns (the C11 run checks all of them).
#[test]
fn c_sensitivity_harness_gxx_cxx17() {
    build_and_run_c_env(
        "g++",
        &["-x", "c++", "-std=c++17"],
        "test_sensitivity.c",
        "test_sensitivity_cxx17",
        &[("KPS_QUICK", "1")],
    );
}

#[test]
fn python_ctypes_harness() {
    require_tool("python3", "run ffi_tests/test_ctypes.py");
    let s = setup();
    let root = common::root();
    let mut py = Command::new("python3");
    py.arg(root.join("ffi_tests/test_ctypes.py"))
        .arg(&s.lib)
        .arg(&root)
        .current_dir(&root)
        .env("PYTHONDONTWRITEBYTECODE", "1");
    let o = run(py, "python3 ffi_tests/test_ctypes.py");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("\nOK"),
        "test_ctypes.py did not report OK:\n{stderr}"
    );
}

/// examples_c/inverse_edit.c (the drag example): builds, runs a 10 mm corner drag on the
/// square frame, reports a target and a result that lowered the objective, writes 3 OBJ and a
/// 3-panel PNG.
#[test]
fn inverse_edit_example_runs() {
    require_tool("gcc", "compile examples_c/inverse_edit.c");
    let s = setup();
    let root = common::root();
    let exe = s.out_dir.join("inverse_edit_example");
    let mut cc = Command::new("gcc");
    cc.current_dir(&root)
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg(root.join("examples_c").join("inverse_edit.c"))
        .arg(format!("-L{}", s.profile_dir.display()))
        .args(["-lkps", "-lm"])
        .arg(format!("-Wl,-rpath,{}", s.rpath_dir.display()))
        .arg("-o")
        .arg(&exe);
    run(cc, "compiling examples_c/inverse_edit.c");
    let out = s.out_dir.join("inverse_edit_out");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let mut t = Command::new(&exe);
    t.arg(root.join("designs").join("square-frame.json"))
        .arg(&out)
        .arg("10");
    let o = run(t, "inverse_edit example");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("target (eq. 7)") && stdout.contains("result (eq. 8): KPS_OK"),
        "{stdout}"
    );
    for f in ["before.obj", "target.obj", "after.obj"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let png = std::fs::read(out.join("inverse_edit.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 3 * 360);
}

/// examples_c/modes.c (the mode-strip program): builds, runs on disk-cross, writes a PNG
/// of the right size and OBJ files with one `v` line per scene vertex, ± shapes differing.
#[test]
fn modes_example_writes_obj_files_and_a_png_strip() {
    require_tool("gcc", "compile examples_c/modes.c");
    let s = setup();
    let root = common::root();
    let exe = s.out_dir.join("modes_example");
    let mut cc = Command::new("gcc");
    cc.current_dir(&root)
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg(root.join("examples_c").join("modes.c"))
        .arg(format!("-L{}", s.profile_dir.display()))
        .args(["-lkps", "-lm"])
        .arg(format!("-Wl,-rpath,{}", s.rpath_dir.display()))
        .arg("-o")
        .arg(&exe);
    run(cc, "compiling examples_c/modes.c");
    let out = s.out_dir.join("modes_example_out");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let mut t = Command::new(&exe);
    t.arg(root.join("designs").join("disk-cross.json"))
        .arg(&out)
        .arg("3");
    let o = run(t, "modes example");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("mode 2: sigma"), "{stdout}");
    let png = std::fs::read(out.join("modes.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!((w, h), (3 * 360, 300));
    let design = std::fs::read_to_string(root.join("designs/disk-cross.json")).unwrap();
    let nv = kps::Scene::new(&kps::design::from_json(&design).unwrap())
        .unwrap()
        .info()
        .vertices;
    let verts = |name: &str| -> Vec<String> {
        std::fs::read_to_string(out.join(name))
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .map(String::from)
            .collect()
    };
    for i in 0..3 {
        let (p, m) = (
            verts(&format!("mode{i}_plus.obj")),
            verts(&format!("mode{i}_minus.obj")),
        );
        assert_eq!(p.len(), nv);
        assert_eq!(m.len(), nv);
        assert_ne!(p, m);
    }
}
