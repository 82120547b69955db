//! The inverse-play model of Shan & Leang eq. (11)-(12):
//!
//! ```text
//! u = k h + sum_j w_j Pinv_{r_j}[h],   h = g0 v + g1,
//! Pinv_r: y_k = max(-h_k - r, min(-h_k + r, y_{k-1})),  y_0 from 0,
//! ```
//!
//! i.e. each inverse-play is a play driven by `-h`. From zero state the play is
//! odd (`P_r[-h] = -P_r[h]`), so the model equals the P-I operator with weights
//! `-w_j`; it is stored that way and shares its fast step.
use crate::error::Result;
use crate::operator::Operator;
use crate::prandtl_ishlinskii::{exponential_density, PrandtlIshlinskii};

#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// Parameters of an inverse-play model.
#[derive(Debug, Clone, PartialEq)]
pub struct InversePlay {
    weights: Vec<f64>,
    inner: PrandtlIshlinskii,
}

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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_equation_12_directly() {
        let thr = vec![0.2, 0.5, 0.9];
        let w = vec![0.3, 0.1, 0.05];
        let (k, g0, g1) = (1.2, 0.8, 0.1);
        let op = InversePlay::new(thr.clone(), w.clone(), k, g0, g1).unwrap();
        let v = [0.0, 0.4, 1.3, 0.7, -0.2, 0.5, 2.0, -1.0];
        let mut s = vec![0.0; 3];
        let mut p = [0.0; 3];
        for &x in &v {
            let h = g0 * x + g1;
            let mut want = k * h;
            for j in 0..3 {
                // eq. (11): max(-h - r, min(-h + r, prev))
                p[j] = (-h - thr[j]).max((-h + thr[j]).min(p[j]));
                want += w[j] * p[j];
            }
            let got = op.step(&mut s, x);
            assert!((got - want).abs() < 1e-14, "{got} {want}");
        }
    }
}
