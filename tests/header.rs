//! include/kps.h must be exactly what cbindgen generates from src/ffi (cbindgen is used as a
//! library, so no binary install is needed). Regenerate with `make header`, or with
//! KPS_BLESS_HEADER=1 cargo test --release --test header.

mod common;

#[test]
fn committed_header_matches_cbindgen_output() {
    let root = common::root();
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&root)
        .with_config(config)
        .generate()
        .expect("cbindgen failed")
        .write(&mut out);
    let generated = String::from_utf8(out).unwrap();
    let path = root.join("include/kps.h");
    if std::env::var("KPS_BLESS_HEADER").is_ok() {
        std::fs::create_dir_all(root.join("include")).unwrap();
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/kps.h differs from the cbindgen output of src/ffi; run `make header` and commit it"
    );
    for name in [
        "kps_design_from_json",
        "kps_scene_new",
        "KPS_VERSION_MAJOR",
        "KPS_ERROR_BUSY",
        "KpsSceneInfo",
    ] {
        assert!(generated.contains(name), "{name} missing from the header");
    }
    // Only the API's own macros: a new internal `pub const` must be excluded in cbindgen.toml.
    for line in generated.lines().filter(|l| l.starts_with("#define ")) {
        let name = line.split_whitespace().nth(1).unwrap_or("");
        assert!(
            name.starts_with("KPS_"),
            "internal constant {name} leaked into include/kps.h: add it to cbindgen.toml's exclude"
        );
    }
}
