//! The one error type of the core: a small `Copy` enum that names the bad
//! parameter. No strings are built in hot code; `Display` writes the message.
use core::fmt;

/// What was wrong with a parameter or an input. The `&'static str` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// A value (or an element of an array) is NaN or infinite.
    NonFinite(&'static str),
    /// An array that must hold at least one element is empty.
    Empty(&'static str),
    /// A value that must be >= 0 is negative.
    Negative(&'static str),
    /// A value that must be > 0 is zero or negative.
    NotPositive(&'static str),
    /// A value that must be non-zero is zero.
    Zero(&'static str),
    /// An array that must be strictly increasing is not.
    NotIncreasing(&'static str),
    /// Two arrays (or an array and a count) that must match in length do not.
    LengthMismatch(&'static str),
    /// A value lies outside its allowed range.
    OutOfRange(&'static str),
    /// An array or count is larger than allowed.
    TooLarge(&'static str),
    /// The operator has no inverse; the string says which condition fails.
    NoInverse(&'static str),
    /// A state vector does not belong to this operator (wrong length or content).
    BadState(&'static str),
    /// A structural condition (stability, shape, ...) fails; the string says which.
    Invalid(&'static str),
    /// A linear system that must be strictly proper (no direct feedthrough,
    /// `num[0] = 0`) is not; the string names the system.
    NotStrictlyProper(&'static str),
    /// A simulation left its bound or produced NaN/inf; the string names the signal.
    Diverged(&'static str),
    /// A square grid that must be lower-triangular has a non-zero entry above
    /// its diagonal.
    NotLowerTriangular(&'static str),
    /// A name that must be one of a fixed set is not; the second string lists
    /// the set (`"\"cell\" or \"relay\""`).
    NotOneOf(&'static str, &'static str),
    /// A count is above its limit: the parameter, the limit and what is
    /// counted (`AtMost("thresholds", MAX_PLAYS, "plays")`).
    AtMost(&'static str, usize, &'static str),
    /// A condition on a parameter fails; the second string says what was
    /// expected (`Expected("q", "|a| + |b| <= 1 and |b| < 1")`).
    Expected(&'static str, &'static str),
}

impl Error {
    /// The name of the parameter (or condition) the error is about.
    pub fn parameter(&self) -> &'static str {
        match *self {
            Error::NonFinite(p)
            | Error::Empty(p)
            | Error::Negative(p)
            | Error::NotPositive(p)
            | Error::Zero(p)
            | Error::NotIncreasing(p)
            | Error::LengthMismatch(p)
            | Error::OutOfRange(p)
            | Error::TooLarge(p)
            | Error::NoInverse(p)
            | Error::BadState(p)
            | Error::Invalid(p)
            | Error::NotStrictlyProper(p)
            | Error::Diverged(p)
            | Error::NotLowerTriangular(p)
            | Error::NotOneOf(p, _)
            | Error::AtMost(p, _, _)
            | Error::Expected(p, _) => p,
        }
    }

    /// A short phrase saying what was expected.
    pub fn expected(&self) -> &'static str {
        match *self {
            Error::NonFinite(_) => "expected finite numbers (no NaN or inf)",
            Error::Empty(_) => "expected at least one element",
            Error::Negative(_) => "expected a value >= 0",
            Error::NotPositive(_) => "expected a value > 0",
            Error::Zero(_) => "expected a non-zero value",
            Error::NotIncreasing(_) => "expected strictly increasing values",
            Error::LengthMismatch(_) => "expected matching lengths",
            Error::OutOfRange(_) => "value outside its allowed range",
            Error::TooLarge(_) => "larger than allowed",
            Error::NoInverse(_) => "the operator has no inverse",
            Error::BadState(_) => "state does not belong to this operator",
            Error::Invalid(_) => "invalid",
            Error::NotStrictlyProper(_) => {
                "expected a strictly proper system (num[0] = 0, no direct feedthrough)"
            }
            Error::Diverged(_) => "the simulation diverged (left its bound or became non-finite)",
            Error::NotLowerTriangular(_) => {
                "expected a square lower-triangular grid (zeros above the diagonal)"
            }
            Error::NotOneOf(_, _) => "expected one of",
            Error::AtMost(_, _, _) => "larger than allowed",
            Error::Expected(_, what) => what,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NotOneOf(p, set) => write!(f, "{p}: expected one of {set}"),
            Error::AtMost(p, n, what) => write!(f, "{p}: expected at most {n} {what}"),
            Error::Expected(p, what) => write!(f, "{p}: expected {what}"),
            Error::NoInverse("kind") => f.write_str(
                "kind: this kind of operator has no inverse (a play's output stays constant \
                 while the input moves inside its dead band)",
            ),
            Error::NoInverse("slopes") => f.write_str(
                "slopes: no exact inverse: the initial loading curve must be strictly \
                 increasing (k > 0 and k + w_0 + ... + w_i > 0 for every i)",
            ),
            Error::NoInverse("initial") => f.write_str(
                "initial: no exact inverse: it is built for plays starting at zero, \
                 and this operator's initial state is not zero",
            ),
            _ => write!(f, "{}: {}", self.parameter(), self.expected()),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, Error>;

/// Check that every value is finite.
pub fn check_finite(name: &'static str, xs: &[f64]) -> Result<()> {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite(name))
    }
}

/// Index of the first element of `x` that is NaN or infinite, if any.
///
/// Chunks are scanned without branches (the loop vectorises), and only the
/// chunk holding such an element is searched for it.
pub fn first_nonfinite(x: &[f64]) -> Option<usize> {
    const CHUNK: usize = 1024;
    x.chunks(CHUNK).enumerate().find_map(|(c, part)| {
        if part.iter().fold(false, |bad, v| bad | !v.is_finite()) {
            part.iter()
                .position(|v| !v.is_finite())
                .map(|i| c * CHUNK + i)
        } else {
            None
        }
    })
}

/// Check that one value is finite.
pub fn check_finite1(name: &'static str, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite(name))
    }
}

/// Check that a list named `name` has at least one and at most `max` elements
/// (`what` names them in the error: `AtMost("taus", MAX_SECTIONS, "sections")`).
#[cfg(feature = "alloc")]
pub(crate) fn check_count(
    name: &'static str,
    len: usize,
    max: usize,
    what: &'static str,
) -> Result<()> {
    if len == 0 {
        return Err(Error::Empty(name));
    }
    if len > max {
        return Err(Error::AtMost(name, max, what));
    }
    Ok(())
}
/// Sample times in model files: 1e-15 s to 1e9 s (outside, frequency grids
/// overflow; it is not a sample time).
pub struct SampleTime;

/// cbindgen:ignore
impl SampleTime {
    /// Smallest sample time accepted, in seconds.
    pub const MIN: f64 = 1e-15;
    /// Largest sample time accepted, in seconds.
    pub const MAX: f64 = 1e9;

    /// Check a sample time named `name`.
    pub fn check(name: &'static str, dt: f64) -> crate::error::Result<f64> {
        if !dt.is_finite() {
            return Err(Error::NonFinite(name));
        }
        if dt <= 0.0 {
            return Err(Error::NotPositive(name));
        }
        if !(Self::MIN..=Self::MAX).contains(&dt) {
            return Err(Error::OutOfRange(name));
        }
        Ok(dt)
    }
}
