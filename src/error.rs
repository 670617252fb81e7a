//! Library error type. Every error carries a kind (mapped 1:1 to a C status code by `ffi`)
//! and a message that names the offending field, index or JSON path and the reason.

use std::fmt;

/// What went wrong, independent of the C ABI.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// An argument is out of range or inconsistent (wrong length, bad index, NaN, ...).
    InvalidArgument,
    /// The JSON text is not valid JSON (message carries line and column).
    Parse,
    /// The JSON is well formed but the design is invalid (message carries the JSON path).
    InvalidDesign,
    /// File could not be read or written.
    Io,
    /// Newton did not reach the tolerance (or the result is unstable).
    NotConverged,
    /// A factorization or a linear solve failed, or non-finite numbers appeared.
    Numerical,
    /// The caller's progress callback asked to stop.
    Cancelled,
}

/// A number as messages print it: plain decimal in the everyday range, scientific notation for
/// tiny or huge magnitudes (`{}` prints 1e-300 as a 300-digit decimal).
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x != 0.0 && x.is_finite() && (x.abs() < 1e-4 || x.abs() >= 1e9) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// A library error: kind plus a human-readable message naming the problem.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub message: String,
}

impl Error {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
        }
    }
    pub fn invalid_argument(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::InvalidArgument, message)
    }
    pub fn invalid_design(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::InvalidDesign, message)
    }
    pub fn numerical(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Numerical, message)
    }
    pub fn io(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Io, message)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
