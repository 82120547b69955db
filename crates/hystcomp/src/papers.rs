//! The parameters the papers print, defined once for every layer (the Python
//! package reads them through the binding; the C ABI tests and the benchmarks use
//! them from here).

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

#[cfg(feature = "alloc")]
impl ExponentialPi {
    /// The operator these parameters describe (output offset 0, plays at 0).
    pub fn build(&self) -> crate::error::Result<crate::PrandtlIshlinskii> {
        crate::PrandtlIshlinskii::exponential(
            self.n, self.rho, self.lam, self.delta, self.k, self.g0, self.g1, 0.0,
        )
    }
}
