//! A discrete transfer function in powers of z^-1 (scipy.signal's convention),
//! run in direct form II transposed, behind an opaque handle (the core keeps
//! the coefficients on the heap).
use crate::handle;
use crate::ptr::{by_mut, by_ref, slice, with_blocks};
use crate::result::{guard, guard_f64, hystcomp_result, Failure};
use hystcomp::discrete_tf::DiscreteTF;

/// A transfer function and its state (one channel). Opaque: create with
/// hystcomp_tf_new() or hystcomp_tf_load_path()/_buffer(), release with
/// hystcomp_tf_free(). Not thread-safe: one thread at a time per handle.
pub struct hystcomp_tf {
    pub(crate) tf: DiscreteTF,
    pub(crate) state: Vec<f64>,
    pub(crate) dt: f64,
}

impl hystcomp_tf {
    pub(crate) fn build(num: &[f64], den: &[f64], dt: f64) -> Result<Self, Failure> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(hystcomp::Error::NotPositive("dt").into());
        }
        let tf = DiscreteTF::new(num, den)?;
        let state = vec![0.0; tf.state_len()];
        Ok(hystcomp_tf { tf, state, dt })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        let tf = hystcomp_tf::build(slice(num, num_len, "num")?, slice(den, den_len, "den")?, dt)?;
        handle::publish(out, tf)
    })
}

/// Release a handle from hystcomp_tf_new() or hystcomp_tf_load_*(); NULL is
/// ignored.
///
/// # Safety
/// `tf` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_free(tf: *mut hystcomp_tf) {
    let _ = guard(|| {
        handle::free(tf);
        Ok(())
    });
}

/// The order (number of state variables) of the transfer function; 0 for NULL.
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_order(tf: *const hystcomp_tf) -> usize {
    tf.as_ref().map_or(0, |t| t.tf.order())
}

/// Return to rest (zero state).
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_reset(tf: *mut hystcomp_tf) -> hystcomp_result {
    guard(|| {
        let t = by_mut(tf, "tf")?;
        t.tf.init_state(&mut t.state);
        Ok(())
    })
}

/// One sample: consume `x`, return the output. Never allocates; NaN for NULL.
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_step(tf: *mut hystcomp_tf, x: f64) -> f64 {
    guard_f64(|| {
        let t = by_mut(tf, "tf")?;
        Ok(t.tf.step(&mut t.state, x))
    })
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
    guard(|| {
        let t = by_mut(tf, "tf")?;
        let (f, s) = (&t.tf, &mut t.state);
        with_blocks(input, output, len, |i, o| f.step_block(s, i, o))
    })
}

/// The sample time the transfer function was made for (NaN for NULL).
///
/// # Safety
/// `tf` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_dt(tf: *const hystcomp_tf) -> f64 {
    by_ref(tf, "tf").map_or(f64::NAN, |t| t.dt)
}
