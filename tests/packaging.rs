//! Packaging (issue 9): the installed tree and its consumers, run by `cargo test --release`.
//!
//! Setup (once per run): `cargo build --release --lib` (cargo test builds only the rlib, so the
//! cdylib/staticlib would be stale), then `make install PREFIX=<temp prefix>` under
//! `target/tmp/packaging-<pid>`. Against that prefix:
//!
//! * the layout: versioned shared object with its soname links, static library, header,
//!   `kps.pc`, the CMake package;
//! * a C11 program (`examples_c/deploy.c`) built with `pkg-config --cflags --libs kps`, and the
//!   same statically linked against `libkps.a` with `pkg-config --static`;
//! * a C++17 program (`cmake/example`) built with CMake `find_package(kps)` and `kps::kps`, and
//!   with `kps::kps_static`; the package's version check;
//! * the plug-in host `examples_c/plugin_host.c` (dlopen/dlsym, no link against libkps),
//!   including its version check against a stub library;
//! * `python/test_kps.py` against the installed library, with plain lists and with NumPy;
//! * `docs/API.md` is what `docs/gen_api.py` generates from `include/kps.h`, and
//!   `docs/DESIGN_FORMAT.md` names every key the design reader accepts.
//!
//! Every program deploys designs/disk-cross.json and must report KPS_OK and a stable
//! equilibrium. Missing make, gcc, g++, pkg-config, cmake or python3 FAILS the test (`.ci/run`
//! installs them); only the NumPy half of the Python run is skipped when no python3 has NumPy.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;
use common::process::{run, show};
use common::root;

const VERSION: &str = env!("CARGO_PKG_VERSION");
const MAJOR: &str = env!("CARGO_PKG_VERSION_MAJOR");

fn design() -> PathBuf {
    root().join("designs").join("disk-cross.json")
}

struct Install {
    /// The temporary install prefix.
    prefix: PathBuf,
    /// Scratch space for builds and outputs.
    work: PathBuf,
}

