//! The interface every rate-independent operator of the core implements.
//!
//! Parameters are immutable and validated once at construction; the state is a
//! flat `[f64]` slice owned by the caller, of length [`Operator::state_len`].
//! A flat state maps directly onto C structs, numpy arrays and JSON.

/// A discrete-time operator with caller-owned state.
pub trait Operator {
    /// Number of `f64` values in the state.
    fn state_len(&self) -> usize;

    /// Write the operator's initial state into `state` (length `state_len()`).
    fn init_state(&self, state: &mut [f64]);

    /// Advance one sample: consume input `x`, update `state`, return the output.
    /// Never allocates and never panics; `state` must come from `init_state` or
    /// from earlier steps of the same operator.
    fn step(&self, state: &mut [f64], x: f64) -> f64;

    /// Advance over a block. `output` must be as long as `input`; extra elements
    /// of the longer slice are left alone.
    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        for (y, &x) in output.iter_mut().zip(input) {
            *y = self.step(state, x);
        }
    }

    /// [`Operator::step_block`] for callers that refuse what is not a finite
    /// number: `true` when every input sample and every output sample is
    /// finite. On `false` the outputs and `state` are unspecified (a caller
    /// keeps a copy of the state to restore). This default checks the input
    /// before stepping it, so no operator ever sees a non-finite sample here;
    /// operators whose block run can tell for free (the P-I) override it.
    fn step_block_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        if crate::error::first_nonfinite(input).is_some() {
            return false;
        }
        self.step_block(state, input, output);
        crate::error::first_nonfinite(&output[..input.len().min(output.len())]).is_none()
    }

    /// Check that a state vector could belong to this operator (length and
    /// finiteness; operators with more structure check more).
    fn check_state(&self, state: &[f64]) -> crate::error::Result<()> {
        if state.len() != self.state_len() {
            return Err(crate::Error::BadState("state"));
        }
        crate::error::check_finite("state", state)
    }

    /// The inputs `[lo, hi]` the operator accepts when it refuses others (a
    /// strict Preisach model, a Duhem model with an input range); `None` when
    /// it takes any input. Callers that honour it (the closed loop) check it;
    /// [`Operator::step`] saturates outside it (Preisach) or returns NaN and
    /// leaves the state unchanged (Duhem).
    fn input_range(&self) -> Option<(f64, f64)> {
        None
    }
}
