//! A discrete-time transfer function in powers of `z^-1`, as `scipy.signal`
//! writes them:
//!
//! ```text
//!         num[0] + num[1] z^-1 + ... + num[n] z^-n
//! H(z) = ------------------------------------------
//!         den[0] + den[1] z^-1 + ... + den[n] z^-n
//! ```
//!
//! run in direct form II transposed (the form of `scipy.signal.lfilter`, so a
//! state here is the `zi` of `lfilter`). The state is a flat `[f64]` owned by the
//! caller, of length `max(len(num), len(den)) - 1`; `step` never allocates.
//!
//! [`DiscreteTF`] keeps its coefficients on the heap (needs `alloc`);
//! [`FixedDiscreteTF`] keeps them in fixed arrays of a capacity chosen at
//! compile time (no heap: `Copy`, fit for static memory). Both run the same
//! code, so they give the same outputs bit for bit.
#[cfg(feature = "alloc")]
use alloc::vec::Vec;

use crate::error::{check_finite, Error, Result};

/// The checks of [`DiscreteTF::new`] on the raw coefficients; returns the
/// common length `n + 1` of the padded polynomials.
fn check_coefficients(num: &[f64], den: &[f64]) -> Result<usize> {
    if num.is_empty() {
        return Err(Error::Empty("num"));
    }
    if den.is_empty() {
        return Err(Error::Empty("den"));
    }
    check_finite("num", num)?;
    check_finite("den", den)?;
    if den[0] == 0.0 {
        return Err(Error::Expected(
            "den",
            "den[0] != 0 (the coefficient of z^0)",
        ));
    }
    Ok(num.len().max(den.len()))
}

/// Normalise checked coefficients into `b` and `a` (zeroed, of the length
/// [`check_coefficients`] returned): divide by `den[0]`, pad with zeros.
fn normalise_into(num: &[f64], den: &[f64], b: &mut [f64], a: &mut [f64]) -> Result<()> {
    let a0 = den[0];
    for (dst, &x) in b.iter_mut().zip(num) {
        *dst = x / a0;
    }
    for (dst, &x) in a.iter_mut().zip(den) {
        *dst = x / a0;
    }
    a[0] = 1.0;
    // Dividing by a tiny den[0] can overflow.
    check_finite("num", b)?;
    check_finite("den", a)
}

/// One sample of direct form II transposed over normalised `b`, `a` (see
/// [`DiscreteTF::step`]).
#[inline(always)]
fn df2t_step(b: &[f64], a: &[f64], state: &mut [f64], x: f64) -> f64 {
    let n = state.len();
    // Both checks let the compiler drop the bounds checks below.
    if b.len() != n + 1 || a.len() != n + 1 {
        return f64::NAN;
    }
    if n == 0 {
        return b[0] * x;
    }
    let y = b[0] * x + state[0];
    for i in 1..n {
        state[i - 1] = state[i] + b[i] * x - a[i] * y;
    }
    state[n - 1] = b[n] * x - a[n] * y;
    y
}

/// The state update of [`df2t_step`] for a strictly proper system whose
/// output `y = state[0]` is already known, with the terms in `y` added first:
/// `state[i-1] = (state[i] - a_i y) + b_i x`, one multiplication and one
/// addition after `x` (a closed loop's serial chain); equal to `df2t_step`'s
/// update up to rounding. `FUSED`: `b_i x` and its sum rounded once
/// ([`crate::math::mul_add`]).
#[cfg(feature = "alloc")]
#[inline(always)]
pub(crate) fn df2t_update_short<const FUSED: bool>(
    b: &[f64],
    a: &[f64],
    state: &mut [f64],
    x: f64,
) {
    let n = state.len();
    if n == 0 || b.len() != n + 1 || a.len() != n + 1 {
        return;
    }
    let y = state[0];
    for i in 1..n {
        state[i - 1] = crate::math::mul_add::<FUSED>(b[i], x, state[i] - a[i] * y);
    }
    state[n - 1] = crate::math::mul_add::<FUSED>(b[n], x, -(a[n] * y));
}