impl Install {
    fn lib(&self) -> PathBuf {
        self.prefix.join("lib")
    }
    fn work(&self, name: &str) -> PathBuf {
        let d = self.work.join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}

/// A command without the environment that would change what it builds or loads: cargo test
/// puts target/release on LD_LIBRARY_PATH (which outranks an executable's RUNPATH), and a
/// parent make's jobserver or a DESTDIR must not leak into ours.
fn clean(mut cmd: Command) -> Command {
    for v in [
        "LD_LIBRARY_PATH",
        "MAKEFLAGS",
        "MFLAGS",
        "MAKELEVEL",
        "DESTDIR",
        "PKG_CONFIG_PATH",
        "PKG_CONFIG_LIBDIR",
        "CMAKE_PREFIX_PATH",
        "KPS_LIB",
        "KPS_NO_NUMPY",
    ] {
        cmd.env_remove(v);
    }
    cmd
}

fn cmd(program: impl AsRef<std::ffi::OsStr>) -> Command {
    clean(Command::new(program))
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A required tool: missing is a failure with a clear message, never a skip.
fn require(tool: &str, purpose: &str) {
    let package = if tool == "pkg-config" {
        "pkgconf"
    } else {
        tool
    };
    common::cdylib::require_tool(tool, purpose, &format!("Debian: apt-get install {package}"));
}

/// Remove scratch directories of earlier runs whose process is gone.
fn sweep_stale(base: &Path) {
    let Ok(entries) = std::fs::read_dir(base) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix("packaging-") {
            if pid.parse::<u32>().is_ok() && !Path::new("/proc").join(pid).exists() {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

fn install() -> &'static Install {
    static INSTALL: OnceLock<Install> = OnceLock::new();
    INSTALL.get_or_init(|| {
        require("make", "run `make install`");
        let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
        sweep_stale(&base);
        let work = base.join(format!("packaging-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&work);
        let prefix = work.join("prefix");
        std::fs::create_dir_all(&prefix).unwrap();

        // The libraries cargo test does not rebuild (it links the rlib).
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut b = cmd(&cargo);
        b.current_dir(root())
            .args(["build", "--release", "--lib", "--quiet"]);
        run(b, "cargo build --release --lib");

        let mut m = cmd("make");
        m.current_dir(root())
            .arg("install")
            .arg(format!("PREFIX={}", prefix.display()))
            .env("CARGO", &cargo);
        let t = std::time::Instant::now();
        run(m, "make install");
        println!("make install: {:.2} s", t.elapsed().as_secs_f64());
        Install { prefix, work }
    })
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()))
}

/// `readelf -d` dynamic section of a binary.
fn dynamic_section(bin: &Path) -> String {
    let mut c = cmd("readelf");
    c.arg("-d").arg(bin);
    stdout(&run(c, &format!("readelf -d {}", bin.display())))
}

fn needed_libkps(bin: &Path) -> bool {
    dynamic_section(bin)
        .lines()
        .any(|l| l.contains("(NEEDED)") && l.contains("libkps"))
}

/// A deploy run's output must say the solve reached KPS_OK and a stable equilibrium.
fn assert_deployed(out: &str, what: &str) {
    assert!(
        out.contains("KPS_OK"),
        "{what}: no KPS_OK in the output:\n{out}"
    );
    assert!(
        out.contains("stable") && !out.contains("NOT stable"),
        "{what}: the equilibrium is not reported stable:\n{out}"
    );
}

/// `ldd` must resolve libkps from the install prefix (not target/release).
fn assert_links_installed(exe: &Path, inst: &Install) {
    let mut c = cmd("ldd");
    c.arg(exe);
    let out = stdout(&run(c, "ldd"));
    let line = out
        .lines()
        .find(|l| l.contains(&format!("libkps.so.{MAJOR}")))
        .unwrap_or_else(|| panic!("{} does not load libkps.so.{MAJOR}:\n{out}", exe.display()));
    assert!(
        line.contains(&inst.lib().display().to_string()),
        "{} loads libkps from outside the install prefix {}: {line}",
        exe.display(),
        inst.prefix.display()
    );
}

fn pkg_config(inst: &Install, args: &[&str]) -> String {
    require("pkg-config", "build against the installed kps.pc");
    let mut c = cmd("pkg-config");
    c.args(args)
        .arg("kps")
        .env("PKG_CONFIG_PATH", inst.lib().join("pkgconfig"));
    stdout(&run(c, &format!("pkg-config {}", args.join(" "))))
        .trim()
        .to_string()
}

fn split(flags: &str) -> Vec<String> {
    flags.split_whitespace().map(str::to_string).collect()
}

// ------------------------------------------------------------------------------------------

#[test]
fn install_layout() {
    let inst = install();
    let lib = inst.lib();
    let real = lib.join(format!("libkps.so.{VERSION}"));
    assert!(
        real.is_file() && !real.is_symlink(),
        "{} missing",
        real.display()
    );
    for (link, target) in [
        (format!("libkps.so.{MAJOR}"), format!("libkps.so.{VERSION}")),
        ("libkps.so".to_string(), format!("libkps.so.{MAJOR}")),
    ] {
        let p = lib.join(&link);
        let t = std::fs::read_link(&p)
            .unwrap_or_else(|e| panic!("{} is not a symlink: {e}", p.display()));
        assert_eq!(t, PathBuf::from(&target), "{link} should point to {target}");
    }
    let soname = dynamic_section(&real);
    assert!(
        soname.contains(&format!("Library soname: [libkps.so.{MAJOR}]")),
        "the installed library has no soname libkps.so.{MAJOR}:\n{soname}"
    );
    assert!(lib.join("libkps.a").is_file(), "lib/libkps.a missing");
    assert_eq!(
        read(&inst.prefix.join("include/kps.h")),
        read(&root().join("include/kps.h")),
        "installed kps.h differs from include/kps.h"
    );
    assert_eq!(
        read(&inst.prefix.join("include/kps.hpp")),
        read(&root().join("include/kps.hpp")),
        "installed kps.hpp differs from include/kps.hpp"
    );

    let pc = read(&lib.join("pkgconfig/kps.pc"));
    assert!(
        pc.contains(&format!("prefix={}\n", inst.prefix.display())),
        "kps.pc prefix:\n{pc}"
    );
    assert!(
        pc.contains(&format!("Version: {VERSION}\n")),
        "kps.pc version:\n{pc}"
    );
    assert!(
        pc.contains("Libs: -L${libdir} -lkps\n"),
        "kps.pc Libs:\n{pc}"
    );
    assert!(
        pc.contains("Libs.private: -lm -lpthread -ldl\n"),
        "kps.pc Libs.private:\n{pc}"
    );
    assert!(
        pc.contains("Cflags: -I${includedir}\n"),
        "kps.pc Cflags:\n{pc}"
    );
    assert_eq!(pkg_config(inst, &["--modversion"]), VERSION);
    assert_eq!(
        pkg_config(inst, &["--variable=libdir"]),
        lib.display().to_string()
    );

    let cm = lib.join("cmake/kps");
    let cfg = read(&cm.join("kpsConfig.cmake"));
    assert!(
        cfg.contains("kps::kps") && cfg.contains("kps::kps_static"),
        "kpsConfig.cmake targets"
    );
    assert!(
        !cfg.contains('@'),
        "unsubstituted placeholder in kpsConfig.cmake:\n{cfg}"
    );
    let ver = read(&cm.join("kpsConfigVersion.cmake"));
    assert!(
        ver.contains(&format!("set(PACKAGE_VERSION \"{VERSION}\")")),
        "kpsConfigVersion.cmake:\n{ver}"
    );
    assert!(
        !ver.contains('@'),
        "unsubstituted placeholder in kpsConfigVersion.cmake"
    );
    for doc in ["API.md", "DESIGN_FORMAT.md", "INSTALL.md"] {
        assert!(
            inst.prefix.join("share/doc/kps").join(doc).is_file(),
            "share/doc/kps/{doc} missing"
        );
    }
}

/// Compile examples_c/deploy.c (C11) against the installed tree with the given link flags.
fn build_deploy_c(inst: &Install, dir: &Path, link: &[String]) -> PathBuf {
    require("gcc", "compile examples_c/deploy.c");
    let exe = dir.join("deploy");
    let mut c = cmd("gcc");
    c.args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"])
        .args(split(&pkg_config(inst, &["--cflags"])))
        .arg(root().join("examples_c/deploy.c"))
        .args(link)
        .arg("-lm") // the preview's rasterizer (examples_c/render.h)
        .arg("-o")
        .arg(&exe);
    run(c, "gcc examples_c/deploy.c");
    exe
}

fn run_deploy(exe: &Path, dir: &Path, what: &str) {
    let mut c = cmd(exe);
    c.arg(design()).arg(dir).current_dir(dir);
    let out = stdout(&run(c, what));
    assert_deployed(&out, what);
    for f in ["deployed.obj", "deployed.ply", "layout.svg"] {
        assert!(dir.join(f).is_file(), "{what}: wrote no {f}");
    }
    assert_preview(&dir.join("deployed.png"), what);
}

/// The preview deploy.c writes: a PNG (signature, IHDR) of 720 × 540 RGB pixels, decoded here
/// (zlib stored blocks, filter 0 rows, as examples_c/render.h writes them), with dark label
/// pixels (grey 40) in the label band at the top left and a shaded shape below it (pixels that
/// are neither the background 245 nor the label).
fn assert_preview(path: &Path, what: &str) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{what}: {}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{what}: not a PNG");
    let be = |o: usize| u32::from_be_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as usize;
    let (mut o, mut size, mut z) = (8, (0, 0), Vec::new());
    while o + 8 <= b.len() {
        let (n, kind) = (be(o), &b[o + 4..o + 8]);
        let data = &b[o + 8..o + 8 + n];
        match kind {
            b"IHDR" => {
                size = (be(o + 8), be(o + 12));
                assert_eq!((data[8], data[9]), (8, 2), "{what}: 8-bit RGB");
            }
            b"IDAT" => z.extend_from_slice(data),
            _ => {}
        }
        o += 12 + n;
    }
    assert_eq!(size, (720, 540), "{what}: preview size");
    let (w, h) = size;
    let mut raw = Vec::new();
    let mut p = 2; // zlib header
    loop {
        let last = z[p] & 1;
        let len = u16::from_le_bytes([z[p + 1], z[p + 2]]) as usize;
        raw.extend_from_slice(&z[p + 5..p + 5 + len]);
        p += 5 + len;
        if last == 1 {
            break;
        }
    }
    assert_eq!(raw.len(), h * (3 * w + 1), "{what}: pixel data");
    let px = |x: usize, y: usize| {
        let i = y * (3 * w + 1) + 1 + 3 * x;
        [raw[i], raw[i + 1], raw[i + 2]]
    };
    let label = (12..27)
        .flat_map(|y| (12..300).map(move |x| (x, y)))
        .filter(|&(x, y)| px(x, y) == [40, 40, 40])
        .count();
    assert!(label > 200, "{what}: label pixels in the top band: {label}");
    let shape = (60..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let c = px(x, y);
            c != [245, 245, 245] && c != [40, 40, 40]
        })
        .count();
    assert!(shape > w * h / 50, "{what}: shape pixels: {shape}");
}

#[test]
fn c_program_with_pkg_config() {
    let inst = install();
    let dir = inst.work("pkg-config-c");
    let libs = pkg_config(inst, &["--libs"]);
    assert!(libs.contains("-lkps"), "pkg-config --libs: {libs}");
    let mut link = split(&libs);
    link.push(format!("-Wl,-rpath,{}", inst.lib().display()));
    let exe = build_deploy_c(inst, &dir, &link);
    assert!(
        needed_libkps(&exe),
        "the program does not link libkps dynamically"
    );
    assert!(
        dynamic_section(&exe).contains(&format!("[libkps.so.{MAJOR}]")),
        "the program should record the soname libkps.so.{MAJOR}"
    );
    assert_links_installed(&exe, inst);
    run_deploy(&exe, &dir, "deploy (C11, pkg-config, shared)");
}

#[test]
fn c_program_static_with_pkg_config() {
    let inst = install();
    let dir = inst.work("pkg-config-static");
    let libs = pkg_config(inst, &["--static", "--libs"]);
    for l in ["-lkps", "-lm", "-lpthread", "-ldl"] {
        assert!(
            libs.split_whitespace().any(|f| f == l),
            "pkg-config --static --libs lacks {l}: {libs}"
        );
    }
    // -lkps would pick the shared object; name the archive explicitly.
    let link: Vec<String> = split(&libs)
        .into_iter()
        .map(|f| {
            if f == "-lkps" {
                "-l:libkps.a".to_string()
            } else {
                f
            }
        })
        .collect();
    let exe = build_deploy_c(inst, &dir, &link);
    assert!(
        !needed_libkps(&exe),
        "the static build still needs a shared libkps"
    );
    run_deploy(&exe, &dir, "deploy (C11, pkg-config --static, libkps.a)");
}

fn cmake_configure(inst: &Install, build: &Path, extra: &[&str]) -> Command {
    require("cmake", "build the C++17 example with find_package(kps)");
    require("g++", "compile the C++17 example");
    let mut c = cmd("cmake");
    c.arg("-S")
        .arg(root().join("cmake/example"))
        .arg("-B")
        .arg(build)
        .arg(format!("-DCMAKE_PREFIX_PATH={}", inst.prefix.display()))
        .arg("-DCMAKE_BUILD_TYPE=Release")
        .args(extra);
    c
}

fn cmake_build_and_run(inst: &Install, name: &str, extra: &[&str], shared: bool) {
    let dir = inst.work(name);
    let build = dir.join("build");
    let out = stdout(&run(
        cmake_configure(inst, &build, extra),
        "cmake configure",
    ));
    assert!(
        out.contains(&format!(
            "kps {VERSION} from {}",
            inst.lib().join("cmake/kps").display()
        )),
        "find_package(kps) did not find the installed package:\n{out}"
    );
    let mut b = cmd("cmake");
    b.arg("--build").arg(&build);
    run(b, "cmake --build");
    let exe = build.join("kps_cpp_deploy");
    assert_eq!(
        needed_libkps(&exe),
        shared,
        "{name}: shared={shared} expected"
    );
    if shared {
        assert_links_installed(&exe, inst);
    }
    let obj = dir.join("deployed.obj");
    let mut r = cmd(&exe);
    r.arg(design()).arg(&obj);
    let out = stdout(&run(r, &format!("kps_cpp_deploy ({name})")));
    assert!(
        out.contains("C++17") && out.contains(" stable"),
        "{name}: not stable:\n{out}"
    );
    assert_deployed(&out, name);
    assert!(
        read(&obj).lines().any(|l| l.starts_with("v ")),
        "{name}: empty OBJ"
    );
}

#[test]
fn cxx17_program_with_cmake_find_package() {
    cmake_build_and_run(install(), "cmake-shared", &[], true);
}

#[test]
fn cxx17_program_with_cmake_static_target() {
    cmake_build_and_run(install(), "cmake-static", &["-DKPS_STATIC=ON"], false);
}

#[test]
fn cmake_package_version_check() {
    let inst = install();
    let dir = inst.work("cmake-version");
    // The example asks for 0.1; a consumer asking for 0.2 (0.x minors are incompatible) or 1.0
    // must be refused. A one-line project is enough to ask.
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    for (want, ok) in [
        ("0.1", true),
        ("0.1.0", true),
        ("0.2", false),
        ("1.0", false),
        ("0.0.9", false),
    ] {
        std::fs::write(
            src.join("CMakeLists.txt"),
            format!(
                "cmake_minimum_required(VERSION 3.12)\nproject(v LANGUAGES NONE)\nfind_package(kps {want} REQUIRED)\n"
            ),
        )
        .unwrap();
        let build = dir.join(format!("build-{want}"));
        let mut c = cmd("cmake");
        c.arg("-S")
            .arg(&src)
            .arg("-B")
            .arg(&build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", inst.prefix.display()));
        require("cmake", "check the CMake package version file");
        let o = c.output().expect("run cmake");
        assert_eq!(
            o.status.success(),
            ok,
            "find_package(kps {want}) against {VERSION}: expected {}\n{}",
            if ok { "success" } else { "failure" },
            show(&c, &o)
        );
    }
}

#[test]
fn plugin_host_loads_libkps_at_run_time() {
    let inst = install();
    require("gcc", "compile examples_c/plugin_host.c");
    require("g++", "compile examples_c/plugin_host.c as C++");
    let dir = inst.work("plugin-host");
    let exe = dir.join("plugin_host");
    let mut c = cmd("gcc");
    c.args([
        "-std=c11",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
    ])
    .arg(format!("-I{}", inst.prefix.join("include").display()))
    .arg(root().join("examples_c/plugin_host.c"))
    .arg("-ldl")
    .arg("-o")
    .arg(&exe);
    run(c, "gcc examples_c/plugin_host.c");
    assert!(
        !needed_libkps(&exe),
        "plugin_host must not link libkps (it loads it with dlopen)"
    );
    // Valid C++ too (CAD hosts are mostly C++).
    let mut cxx = cmd("g++");
    cxx.args([
        "-x",
        "c++",
        "-std=c++17",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-fsyntax-only",
    ])
    .arg(format!("-I{}", inst.prefix.join("include").display()))
    .arg(root().join("examples_c/plugin_host.c"));
    run(cxx, "g++ -std=c++17 examples_c/plugin_host.c");

    // An explicit path to the installed library.
    let obj = dir.join("explicit.obj");
    let mut r = cmd(&exe);
    r.arg(inst.lib().join(format!("libkps.so.{MAJOR}")))
        .arg(design())
        .arg(&obj);
    let out = stdout(&run(r, "plugin_host <installed libkps.so.MAJOR>"));
    assert!(
        out.contains(&format!("kps {VERSION}")),
        "no version line:\n{out}"
    );
    assert_deployed(&out, "plugin_host");
    let text = read(&obj);
    let v = text.lines().filter(|l| l.starts_with("v ")).count();
    let f = text.lines().filter(|l| l.starts_with("f ")).count();
    assert!(v > 1000 && f > 2000, "OBJ has {v} vertices and {f} faces");

    // The default: the soname through the loader's search path, defaults for the rest.
    let mut r = cmd(&exe);
    r.current_dir(root())
        .env("LD_LIBRARY_PATH", inst.lib())
        .arg("")
        .arg("designs/disk-cross.json")
        .arg(dir.join("default.obj"));
    let out = stdout(&run(r, "plugin_host (soname via LD_LIBRARY_PATH)"));
    assert!(out.contains(&format!("loaded libkps.so.{MAJOR}")), "{out}");
    assert_deployed(&out, "plugin_host default");

    // A library that is not there: exit status 2 with the loader's reason.
    let mut r = cmd(&exe);
    r.arg(dir.join("no-such-libkps.so"));
    let o = r.output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", show(&r, &o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot load"));

    // A library of another major version: refused (exit status 3) before any other call.
    let stub_c = dir.join("stub.c");
    let mut src = String::from("#include <stdint.h>\n#include <stddef.h>\n");
    src.push_str("uint32_t kps_version(void) { return 10000; }\n");
    src.push_str("const char *kps_version_string(void) { return \"1.0.0\"; }\n");
    for f in [
        "kps_status_name",
        "kps_last_error_message",
        "kps_design_from_file",
        "kps_design_free",
        "kps_scene_new",
        "kps_scene_free",
        "kps_scene_info",
        "kps_solve_options_default",
        "kps_scene_solve",
        "kps_scene_write_obj",
    ] {
        src.push_str(&format!("int {f}(void) {{ return 12; }}\n"));
    }
    std::fs::write(&stub_c, src).unwrap();
    let stub = dir.join("libkps-stub.so");
    let mut c = cmd("gcc");
    c.args(["-shared", "-fPIC", "-o"]).arg(&stub).arg(&stub_c);
    run(c, "gcc stub library");
    let mut r = cmd(&exe);
    r.arg(&stub);
    let o = r.output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", show(&r, &o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not compatible"));
}

