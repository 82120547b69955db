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

    /// [`Operator::step`] for callers that refuse what is not a finite number:
    /// the output when `x` and the output are finite, else `None` with `state`
    /// as it was. `spare` is the caller's scratch of `state_len()` values (so
    /// nothing allocates): the state is copied there before the step and back
    /// after a refused one.
    fn step_finite(&self, state: &mut [f64], spare: &mut [f64], x: f64) -> Option<f64> {
        step_kept(state, spare, x, |s, x| self.step(s, x))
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

/// One step of any model with a flat state, kept only when it is finite: `None`
/// for a non-finite `x` (not stepped) or a non-finite output (the state put
/// back from `spare`, the caller's scratch of at least `state.len()` values).
/// What [`Operator::step_finite`] runs, and the C handles for the flat-state
/// models that are not operators (a transfer function).
#[inline]
pub fn step_kept(
    state: &mut [f64],
    spare: &mut [f64],
    x: f64,
    step: impl FnOnce(&mut [f64], f64) -> f64,
) -> Option<f64> {
    if !x.is_finite() {
        return None;
    }
    let keep = !state.is_empty() && spare.len() >= state.len();
    if keep {
        spare[..state.len()].copy_from_slice(state);
    }
    let y = step(state, x);
    if y.is_finite() {
        return Some(y);
    }
    if keep {
        state.copy_from_slice(&spare[..state.len()]);
    }
    None
}

/// `impl Operator` for a differential model whose state is its path variable
/// `v` (Bouc-Wen's `h`, Duhem's `y`) and the last input `u`: two values,
/// starting at `(self.initial, 0)`. The type supplies the step as an inherent
/// `fn path_step(&self, v: &mut f64, u: &mut f64, x: f64) -> f64` and the
/// structure a finite state must have as `fn admits_state(&self, v: f64, u: f64)
/// -> bool`; the doc comment given is `check_state`'s, and the braces after it
/// hold further items of the impl (`input_range`).
macro_rules! path_state_operator {
    ($ty:ty, $(#[$check_doc:meta])* { $($rest:tt)* }) => {
        impl $crate::operator::Operator for $ty {
            fn state_len(&self) -> usize {
                2
            }

            fn init_state(&self, state: &mut [f64]) {
                if let [v, u, ..] = state {
                    *v = self.initial;
                    *u = 0.0;
                }
            }

            #[inline]
            fn step(&self, state: &mut [f64], x: f64) -> f64 {
                let [v, u, ..] = state else {
                    return f64::NAN;
                };
                self.path_step(v, u, x)
            }

            $(#[$check_doc])*
            fn check_state(&self, state: &[f64]) -> $crate::error::Result<()> {
                if state.len() != 2 {
                    return Err($crate::Error::BadState("state"));
                }
                $crate::error::check_finite("state", state)?;
                if !self.admits_state(state[0], state[1]) {
                    return Err($crate::Error::BadState("state"));
                }
                Ok(())
            }

            $($rest)*
        }
    };
}
pub(crate) use path_state_operator;

/// The outputs of `op` over `u` from its initial state, by `step_block`.
#[cfg(test)]
pub(crate) fn run_block<O: Operator + ?Sized>(op: &O, u: &[f64]) -> std::vec::Vec<f64> {
    let mut s = std::vec![0.0; op.state_len()];
    op.init_state(&mut s);
    let mut y = std::vec![0.0; u.len()];
    op.step_block(&mut s, u, &mut y);
    y
}

/// The outputs of `op` over `u` from its initial state, one `step` a sample.
#[cfg(test)]
pub(crate) fn run_steps<O: Operator + ?Sized>(op: &O, u: &[f64]) -> std::vec::Vec<f64> {
    let mut s = std::vec![0.0; op.state_len()];
    op.init_state(&mut s);
    u.iter().map(|&x| op.step(&mut s, x)).collect()
}

/// The bit patterns of `v`, to compare runs bit for bit (NaN included).
#[cfg(all(test, feature = "alloc"))]
pub(crate) fn bits(v: &[f64]) -> std::vec::Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// `op` over `u` from its initial state, one `step` a sample and then by
/// `step_block`: each run's outputs as bits and its final state, to compare.
#[cfg(all(test, feature = "alloc"))]
pub(crate) fn steps_and_block<O: Operator + ?Sized>(
    op: &O,
    u: &[f64],
) -> [(std::vec::Vec<u64>, std::vec::Vec<f64>); 2] {
    let mut s_step = std::vec![0.0; op.state_len()];
    op.init_state(&mut s_step);
    let mut s_block = s_step.clone();
    let steps: std::vec::Vec<f64> = u.iter().map(|&x| op.step(&mut s_step, x)).collect();
    let mut block = std::vec![0.0; u.len()];
    op.step_block(&mut s_block, u, &mut block);
    [(bits(&steps), s_step), (bits(&block), s_block)]
}

/// Whether `step_block` gives, bit for bit, what `step` gives sample by sample.
#[cfg(test)]
pub(crate) fn block_equals_steps<O: Operator + ?Sized>(op: &O, u: &[f64]) -> bool {
    let block = run_block(op, u);
    run_steps(op, u)
        .iter()
        .zip(&block)
        .all(|(a, b)| a.to_bits() == b.to_bits())
}
