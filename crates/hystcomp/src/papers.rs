//! The parameters the papers print, defined once for every layer (the Python
//! package reads them through the binding; the C ABI tests and the benchmarks use
//! them from here).
use crate::prandtl_ishlinskii::{exponential_density_into, PrandtlIshlinskiiRef};

/// The parameters of an exponential-density P-I operator,
/// `PrandtlIshlinskii::exponential(n, rho, lam, delta, k, g0, g1, 0.0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialPi {
    /// Number of plays.
    pub n: usize,
    /// Threshold step: `r_j = rho j`, j = 1..n (input units after `g0 u + g1`).
    pub rho: f64,
    /// Density scale `lam` of `lam exp(-delta r)` (output per input unit).
    pub lam: f64,
    /// Density exponent `delta` (1 / input unit).
    pub delta: f64,
    /// Weight of the linear term.
    pub k: f64,
    /// Input gain of `f = g0 u + g1`.
    pub g0: f64,
    /// Input offset of `f = g0 u + g1`.
    pub g1: f64,
}

/// Shan & Leang, "Repetitive control with Prandtl-Ishlinskii hysteresis inverse
/// for piezo-based nanopositioning", section IV-B: the fitted forward P-I model
/// of their stage (input in volts). With the quadrature convention of
/// `docs/conventions.md` it gives a loop about 14 % of range wide for +-2 V.
pub const SHAN_LEANG_PI: ExponentialPi = ExponentialPi {
    n: 8,
    rho: 0.0919,
    lam: 0.0211,
    delta: -6.2904,
    k: 1.0,
    g0: 0.7938,
    g1: 0.0295,
};

impl ExponentialPi {
    /// The operator these parameters describe (output offset 0, plays at 0).
    #[cfg(feature = "alloc")]
    pub fn build(&self) -> crate::error::Result<crate::PrandtlIshlinskii> {
        crate::PrandtlIshlinskii::exponential(
            self.n, self.rho, self.lam, self.delta, self.k, self.g0, self.g1, 0.0,
        )
    }

    /// The same operator on caller arrays (their first `n` elements hold its
    /// thresholds and weights), without a heap: the same checks and numbers as
    /// [`ExponentialPi::build`]. Plays start at 0.
    pub fn build_into<'a>(
        &self,
        thresholds: &'a mut [f64],
        weights: &'a mut [f64],
    ) -> crate::error::Result<PrandtlIshlinskiiRef<'a>> {
        exponential_density_into(self.n, self.rho, self.lam, self.delta, thresholds, weights)?;
        let op = PrandtlIshlinskiiRef {
            thresholds: &thresholds[..self.n],
            weights: &weights[..self.n],
            k: self.k,
            g0: self.g0,
            g1: self.g1,
            offset: 0.0,
        };
        op.validate_virgin()?;
        Ok(op)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shan_leang_pi_on_arrays() {
        let (mut t, mut w) = ([0.0; 8], [0.0; 8]);
        let op = SHAN_LEANG_PI.build_into(&mut t, &mut w).unwrap();
        assert_eq!(op.thresholds.len(), 8);
        assert_eq!(op.thresholds[0], 0.0919);
        assert_eq!(op.thresholds[7], 0.0919 * 8.0);
        // w_1 = lam exp(-delta r_1) rho, delta < 0: the weights grow.
        assert!((op.weights[0] - 0.0211 * libm::exp(6.2904 * 0.0919) * 0.0919).abs() < 1e-18);
        assert!(op.weights.windows(2).all(|p| p[1] > p[0]));
        assert_eq!((op.k, op.g0, op.g1, op.offset), (1.0, 0.7938, 0.0295, 0.0));
        let (mut short, mut w7) = ([0.0; 7], [0.0; 7]);
        assert_eq!(
            SHAN_LEANG_PI.build_into(&mut short, &mut w7),
            Err(crate::Error::TooLarge("n"))
        );
        let bad = ExponentialPi {
            g0: 0.0,
            ..SHAN_LEANG_PI
        };
        assert_eq!(
            bad.build_into(&mut t, &mut w),
            Err(crate::Error::Zero("g0"))
        );
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn build_into_equals_build_bitwise() {
        let (mut t, mut w) = ([0.0; 8], [0.0; 8]);
        let view = SHAN_LEANG_PI.build_into(&mut t, &mut w).unwrap();
        let owned = SHAN_LEANG_PI.build().unwrap();
        assert_eq!(owned.as_ref(), view);
        use crate::operator::bits;
        assert_eq!(bits(owned.weights()), bits(view.weights));
    }
}
