//! CLI failures with their exit status: 2 for usage or config errors, 1 for processing
//! failures, 3 for a result printed but suspect (a failed health check). The message is
//! one line naming the file and the field or frame.

use std::fmt;

/// The exit status of a suspect result.
pub const SUSPECT: i32 = 3;

/// A failure of a command.
#[derive(Debug)]
pub struct Fail {
    /// Exit status.
    pub code: i32,
    /// One-line message.
    pub message: String,
}

impl Fail {
    /// A usage or config error (exit 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            code: 2,
            message: message.into(),
        }
    }
    /// A result that was printed but failed a health check (exit 3).
    pub fn suspect(message: impl Into<String>) -> Self {
        Self {
            code: SUSPECT,
            message: message.into(),
        }
    }
    /// A processing failure (exit 1).
    pub fn processing(message: impl Into<String>) -> Self {
        Self {
            code: 1,
            message: message.into(),
        }
    }
}

impl fmt::Display for Fail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Attaches a context and an exit status to a result.
pub trait FailExt<T> {
    /// As a usage/config error with the context.
    fn usage(self, context: impl fmt::Display) -> Result<T, Fail>;
    /// As a processing error with the context.
    fn processing(self, context: impl fmt::Display) -> Result<T, Fail>;
}

impl<T, E: fmt::Display> FailExt<T> for Result<T, E> {
    fn usage(self, context: impl fmt::Display) -> Result<T, Fail> {
        self.map_err(|e| Fail::usage(format!("{context}: {e}")))
    }
    fn processing(self, context: impl fmt::Display) -> Result<T, Fail> {
        self.map_err(|e| Fail::processing(format!("{context}: {e}")))
    }
}