/// A python3 that can import numpy: `python3` itself, else Debian's /usr/bin/python3 (where
/// .ci/run's python3-numpy lands when python3 on PATH is another installation).
fn python_with_numpy() -> Option<String> {
    for py in ["python3", "/usr/bin/python3"] {
        let ok = cmd(py)
            .args(["-c", "import numpy"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if ok {
            return Some(py.to_string());
        }
    }
    None
}

fn run_python_suite(inst: &Install, python: &str, numpy: bool) {
    let mut c = cmd(python);
    c.arg(root().join("python/test_kps.py"))
        .current_dir(root())
        .env("KPS_LIB", inst.lib().join(format!("libkps.so.{MAJOR}")))
        .env("KPS_ROOT", root())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("MPLBACKEND", "Agg");
    if numpy {
        c.env("KPS_EXPECT_NUMPY", "1");
    } else {
        c.env("KPS_NO_NUMPY", "1");
    }
    let what = format!(
        "{python} python/test_kps.py ({})",
        if numpy { "NumPy" } else { "lists" }
    );
    let t = std::time::Instant::now();
    let o = run(c, &what);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("\nOK"), "{what} did not report OK:\n{err}");
    println!("{what}: {:.1} s", t.elapsed().as_secs_f64());
}

/// The installed Python module and designs work from the install tree alone: the module in
/// PREFIX/share/kps/python finds PREFIX/lib's library without KPS_LIB, and deploys an installed
/// design to a stable equilibrium.
#[test]
fn installed_python_module_and_designs() {
    require("python3", "import the installed python module");
    let inst = install();
    let share = inst.prefix.join("share/kps");
    let design = share.join("designs/disk-cross.json");
    assert!(design.is_file(), "{} missing", design.display());
    let mut c = cmd("python3");
    c.arg("-c")
        .arg(
            "import kps, sys\n\
             s = kps.Scene(kps.Design.from_file(sys.argv[1]))\n\
             r = s.solve()\n\
             print(kps.library_path(), r.stable, r.iterations)",
        )
        .arg(&design)
        .current_dir(&share)
        .env("PYTHONPATH", share.join("python"))
        .env_remove("KPS_LIB")
        .env("PYTHONDONTWRITEBYTECODE", "1");
    let out = stdout(&run(c, "the installed python module"));
    let lib = std::fs::canonicalize(inst.lib()).unwrap();
    let loaded = out.split_whitespace().next().unwrap_or("");
    let loaded = std::fs::canonicalize(loaded).unwrap_or_default();
    assert!(
        loaded.starts_with(&lib),
        "loaded {} instead of the installed library in {}",
        loaded.display(),
        lib.display()
    );
    assert!(out.contains(" True "), "not stable:\n{out}");
}

#[test]
fn python_module_with_lists() {
    require("python3", "run python/test_kps.py");
    run_python_suite(install(), "python3", false);
}

#[test]
fn python_module_with_numpy() {
    require("python3", "run python/test_kps.py");
    match python_with_numpy() {
        Some(py) => run_python_suite(install(), &py, true),
        None => println!(
            "NOTE: no python3 with NumPy (apt-get install python3-numpy): the NumPy half of \
             python/test_kps.py is skipped; the list half ran in python_module_with_lists"
        ),
    }
}

#[test]
fn api_docs_are_up_to_date() {
    require("python3", "run docs/gen_api.py");
    let mut c = cmd("python3");
    c.current_dir(root())
        .arg("docs/gen_api.py")
        .arg("include/kps.h")
        .arg("--check")
        .arg("docs/API.md");
    let o = c.output().expect("run docs/gen_api.py");
    assert!(
        o.status.success(),
        "docs/API.md is stale or include/kps.h has undocumented items; run `make docs`\n{}",
        show(&c, &o)
    );
    // Every function of the header has its section.
    let api = read(&root().join("docs/API.md"));
    let header = read(&root().join("include/kps.h"));
    for line in header.lines() {
        if let Some(i) = line.find("kps_") {
            if line.trim_end().ends_with(");") && !line.trim_start().starts_with("//") {
                let name: String = line[i..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                assert!(
                    api.contains(&format!("#### `{name}`")),
                    "docs/API.md lacks {name}"
                );
            }
        }
    }
}

#[test]
fn design_format_doc_names_every_key() {
    // Keys the reader accepts: the `&["…", …]` allow-lists of src/design/json.rs.
    let src = read(&root().join("src/design/json.rs"));
    let doc = read(&root().join("docs/DESIGN_FORMAT.md"));
    let mut keys = std::collections::BTreeSet::new();
    let mut rest = src.as_str();
    while let Some(i) = rest.find("&[") {
        rest = &rest[i + 2..];
        let end = rest.find(']').unwrap_or(0);
        let list = &rest[..end];
        if list.trim_start().starts_with('"') {
            for k in list.split(',') {
                let k = k.trim().trim_matches('"');
                if !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
                    keys.insert(k.to_string());
                }
            }
        }
    }
    assert!(
        keys.len() >= 30,
        "found only {} keys in json.rs: {keys:?}",
        keys.len()
    );
    let missing: Vec<_> = keys
        .iter()
        .filter(|k| !doc.contains(&format!("`{k}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/DESIGN_FORMAT.md does not document the design keys {missing:?}"
    );
}
