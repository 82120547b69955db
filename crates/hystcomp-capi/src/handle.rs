//! Opaque handles: a model whose parameters live on the heap in the core (a
//! Preisach grid and its tables, a repetitive controller's delay line, a
//! transfer function's coefficients, any operator) together with one state,
//! created by a `_new`, `_load_*` or `_inverse` function and released by the
//! matching `_free`.
//!
//! Every handle is a [`Channel`] (a model and its state) under its C name; the
//! `extern "C"` functions of each handle are one-line calls of the generic
//! functions here, so that the boundary (NULL checks, the panic guard, the
//! in-place rules of block functions) is written once.
use crate::operator::Held;
use crate::ptr::{by_mut, by_ref, fill, Blocks};
use crate::result::{guard, guard_f64, hystcomp_result, Failure, Message};
use hystcomp::discrete_tf::DiscreteTF;
use hystcomp::preisach::{Preisach, PreisachInverse};
use hystcomp::repetitive::{RcMark, RcState, RepetitiveControl};
use hystcomp::Operator;

/// A model that runs sample by sample on a state of its own type. Only
/// [`Model::initial`] allocates; the other methods never do.
pub(crate) trait Model {
    /// The state the model runs on.
    type State;
    /// What [`Model::keep`] saves besides the scratch.
    type Mark: Copy;
    /// A new state at the model's initial state (allocates: setup only).
    fn initial(&self) -> Self::State;
    /// Return `state` to the initial state.
    fn restart(&self, state: &mut Self::State);
    /// Consume one sample, return the output.
    fn advance(&self, state: &mut Self::State, x: f64) -> f64;
    /// The length of the scratch [`Model::advance_finite`] takes.
    fn spare_len(&self) -> usize {
        0
    }
    /// [`Model::advance`] for a finite `x` whose output is finite: `None`
    /// otherwise, with the state as it was (`spare`, [`Model::spare_len`]
    /// long, keeps a copy while the sample runs).
    fn advance_finite(&self, state: &mut Self::State, spare: &mut [f64], x: f64) -> Option<f64> {
        let _ = spare;
        if !x.is_finite() {
            return None;
        }
        let y = self.advance(state, x);
        y.is_finite().then_some(y)
    }
    /// Save into `spare` (and the mark) what the next `n` samples change,
    /// for [`Model::restore`].
    fn keep(&self, state: &Self::State, spare: &mut [f64], n: usize) -> Self::Mark;
    /// Put back the state [`Model::keep`] saved.
    fn restore(&self, state: &mut Self::State, spare: &[f64], mark: Self::Mark);
    /// Consume `input`, write the outputs to `output` (same length).
    fn advance_block(&self, state: &mut Self::State, input: &[f64], output: &mut [f64]);
    /// [`Model::advance_block`] on finite inputs, stopping at the first
    /// sample whose output (or new state) is not finite: its index, the
    /// state then to be restored.
    fn advance_block_finite(
        &self,
        state: &mut Self::State,
        input: &[f64],
        output: &mut [f64],
    ) -> Option<usize> {
        self.advance_block(state, input, output);
        hystcomp::error::first_nonfinite(output)
    }
}

/// [`Model`] for models whose state is a flat `Vec<f64>` with the methods of
/// [`Operator`] (the operators, what the generic operator handle holds, and
/// the transfer function, which has them without being an operator).
macro_rules! flat_state_models {
    ($($model:ty),+) => {$(
        impl Model for $model {
            type State = Vec<f64>;
            type Mark = ();
            fn initial(&self) -> Vec<f64> {
                let mut state = vec![0.0; self.state_len()];
                self.init_state(&mut state);
                state
            }
            fn restart(&self, state: &mut Vec<f64>) {
                self.init_state(state)
            }
            #[inline(always)]
            fn advance(&self, state: &mut Vec<f64>, x: f64) -> f64 {
                self.step(state, x)
            }
            fn spare_len(&self) -> usize {
                self.state_len()
            }
            #[inline(always)]
            fn advance_finite(&self, state: &mut Vec<f64>, spare: &mut [f64], x: f64) -> Option<f64> {
                hystcomp::operator::step_kept(state, spare, x, |s, x| self.step(s, x))
            }
            fn keep(&self, state: &Vec<f64>, spare: &mut [f64], _n: usize) {
                spare[..state.len()].copy_from_slice(state);
            }
            fn restore(&self, state: &mut Vec<f64>, spare: &[f64], _mark: ()) {
                let n = state.len();
                state.copy_from_slice(&spare[..n]);
            }
            fn advance_block(&self, state: &mut Vec<f64>, input: &[f64], output: &mut [f64]) {
                self.step_block(state, input, output)
            }
        }
    )+};
}

