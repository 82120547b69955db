//! The play (backlash) operator, Shan & Leang eq. (8)-(9):
//! `y_k = max(x_k - r, min(x_k + r, y_{k-1}))`.
use crate::error::{check_finite1, Error, Result};
use crate::operator::Operator;
use crate::time_parallel::{self, BlockRun, Blocked, Recurrence, Simd};

/// One play step: the output that follows input `x` from previous output `y`.
#[inline(always)]
pub fn play(r: f64, x: f64, y: f64) -> f64 {
    (x - r).max((x + r).min(y))
}

/// The play operator with threshold `r >= 0` and an initial output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Play {
    r: f64,
    initial: f64,
}

impl Play {
    /// Build a play operator. `r` must be finite and >= 0, `initial` finite.
    pub fn new(r: f64, initial: f64) -> Result<Self> {
        check_finite1("r", r)?;
        check_finite1("initial", initial)?;
        if r < 0.0 {
            return Err(Error::Negative("r"));
        }
        Ok(Play { r, initial })
    }

    /// The threshold.
    pub fn r(&self) -> f64 {
        self.r
    }

    /// The output before the first sample.
    pub fn initial(&self) -> f64 {
        self.initial
    }
}

impl Operator for Play {
    fn state_len(&self) -> usize {
        1
    }

    fn init_state(&self, state: &mut [f64]) {
        if let Some(s) = state.first_mut() {
            *s = self.initial;
        }
    }

    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        match state.first_mut() {
            Some(y) => {
                *y = play(self.r, x, *y);
                *y
            }
            None => f64::NAN,
        }
    }

    /// The serial recurrence ([`BlockRun::Serial`]). One play is too little
    /// work per sample for the time-parallel run to pay (docs/performance.md
    /// has the figures), so a lone play stays serial; [`Play::run_block`]
    /// runs it time-parallel on request. The P-I and the inverse-play, n
    /// plays a sample, gain from it.
    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        self.serial(state, input, output);
    }
}

impl Play {
    /// A block of samples from `state`, run as `how` says: the one block-run
    /// entry point (see [`BlockRun`]; [`Operator::step_block`] is
    /// [`BlockRun::Serial`]). Every choice gives the serial recurrence's
    /// outputs and final state bit for bit; `scratch` is the caller's for
    /// [`BlockRun::Scratch`] (`time_parallel::scratch_len_for(1, len)` long
    /// for the full plan) and [`BlockRun::Tuned`], `&mut []` otherwise.
    /// Returns what a time-parallel run saw of the play inputs (`None` for a
    /// serial run).
    pub fn run_block(
        &self,
        state: &mut [f64],
        input: &[f64],
        output: &mut [f64],
        scratch: &mut [f64],
        how: BlockRun,
    ) -> Option<time_parallel::Seen> {
        time_parallel::run_block(self, state, input, output, scratch, how)
    }
}

/// A lone play's time-parallel run: one kernel, one play.
impl Blocked for Play {
    fn tuned(
        &self,
        state: &mut [f64],
        input: &[f64],
        output: &mut [f64],
        scratch: &mut [f64],
        t: &time_parallel::Tuning,
    ) -> Option<time_parallel::Seen> {
        time_parallel::run_in::<_, 1>(self, state, input, output, scratch, t)
    }
}

impl Recurrence for Play {
    #[inline(always)]
    fn n(&self) -> usize {
        1
    }
    #[inline(always)]
    fn r(&self, _j: usize) -> f64 {
        self.r
    }
    #[inline(always)]
    fn input<S: Simd>(&self, u: S) -> S {
        u
    }
    #[inline(always)]
    fn play<S: Simd>(r: S, f: S, y: S) -> S {
        time_parallel::play_std(r, f, y)
    }
    #[inline(always)]
    fn output<S: Simd, const N: usize>(&self, _f: S, p: &[S; N]) -> S {
        p[0]
    }
    /// The serial recurrence.
    fn serial(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        let Some(s) = state.first_mut() else { return };
        let mut y = *s;
        for (o, &x) in output.iter_mut().zip(input) {
            y = play(self.r, x, y);
            *o = y;
        }
        *s = y;
    }
}

#[cfg(feature = "serde")]
pub use self::file::PlayParams;

#[cfg(feature = "alloc")]
impl crate::OperatorKind for Play {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Err(Error::NoInverse("kind"))
    }
}

/// The play's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::Play;
    use crate::model_file::kit::*;

    /// `"Play"`: `{"r": number, "initial": number = 0}`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct PlayParams {
        /// Threshold (half the dead band), >= 0.
        pub r: f64,
        /// Output before the first sample.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub initial: Option<f64>,
    }

    impl KindParams for PlayParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            typed(kind, raw)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("r", Field::Number(self.r));
            opt(f, "initial", self.initial);
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let p = Play::new(self.r, self.initial.unwrap_or(0.0));
            Ok(Model::Play(p.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    use crate::operator::run_block as run;

    #[test]
    fn hand_worked_values() {
        // r = 1, y0 = 0: the output stays until the input leaves the band [y-1, y+1].
        let p = Play::new(1.0, 0.0).unwrap();
        let u = [0.5, 2.0, 3.0, 2.5, 1.5, 0.0, -1.0, 0.0];
        let want = [0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.0];
        assert_eq!(run(&p, &u), want);
    }

    #[test]
    fn zero_threshold_is_identity() {
        let p = Play::new(0.0, 5.0).unwrap();
        let u = [1.0, -2.0, 3.5];
        assert_eq!(run(&p, &u), u);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(Play::new(-1.0, 0.0), Err(Error::Negative("r")));
        assert_eq!(Play::new(f64::NAN, 0.0), Err(Error::NonFinite("r")));
        assert_eq!(
            Play::new(1.0, f64::INFINITY),
            Err(Error::NonFinite("initial"))
        );
    }

    proptest! {
        #[test]
        fn output_within_band(r in 0.0f64..5.0, u in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            let p = Play::new(r, 0.0).unwrap();
            let y = run(&p, &u);
            for (x, y) in u.iter().zip(&y) {
                prop_assert!((x - y).abs() <= r + 1e-12);
            }
        }

        #[test]
        fn block_equals_steps(r in 0.0f64..5.0, u in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            let p = Play::new(r, 0.3).unwrap();
            let mut s = [0.0];
            p.init_state(&mut s);
            let stepped: Vec<f64> = u.iter().map(|&x| p.step(&mut s, x)).collect();
            prop_assert_eq!(stepped, run(&p, &u));
        }
    }
}