/// `H(1) = sum(num) / sum(den)`.
fn dc_gain(b: &[f64], a: &[f64]) -> f64 {
    let sb: f64 = b.iter().sum();
    let sa: f64 = a.iter().sum();
    sb / sa
}

/// The methods both forms share, written once over their `coefficients()`
/// (the normalised `b` and `a` in use): accessors, state checks, step and block.
macro_rules! shared_methods {
    () => {
        /// A pure gain `k` (no state).
        pub fn gain(k: f64) -> Result<Self> {
            Self::new(&[k], &[1.0])
        }

        /// The normalised numerator (length `order() + 1`).
        pub fn num(&self) -> &[f64] {
            self.coefficients().0
        }

        /// The normalised denominator, `den[0] = 1` (length `order() + 1`).
        pub fn den(&self) -> &[f64] {
            self.coefficients().1
        }

        /// The order `n`: the number of state variables.
        pub fn order(&self) -> usize {
            self.num().len().saturating_sub(1)
        }

        /// Length of the state vector (= `order()`).
        pub fn state_len(&self) -> usize {
            self.order()
        }

        /// `true` when there is no direct feedthrough (`num[0] = 0`): the output
        /// at sample `k` depends only on inputs before `k`.
        pub fn is_strictly_proper(&self) -> bool {
            self.num().first() == Some(&0.0)
        }

        /// `H(1)`, the gain at DC: `sum(num) / sum(den)` (infinite or NaN when
        /// the system has a pole at `z = 1`).
        pub fn dc_gain(&self) -> f64 {
            let (b, a) = self.coefficients();
            dc_gain(b, a)
        }

        /// Write the zero (rest) state.
        pub fn init_state(&self, state: &mut [f64]) {
            state.iter_mut().for_each(|s| *s = 0.0);
        }

        /// Check that `state` could belong to this system (length, finiteness).
        pub fn check_state(&self, state: &[f64]) -> Result<()> {
            if state.len() != self.state_len() {
                return Err(Error::BadState("state"));
            }
            check_finite("state", state)
        }

        /// One sample of direct form II transposed:
        /// `y = b0 x + s0`, `s_i = b_{i+1} x - a_{i+1} y + s_{i+1}` (with
        /// `s_n = 0`). Returns NaN (and leaves `state` alone) when `state` is
        /// not `state_len()` long.
        #[inline(always)]
        pub fn step(&self, state: &mut [f64], x: f64) -> f64 {
            let (b, a) = self.coefficients();
            df2t_step(b, a, state, x)
        }

        /// Run over a block; `output` must be as long as `input` (extra
        /// elements of the longer slice are left alone).
        pub fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
            for (y, &x) in output.iter_mut().zip(input) {
                *y = self.step(state, x);
            }
        }
    };
}

/// A discrete transfer function with coefficients normalised so `den[0] = 1`
/// and both polynomials padded with zeros to a common length `n + 1`.
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteTF {
    b: Vec<f64>,
    a: Vec<f64>,
}

#[cfg(feature = "alloc")]
impl DiscreteTF {
    /// Build from numerator and denominator coefficients in powers of `z^-1`.
    ///
    /// Errors: `Empty("num"|"den")`, `NonFinite("num"|"den")`, `Expected("den", ..)` for den[0] = 0.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self> {
        let n = check_coefficients(num, den)?;
        let mut b = alloc::vec![0.0; n];
        let mut a = alloc::vec![0.0; n];
        normalise_into(num, den, &mut b, &mut a)?;
        Ok(DiscreteTF { b, a })
    }

    /// The coefficients (see `shared_methods`).
    #[inline(always)]
    fn coefficients(&self) -> (&[f64], &[f64]) {
        (&self.b, &self.a)
    }

    shared_methods!();

    /// The output the next `step` will return for input `x`, without changing
    /// the state. For a strictly proper system it does not depend on `x`.
    #[inline]
    pub fn peek(&self, state: &[f64], x: f64) -> f64 {
        self.b[0] * x + state.first().copied().unwrap_or(0.0)
    }

    /// Filter a whole sequence from rest into `output` (as `lfilter(num, den, x)`).
    /// Allocates the state once.
    pub fn simulate(&self, input: &[f64], output: &mut [f64]) -> Result<()> {
        if input.len() != output.len() {
            return Err(Error::LengthMismatch("output"));
        }
        let mut state = alloc::vec![0.0; self.state_len()];
        self.step_block(&mut state, input, output);
        Ok(())
    }
}