flat_state_models!(Preisach, PreisachInverse, Held, DiscreteTF);

/// The repetitive controller keeps, to undo samples, the delay-line values
/// they overwrite (its spare is one delay line long), not a copy of the line.
impl Model for RepetitiveControl {
    type State = RcState;
    type Mark = RcMark;
    fn initial(&self) -> RcState {
        self.state()
    }
    fn restart(&self, state: &mut RcState) {
        self.reset(state)
    }
    #[inline(always)]
    fn advance(&self, state: &mut RcState, e: f64) -> f64 {
        self.step(state, e)
    }
    fn spare_len(&self) -> usize {
        self.ring_len()
    }
    #[inline(always)]
    fn advance_finite(&self, state: &mut RcState, _spare: &mut [f64], e: f64) -> Option<f64> {
        self.step_finite(state, e)
    }
    fn keep(&self, state: &RcState, spare: &mut [f64], n: usize) -> RcMark {
        RepetitiveControl::keep(self, state, n, spare)
    }
    fn restore(&self, state: &mut RcState, spare: &[f64], mark: RcMark) {
        RepetitiveControl::restore(self, state, mark, spare)
    }
    fn advance_block(&self, state: &mut RcState, input: &[f64], output: &mut [f64]) {
        self.step_block(state, input, output)
    }
    fn advance_block_finite(
        &self,
        state: &mut RcState,
        input: &[f64],
        output: &mut [f64],
    ) -> Option<usize> {
        for (k, (o, &e)) in output.iter_mut().zip(input).enumerate() {
            *o = self.step(state, e);
            if !(o.is_finite() && self.stepped_finite(state)) {
                return Some(k);
            }
        }
        None
    }
}

/// A model and one state: the contents of every opaque handle.
pub(crate) struct Channel<M: Model> {
    pub(crate) model: M,
    pub(crate) state: M::State,
    /// Scratch for a refused sample's state ([`Model::spare_len`] long).
    pub(crate) spare: Vec<f64>,
}

impl<M: Model> Channel<M> {
    /// The model at its initial state (allocates the state).
    pub(crate) fn new(model: M) -> Self {
        Channel {
            state: model.initial(),
            spare: vec![0.0; model.spare_len()],
            model,
        }
    }
}

/// An opaque C handle: a [`Channel`] under a C name.
pub(crate) trait Handle {
    /// The model the handle runs.
    type M: Model;
    /// The name the last error gives a NULL handle.
    const NAME: &'static str;
    /// The handle's model and state.
    fn channel(&self) -> &Channel<Self::M>;
    /// The handle's model and state, to run.
    fn channel_mut(&mut self) -> &mut Channel<Self::M>;
}

/// Implement [`Handle`] for a C handle struct with a `channel` field; for a
/// handle whose only field that is, also `From` its model. A handle with
/// more fields names them (`with dt`) and is built by hand.
macro_rules! handle {
    (@handle $c:ident: $model:ty, $name:literal) => {
        impl $crate::handle::Handle for $c {
            type M = $model;
            const NAME: &'static str = $name;
            fn channel(&self) -> &$crate::handle::Channel<$model> {
                &self.channel
            }
            fn channel_mut(&mut self) -> &mut $crate::handle::Channel<$model> {
                &mut self.channel
            }
        }
    };
    ($c:ident: $model:ty, $name:literal, with $($more:ident),+) => {
        handle!(@handle $c: $model, $name);
    };
    ($c:ident: $model:ty, $name:literal) => {
        handle!(@handle $c: $model, $name);
        impl From<$model> for $c {
            fn from(model: $model) -> Self {
                $c {
                    channel: $crate::handle::Channel::new(model),
                }
            }
        }
    };
}
pub(crate) use handle;

