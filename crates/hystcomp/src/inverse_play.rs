//! The inverse-play model of Shan & Leang eq. (11)-(12):
//!
//! ```text
//! u = k h + sum_j w_j Pinv_{r_j}[h],   h = g0 v + g1,
//! Pinv_r: y_k = max(-h_k - r, min(-h_k + r, y_{k-1})),  y_0 from 0,
//! ```
//!
//! i.e. each inverse-play is a play driven by `-h`. From zero state the play is
//! odd (`P_r[-h] = -P_r[h]`), so the model equals the P-I operator with weights
//! `-w_j`; it is stored that way and shares its fast step. [`InversePlay`] owns
//! its arrays (needs `alloc`); [`InversePlayRef`] borrows them and writes the
//! equivalent P-I operator's weights into a caller array (no heap).
use crate::error::{Error, Result};
use crate::prandtl_ishlinskii::PrandtlIshlinskiiRef;

#[cfg(feature = "alloc")]
use crate::operator::Operator;
#[cfg(feature = "alloc")]
use crate::prandtl_ishlinskii::{exponential_density, PrandtlIshlinskii};
#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// Inverse-play parameters borrowed from storage the caller owns, as in
/// Shan & Leang eq. (12): thresholds (>= 0, strictly increasing), the weights
/// `w_j`, `k`, `g0` (non-zero) and `g1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InversePlayRef<'a> {
    /// Thresholds `r'_j`.
    pub thresholds: &'a [f64],
    /// Weights `w_j` as in eq. (12), one per threshold.
    pub weights: &'a [f64],
    /// Linear gain.
    pub k: f64,
    /// Input gain `g0'` (non-zero).
    pub g0: f64,
    /// Input offset `g1'`.
    pub g1: f64,
}

impl<'a> InversePlayRef<'a> {
    /// The checks of [`InversePlay::new`].
    pub fn validate(&self) -> Result<()> {
        // The equivalent P-I operator's weights are these negated: the same
        // finiteness and length, so the P-I checks apply to these directly.
        self.with_weights(self.weights).validate_virgin()
    }

    /// The equivalent P-I operator (what [`InversePlay`] stores), its weights
    /// `-w_j` written to the first `n` elements of `weights_out`. Its step,
    /// block and [`PrandtlIshlinskiiRef::inverse_into`] run the model without a
    /// heap, bit for bit as [`InversePlay`]'s. Fails as [`InversePlay::new`]
    /// does, and with `TooLarge("weights")` when `weights_out` is shorter than
    /// the weights.
    pub fn to_prandtl_ishlinskii<'b>(
        &self,
        weights_out: &'b mut [f64],
    ) -> Result<PrandtlIshlinskiiRef<'b>>
    where
        'a: 'b,
    {
        self.validate()?;
        let n = self.weights.len();
        let Some(out) = weights_out.get_mut(..n) else {
            return Err(Error::TooLarge("weights"));
        };
        for (d, &w) in out.iter_mut().zip(self.weights) {
            *d = -w;
        }
        Ok(self.with_weights(out))
    }

    fn with_weights<'b>(&self, weights: &'b [f64]) -> PrandtlIshlinskiiRef<'b>
    where
        'a: 'b,
    {
        PrandtlIshlinskiiRef {
            thresholds: self.thresholds,
            weights,
            k: self.k,
            g0: self.g0,
            g1: self.g1,
            offset: 0.0,
        }
    }
}

/// Parameters of an inverse-play model.
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, PartialEq)]
pub struct InversePlay {
    weights: Vec<f64>,
    inner: PrandtlIshlinskii,
}

#[cfg(feature = "alloc")]
impl InversePlay {
    /// Build from thresholds (>= 0, strictly increasing), weights, `k`, `g0`
    /// (non-zero) and `g1`, as in Shan & Leang eq. (12).
    pub fn new(thresholds: Vec<f64>, weights: Vec<f64>, k: f64, g0: f64, g1: f64) -> Result<Self> {
        let neg: Vec<f64> = weights.iter().map(|w| -w).collect();
        let inner = PrandtlIshlinskii::new(thresholds, neg, k, g0, g1, 0.0)?;
        Ok(InversePlay { weights, inner })
    }

    /// Shan & Leang section IV-C's exponential form, as [`PrandtlIshlinskii::exponential`].
    pub fn exponential(
        n: usize,
        rho: f64,
        lam: f64,
        delta: f64,
        k: f64,
        g0: f64,
        g1: f64,
    ) -> Result<Self> {
        let (t, w) = exponential_density(n, rho, lam, delta)?;
        Self::new(t, w, k, g0, g1)
    }

    /// Thresholds `r'_j`.
    pub fn thresholds(&self) -> &[f64] {
        self.inner.thresholds()
    }
    /// Weights `w_j` as in eq. (12).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// Linear gain.
    pub fn k(&self) -> f64 {
        self.inner.k()
    }
    /// Input gain `g0'`.
    pub fn g0(&self) -> f64 {
        self.inner.g0()
    }
    /// Input offset `g1'`.
    pub fn g1(&self) -> f64 {
        self.inner.g1()
    }
    /// The equivalent P-I operator (weights negated).
    pub fn as_prandtl_ishlinskii(&self) -> &PrandtlIshlinskii {
        &self.inner
    }

    /// The exact inverse: a P-I operator, when the loading curve of the
    /// equivalent P-I operator is strictly increasing.
    pub fn inverse(&self) -> Result<PrandtlIshlinskii> {
        self.inner.inverse()
    }
}

