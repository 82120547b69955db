//! A discrete transfer function in powers of z^-1 (scipy.signal's convention),
//! run in direct form II transposed, behind an opaque handle (the core keeps
//! the coefficients on the heap).
use crate::handle::{self, handle, Channel};
use crate::ptr::{by_ref, slice};
use crate::result::hystcomp_result;
use hystcomp::discrete_tf::DiscreteTF;

/// A transfer function and its state (one channel). Opaque: create with
/// hystcomp_tf_new() or hystcomp_tf_load_path()/_buffer(), release with
/// hystcomp_tf_free(). Not thread-safe: one thread at a time per handle.
pub struct hystcomp_tf {
    pub(crate) channel: Channel<DiscreteTF>,
    pub(crate) dt: f64,
}

handle!(hystcomp_tf: DiscreteTF, "tf", with dt);

impl hystcomp_tf {
    pub(crate) fn new(tf: DiscreteTF, dt: f64) -> Self {
        hystcomp_tf {
            channel: Channel::new(tf),
            dt,
        }
    }
}

/// Create a transfer function from `num_len` numerator and `den_len`
/// denominator coefficients (powers of z^-1, den[0] != 0) and the sample time
/// `dt > 0`, at rest. Writes the new handle to `*out`; the caller owns it and
/// must release it with hystcomp_tf_free().
///
/// # Safety
/// `num`/`den` hold `num_len`/`den_len` doubles; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_new(
    num: *const f64,
    num_len: usize,
    den: *const f64,
    den_len: usize,
    dt: f64,
    out: *mut *mut hystcomp_tf,
) -> hystcomp_result {
    handle::create(out, || {
        let (num, den) = (slice(num, num_len, "num")?, slice(den, den_len, "den")?);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(hystcomp::Error::NotPositive("dt").into());
        }
        Ok(hystcomp_tf::new(DiscreteTF::new(num, den)?, dt))
    })
}

/// Release a handle from hystcomp_tf_new() or hystcomp_tf_load_*(); NULL is
/// ignored.
///
/// # Safety
/// `tf` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_free(tf: *mut hystcomp_tf) {
    handle::release(tf)
}

/// The order (number of state variables) of the transfer function; 0 for NULL.
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_order(tf: *const hystcomp_tf) -> usize {
    tf.as_ref().map_or(0, |t| t.channel.model.order())
}

/// Return to rest (zero state).
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_reset(tf: *mut hystcomp_tf) -> hystcomp_result {
    handle::reset(tf)
}

/// One sample: consume `x`, return the output. Never allocates; NaN for NULL.
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_step(tf: *mut hystcomp_tf, x: f64) -> f64 {
    handle::step(tf, x)
}

/// Run over `len` samples (in place allowed). Never allocates.
///
/// # Safety
/// `tf` is NULL or a live handle; `input`/`output` hold `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_block(
    tf: *mut hystcomp_tf,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    handle::block(tf, input, output, len)
}

/// The sample time the transfer function was made for (NaN for NULL).
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_dt(tf: *const hystcomp_tf) -> f64 {
    by_ref(tf, "tf").map_or(f64::NAN, |t| t.dt)
}
