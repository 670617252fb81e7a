//! Status codes, their names, and the thread-local last error message.

use std::cell::RefCell;
use std::os::raw::c_char;

/// Result of every fallible kps call. `KPS_OK` is 0; everything else is an error whose
/// details are available from `kps_last_error_message` on the same thread.
#[allow(non_camel_case_types)]
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KpsStatus {
    /// Success.
    KPS_OK = 0,
    /// A required pointer argument was NULL.
    KPS_ERROR_NULL_ARGUMENT = 1,
    /// A handle was freed, of the wrong type, or never created by kps.
    KPS_ERROR_INVALID_HANDLE = 2,
    /// An argument is out of range or inconsistent (index, length, non-finite number, ...).
    KPS_ERROR_INVALID_ARGUMENT = 3,
    /// The design text is not valid JSON (the message gives line and column).
    KPS_ERROR_PARSE = 4,
    /// The design is well-formed JSON but invalid (the message names the JSON path and reason).
    KPS_ERROR_INVALID_DESIGN = 5,
    /// A file could not be read or written.
    KPS_ERROR_IO = 6,
    /// A caller buffer is too short; the needed length is reported where the call has a length out-parameter.
    KPS_ERROR_BUFFER_TOO_SMALL = 7,
    /// The solver stopped before reaching the tolerance, or ended unstable.
    KPS_ERROR_NOT_CONVERGED = 8,
    /// A factorization or linear solve failed, or non-finite values appeared.
    KPS_ERROR_NUMERICAL = 9,
    /// The progress callback asked to stop.
    KPS_ERROR_CANCELLED = 10,
    /// The handle is in use by another thread.
    KPS_ERROR_BUSY = 11,
    /// An internal error (a caught panic); the handle keeps its last good state.
    KPS_ERROR_PANIC = 12,
}

const NAMES: [&[u8]; 13] = [
    b"KPS_OK\0",
    b"KPS_ERROR_NULL_ARGUMENT\0",
    b"KPS_ERROR_INVALID_HANDLE\0",
    b"KPS_ERROR_INVALID_ARGUMENT\0",
    b"KPS_ERROR_PARSE\0",
    b"KPS_ERROR_INVALID_DESIGN\0",
    b"KPS_ERROR_IO\0",
    b"KPS_ERROR_BUFFER_TOO_SMALL\0",
    b"KPS_ERROR_NOT_CONVERGED\0",
    b"KPS_ERROR_NUMERICAL\0",
    b"KPS_ERROR_CANCELLED\0",
    b"KPS_ERROR_BUSY\0",
    b"KPS_ERROR_PANIC\0",
];

/// The name of a status code as a static NUL-terminated string ("KPS_OK", ...), or
/// "KPS_UNKNOWN_STATUS" for a value that is not a status. Never NULL; thread-safe. Takes
/// `int32_t`, not `KpsStatus`: any integer a host holds (a status stored as int, read from a
/// log) is safe to pass, where an out-of-range enum value would be undefined behaviour.
#[no_mangle]
pub extern "C" fn kps_status_name(status: i32) -> *const c_char {
    match NAMES.get(status as usize) {
        Some(n) if status >= 0 => n.as_ptr() as *const c_char,
        _ => c"KPS_UNKNOWN_STATUS".as_ptr(),
    }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

pub(crate) fn set_last_error(msg: &str) {
    LAST_ERROR.with(|e| {
        let mut e = e.borrow_mut();
        e.clear();
        e.push_str(msg);
    });
}

/// Copy this thread's last error message (set by the most recent failing kps call on this
/// thread; successful calls do not clear it) into `buf` (capacity `cap` bytes, always
/// NUL-terminated when `cap > 0`, truncated if short). Returns the buffer size needed for the
/// whole message including the terminating NUL, so `kps_last_error_message(NULL, 0)` sizes a
/// buffer. Never fails.
#[no_mangle]
pub extern "C" fn kps_last_error_message(buf: *mut c_char, cap: usize) -> usize {
    std::panic::catch_unwind(|| {
        LAST_ERROR.with(|e| {
            let e = e.borrow();
            let bytes = e.as_bytes();
            if !buf.is_null() && cap > 0 {
                let n = bytes.len().min(cap - 1);
                // SAFETY: the caller promises `buf` has `cap` writable bytes.
                unsafe {
                    std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf as *mut u8, n);
                    *buf.add(n) = 0;
                }
            }
            bytes.len() + 1
        })
    })
    .unwrap_or(1)
}
