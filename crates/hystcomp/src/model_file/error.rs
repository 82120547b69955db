//! Errors of the model-file reader: a code, the parameter at fault and a message.
use alloc::string::String;
use core::fmt;

use crate::error::Error;

/// What kind of failure a [`FileError`] is (the bindings map it: the C ABI to
/// its result codes, Python to `ModelFileError`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileErrorCode {
    /// Not valid JSON, or not a valid hystcomp model (unknown, missing or
    /// duplicated key, wrong type, wrong schema).
    Parse,
    /// Larger than allowed (the file, its structure count, an array).
    TooLarge,
    /// A valid file of another kind than the caller asked for.
    WrongKind,
    /// A value is invalid (the core's check failed; see [`FileError::core`]).
    Invalid,
    /// The model has no inverse.
    NoInverse,
    /// A recorded state does not belong to the model.
    BadState,
}

/// A model file that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct FileError {
    /// What kind of failure.
    pub code: FileErrorCode,
    /// The parameter (or part of the file) at fault: `"file"`, `"schema"`,
    /// `"kind"`, `"params"`, `"meta"` or a parameter's name.
    pub parameter: &'static str,
    /// The message, naming the parameter and what was expected.
    pub message: String,
    /// The core's error, when a value check failed.
    pub core: Option<Error>,
}

impl FileError {
    /// A failure of `code` naming `parameter`.
    pub fn new(code: FileErrorCode, parameter: &'static str, message: String) -> Self {
        FileError {
            code,
            parameter,
            message,
            core: None,
        }
    }
    /// A parse failure (not JSON, or not a hystcomp model).
    pub fn parse(parameter: &'static str, message: String) -> Self {
        Self::new(FileErrorCode::Parse, parameter, message)
    }
    pub(crate) fn too_large(parameter: &'static str, message: String) -> Self {
        Self::new(FileErrorCode::TooLarge, parameter, message)
    }
    pub(crate) fn wrong_kind(parameter: &'static str, message: String) -> Self {
        Self::new(FileErrorCode::WrongKind, parameter, message)
    }

    /// A core value check that failed while building `kind`.
    pub fn from_core(kind: &str, e: Error) -> Self {
        let code = match e {
            Error::TooLarge(_) | Error::AtMost(..) => FileErrorCode::TooLarge,
            Error::NoInverse(_) => FileErrorCode::NoInverse,
            Error::BadState(_) => FileErrorCode::BadState,
            _ => FileErrorCode::Invalid,
        };
        FileError {
            code,
            parameter: e.parameter(),
            message: alloc::format!("{kind}: {e}"),
            core: Some(e),
        }
    }

    /// The same error with `prefix: ` in front of its message.
    pub fn context(mut self, prefix: &str) -> Self {
        self.message = alloc::format!("{prefix}: {}", self.message);
        self
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for FileError {}
