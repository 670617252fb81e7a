//! Design JSON through the C ABI: the length `kps_design_to_json` reports (it counts the
//! terminating NUL) can be passed back to `kps_design_from_json` (DESIGN §8: one trailing NUL
//! within the length is accepted), and a syntax error states its position once.

mod common;
use common::abi::last_error;
use kps::ffi::*;
use std::ffi::CString;

#[test]
fn to_json_length_round_trips_and_errors_say_the_position_once() {
    let path = CString::new(
        common::root()
            .join("designs/disk-cross.json")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let mut d: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_file(path.as_ptr(), &mut d),
        KpsStatus::KPS_OK
    );
    let mut len = 0usize;
    assert_eq!(
        kps_design_to_json(d, std::ptr::null_mut(), 0, &mut len),
        KpsStatus::KPS_OK
    );
    let mut buf = vec![0u8; len];
    assert_eq!(
        kps_design_to_json(d, buf.as_mut_ptr() as *mut _, len, &mut len),
        KpsStatus::KPS_OK
    );
    assert_eq!(buf[len - 1], 0, "the reported length counts the NUL");
    // Passed back with that length (NUL included): the same design.
    let mut d2: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_json(buf.as_ptr() as *const _, len, &mut d2),
        KpsStatus::KPS_OK,
        "{}",
        last_error()
    );
    let mut len2 = 0usize;
    assert_eq!(
        kps_design_to_json(d2, std::ptr::null_mut(), 0, &mut len2),
        KpsStatus::KPS_OK
    );
    let mut buf2 = vec![0u8; len2];
    assert_eq!(
        kps_design_to_json(d2, buf2.as_mut_ptr() as *mut _, len2, &mut len2),
        KpsStatus::KPS_OK
    );
    assert_eq!(buf, buf2);
    // Only one NUL is forgiven: two are trailing characters, an error.
    let mut two = buf.clone();
    two.push(0);
    let mut d3: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_json(two.as_ptr() as *const _, two.len(), &mut d3),
        KpsStatus::KPS_ERROR_PARSE
    );
    let msg = last_error();
    eprintln!("{msg}");
    assert_eq!(
        msg.matches("line").count(),
        1,
        "position stated once: {msg}"
    );
    assert!(msg.contains("trailing characters"), "{msg}");
    assert_eq!(kps_design_free(d), KpsStatus::KPS_OK);
    assert_eq!(kps_design_free(d2), KpsStatus::KPS_OK);
}
