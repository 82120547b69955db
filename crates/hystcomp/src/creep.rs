//! A linear creep block, `C(s) = c0 + sum_j w_j / (tau_j s + 1)` (c0 > 0,
//! w_j >= 0), discretised by zero-order hold at `dt` and run as a sum of
//! first-order sections (docs/models.md, "Creep").
//!
//! Section `j` holds `x_j`, the ZOH response of `1 / (tau_j s + 1)`:
//! `x_j[k+1] = a_j x_j[k] + (1 - a_j) u[k]` with `a_j = exp(-dt / tau_j)`, and
//! `y[k] = c0 u[k] + sum_j w_j x_j[k]`, so
//! `C(z) = c0 + sum_j w_j (1 - a_j) / (z - a_j)`. The inverse runs on the same
//! sections, `u[k] = (y[k] - sum_j w_j x_j[k]) / c0`; its poles are the zeros of
//! `C(z)`. Those interlace the poles `a_j` in `(0, 1)` except the leftmost,
//! which lies in `(-inf, min a_j)` where `C` falls from `c0` to `-inf`; it is
//! inside the unit circle iff `C(-1) > 0`, that is
//! `c0 > sum_j w_j tanh(dt / (2 tau_j))` (since `(1 - a) / (1 + a) =
//! tanh(dt / (2 tau))`). The state is `[x_0, ..., x_{n-1}]`, zero at rest.
use alloc::vec::Vec;

use crate::discrete_tf::DiscreteTF;
use crate::error::{check_count, check_finite, check_finite1, Error, Result};
use crate::operator::Operator;

/// The condition for a stable inverse (the name [`Error::NoInverse`] carries).
pub const ZERO_INSIDE: &str = "c0 (c0 > sum_j weights[j] tanh(dt / (2 taus[j])): otherwise \
     the sampled creep has a zero at or outside z = -1 and its inverse is unstable)";

/// Most sections a creep block may have.
pub const MAX_SECTIONS: usize = 64;

/// The creep block, validated; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Creep {
    taus: Vec<f64>,
    weights: Vec<f64>,
    c0: f64,
    dt: f64,
    a: Vec<f64>,
    inverse: bool,
}

impl Creep {
    /// Build the block: `taus > 0` (at least one, at most [`MAX_SECTIONS`]),
    /// one weight `>= 0` per time constant, `c0 > 0` and `dt > 0`, all finite.
    pub fn new(taus: Vec<f64>, weights: Vec<f64>, c0: f64, dt: f64) -> Result<Self> {
        check_count("taus", taus.len(), MAX_SECTIONS, "sections")?;
        check_finite("taus", &taus)?;
        check_finite("weights", &weights)?;
        check_finite1("c0", c0)?;
        check_finite1("dt", dt)?;
        if weights.len() != taus.len() {
            return Err(Error::LengthMismatch("weights"));
        }
        if taus.iter().any(|&t| t <= 0.0) {
            return Err(Error::NotPositive("taus"));
        }
        if weights.iter().any(|&w| w < 0.0) {
            return Err(Error::Negative("weights"));
        }
        if c0 <= 0.0 {
            return Err(Error::NotPositive("c0"));
        }
        if dt <= 0.0 {
            return Err(Error::NotPositive("dt"));
        }
        let a = taus.iter().map(|&t| libm::exp(-dt / t)).collect();
        Ok(Creep {
            taus,
            weights,
            c0,
            dt,
            a,
            inverse: false,
        })
    }

    /// The same block as its inverse (`true`) or as the model (`false`); the
    /// inverse needs [`Creep::invertible`] ([`Error::NoInverse`] naming
    /// [`ZERO_INSIDE`] otherwise).
    pub fn with_inverse(self, inverse: bool) -> Result<Self> {
        if inverse && !self.invertible() {
            return Err(Error::NoInverse(ZERO_INSIDE));
        }
        Ok(Creep { inverse, ..self })
    }

    /// The inverse block: the stable causal inverse of the model, the model of
    /// an inverse.
    pub fn inverse(&self) -> Result<Self> {
        self.clone().with_inverse(!self.inverse)
    }

    /// `C(-1) = c0 - sum_j w_j tanh(dt / (2 tau_j))`: positive iff the inverse
    /// is stable.
    pub fn margin(&self) -> f64 {
        let s: f64 = self
            .taus
            .iter()
            .zip(&self.weights)
            .map(|(&t, &w)| w * libm::tanh(self.dt / (2.0 * t)))
            .sum();
        self.c0 - s
    }

    /// Whether the sampled block has a stable causal inverse.
    pub fn invertible(&self) -> bool {
        self.margin() > 0.0
    }

    /// The time constants (seconds).
    pub fn taus(&self) -> &[f64] {
        &self.taus
    }

    /// The weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The static part `c0`.
    pub fn c0(&self) -> f64 {
        self.c0
    }

    /// The sample time (seconds).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Whether this is the inverse block.
    pub fn is_inverse(&self) -> bool {
        self.inverse
    }

