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
use crate::ptr::{by_mut, by_ref, fill, Blocks};
use crate::result::{guard, guard_f64, hystcomp_result, Failure, Message};
use hystcomp::discrete_tf::DiscreteTF;
use hystcomp::preisach::{Preisach, PreisachInverse};
use hystcomp::repetitive::{RcState, RepetitiveControl};
use hystcomp::{AnyOperator, Operator};

/// A model that runs sample by sample on a state of its own type. Only
/// [`Model::initial`] allocates; the other methods never do.
pub(crate) trait Model {
    /// The state the model runs on.
    type State;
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
    /// Copy `state` into `spare` (for [`Model::restore`]), where the state is
    /// a flat vector; nothing otherwise.
    fn keep(&self, state: &Self::State, spare: &mut [f64]) {
        let _ = (state, spare);
    }
    /// Put back the state [`Model::keep`] copied.
    fn restore(&self, state: &mut Self::State, spare: &[f64]) {
        let _ = (state, spare);
    }
    /// Consume `input`, write the outputs to `output` (same length).
    fn advance_block(&self, state: &mut Self::State, input: &[f64], output: &mut [f64]);
}

/// [`Model`] for models whose state is a flat `Vec<f64>` with the methods of
/// [`Operator`] (the operators, and the transfer function, which has them
/// without being an operator).
macro_rules! flat_state_models {
    ($($model:ty),+) => {$(
        impl Model for $model {
            type State = Vec<f64>;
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
            fn keep(&self, state: &Vec<f64>, spare: &mut [f64]) {
                spare[..state.len()].copy_from_slice(state);
            }
            fn restore(&self, state: &mut Vec<f64>, spare: &[f64]) {
                let n = state.len();
                state.copy_from_slice(&spare[..n]);
            }
            fn advance_block(&self, state: &mut Vec<f64>, input: &[f64], output: &mut [f64]) {
                self.step_block(state, input, output)
            }
        }
    )+};
}

flat_state_models!(Preisach, PreisachInverse, AnyOperator, DiscreteTF);

impl Model for RepetitiveControl {
    type State = RcState;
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
    fn advance_block(&self, state: &mut RcState, input: &[f64], output: &mut [f64]) {
        self.step_block(state, input, output)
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
        m.keep(s, spare);
        let mut refused = None;
        blocks.run(|i, o| {
            if refused.is_some() {
                return;
            }
            if let Some(k) = hystcomp::error::first_nonfinite(i) {
                refused = Some(i[k]);
                return;
            }
            m.advance_block(s, i, o);
            if let Some(k) = hystcomp::error::first_nonfinite(o) {
                refused = Some(i[k]);
            }
        })?;
        match refused {
            None => Ok(()),
            Some(x) => {
                m.restore(s, spare);
                Err(refused_sample("input", x))
            }
        }
    })
}
