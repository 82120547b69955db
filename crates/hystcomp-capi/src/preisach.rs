//! The Preisach model (memory-curve simulation over an L x L weight grid) and
//! its numerical inverse, behind opaque handles: the grid and its Everett
//! tables live on the heap, allocated once at creation with the state.
use crate::handle::{self, handle, Channel};
use crate::ptr::slice;
use crate::result::{hystcomp_result, Failure, Message};
use hystcomp::preisach::{Density, Initial, Preisach, PreisachConfig, PreisachInverse};

/// How each grid cell's weight is spread (see docs/preisach.md).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum hystcomp_preisach_density {
    /// Uniformly over the cell: continuous output ("cell").
    Cell = 0,
    /// On the cell's centre relay: a staircase ("relay").
    Relay = 1,
}

/// The state a Preisach model starts from.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum hystcomp_preisach_initial {
    /// All relays at -1.
    Negative = 0,
    /// All relays at +1.
    Positive = 1,
    /// The state a decaying sinusoid leaves (Leang & Devasia section VI).
    Demagnetized = 2,
}

/// A Preisach model and its state (one channel). Opaque: create with
/// hystcomp_preisach_new() or hystcomp_preisach_load_path()/_buffer(),
/// release with hystcomp_preisach_free(). Not thread-safe: one thread at a
/// time per handle.
pub struct hystcomp_preisach {
    pub(crate) channel: Channel<Preisach>,
}

handle!(hystcomp_preisach: Preisach, "preisach");

/// The numerical inverse of a Preisach model and its state. Opaque: create
/// with hystcomp_preisach_inverse_new(), release with
/// hystcomp_preisach_inverse_free().
pub struct hystcomp_preisach_inverse {
    pub(crate) channel: Channel<PreisachInverse>,
}

handle!(hystcomp_preisach_inverse: PreisachInverse, "inverse");

/// The refusal of a C enum argument that is none of the enum's numbers (C
/// passes any `int`), naming `param`, the value and the values it takes.
fn unknown(param: &'static str, value: i32, expected: &str) -> Failure {
    Failure::new(
        hystcomp_result::InvalidParameter,
        param,
        Message::Owned(format!("{param} is {value}: expected {expected}")),
    )
}

/// The `density` argument of C (a hystcomp_preisach_density number).
fn density(value: i32) -> Result<Density, Failure> {
    const CELL: i32 = hystcomp_preisach_density::Cell as i32;
    const RELAY: i32 = hystcomp_preisach_density::Relay as i32;
    match value {
        CELL => Ok(Density::Cell),
        RELAY => Ok(Density::Relay),
        _ => Err(unknown(
            "density",
            value,
            "HYSTCOMP_PREISACH_DENSITY_CELL (0) or HYSTCOMP_PREISACH_DENSITY_RELAY (1)",
        )),
    }
}

/// The `initial` argument of C (a hystcomp_preisach_initial number).
fn initial(value: i32) -> Result<Initial, Failure> {
    const NEGATIVE: i32 = hystcomp_preisach_initial::Negative as i32;
    const POSITIVE: i32 = hystcomp_preisach_initial::Positive as i32;
    const DEMAGNETIZED: i32 = hystcomp_preisach_initial::Demagnetized as i32;
    match value {
        NEGATIVE => Ok(Initial::Negative),
        POSITIVE => Ok(Initial::Positive),
        DEMAGNETIZED => Ok(Initial::Demagnetized),
        _ => Err(unknown(
            "initial",
            value,
            "HYSTCOMP_PREISACH_INITIAL_NEGATIVE (0), HYSTCOMP_PREISACH_INITIAL_POSITIVE (1) \
             or HYSTCOMP_PREISACH_INITIAL_DEMAGNETIZED (2)",
        )),
    }
}

pub(crate) fn config(density: Density, initial: Initial) -> PreisachConfig {
    PreisachConfig {
        density,
        initial,
        ..PreisachConfig::default()
    }
}