    /// The same system as one transfer function in powers of `z^-1`:
    /// `den = prod_j (1 - a_j z^-1)`, `num = c0 den + sum_j w_j (1 - a_j) z^-1
    /// prod_{i != j} (1 - a_i z^-1)` (swapped for the inverse).
    pub fn to_tf(&self) -> Result<DiscreteTF> {
        let n = self.taus.len();
        let mut den = alloc::vec![0.0; n + 1];
        den[0] = 1.0;
        for (k, &a) in self.a.iter().enumerate() {
            for i in (1..=k + 1).rev() {
                den[i] -= a * den[i - 1];
            }
        }
        let mut num: Vec<f64> = den.iter().map(|d| self.c0 * d).collect();
        let mut part = alloc::vec![0.0; n + 1];
        for j in 0..n {
            part.iter_mut().for_each(|p| *p = 0.0);
            part[1] = self.weights[j] * (1.0 - self.a[j]);
            let mut len = 2;
            for (i, &a) in self.a.iter().enumerate() {
                if i == j {
                    continue;
                }
                for m in (1..=len).rev() {
                    part[m] -= a * part[m - 1];
                }
                len += 1;
            }
            for (x, p) in num.iter_mut().zip(&part) {
                *x += p;
            }
        }
        if self.inverse {
            DiscreteTF::new(&den, &num)
        } else {
            DiscreteTF::new(&num, &den)
        }
    }

    /// `sum_j w_j x_j`.
    #[inline]
    fn creep(&self, state: &[f64]) -> f64 {
        state.iter().zip(&self.weights).map(|(x, w)| w * x).sum()
    }
}

impl Operator for Creep {
    fn state_len(&self) -> usize {
        self.taus.len()
    }

    fn init_state(&self, state: &mut [f64]) {
        state.iter_mut().for_each(|x| *x = 0.0);
    }

    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        if state.len() != self.a.len() {
            return f64::NAN;
        }
        let c = self.creep(state);
        let (u, y) = if self.inverse {
            let u = (x - c) / self.c0;
            (u, u)
        } else {
            (x, self.c0 * x + c)
        };
        for (s, &a) in state.iter_mut().zip(&self.a) {
            *s = a * *s + (1.0 - a) * u;
        }
        y
    }
}

#[cfg(feature = "serde")]
pub use self::file::CreepParams;

impl crate::OperatorKind for Creep {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::Creep(self.inverse()?))
    }

    fn sample_time(&self) -> Option<f64> {
        Some(self.dt)
    }
}

/// The creep block's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::Creep;
    use crate::model_file::kit::*;

    /// `"Creep"`: `{"taus", "weights": [number], "c0", "dt": number,
    /// "mode": "forward" | "inverse" = "forward"}`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct CreepParams {
        /// Time constants in seconds (> 0).
        pub taus: Vec<f64>,
        /// One weight (>= 0) per time constant.
        pub weights: Vec<f64>,
        /// The static part, > 0.
        pub c0: f64,
        /// Sample time in seconds.
        pub dt: f64,
        /// What the block computes (default `"forward"`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub mode: Option<String>,
    }

    impl KindParams for CreepParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let p: CreepParams = typed(kind, raw)?;
            nonempty("taus", kind, &p.taus)?;
            Ok(p)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("taus", Field::Array(&self.taus));
            f("weights", Field::Array(&self.weights));
            f("c0", Field::Number(self.c0));
            f("dt", Field::Number(self.dt));
            if let Some(m) = &self.mode {
                f("mode", Field::Str(m));
            }
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            Ok(Model::Creep(self.block().map_err(core(kind))?))
        }
    }

    impl CreepParams {
        /// The creep block of these params.
        fn block(&self) -> crate::error::Result<Creep> {
            let dt = SampleTime::check("dt", self.dt)?;
            let inverse = inverse_mode(self.mode.as_deref())?;
            Creep::new(self.taus.clone(), self.weights.clone(), self.c0, dt)?.with_inverse(inverse)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    use crate::operator::run_steps as run;

    #[test]
    fn step_response_is_the_sampled_exponentials() {
        let c = Creep::new(vec![0.5, 5.0], vec![0.02, 0.01], 1.0, 0.1).unwrap();
        let y = run(&c, &[1.0; 40]);
        for (k, v) in y.iter().enumerate() {
            let t = k as f64 * 0.1;
            let want = 1.0 + 0.02 * (1.0 - (-t / 0.5).exp()) + 0.01 * (1.0 - (-t / 5.0).exp());
            assert!((v - want).abs() < 1e-14, "{k}: {v} vs {want}");
        }
    }

    #[test]
    fn the_zero_condition() {
        // c0 = 1, one weight of 3 at tau = dt: the zero is a - 3 (1 - a) = -1.53.
        let c = Creep::new(vec![1.0], vec![3.0], 1.0, 1.0).unwrap();
        assert!(c.margin() < 0.0);
        assert_eq!(c.inverse(), Err(Error::NoInverse(ZERO_INSIDE)));
        let ok = Creep::new(vec![1.0], vec![2.0], 1.0, 1.0).unwrap();
        assert!(ok.margin() > 0.0 && ok.inverse().is_ok());
    }

    proptest! {
        #[test]
        fn tf_equals_sections(u in prop::collection::vec(-10.0f64..10.0, 1..60)) {
            let c = Creep::new(vec![0.3, 3.0, 30.0], vec![0.01, 0.02, 0.03], 1.0, 0.1).unwrap();
            for c in [c.clone(), c.inverse().unwrap()] {
                let tf = c.to_tf().unwrap();
                let mut out = vec![0.0; u.len()];
                tf.simulate(&u, &mut out).unwrap();
                for (a, b) in run(&c, &u).iter().zip(&out) {
                    prop_assert!((a - b).abs() < 1e-10);
                }
            }
        }

        #[test]
        fn inverse_round_trip(y in prop::collection::vec(-10.0f64..10.0, 1..60)) {
            let c = Creep::new(vec![0.01, 1.0], vec![0.4, 0.3], 0.8, 0.01).unwrap();
            let u = run(&c.inverse().unwrap(), &y);
            for (a, b) in y.iter().zip(run(&c, &u)) {
                prop_assert!((a - b).abs() < 1e-12);
            }
        }
    }
}
