//! The interface every multi-input multi-output model of the core implements:
//! `m` inputs and `p` outputs per sample, a flat caller-owned state, a sample
//! time. As for the scalar [`Operator`](crate::Operator), parameters are
//! validated once and the per-sample path never allocates and never panics.

/// A discrete-time model of `inputs()` inputs and `outputs()` outputs with
/// caller-owned state.
pub trait MimoOperator {
    /// Number of inputs `m` (the length of one input vector).
    fn inputs(&self) -> usize;

    /// Number of outputs `p` (the length of one output vector).
    fn outputs(&self) -> usize;

    /// Number of `f64` values in the state.
    fn state_len(&self) -> usize;

    /// The sample time the model runs at, in seconds.
    fn sample_time(&self) -> f64;

    /// Write the model's initial state (at rest) into `state` (length
    /// `state_len()`).
    fn init_state(&self, state: &mut [f64]);

    /// Advance one sample: consume `u` (`inputs()` values), update `state`,
    /// write the outputs to `y` (`outputs()` values). Never allocates and
    /// never panics; with a slice of the wrong length `y` is filled with NaN
    /// and `state` is left alone.
    fn step_vec(&self, state: &mut [f64], u: &[f64], y: &mut [f64]);

    /// Advance over a block of samples: `input` is row-major `(n, m)` (one
    /// input vector after another), `output` row-major `(n, p)`. Whole rows
    /// only: the number of samples is the smaller of `input.len() / m` and
    /// `output.len() / p`, and the rest of the longer slice is left alone.
    fn step_block_vec(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        let (m, p) = (self.inputs(), self.outputs());
        if m == 0 || p == 0 {
            return;
        }
        for (u, y) in input.chunks_exact(m).zip(output.chunks_exact_mut(p)) {
            self.step_vec(state, u, y);
        }
    }

    /// [`MimoOperator::step_block_vec`] for callers that refuse what is not a
    /// finite number: `true` when every input and every output sample is
    /// finite, and so is the state at the end. On `false` the outputs and `state` are unspecified (a caller
    /// keeps a copy of the state to restore); the input is checked before it
    /// is stepped, so no model ever sees a non-finite sample here.
    fn step_block_vec_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        let (m, p) = (self.inputs(), self.outputs());
        if m == 0 || p == 0 {
            return true;
        }
        let rows = (input.len() / m).min(output.len() / p);
        if crate::error::first_nonfinite(&input[..rows * m]).is_some() {
            return false;
        }
        self.step_block_vec(state, input, output);
        crate::error::first_nonfinite(&output[..rows * p]).is_none()
            && crate::error::first_nonfinite(state).is_none()
    }

    /// [`MimoOperator::step_vec`] for callers that refuse what is not a
    /// finite number: `true` when `u`, the outputs and the new state are
    /// finite, else `false` with `state` as it was (a state that overflows
    /// while the output is still finite is refused at once, not a sample
    /// later). `spare` is the caller's scratch of
    /// `state_len()` values (so nothing allocates): the state is copied there
    /// before the step and back after a refused one.
    fn step_vec_finite(
        &self,
        state: &mut [f64],
        spare: &mut [f64],
        u: &[f64],
        y: &mut [f64],
    ) -> bool {
        if crate::error::first_nonfinite(u).is_some()
            || u.len() != self.inputs()
            || y.len() != self.outputs()
            || state.len() != self.state_len()
        {
            return false;
        }
        let keep = spare.len() >= state.len();
        if keep {
            spare[..state.len()].copy_from_slice(state);
        }
        self.step_vec(state, u, y);
        if crate::error::first_nonfinite(y).is_none()
            && crate::error::first_nonfinite(state).is_none()
        {
            return true;
        }
        if keep {
            state.copy_from_slice(&spare[..state.len()]);
        }
        false
    }

    /// Whether an output can depend on the input of the same sample (direct
    /// feedthrough): a loop around a model that does not can read `y_k`
    /// before it computes `u_k`. `true` unless the model's structure rules
    /// it out.
    fn feeds_through(&self) -> bool {
        true
    }

    /// Check that a state vector could belong to this model (length and
    /// finiteness; models with more structure check more).
    fn check_state(&self, state: &[f64]) -> crate::error::Result<()> {
        if state.len() != self.state_len() {
            return Err(crate::Error::BadState("state"));
        }
        crate::error::check_finite("state", state)
    }
}

/// Whether the slices of one step have the model's lengths (else `y` is
/// filled with NaN, as [`MimoOperator::step_vec`] promises).
#[inline]
pub(crate) fn lengths_fit<M: MimoOperator + ?Sized>(
    model: &M,
    state: &[f64],
    u: &[f64],
    y: &mut [f64],
) -> bool {
    let fit =
        state.len() == model.state_len() && u.len() == model.inputs() && y.len() == model.outputs();
    if !fit {
        y.fill(f64::NAN);
    }
    fit
}

/// The outputs of `model` over the row-major `(n, m)` input `u` from its
/// initial state, one `step_vec` a sample.
#[cfg(test)]
pub(crate) fn run_steps<M: MimoOperator + ?Sized>(model: &M, u: &[f64]) -> std::vec::Vec<f64> {
    let mut s = std::vec![0.0; model.state_len()];
    model.init_state(&mut s);
    let (m, p) = (model.inputs(), model.outputs());
    let mut out = std::vec![0.0; u.len() / m * p];
    for (x, y) in u.chunks_exact(m).zip(out.chunks_exact_mut(p)) {
        model.step_vec(&mut s, x, y);
    }
    out
}