/// A discrete transfer function as [`DiscreteTF`], its coefficients in fixed
/// arrays of `L` values each: any order up to `L - 1`. No heap, `Copy`: it can
/// live in static memory beside its state, a `[f64; L - 1]` (or longer array)
/// whose first [`FixedDiscreteTF::state_len`] values the step functions take.
///
/// ```
/// use hystcomp::discrete_tf::FixedDiscreteTF;
/// // A second-order plant in a type that holds up to order 3.
/// let g = FixedDiscreteTF::<4>::new(&[0.0, 0.1, 0.05], &[1.0, -1.2, 0.45]).unwrap();
/// let mut s = [0.0; 3];
/// let s = &mut s[..g.state_len()];
/// assert_eq!(g.step(s, 1.0), 0.0);
/// assert_eq!(g.step(s, 1.0), 0.1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedDiscreteTF<const L: usize> {
    /// Normalised numerator; elements from `len` on are zero.
    b: [f64; L],
    /// Normalised denominator (`a[0] = 1`); elements from `len` on are zero.
    a: [f64; L],
    /// `order + 1`, in `1..=L`.
    len: usize,
}

impl<const L: usize> FixedDiscreteTF<L> {
    /// The highest order the type holds, `L - 1`.
    pub const MAX_ORDER: usize = L.saturating_sub(1);

    /// Build from numerator and denominator coefficients in powers of `z^-1`,
    /// as [`DiscreteTF::new`] (the same errors), plus `TooLarge("num")` or
    /// `TooLarge("den")` when a polynomial has more than `L` coefficients.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self> {
        let len = check_coefficients(num, den)?;
        if num.len() > L {
            return Err(Error::TooLarge("num"));
        }
        if den.len() > L {
            return Err(Error::TooLarge("den"));
        }
        let mut tf = FixedDiscreteTF {
            b: [0.0; L],
            a: [0.0; L],
            len,
        };
        normalise_into(num, den, &mut tf.b[..len], &mut tf.a[..len])?;
        Ok(tf)
    }

    /// The coefficients in use (`len` is at most `L` by construction, so the
    /// fallback, which makes every step return NaN, is never taken).
    #[inline(always)]
    fn coefficients(&self) -> (&[f64], &[f64]) {
        (
            self.b.get(..self.len).unwrap_or(&[]),
            self.a.get(..self.len).unwrap_or(&[]),
        )
    }

    shared_methods!();

    /// The output the next `step` will return for input `x`, without changing
    /// the state (as [`DiscreteTF::peek`]).
    #[inline]
    pub fn peek(&self, state: &[f64], x: f64) -> f64 {
        self.num().first().copied().unwrap_or(f64::NAN) * x + state.first().copied().unwrap_or(0.0)
    }

    /// Filter a whole sequence from rest into `output` (as `lfilter(num, den, x)`);
    /// the state lives on the stack.
    pub fn simulate(&self, input: &[f64], output: &mut [f64]) -> Result<()> {
        if input.len() != output.len() {
            return Err(Error::LengthMismatch("output"));
        }
        let mut state = [0.0; L];
        let n = self.state_len();
        self.step_block(&mut state[..n], input, output);
        Ok(())
    }
}

