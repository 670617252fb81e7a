//! Gives the shared object a soname with the major version (libkps.so.MAJOR) so that
//! installed copies can be upgraded compatibly.
fn main() {
    let major = std::env::var("CARGO_PKG_VERSION_MAJOR").unwrap();
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libkps.so.{major}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
