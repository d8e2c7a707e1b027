//! The crate's one error type.

use core::fmt;

/// Errors of the shared crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SharedError {
    /// A controller index outside `0..CONTROLLERS.len()`.
    UnknownController(u8),
    /// A controller name that is not one of the seven.
    UnknownControllerName,
}

impl fmt::Display for SharedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SharedError::UnknownController(i) => {
                write!(f, "unknown controller index {i} (there are 7: 0..=6)")
            }
            SharedError::UnknownControllerName => write!(
                f,
                "unknown controller name (expected one of u1, rl+5, rl-5, fl+5, fl-5, f+2, f-2)"
            ),
        }
    }
}

#[cfg(any(test, feature = "std"))]
impl std::error::Error for SharedError {}
