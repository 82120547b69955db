//! Result codes, the per-thread last error, and the panic boundary that every
//! entry point goes through.
use std::cell::RefCell;
use std::ffi::{c_char, CStr};
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a hystcomp call returns. The numbers are part of the ABI and never
/// change; new codes are only ever appended.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum hystcomp_result {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL (the parameter names it).
    NullPointer = 1,
    /// A parameter is invalid: non-finite, negative, not increasing, wrong
    /// length, ... (the parameter and the message say which and why).
    InvalidParameter = 2,
    /// The operator has no inverse (the parameter names the failing condition:
    /// "slopes", "initial", "thresholds").
    NoInverse = 3,
    /// A state vector does not belong to the operator.
    BadState = 4,
    /// A model file is not valid JSON, or not a valid hystcomp model (unknown
    /// or duplicated key, wrong type, wrong schema).
    ParseError = 5,
    /// An array or a file is larger than this ABI accepts (for example more
    /// than HYSTCOMP_PI_MAX_PLAYS plays, or a model file over
    /// HYSTCOMP_MAX_MODEL_BYTES).
    TooLarge = 6,
    /// A model file holds another kind of model than the function loads.
    WrongKind = 7,
    /// A model file could not be opened or read.
    IoError = 8,
    /// A Rust panic was caught at the boundary (a bug in hystcomp: please
    /// report it). No state passed to the failing call should be trusted.
    Panic = 9,
}

/// Longest parameter name kept by the last error (bytes, NUL included).
const PARAM_LEN: usize = 64;
/// Longest message kept by the last error (bytes, NUL included).
const MESSAGE_LEN: usize = 512;

struct LastError {
    param: [u8; PARAM_LEN],
    message: [u8; MESSAGE_LEN],
}

thread_local! {
    static LAST: RefCell<LastError> = const {
        RefCell::new(LastError { param: [0; PARAM_LEN], message: [0; MESSAGE_LEN] })
    };
}

/// The message of a failure, formatted into the last-error buffer without
/// allocating (owned text only appears on setup paths: parse errors, I/O).
#[derive(Debug)]
pub(crate) enum Message {
    Static(&'static str),
    Core(hystcomp::Error),
    Owned(String),
}

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Message::Static(s) => f.write_str(s),
            Message::Core(e) => write!(f, "{e}"),
            Message::Owned(s) => f.write_str(s),
        }
    }
}

/// A failed call: its code, the parameter it names, and a message.
#[derive(Debug)]
pub(crate) struct Failure {
    pub code: hystcomp_result,
    pub param: &'static str,
    pub message: Message,
}

impl Failure {
    pub fn new(code: hystcomp_result, param: &'static str, message: Message) -> Self {
        Failure {
            code,
            param,
            message,
        }
    }

    pub fn null(param: &'static str) -> Self {
        Failure::new(
            hystcomp_result::NullPointer,
            param,
            Message::Static("a required pointer is NULL"),
        )
    }

    pub fn too_large(param: &'static str, message: &'static str) -> Self {
        Failure::new(hystcomp_result::TooLarge, param, Message::Static(message))
    }

    /// `BAD_STATE` naming "len" unless `len` is `state_len`, the handle's state
    /// length (`message` names the function that tells it).
    pub(crate) fn check_state_len(len: usize, state_len: usize, message: &'static str) -> Outcome {
        if len == state_len {
            return Ok(());
        }
        Err(Failure::new(
            hystcomp_result::BadState,
            "len",
            Message::Static(message),
        ))
    }
}

impl From<hystcomp::Error> for Failure {
    fn from(e: hystcomp::Error) -> Self {
        use hystcomp::Error as E;
        let code = match e {
            E::NoInverse(_) => hystcomp_result::NoInverse,
            E::BadState(_) => hystcomp_result::BadState,
            E::TooLarge(_) | E::AtMost(..) => hystcomp_result::TooLarge,
            _ => hystcomp_result::InvalidParameter,
        };
        Failure::new(code, e.parameter(), Message::Core(e))
    }
}

pub(crate) type Outcome = Result<(), Failure>;

/// Copies as much of a string as fits, always NUL-terminated.
struct Buf<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl fmt::Write for Buf<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = self.buf.len().saturating_sub(1 + self.len);
        let mut take = s.len().min(room);
        // Never cut a UTF-8 sequence in half.
        while take > 0 && !s.is_char_boundary(take) {
            take -= 1;
        }
        self.buf[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

fn fill(buf: &mut [u8], args: fmt::Arguments<'_>) {
    let mut b = Buf { buf, len: 0 };
    let _ = b.write_fmt(args);
    let end = b.len;
    b.buf[end] = 0;
}

fn record(f: &Failure) {
    // try_with: during thread teardown the slot may be gone; then there is
    // nowhere to record and the code alone must do.
    let _ = LAST.try_with(|last| {
        if let Ok(mut last) = last.try_borrow_mut() {
            fill(&mut last.param, format_args!("{}", f.param));
            fill(&mut last.message, format_args!("{}", f.message));
        }
    });
}

/// The panic boundary: runs `f`, records a failure or a caught panic in the
/// last error, and turns it into the value `failed` gives for its code.
#[inline(always)]
fn boundary<T>(
    f: impl FnOnce() -> Result<T, Failure>,
    failed: impl FnOnce(hystcomp_result) -> T,
) -> T {
    let failure = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => return v,
        Ok(Err(failure)) => failure,
        Err(_) => Failure::new(
            hystcomp_result::Panic,
            "",
            Message::Static("internal error: a panic was caught at the C boundary"),
        ),
    };
    record(&failure);
    failed(failure.code)
}

