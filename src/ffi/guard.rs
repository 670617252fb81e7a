//! The wrapper around every export: catches panics, maps errors to status codes and records
//! the message for `kps_last_error_message`; plus argument-checking helpers.

use super::status::{set_last_error, KpsStatus};
use crate::error::{Error, ErrorKind};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// An error on its way to C: a status and a message.
pub(crate) struct FfiError {
    pub status: KpsStatus,
    pub message: String,
}

impl FfiError {
    pub fn new(status: KpsStatus, message: impl Into<String>) -> Self {
        FfiError {
            status,
            message: message.into(),
        }
    }
    pub fn null(name: &str) -> Self {
        Self::new(
            KpsStatus::KPS_ERROR_NULL_ARGUMENT,
            format!("{name}: NULL pointer"),
        )
    }
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(KpsStatus::KPS_ERROR_INVALID_ARGUMENT, message)
    }
    pub fn too_small(name: &str, needed: usize, given: usize) -> Self {
        Self::new(
            KpsStatus::KPS_ERROR_BUFFER_TOO_SMALL,
            format!("{name}: buffer holds {given} elements, {needed} needed"),
        )
    }
}

impl From<Error> for FfiError {
    fn from(e: Error) -> Self {
        let status = match e.kind {
            ErrorKind::InvalidArgument => KpsStatus::KPS_ERROR_INVALID_ARGUMENT,
            ErrorKind::Parse => KpsStatus::KPS_ERROR_PARSE,
            ErrorKind::InvalidDesign => KpsStatus::KPS_ERROR_INVALID_DESIGN,
            ErrorKind::Io => KpsStatus::KPS_ERROR_IO,
            ErrorKind::NotConverged => KpsStatus::KPS_ERROR_NOT_CONVERGED,
            ErrorKind::Numerical => KpsStatus::KPS_ERROR_NUMERICAL,
            ErrorKind::Cancelled => KpsStatus::KPS_ERROR_CANCELLED,
        };
        FfiError {
            status,
            message: e.message,
        }
    }
}

pub(crate) type FfiResult = Result<(), FfiError>;

/// Run `f`, never letting a panic escape; record the message of a failure.
pub(crate) fn guard(name: &str, f: impl FnOnce() -> FfiResult) -> KpsStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => KpsStatus::KPS_OK,
        Ok(Err(e)) => {
            set_last_error(&format!("{name}: {}", e.message));
            e.status
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(&format!("{name}: internal error (caught panic: {what}); the handle keeps its last good state"));
            KpsStatus::KPS_ERROR_PANIC
        }
    }
}

/// Non-NULL check for an out-parameter.
pub(crate) fn out<'a, T>(p: *mut T, name: &str) -> Result<&'a mut T, FfiError> {
    // SAFETY: non-NULL out-parameters must point to writable, aligned storage (API contract).
    unsafe { p.as_mut() }.ok_or_else(|| FfiError::null(name))
}

/// A caller array of `n` elements as a slice (NULL allowed only when `n == 0`).
pub(crate) fn slice<'a, T>(p: *const T, n: usize, name: &str) -> Result<&'a [T], FfiError> {
    if p.is_null() {
        return if n == 0 {
            Ok(&[])
        } else {
            Err(FfiError::null(name))
        };
    }
    // SAFETY: the caller promises `n` readable elements at `p`.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A caller output array of length `n` that must hold at least `needed` elements.
pub(crate) fn out_slice<'a, T>(
    p: *mut T,
    n: usize,
    needed: usize,
    name: &str,
) -> Result<&'a mut [T], FfiError> {
    if p.is_null() {
        return Err(FfiError::null(name));
    }
    if n < needed {
        return Err(FfiError::too_small(name, needed, n));
    }
    // SAFETY: the caller promises `n` writable elements at `p`.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, needed) })
}

/// A NUL-terminated UTF-8 string argument.
pub(crate) fn cstr<'a>(p: *const std::os::raw::c_char, name: &str) -> Result<&'a str, FfiError> {
    if p.is_null() {
        return Err(FfiError::null(name));
    }
    // SAFETY: the caller promises a NUL-terminated string.
    unsafe { std::ffi::CStr::from_ptr(p) }
        .to_str()
        .map_err(|e| FfiError::invalid(format!("{name}: not valid UTF-8 ({e})")))
}

/// snprintf-style string output: `(NULL, 0, &len)` is the size query; a short buffer returns
/// `KPS_ERROR_BUFFER_TOO_SMALL` and still reports the needed length (NUL included).
pub(crate) fn write_string(
    s: &str,
    buf: *mut std::os::raw::c_char,
    cap: usize,
    len: *mut usize,
    name: &str,
) -> FfiResult {
    let needed = s.len() + 1;
    // SAFETY: `len`, if non-NULL, points to writable storage.
    let set_len = || unsafe {
        if let Some(l) = len.as_mut() {
            *l = needed;
        }
    };
    if buf.is_null() {
        if cap != 0 {
            return Err(FfiError::null(name));
        }
        if len.is_null() {
            return Err(FfiError::null("len"));
        }
        set_len();
        return Ok(());
    }
    if cap < needed {
        set_len();
        return Err(FfiError::new(
            crate::ffi::KpsStatus::KPS_ERROR_BUFFER_TOO_SMALL,
            format!("{name}: buffer holds {cap} bytes, {needed} needed"),
        ));
    }
    // SAFETY: `buf` has `cap ≥ needed` writable bytes.
    unsafe {
        std::ptr::copy_nonoverlapping(s.as_ptr(), buf as *mut u8, s.len());
        *buf.add(s.len()) = 0;
    }
    set_len();
    Ok(())
}

/// Count-returning array output in the same snprintf style, for `uint32_t` index lists.
pub(crate) fn write_indices(
    v: &[usize],
    buf: *mut u32,
    n: usize,
    count: *mut usize,
    name: &str,
) -> FfiResult {
    let needed = v.len();
    // SAFETY: `count`, if non-NULL, points to writable storage.
    let set = || unsafe {
        if let Some(c) = count.as_mut() {
            *c = needed;
        }
    };
    if buf.is_null() {
        if n != 0 {
            return Err(FfiError::null(name));
        }
        if count.is_null() {
            return Err(FfiError::null("count"));
        }
        set();
        return Ok(());
    }
    if n < needed {
        set();
        return Err(FfiError::too_small(name, needed, n));
    }
    // SAFETY: `buf` has `n ≥ needed` writable elements.
    let out = unsafe { std::slice::from_raw_parts_mut(buf, needed) };
    for (o, &i) in out.iter_mut().zip(v) {
        *o = i as u32;
    }
    set();
    Ok(())
}