/// The tests both forms pass, for a type `$tf` (a `FixedDiscreteTF` of
/// capacity 12 or more, or `DiscreteTF`) and its `$run`, which filters a
/// sequence from rest.
#[cfg(test)]
macro_rules! shared_tests {
    ($tf:ty, $run:expr) => {
        #[test]
        fn hand_worked_first_order() {
            // (1 + 0.5 z^-1) / (2 - z^-1):  y_k = 0.5 y_{k-1} + 0.5 x_k + 0.25 x_{k-1}.
            let tf = <$tf>::new(&[1.0, 0.5], &[2.0, -1.0]).unwrap();
            assert_eq!(tf.num(), &[0.5, 0.25]);
            assert_eq!(tf.den(), &[1.0, -0.5]);
            assert_eq!((tf.order(), tf.state_len()), (1, 1));
            assert!(!tf.is_strictly_proper());
            let y = $run(&tf, &[1.0, 0.0, 0.0, 0.0, 2.0]);
            // impulse: 0.5, 0.25 + 0.25, 0.25, 0.125, then 0.0625 + 2 * 0.5
            assert_eq!(y, vec![0.5, 0.5, 0.25, 0.125, 1.0625]);
            assert_eq!(tf.dc_gain(), 1.5);
        }

        #[test]
        fn hand_worked_pure_delay_and_second_order() {
            // z^-2: the input two samples late.
            let d = <$tf>::new(&[0.0, 0.0, 1.0], &[1.0]).unwrap();
            assert_eq!(d.state_len(), 2);
            assert!(d.is_strictly_proper());
            assert_eq!(d.den(), &[1.0, 0.0, 0.0]);
            assert_eq!($run(&d, &[1.0, 2.0, 3.0, 4.0]), vec![0.0, 0.0, 1.0, 2.0]);
            // y_k = x_{k-1} + y_{k-1} - 0.5 y_{k-2}: step response 0, 1, 2, 2.5, 2.5, 2.25
            let g = <$tf>::new(&[0.0, 1.0], &[1.0, -1.0, 0.5]).unwrap();
            assert_eq!($run(&g, &[1.0; 6]), vec![0.0, 1.0, 2.0, 2.5, 2.5, 2.25]);
            assert_eq!(g.dc_gain(), 2.0);
            let k = <$tf>::gain(-3.0).unwrap();
            assert_eq!((k.order(), k.step(&mut [], 2.0)), (0, -6.0));
        }

        #[test]
        fn peek_matches_step_for_strictly_proper() {
            let g = <$tf>::new(&[0.0, 0.3, 0.1], &[1.0, -1.2, 0.5]).unwrap();
            let mut s = [0.0; 2];
            for k in 0..20 {
                let x = libm::sin(k as f64 * 0.7);
                let p = g.peek(&s, 123.0);
                assert_eq!(p, g.step(&mut s, x));
            }
            assert_ne!(s, [0.0; 2]);
        }

        #[test]
        fn wrong_state_length_gives_nan() {
            let g = <$tf>::new(&[0.0, 1.0], &[1.0, -0.5]).unwrap();
            let mut s = [0.0; 3];
            assert!(g.step(&mut s, 1.0).is_nan());
            assert_eq!(s, [0.0; 3]);
            let mut y = [0.0; 2];
            g.step_block(&mut s, &[1.0, 2.0], &mut y);
            assert!(y.iter().all(|v| v.is_nan()));
            assert_eq!(s, [0.0; 3]);
            assert_eq!(g.check_state(&s), Err(Error::BadState("state")));
            assert_eq!(g.check_state(&[f64::NAN]), Err(Error::NonFinite("state")));
            assert_eq!(g.check_state(&[0.5]), Ok(()));
        }

        #[test]
        fn rejects_bad_coefficients() {
            assert_eq!(<$tf>::new(&[], &[1.0]), Err(Error::Empty("num")));
            assert_eq!(<$tf>::new(&[1.0], &[]), Err(Error::Empty("den")));
            let den0 = "den[0] != 0 (the coefficient of z^0)";
            let bad = [
                (
                    [1.0].as_slice(),
                    [0.0, 1.0].as_slice(),
                    Error::Expected("den", den0),
                ),
                (&[f64::NAN], &[1.0], Error::NonFinite("num")),
                (&[1.0], &[1.0, f64::INFINITY], Error::NonFinite("den")),
                (&[1e300], &[1e-300], Error::NonFinite("num")),
            ];
            for (num, den, err) in bad {
                assert_eq!(<$tf>::new(num, den), Err(err), "{num:?} / {den:?}");
            }
            let g = <$tf>::gain(2.0).unwrap();
            let mut y = [0.0; 2];
            assert_eq!(
                g.simulate(&[1.0], &mut y),
                Err(Error::LengthMismatch("output"))
            );
        }

        proptest! {
            #[test]
            fn df2t_equals_direct_form_1(
                num in prop::collection::vec(-1.0f64..1.0, 1..12),
                den_tail in prop::collection::vec(-0.1f64..0.1, 0..11),
                a0 in 0.5f64..2.0,
                x in prop::collection::vec(-5.0f64..5.0, 1..80),
            ) {
                let mut den = vec![a0];
                den.extend(den_tail);
                let tf = <$tf>::new(&num, &den).unwrap();
                prop_assert_eq!(tf.state_len(), num.len().max(den.len()) - 1);
                let got = $run(&tf, &x);
                let want = direct_form_1(&num, &den, &x);
                for (g, w) in got.iter().zip(&want) {
                    prop_assert!((g - w).abs() <= 1e-9 * (1.0 + w.abs()), "{} vs {}", g, w);
                }
            }

            #[test]
            fn block_equals_steps(
                num in prop::collection::vec(-1.0f64..1.0, 1..12),
                den_tail in prop::collection::vec(-0.1f64..0.1, 0..11),
                x in prop::collection::vec(-5.0f64..5.0, 1..60),
            ) {
                let mut den = vec![1.0];
                den.extend(den_tail);
                let tf = <$tf>::new(&num, &den).unwrap();
                let mut s = vec![0.0; tf.state_len()];
                let stepped: Vec<f64> = x.iter().map(|&v| tf.step(&mut s, v)).collect();
                prop_assert_eq!(stepped, $run(&tf, &x));
            }
        }
    };
}