/// Runs an entry point behind the panic boundary and records a failure.
pub(crate) fn guard(f: impl FnOnce() -> Outcome) -> hystcomp_result {
    boundary(|| f().map(|()| hystcomp_result::Ok), |code| code)
}

/// Runs a step function behind the panic boundary: NaN on failure or panic.
#[inline(always)]
pub(crate) fn guard_f64(f: impl FnOnce() -> Result<f64, Failure>) -> f64 {
    boundary(f, |_| f64::NAN)
}

/// The name of the result code numbered `result` as a static NUL-terminated
/// string, e.g. "HYSTCOMP_RESULT_NO_INVERSE"; "unknown result" for a number
/// that is no code of this library (a code appended by a newer header, or
/// garbage). The argument is a plain number so that any value is safe to
/// pass; a hystcomp_result converts to it implicitly. Never NULL; the caller
/// must not free it.
#[no_mangle]
pub extern "C" fn hystcomp_result_name(result: i32) -> *const c_char {
    const OK: i32 = hystcomp_result::Ok as i32;
    const NULL_POINTER: i32 = hystcomp_result::NullPointer as i32;
    const INVALID_PARAMETER: i32 = hystcomp_result::InvalidParameter as i32;
    const NO_INVERSE: i32 = hystcomp_result::NoInverse as i32;
    const BAD_STATE: i32 = hystcomp_result::BadState as i32;
    const PARSE_ERROR: i32 = hystcomp_result::ParseError as i32;
    const TOO_LARGE: i32 = hystcomp_result::TooLarge as i32;
    const WRONG_KIND: i32 = hystcomp_result::WrongKind as i32;
    const IO_ERROR: i32 = hystcomp_result::IoError as i32;
    const PANIC: i32 = hystcomp_result::Panic as i32;
    let s: &'static CStr = match result {
        OK => c"HYSTCOMP_RESULT_OK",
        NULL_POINTER => c"HYSTCOMP_RESULT_NULL_POINTER",
        INVALID_PARAMETER => c"HYSTCOMP_RESULT_INVALID_PARAMETER",
        NO_INVERSE => c"HYSTCOMP_RESULT_NO_INVERSE",
        BAD_STATE => c"HYSTCOMP_RESULT_BAD_STATE",
        PARSE_ERROR => c"HYSTCOMP_RESULT_PARSE_ERROR",
        TOO_LARGE => c"HYSTCOMP_RESULT_TOO_LARGE",
        WRONG_KIND => c"HYSTCOMP_RESULT_WRONG_KIND",
        IO_ERROR => c"HYSTCOMP_RESULT_IO_ERROR",
        PANIC => c"HYSTCOMP_RESULT_PANIC",
        _ => c"unknown result",
    };
    s.as_ptr()
}

/// A string of the last error of this thread ("" while the slot is gone or
/// busy, which only happens during thread teardown).
fn last_error(field: fn(&LastError) -> &[u8]) -> *const c_char {
    LAST.try_with(|last| match last.try_borrow() {
        Ok(l) => field(&l).as_ptr().cast(),
        Err(_) => c"".as_ptr(),
    })
    .unwrap_or(c"".as_ptr())
}

/// The parameter named by the last failed call on this thread (for example
/// "thresholds", "weights", "g0", "params"), as a NUL-terminated string; empty
/// if no call failed yet. Successful calls leave it unchanged. The string is
/// owned by the library (thread-local storage): do not free it; it stays valid
/// until the next failing call on the same thread.
#[no_mangle]
pub extern "C" fn hystcomp_last_error_parameter() -> *const c_char {
    last_error(|l| &l.param)
}

/// The message of the last failed call on this thread (what was wrong and what
/// was expected; for model files, where), as a NUL-terminated string owned by
/// the library, valid until the next failing call on the same thread; empty if
/// no call failed yet. Messages longer than 511 bytes are cut.
#[no_mangle]
pub extern "C" fn hystcomp_last_error_message() -> *const c_char {
    last_error(|l| &l.message)
}

/// The library version ("0.1.0"), a static NUL-terminated string.
#[no_mangle]
pub extern "C" fn hystcomp_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn messages_are_cut_at_char_boundaries() {
        let mut b = [0u8; 6];
        fill(&mut b, format_args!("ab\u{e9}\u{e9}"));
        // "ab" + one 2-byte char fits in 5 bytes; the second would not.
        assert_eq!(
            CStr::from_bytes_until_nul(&b).unwrap().to_str().unwrap(),
            "ab\u{e9}"
        );
    }

    #[test]
    fn panics_become_codes() {
        let r = guard(|| panic!("boom"));
        assert_eq!(r, hystcomp_result::Panic);
        assert!(guard_f64(|| panic!("boom")).is_nan());
    }
}
