//! The play (backlash) operator, Shan & Leang eq. (8)-(9):
//! `y_k = max(u_k - r, min(u_k + r, y_{k-1}))`.
use crate::fixed::{self, Fixed};
use crate::ptr::{by_mut, by_ref, fill, Blocks};
use crate::result::{guard, hystcomp_result, Failure, Outcome};
use hystcomp::{Operator, Play};

/// Parameters of a play operator. Caller-allocated; fill with
/// hystcomp_play_init() or hystcomp_play_load_path()/_buffer(). The library
/// keeps no pointer to it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_play_params {
    /// Threshold r >= 0 (half the dead band).
    pub r: f64,
    /// Output before the first sample.
    pub initial: f64,
}

/// State of a play operator: its last output. Caller-allocated; set with
/// hystcomp_play_state_init().
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_play_state {
    /// The last output.
    pub y: f64,
}

impl hystcomp_play_params {
    pub(crate) fn core(&self) -> Result<Play, hystcomp::Error> {
        Play::new(self.r, self.initial)
    }
}

impl Fixed for hystcomp_play_params {
    type State = hystcomp_play_state;

    #[inline(always)]
    fn step(&self, s: &mut hystcomp_play_state, u: f64) -> Result<f64, Failure> {
        s.y = hystcomp::play::play(self.r, u, s.y);
        Ok(s.y)
    }

    fn block(&self, s: &mut hystcomp_play_state, blocks: Blocks) -> Outcome {
        // Play::new cannot fail on parameters that passed init; a caller that
        // edited the struct gets the check here (it costs nothing per sample).
        let op = self.core()?;
        let mut st = [s.y];
        blocks.run(|i, o| op.step_block(&mut st, i, o))?;
        s.y = st[0];
        Ok(())
    }
}

/// Validate `r` (finite, >= 0) and `initial` (finite) and write them to
/// `*params`. On failure `*params` is left unchanged.
///
/// # Safety
/// `params` is NULL or points to a writable hystcomp_play_params.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_init(
    params: *mut hystcomp_play_params,
    r: f64,
    initial: f64,
) -> hystcomp_result {
    fill(params, "params", || {
        let p = hystcomp_play_params { r, initial };
        p.core()?;
        Ok(p)
    })
}

/// Set `*state` to the operator's initial state (output = params->initial).
///
/// # Safety
/// `params` is NULL or points to a hystcomp_play_params; `state` is NULL or
/// points to a writable hystcomp_play_state.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_state_init(
    params: *const hystcomp_play_params,
    state: *mut hystcomp_play_state,
) -> hystcomp_result {
    guard(|| {
        let p = by_ref(params, "params")?;
        by_mut(state, "state")?.y = p.initial;
        Ok(())
    })
}

/// Advance one sample: consume `u`, update `*state`, return the output.
/// Never allocates; returns NaN if a pointer is NULL.
///
/// # Safety
/// `params` and `state` are NULL or point to valid structs.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_step(
    params: *const hystcomp_play_params,
    state: *mut hystcomp_play_state,
    u: f64,
) -> f64 {
    fixed::step(params, state, u)
}

/// Advance over `len` samples: `output[i]` is the output for `input[i]`.
/// `input == output` (in place) is allowed; partly overlapping arrays are not.
/// Never allocates.
///
/// # Safety
/// `params`/`state` as in hystcomp_play_step(); `input` and `output` are NULL
/// (only when `len` is 0) or point to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_block(
    params: *const hystcomp_play_params,
    state: *mut hystcomp_play_state,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    fixed::block(params, state, input, output, len)
}