/// The failure of a refused sample (static messages: the step path never
/// allocates): `x` not finite, or its output not finite (outside the model's
/// input range, or beyond the range of a double); the state is as it was.
fn refused_sample(param: &'static str, x: f64) -> Failure {
    let message = if x.is_finite() {
        "expected a sample whose output is finite (inside the model's input range, \
         and not overflowing); the state is unchanged"
    } else {
        "expected a finite sample; the state is unchanged"
    };
    Failure::new(
        hystcomp_result::InvalidParameter,
        param,
        Message::Static(message),
    )
}

/// Box a value and hand its pointer to C.
pub(crate) fn into_raw<T>(v: T) -> *mut T {
    Box::into_raw(Box::new(v))
}

/// Write a new handle made by `make` to `*out`; on failure `*out` is left
/// unchanged and nothing is allocated past the call.
///
/// # Safety
/// `out` is NULL or writable.
pub(crate) unsafe fn create<H>(
    out: *mut *mut H,
    make: impl FnOnce() -> Result<H, Failure>,
) -> hystcomp_result {
    fill(out, "out", || make().map(into_raw))
}

/// Write a new handle that `make` makes from the model of the handle `src`
/// (NULL named `name`; `src` itself is not changed) to `*out`.
///
/// # Safety
/// `src` is NULL or a live handle; `out` is NULL or writable.
pub(crate) unsafe fn derive<S: Handle, H>(
    src: *const S,
    name: &'static str,
    out: *mut *mut H,
    make: impl FnOnce(&S::M) -> Result<H, Failure>,
) -> hystcomp_result {
    create(out, || make(&by_ref(src, name)?.channel().model))
}

/// Release a handle made by [`into_raw`]; NULL is ignored.
///
/// # Safety
/// `p` is NULL or came from [`into_raw`] for the same `H` and was not freed.
pub(crate) unsafe fn release<H>(p: *mut H) {
    let _ = guard(|| {
        if !p.is_null() {
            drop(Box::from_raw(p));
        }
        Ok(())
    });
}

/// Return a handle to its model's initial state, without allocating.
///
/// # Safety
/// `h` is NULL or a live handle.
pub(crate) unsafe fn reset<H: Handle>(h: *mut H) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, H::NAME)?.channel_mut();
        c.model.restart(&mut c.state);
        Ok(())
    })
}

/// One sample through a handle; NaN (and the last error) for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[inline(always)]
pub(crate) unsafe fn step<H: Handle>(h: *mut H, x: f64) -> f64 {
    guard_f64(|| {
        let c = by_mut(h, H::NAME)?.channel_mut();
        c.model
            .advance_finite(&mut c.state, &mut c.spare, x)
            .ok_or_else(|| refused_sample("x", x))
    })
}

/// `len` samples through a handle, with the rules of [`Blocks::run`].
///
/// # Safety
/// `h` is NULL or a live handle; `input`/`output` as for [`Blocks::new`].
pub(crate) unsafe fn block<H: Handle>(
    h: *mut H,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    let blocks = Blocks::new(input, output, len);
    guard(|| {
        let c = by_mut(h, H::NAME)?.channel_mut();
        let (m, s, spare) = (&c.model, &mut c.state, &mut c.spare);
        let mark = m.keep(s, spare, len);
        let mut refused = None;
        blocks.run(|i, o| {
            if refused.is_some() {
                return;
            }
            if let Some(k) = hystcomp::error::first_nonfinite(i) {
                refused = Some(i[k]);
                return;
            }
            if let Some(k) = m.advance_block_finite(s, i, o) {
                refused = Some(i[k]);
            }
        })?;
        match refused {
            None => Ok(()),
            Some(x) => {
                m.restore(s, spare, mark);
                Err(refused_sample("input", x))
            }
        }
    })
}