/// Tests of the fixed-capacity form; they need no heap in the code under test
/// (the test code itself uses std), so they run under every feature set.
#[cfg(feature = "serde")]
pub use self::file::DiscreteTfParams;

/// The transfer function's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::DiscreteTF;
    use crate::model_file::kit::*;

    /// `"DiscreteTF"`: coefficients in powers of `z^-1` and the sample time.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DiscreteTfParams {
        /// Numerator coefficients.
        pub num: Vec<f64>,
        /// Denominator coefficients (`den[0] != 0`).
        pub den: Vec<f64>,
        /// Sample time in seconds.
        pub dt: f64,
    }

    impl KindParams for DiscreteTfParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let p: DiscreteTfParams = typed(kind, raw)?;
            nonempty("num", kind, &p.num)?;
            nonempty("den", kind, &p.den)?;
            Ok(p)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("num", Field::Array(&self.num));
            f("den", Field::Array(&self.den));
            f("dt", Field::Number(self.dt));
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let dt = SampleTime::check("dt", self.dt).map_err(core(kind))?;
            let tf = DiscreteTF::new(&self.num, &self.den).map_err(core(kind))?;
            Ok(Model::DiscreteTf(tf, dt))
        }
    }
}

#[cfg(test)]
mod fixed_tests {
    use super::*;
    use proptest::prelude::*;
    use std::{vec, vec::Vec};

    /// Direct form I written out from the difference equation, independent of
    /// the DF-II-T code: `sum_j den[j] y[k-j] = sum_j num[j] x[k-j]`.
    pub(super) fn direct_form_1(num: &[f64], den: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for k in 0..x.len() {
            let mut acc = 0.0;
            for (j, &bj) in num.iter().enumerate() {
                if j <= k {
                    acc += bj * x[k - j];
                }
            }
            for (j, &aj) in den.iter().enumerate().skip(1) {
                if j <= k {
                    acc -= aj * y[k - j];
                }
            }
            y[k] = acc / den[0];
        }
        y
    }

