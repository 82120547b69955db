//! Kuhnen's dead-zone ("superposition") operator: the memoryless map
//! `S[x] = sum_i w_i s_{r_i}(x)` with `s_r(x) = max(x - r, 0)` for `r > 0`,
//! `x` for `r = 0` and `min(x - r, 0)` for `r < 0` (docs/models.md, "The
//! modified Prandtl-Ishlinskii model").
//!
//! `S` is piecewise linear and continuous with `S(0) = 0`. Its slope between two
//! thresholds is a partial sum of the weights taken outward from `r = 0`: on
//! `(r_i, r_{i+1})` with `r_i >= 0` it is `w_0 + sum_{0 < r_j <= r_i} w_j`, on
//! `(r_{i-1}, r_i)` with `r_i <= 0` it is `w_0 + sum_{r_i <= r_j < 0} w_j`
//! (`w_0` the weight of the threshold at 0, or 0 without one). So `S` is
//! strictly increasing iff there is a threshold at 0 and every such partial sum
//! (the first being `w_0`) is positive. Its inverse is then a dead-zone
//! operator too: thresholds `r'_i = S(r_i)`, weights `w'_0 = 1 / w_0` and, going
//! outward, `w'_i = 1 / g_i - 1 / g_{i-1}` with `g_i` the slope just outside
//! `r_i` and `g_{i-1}` the slope just inside it. No state.
use alloc::vec::Vec;

use crate::error::{check_count, check_finite, Error, Result};
use crate::operator::Operator;
use crate::prandtl_ishlinskii::MAX_PLAYS;

/// The condition for an exact inverse (the name [`Error::NoInverse`] carries).
pub const MONOTONE: &str =
    "weights (a threshold at 0 and every partial sum of the weights outward from 0 positive)";

/// Most thresholds a dead-zone operator may have (as many as a P-I has plays).
pub const MAX_THRESHOLDS: usize = MAX_PLAYS;

/// The dead-zone operator, validated; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadZone {
    thresholds: Vec<f64>,
    weights: Vec<f64>,
}

/// `s_r(x)`.
#[inline]
fn s(r: f64, x: f64) -> f64 {
    if r > 0.0 {
        if x > r {
            x - r
        } else {
            0.0
        }
    } else if r < 0.0 {
        if x < r {
            x - r
        } else {
            0.0
        }
    } else {
        x
    }
}

impl DeadZone {
    /// Build the operator: thresholds finite and strictly increasing (at least
    /// one, at most [`MAX_THRESHOLDS`]), one finite weight per threshold.
    pub fn new(thresholds: Vec<f64>, weights: Vec<f64>) -> Result<Self> {
        check_count("thresholds", thresholds.len(), MAX_THRESHOLDS, "thresholds")?;
        check_finite("thresholds", &thresholds)?;
        check_finite("weights", &weights)?;
        if weights.len() != thresholds.len() {
            return Err(Error::LengthMismatch("weights"));
        }
        if thresholds.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::NotIncreasing("thresholds"));
        }
        Ok(DeadZone {
            thresholds,
            weights,
        })
    }

    /// The thresholds (strictly increasing).
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }

    /// The weights, one per threshold.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `S[x]`.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        self.thresholds
            .iter()
            .zip(&self.weights)
            .map(|(&r, &w)| w * s(r, x))
            .sum()
    }

    /// Index of the threshold at 0, if any.
    fn zero(&self) -> Option<usize> {
        self.thresholds.iter().position(|&r| r == 0.0)
    }

    /// Whether `S` is strictly increasing (see the module documentation).
    pub fn invertible(&self) -> bool {
        self.inverse().is_ok()
    }

    /// The exact inverse, a dead-zone operator (closed form, module
    /// documentation); [`Error::NoInverse`] naming [`MONOTONE`] when `S` is not
    /// strictly increasing.
    pub fn inverse(&self) -> Result<DeadZone> {
        let z = self.zero().ok_or(Error::NoInverse(MONOTONE))?;
        let w0 = self.weights[z];
        if w0 <= 0.0 {
            return Err(Error::NoInverse(MONOTONE));
        }
        let n = self.thresholds.len();
        let mut thr = alloc::vec![0.0; n];
        let mut wts = alloc::vec![0.0; n];
        wts[z] = 1.0 / w0;
        // Outward on each side: i runs away from z; `g` is the slope inside.
        for outward in [true, false] {
            let (mut g, mut at, mut value) = (w0, 0.0, 0.0);
            let mut i = z;
            loop {
                if outward {
                    if i + 1 >= n {
                        break;
                    }
                    i += 1;
                } else {
                    if i == 0 {
                        break;
                    }
                    i -= 1;
                }
                let r = self.thresholds[i];
                value += g * (r - at);
                let g_out = g + self.weights[i];
                if g_out <= 0.0 {
                    return Err(Error::NoInverse(MONOTONE));
                }
                thr[i] = value;
                wts[i] = 1.0 / g_out - 1.0 / g;
                g = g_out;
                at = r;
            }
        }
        // Rounding could only merge thresholds for slopes near overflow.
        DeadZone::new(thr, wts).map_err(|_| Error::NoInverse(MONOTONE))
    }
}

