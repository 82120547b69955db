//! The discrete PID of Shan & Leang section IV-D,
//! `Gc(z) = Kp + Ki z/(z - 1) + Kd (z - 1)/z`, with optional output limits and
//! conditional-integration anti-windup (see the core's `pid` module).
use crate::ptr::{by_mut, by_ref, with_blocks};
use crate::result::{guard, guard_f64, hystcomp_result, Failure};
use hystcomp::pid::{Pid, PidState};

/// Parameters of a PID. Caller-allocated; fill with hystcomp_pid_init() or
/// hystcomp_pid_load_path()/_buffer(). Gains are per sample (as in the paper);
/// `dt` is the sample time it was designed for (informational).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_pid_params {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (per sample).
    pub ki: f64,
    /// Derivative gain (per sample).
    pub kd: f64,
    /// Lower output limit (-INFINITY: none).
    pub lo: f64,
    /// Upper output limit (INFINITY: none).
    pub hi: f64,
    /// Sample time in seconds (not used by the step).
    pub dt: f64,
}

/// State of a PID: the running sum of the errors and the previous error.
/// Caller-allocated; zero it with hystcomp_pid_state_init().
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_pid_state {
    /// I_{k-1}.
    pub integral: f64,
    /// e_{k-1}.
    pub prev_error: f64,
}

impl hystcomp_pid_params {
    /// The core PID (a few comparisons: the step re-checks the plain fields
    /// so that a struct edited by hand can never produce garbage silently).
    #[inline(always)]
    pub(crate) fn core(&self) -> Result<Pid, hystcomp::Error> {
        Pid::new(self.kp, self.ki, self.kd)?.with_limits(self.lo, self.hi)
    }

    pub(crate) fn build(
        kp: f64,
        ki: f64,
        kd: f64,
        lo: f64,
        hi: f64,
        dt: f64,
    ) -> Result<Self, Failure> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(hystcomp::Error::NotPositive("dt").into());
        }
        let p = hystcomp_pid_params {
            kp,
            ki,
            kd,
            lo,
            hi,
            dt,
        };
        p.core()?;
        Ok(p)
    }
}

/// Validate and fill `*params`. `lo`/`hi` are the output limits (`lo < hi`;
/// -INFINITY / INFINITY for an open side); `dt > 0` the sample time.
///
/// # Safety
/// `params` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_init(
    params: *mut hystcomp_pid_params,
    kp: f64,
    ki: f64,
    kd: f64,
    lo: f64,
    hi: f64,
    dt: f64,
) -> hystcomp_result {
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = hystcomp_pid_params::build(kp, ki, kd, lo, hi, dt)?;
        Ok(())
    })
}

/// Zero `*state` (the controller at rest).
///
/// # Safety
/// `state` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_state_init(
    state: *mut hystcomp_pid_state,
) -> hystcomp_result {
    guard(|| {
        *by_mut(state, "state")? = hystcomp_pid_state {
            integral: 0.0,
            prev_error: 0.0,
        };
        Ok(())
    })
}

/// One sample: consume the error `e`, return the control output. Never
/// allocates; NaN if a pointer is NULL or the parameters are invalid.
///
/// # Safety
/// `params` and `state` are NULL or point to valid structs.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_step(
    params: *const hystcomp_pid_params,
    state: *mut hystcomp_pid_state,
    e: f64,
) -> f64 {
    guard_f64(|| {
        let pid = by_ref(params, "params")?.core()?;
        let s = by_mut(state, "state")?;
        let mut st = PidState {
            integral: s.integral,
            prev_error: s.prev_error,
        };
        let u = pid.step(&mut st, e);
        s.integral = st.integral;
        s.prev_error = st.prev_error;
        Ok(u)
    })
}

/// Run over `len` errors (in place allowed, see hystcomp_pi_block()).
///
/// # Safety
/// As hystcomp_pid_step(); `input`/`output` hold `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_block(
    params: *const hystcomp_pid_params,
    state: *mut hystcomp_pid_state,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let pid = by_ref(params, "params")?.core()?;
        let s = by_mut(state, "state")?;
        let mut st = PidState {
            integral: s.integral,
            prev_error: s.prev_error,
        };
        with_blocks(input, output, len, |i, o| pid.step_block(&mut st, i, o))?;
        s.integral = st.integral;
        s.prev_error = st.prev_error;
        Ok(())
    })
}
