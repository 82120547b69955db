//! The discrete PID of Shan & Leang section IV-D,
//! `Gc(z) = Kp + Ki z/(z - 1) + Kd (z - 1)/z`, with optional output limits and
//! conditional-integration anti-windup (see the core's `pid` module).
use crate::fixed::{self, Fixed};
use crate::ptr::{fill, Blocks};
use crate::result::{hystcomp_result, Failure, Outcome};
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

    /// These parameters, if the core accepts them and `dt` is a sample time.
    pub(crate) fn validated(self) -> Result<Self, Failure> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(hystcomp::Error::NotPositive("dt").into());
        }
        self.core()?;
        Ok(self)
    }
}

impl hystcomp_pid_state {
    /// Run `f` on the core's form of this state and store the result back.
    #[inline(always)]
    fn with_core<R>(&mut self, f: impl FnOnce(&mut PidState) -> R) -> R {
        let mut st = PidState {
            integral: self.integral,
            prev_error: self.prev_error,
        };
        let r = f(&mut st);
        (self.integral, self.prev_error) = (st.integral, st.prev_error);
        r
    }
}

impl Fixed for hystcomp_pid_params {
    type State = hystcomp_pid_state;

    #[inline(always)]
    fn step(&self, s: &mut hystcomp_pid_state, e: f64) -> Result<f64, Failure> {
        let pid = self.core()?;
        Ok(s.with_core(|st| pid.step(st, e)))
    }

    fn block(&self, s: &mut hystcomp_pid_state, blocks: Blocks) -> Outcome {
        let pid = self.core()?;
        s.with_core(|st| blocks.run(|i, o| pid.step_block(st, i, o)))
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
    let p = hystcomp_pid_params {
        kp,
        ki,
        kd,
        lo,
        hi,
        dt,
    };
    fill(params, "params", || p.validated())
}

/// Zero `*state` (the controller at rest).
///
/// # Safety
/// `state` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_state_init(
    state: *mut hystcomp_pid_state,
) -> hystcomp_result {
    let rest = hystcomp_pid_state {
        integral: 0.0,
        prev_error: 0.0,
    };
    fill(state, "state", || Ok(rest))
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
    fixed::step(params, state, e)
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
    fixed::block(params, state, input, output, len)
}