impl Operator for DeadZone {
    fn state_len(&self) -> usize {
        0
    }

    fn init_state(&self, _state: &mut [f64]) {}

    #[inline]
    fn step(&self, _state: &mut [f64], x: f64) -> f64 {
        self.eval(x)
    }
}

#[cfg(feature = "serde")]
pub use self::file::DeadZoneParams;

impl crate::OperatorKind for DeadZone {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::DeadZone(self.inverse()?))
    }
}

/// The dead zone's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::DeadZone;
    use crate::model_file::kit::*;

    /// `"DeadZone"`: `{"thresholds": [number], "weights": [number]}`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DeadZoneParams {
        /// Thresholds, strictly increasing, at least one.
        pub thresholds: Vec<f64>,
        /// One weight per threshold.
        pub weights: Vec<f64>,
    }

    impl KindParams for DeadZoneParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let p: DeadZoneParams = typed(kind, raw)?;
            nonempty("thresholds", kind, &p.thresholds)?;
            Ok(p)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("thresholds", Field::Array(&self.thresholds));
            f("weights", Field::Array(&self.weights));
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let dz = DeadZone::new(self.thresholds.clone(), self.weights.clone());
            Ok(Model::DeadZone(dz.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    fn example() -> DeadZone {
        DeadZone::new(
            vec![-2.0, -0.5, 0.0, 1.0, 3.0],
            vec![0.3, -0.2, 1.0, 0.5, -0.4],
        )
        .unwrap()
    }

    #[test]
    fn hand_worked_values() {
        let d = example();
        // x = 2: 1.0 * 2 + 0.5 * (2 - 1) = 2.5; x = -1: 1.0 * -1 - 0.2 * (-1 + 0.5) = -0.9.
        assert!((d.eval(2.0) - 2.5).abs() < 1e-15);
        assert!((d.eval(-1.0) + 0.9).abs() < 1e-15);
        assert_eq!(d.eval(0.0), 0.0);
    }

    #[test]
    fn refuses_what_is_not_invertible() {
        let no_zero = DeadZone::new(vec![-1.0, 1.0], vec![1.0, 1.0]).unwrap();
        assert_eq!(no_zero.inverse(), Err(Error::NoInverse(MONOTONE)));
        let falls = DeadZone::new(vec![0.0, 1.0], vec![1.0, -1.0]).unwrap();
        assert_eq!(falls.inverse(), Err(Error::NoInverse(MONOTONE)));
        assert_eq!(
            DeadZone::new(vec![1.0, 0.0], vec![1.0, 1.0]),
            Err(Error::NotIncreasing("thresholds"))
        );
        assert_eq!(
            DeadZone::new(vec![0.0], vec![1.0, 1.0]),
            Err(Error::LengthMismatch("weights"))
        );
    }

    proptest! {
        #[test]
        fn inverse_round_trip(x in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            let d = example();
            let inv = d.inverse().unwrap();
            for &v in &x {
                prop_assert!((inv.eval(d.eval(v)) - v).abs() < 1e-12 * (1.0 + v.abs()));
                prop_assert!((d.eval(inv.eval(v)) - v).abs() < 1e-12 * (1.0 + v.abs()));
            }
        }

        #[test]
        fn slopes_are_the_outward_partial_sums(x in -5.0f64..5.0) {
            let d = example();
            let h = 1e-7;
            let slope = (d.eval(x + h) - d.eval(x - h)) / (2.0 * h);
            // Partial sums outward from 0 over the thresholds between 0 and x.
            let mut want = 1.0;
            for (&r, &w) in d.thresholds().iter().zip(d.weights()) {
                if (r > 0.0 && x > r) || (r < 0.0 && x < r) {
                    want += w;
                }
            }
            let near = d.thresholds().iter().any(|&r| (r - x).abs() < 2.0 * h);
            prop_assert!(near || (slope - want).abs() < 1e-6);
        }

        #[test]
        fn block_equals_steps(u in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            prop_assert!(crate::operator::block_equals_steps(&example(), &u));
        }
    }
}
