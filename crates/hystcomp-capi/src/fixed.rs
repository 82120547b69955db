//! Caller-allocated parameter and state structs (play, P-I, PID): the
//! boundary of their step and block functions (NULL checks, the panic guard,
//! the in-place rules of block functions), written once. No heap anywhere.
use crate::ptr::{by_mut, by_ref, Blocks};
use crate::result::{guard, guard_f64, hystcomp_result, Failure, Outcome};

/// Parameters in a caller-allocated struct that run on a caller-allocated
/// state struct. Neither method allocates.
pub(crate) trait Fixed {
    /// The state struct.
    type State;
    /// One sample: consume `x`, update `state`, return the output.
    fn step(&self, state: &mut Self::State, x: f64) -> Result<f64, Failure>;
    /// The samples of `blocks`, with the rules of [`Blocks::run`].
    fn block(&self, state: &mut Self::State, blocks: Blocks) -> Outcome;
}

/// The body of a `_step` function: NaN (and the last error) for NULL.
///
/// # Safety
/// `params` and `state` are NULL or point to valid structs.
#[inline(always)]
pub(crate) unsafe fn step<P: Fixed>(params: *const P, state: *mut P::State, x: f64) -> f64 {
    guard_f64(|| by_ref(params, "params")?.step(by_mut(state, "state")?, x))
}

/// The body of a `_block` function.
///
/// # Safety
/// `params` and `state` as for [`step`]; `input`/`output` as for
/// [`Blocks::new`].
pub(crate) unsafe fn block<P: Fixed>(
    params: *const P,
    state: *mut P::State,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    let blocks = Blocks::new(input, output, len);
    guard(|| by_ref(params, "params")?.block(by_mut(state, "state")?, blocks))
}