#[cfg(feature = "alloc")]
impl Operator for InversePlay {
    fn state_len(&self) -> usize {
        self.inner.state_len()
    }
    fn init_state(&self, state: &mut [f64]) {
        self.inner.init_state(state)
    }
    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        self.inner.step(state, x)
    }
    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        self.inner.step_block(state, input, output)
    }
    fn step_block_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        self.inner.step_block_finite(state, input, output)
    }
}

#[cfg(feature = "serde")]
pub use self::file::InversePlayParams;

#[cfg(feature = "alloc")]
impl crate::OperatorKind for InversePlay {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::PrandtlIshlinskii(self.inverse()?))
    }
}

/// The inverse-play model's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::InversePlay;
    use crate::model_file::kit::*;

    play_sum_params! {
        /// `"InversePlay"`: as the P-I, without offset and initial state.
        pub struct InversePlayParams {}
    }

    impl KindParams for InversePlayParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let p: InversePlayParams = typed(kind, raw)?;
            plays(kind, &p.thresholds)?;
            Ok(p)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            self.play_fields(f);
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let (t, w, k, g0, g1) = self.play_args();
            let op = InversePlay::new(t, w, k, g0, g1);
            Ok(Model::InversePlay(op.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const THR: [f64; 3] = [0.2, 0.5, 0.9];
    const W: [f64; 3] = [0.3, 0.1, 0.05];
    const K_G0_G1: (f64, f64, f64) = (1.2, 0.8, 0.1);
    const V: [f64; 8] = [0.0, 0.4, 1.3, 0.7, -0.2, 0.5, 2.0, -1.0];

    /// Shan & Leang eq. (11)-(12) written out: each inverse-play driven by `-h`.
    fn equation_12(x: f64, p: &mut [f64; 3]) -> f64 {
        let (k, g0, g1) = K_G0_G1;
        let h = g0 * x + g1;
        let mut want = k * h;
        for j in 0..3 {
            // eq. (11): max(-h - r, min(-h + r, prev))
            p[j] = (-h - THR[j]).max((-h + THR[j]).min(p[j]));
            want += W[j] * p[j];
        }
        want
    }

    fn model() -> InversePlayRef<'static> {
        let (k, g0, g1) = K_G0_G1;
        InversePlayRef {
            thresholds: &THR,
            weights: &W,
            k,
            g0,
            g1,
        }
    }

    #[test]
    fn borrowed_form_matches_equation_12() {
        let mut neg = [0.0; 4];
        let op = model().to_prandtl_ishlinskii(&mut neg).unwrap();
        assert_eq!(op.weights, &[-0.3, -0.1, -0.05]);
        let (mut s, mut p) = ([0.0; 3], [0.0; 3]);
        for &x in &V {
            let want = equation_12(x, &mut p);
            let got = op.step(&mut s, x);
            assert!((got - want).abs() < 1e-14, "{got} {want}");
        }
    }

    #[test]
    fn borrowed_form_rejects_bad_parameters() {
        let mut neg = [0.0; 3];
        let mut short = [0.0; 2];
        let m = model();
        assert_eq!(
            m.to_prandtl_ishlinskii(&mut short),
            Err(Error::TooLarge("weights"))
        );
        let zero_gain = InversePlayRef { g0: 0.0, ..m };
        assert_eq!(zero_gain.validate(), Err(Error::Zero("g0")));
        assert_eq!(
            zero_gain.to_prandtl_ishlinskii(&mut neg),
            Err(Error::Zero("g0"))
        );
        let unsorted = InversePlayRef {
            thresholds: &[0.5, 0.2, 0.9],
            ..m
        };
        assert_eq!(unsorted.validate(), Err(Error::NotIncreasing("thresholds")));
        let mismatched = InversePlayRef {
            weights: &[0.3, 0.1],
            ..m
        };
        assert_eq!(mismatched.validate(), Err(Error::LengthMismatch("weights")));
        let nan = InversePlayRef {
            weights: &[0.3, f64::NAN, 0.1],
            ..m
        };
        assert_eq!(nan.validate(), Err(Error::NonFinite("weights")));
        assert_eq!(neg, [0.0; 3], "nothing written on failure");
        assert_eq!(m.validate(), Ok(()));
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn borrowed_equals_owned_bitwise() {
        use crate::prandtl_ishlinskii::exponential_density_into;
        // n = 8 runs the fixed-size path, n = 5 the generic one.
        for n in [5, 8] {
            let owned = InversePlay::exponential(n, 0.2, 0.4, 1.5, 1.1, -0.9, 0.05).unwrap();
            let (mut t, mut w, mut neg) = ([0.0; 8], [0.0; 8], [0.0; 8]);
            exponential_density_into(n, 0.2, 0.4, 1.5, &mut t, &mut w).unwrap();
            let m = InversePlayRef {
                thresholds: &t[..n],
                weights: &w[..n],
                k: 1.1,
                g0: -0.9,
                g1: 0.05,
            };
            let view = m.to_prandtl_ishlinskii(&mut neg).unwrap();
            assert_eq!(&view, &owned.as_prandtl_ishlinskii().as_ref());
            let (mut s1, mut s2) = ([0.0; 8], [0.0; 8]);
            for &x in &V {
                let a = owned.step(&mut s1[..n], x);
                let b = view.step(&mut s2[..n], x);
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn matches_equation_12_directly() {
        let (k, g0, g1) = K_G0_G1;
        let op = InversePlay::new(THR.to_vec(), W.to_vec(), k, g0, g1).unwrap();
        let mut s = alloc::vec![0.0; 3];
        let mut p = [0.0; 3];
        for &x in &V {
            let want = equation_12(x, &mut p);
            let got = op.step(&mut s, x);
            assert!((got - want).abs() < 1e-14, "{got} {want}");
        }
    }
}
