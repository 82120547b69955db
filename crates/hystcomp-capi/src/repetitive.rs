//! The plug-in repetitive controller of Shan & Leang Fig. 1(a) behind an opaque
//! handle: its delay line of N - m1 + 1 samples is allocated once, at creation.
use crate::handle::{self, handle, Channel};
use crate::result::hystcomp_result;
use hystcomp::repetitive::RepetitiveControl;

/// A repetitive controller and its state (one channel). Opaque: create with
/// hystcomp_rc_new() or hystcomp_rc_load_path()/_buffer(), release with
/// hystcomp_rc_free(). Not thread-safe: one thread at a time per handle.
pub struct hystcomp_rc {
    pub(crate) channel: Channel<RepetitiveControl>,
}

handle!(hystcomp_rc: RepetitiveControl, "rc");

/// Create a repetitive controller: period N (samples, N >= m1 + m2 + 2),
/// gain `k_rc >= 0`, `Q(z) = a/(z + b)` (|a| + |b| <= 1, |b| < 1), leads
/// `P1 = z^m1`, `P2 = z^m2`; at rest. Allocates the delay line here (never
/// later). The caller owns `*out` and releases it with hystcomp_rc_free().
///
/// # Safety
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_new(
    period: usize,
    k_rc: f64,
    a: f64,
    b: f64,
    m1: usize,
    m2: usize,
    out: *mut *mut hystcomp_rc,
) -> hystcomp_result {
    handle::create(out, || {
        Ok(RepetitiveControl::new(period, k_rc, (a, b), m1, m2)?.into())
    })
}

/// Release a handle; NULL is ignored.
///
/// # Safety
/// `rc` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_free(rc: *mut hystcomp_rc) {
    handle::release(rc)
}

/// Return to rest (zero delay line), without allocating.
///
/// # Safety
/// `rc` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_reset(rc: *mut hystcomp_rc) -> hystcomp_result {
    handle::reset(rc)
}

/// One sample: consume the tracking error `e`, return the RC output to add
/// to the error entering the feedback controller. Never allocates; NaN for
/// NULL, and NaN with the state unchanged (and the last error naming "x")
/// for a non-finite `e` or one that overflows the output or the delay line.
///
/// # Safety
/// `rc` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_step(rc: *mut hystcomp_rc, e: f64) -> f64 {
    handle::step(rc, e)
}

/// Run over `len` errors (in place allowed). A non-finite error, or one that
/// overflows the output or the delay line, refuses the block with
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming "input": the state is then as
/// before the block (the outputs unspecified). Never allocates.
///
/// # Safety
/// `rc` is NULL or a live handle; `input`/`output` hold `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_block(
    rc: *mut hystcomp_rc,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    handle::block(rc, input, output, len)
}
