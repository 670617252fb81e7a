//! Version macros and `kps_version`.

/// Major version (the shared object's soname is libkps.so.MAJOR).
pub const KPS_VERSION_MAJOR: u32 = 0;
/// Minor version.
pub const KPS_VERSION_MINOR: u32 = 1;
/// Patch version.
pub const KPS_VERSION_PATCH: u32 = 0;

/// The library's version as MAJOR·10000 + MINOR·100 + PATCH, to compare with the
/// KPS_VERSION_* macros of the header a program was compiled against. Never fails.
#[no_mangle]
pub extern "C" fn kps_version() -> u32 {
    KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH
}

/// The version as a static NUL-terminated string "MAJOR.MINOR.PATCH". Never NULL.
#[no_mangle]
pub extern "C" fn kps_version_string() -> *const std::os::raw::c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const std::os::raw::c_char
}

#[cfg(test)]
mod tests {
    #[test]
    fn macros_match_the_crate_version() {
        let v = format!(
            "{}.{}.{}",
            super::KPS_VERSION_MAJOR,
            super::KPS_VERSION_MINOR,
            super::KPS_VERSION_PATCH
        );
        assert_eq!(v, env!("CARGO_PKG_VERSION"));
    }
}