    pub(super) fn run_fixed<const L: usize>(tf: &FixedDiscreteTF<L>, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        tf.simulate(x, &mut y).unwrap();
        y
    }

    shared_tests!(FixedDiscreteTF<12>, run_fixed);

    #[test]
    fn capacity() {
        // z^-2 and a second order in a type of exactly three coefficients.
        assert_eq!(FixedDiscreteTF::<3>::MAX_ORDER, 2);
        let d = FixedDiscreteTF::<3>::new(&[0.0, 0.0, 1.0], &[1.0]).unwrap();
        assert_eq!(d.den(), &[1.0, 0.0, 0.0]);
        assert_eq!(
            run_fixed(&d, &[1.0, 2.0, 3.0, 4.0]),
            vec![0.0, 0.0, 1.0, 2.0]
        );
        let g = FixedDiscreteTF::<3>::new(&[0.0, 1.0], &[1.0, -1.0, 0.5]).unwrap();
        assert_eq!(
            run_fixed(&g, &[1.0; 6]),
            vec![0.0, 1.0, 2.0, 2.5, 2.5, 2.25]
        );
        let k = FixedDiscreteTF::<1>::gain(-3.0).unwrap();
        assert_eq!((k.order(), k.step(&mut [], 2.0)), (0, -6.0));
        type Tf = FixedDiscreteTF<2>;
        assert_eq!(
            Tf::new(&[0.0, 1.0, 2.0], &[1.0]),
            Err(Error::TooLarge("num"))
        );
        assert_eq!(
            Tf::new(&[1.0], &[1.0, 0.5, 0.2]),
            Err(Error::TooLarge("den"))
        );
        assert_eq!(FixedDiscreteTF::<0>::gain(1.0), Err(Error::TooLarge("num")));
    }

    #[test]
    fn state_in_a_longer_array() {
        // The caller's array holds the largest order; the step takes its prefix.
        let g = FixedDiscreteTF::<5>::new(&[0.0, 0.3, 0.1], &[1.0, -1.2, 0.5]).unwrap();
        let mut storage = [0.0; 4];
        let s = &mut storage[..g.state_len()];
        let x = [1.0, -0.5, 0.25, 2.0, 0.0, 0.0];
        let got: Vec<f64> = x.iter().map(|&v| g.step(s, v)).collect();
        let want = direct_form_1(&[0.0, 0.3, 0.1], &[1.0, -1.2, 0.5], &x);
        // 0, 0.3, 0.3 * 1.2 + 0.1 - 0.15, ...
        assert_eq!(&got[..3], &[0.0, 0.3, 0.31]);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-15, "{g} vs {w}");
        }
        assert_eq!(storage[2..], [0.0, 0.0], "only the prefix is used");
    }
}

/// Tests of the heap form.
#[cfg(all(test, feature = "alloc"))]
mod tests {
    use super::fixed_tests::direct_form_1;
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    fn run(tf: &DiscreteTF, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        tf.simulate(x, &mut y).unwrap();
        y
    }

    shared_tests!(DiscreteTF, run);

    fn coeffs(max_len: usize) -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(-1.0f64..1.0, 1..max_len)
    }

    proptest! {
        #[test]
        fn fixed_form_equals_heap_form_bitwise(
            num in coeffs(9),
            den_tail in prop::collection::vec(-0.3f64..0.3, 0..8),
            a0 in 0.5f64..2.0,
            x in prop::collection::vec(-5.0f64..5.0, 1..80),
        ) {
            let mut den = vec![a0];
            den.extend(den_tail);
            let heap = DiscreteTF::new(&num, &den).unwrap();
            let fixed = FixedDiscreteTF::<8>::new(&num, &den).unwrap();
            prop_assert_eq!(heap.num(), fixed.num());
            prop_assert_eq!(heap.den(), fixed.den());
            prop_assert_eq!(heap.dc_gain().to_bits(), fixed.dc_gain().to_bits());
            let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
            prop_assert_eq!(bits(run(&heap, &x)), bits(super::fixed_tests::run_fixed(&fixed, &x)));
        }
    }
}