/// Create a Preisach model from an `levels x levels` row-major lower-triangular
/// weight grid (`levels * levels` doubles; weights[i * levels + j] for
/// i >= j), the input range `u_min < u_max`, the density and the initial
/// state, with the default stack capacity and tolerance. The caller owns
/// `*out` and releases it with hystcomp_preisach_free().
///
/// `density` is a hystcomp_preisach_density and `initial` a
/// hystcomp_preisach_initial value, taken as plain numbers so that any value
/// is safe to pass: another number gives HYSTCOMP_RESULT_INVALID_PARAMETER
/// naming "density" or "initial", and `*out` is left unchanged.
///
/// # Safety
/// `weights` holds `levels * levels` doubles; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_new(
    weights: *const f64,
    levels: usize,
    u_min: f64,
    u_max: f64,
    density: i32,
    initial: i32,
    out: *mut *mut hystcomp_preisach,
) -> hystcomp_result {
    handle::create(out, || {
        let (d, i) = (self::density(density)?, self::initial(initial)?);
        let cells = levels
            .checked_mul(levels)
            .ok_or(Failure::too_large("levels", "levels * levels overflows"))?;
        if levels > hystcomp::preisach::MAX_LEVELS {
            return Err(hystcomp::Error::TooLarge("levels").into());
        }
        let w = slice(weights, cells, "weights")?;
        let model = Preisach::new(w, levels, u_min, u_max, config(d, i))?;
        Ok(model.into())
    })
}

/// Release a handle; NULL is ignored.
///
/// # Safety
/// `p` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_free(p: *mut hystcomp_preisach) {
    handle::release(p)
}

/// Return to the model's initial state, without allocating.
///
/// # Safety
/// `p` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_reset(p: *mut hystcomp_preisach) -> hystcomp_result {
    handle::reset(p)
}

/// One sample: consume input `u` (saturated to [u_min, u_max]), return the
/// output. Never allocates; NaN for NULL.
///
/// # Safety
/// `p` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_step(p: *mut hystcomp_preisach, u: f64) -> f64 {
    handle::step(p, u)
}

/// Run over `len` samples (in place allowed). Never allocates.
///
/// # Safety
/// `p` is NULL or a live handle; `input`/`output` hold `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_block(
    p: *mut hystcomp_preisach,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    handle::block(p, input, output, len)
}

/// Create the numerical inverse of a Preisach model (a copy: `forward` stays
/// usable and may be freed independently), started at the forward model's
/// initial state. The caller owns `*out` and releases it with
/// hystcomp_preisach_inverse_free().
///
/// # Safety
/// `forward` is NULL or a live handle; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_inverse_new(
    forward: *const hystcomp_preisach,
    out: *mut *mut hystcomp_preisach_inverse,
) -> hystcomp_result {
    handle::derive(forward, "forward", out, |model| Ok(model.inverse().into()))
}

/// Release a handle; NULL is ignored.
///
/// # Safety
/// `p` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_inverse_free(p: *mut hystcomp_preisach_inverse) {
    handle::release(p)
}

/// Return to the forward model's initial state, without allocating.
///
/// # Safety
/// `p` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_inverse_reset(
    p: *mut hystcomp_preisach_inverse,
) -> hystcomp_result {
    handle::reset(p)
}

/// One sample: the input that makes the model's output `v` (saturated at the
/// ends of the reachable range), advancing the model with it. Never
/// allocates; NaN for NULL.
///
/// # Safety
/// `p` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_inverse_step(
    p: *mut hystcomp_preisach_inverse,
    v: f64,
) -> f64 {
    handle::step(p, v)
}

/// Run over `len` desired outputs (in place allowed). Never allocates.
///
/// # Safety
/// `p` is NULL or a live handle; `input`/`output` hold `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_inverse_block(
    p: *mut hystcomp_preisach_inverse,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    handle::block(p, input, output, len)
}
