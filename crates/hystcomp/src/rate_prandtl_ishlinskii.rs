//! A rate-dependent Prandtl-Ishlinskii operator: plays whose thresholds grow
//! with the input's rate (Al Janaideh, Su & Rakheja, "Development of the
//! rate-dependent Prandtl-Ishlinskii model for smart actuators"; Al Janaideh,
//! Krejci & Monteiro, "Inverse rate-dependent Prandtl-Ishlinskii operators and
//! applications"), sampled at `dt` (docs/models.md, "Rate-dependent P-I").
//!
//! ```text
//! f[k]   = g0 u[k] + g1
//! v[k]   = (1 - c) v[k-1] + c (f[k] - f[k-1]) / dt,   c = 1 - exp(-dt / tau)
//! r_j[k] = r_j + beta |v[k]|
//! p_j[k] = min(f[k] + r_j[k], max(f[k] - r_j[k], p_j[k-1]))
//! y[k]   = offset + k f[k] + sum_j w_j p_j[k]
//! ```
//!
//! `v` is the input's rate, estimated from consecutive samples through a
//! first-order low-pass of time constant `tau` (`tau = 0`: the plain
//! difference, `c = 1`). At rest `v = 0` and the operator is the P-I of
//! [`crate::PrandtlIshlinskii`]; on a scan at rate `v` every play's threshold
//! is `beta |v|` wider, so the loop widens with the rate. The state is `[p_0,
//! ..., p_{n-1}, f_prev, v]`, all zero at start (the plays virgin, the input at
//! rest at `f = 0`).
//!
//! # The inverse
//! With `k > 0`, `w_j >= 0` and `b = beta c / dt <= 1`, each sample's output
//! is a continuous, strictly increasing function of `f[k]` (the state fixed):
//! both edges `f -+ r_j(f)` of each play have slope `1 -+ b sign(v) >= 0`, so
//! each play's clipped output is nondecreasing in `f`, and the sum has slope
//! at least `k` and at most `k + 2 sum_j w_j`. The inverse solves that
//! piecewise-linear equation for `f[k]` on every sample, by the safeguarded
//! Newton root of [`crate::monotone_root`] in the bracket those slopes give
//! (Newton is exact on each linear piece), then takes the forward model's
//! step with the root, so that forward after inverse is the identity to
//! rounding. The inverse's own dynamics: on a branch where plays of weight
//! `W` move, the model is `(k + W) f - W beta v`, whose zero (the inverse's
//! pole) is `z0 = ((k + W) a - W b) / (k + W (1 - b))`, `a = 1 - c`; it lies
//! in `(-1, 1)` for every `W >= 0` iff `b <= (1 + a) / 2`. That is the
//! condition checked ([`STABLE`]): `beta c / dt <= 1 - c / 2` (about `beta <=
//! tau` when `tau >> dt`; `beta <= dt / 2` with the unfiltered rate, `tau =
//! 0`), which also gives the monotone sample map.
use alloc::vec::Vec;

use crate::error::{check_finite1, Error, Result, SampleTime};
use crate::math::abs;
use crate::monotone_root::increasing_root;
use crate::operator::Operator;
use crate::prandtl_ishlinskii::PrandtlIshlinskiiRef;

/// The condition for an exact inverse with stable dynamics (the name
/// [`Error::Expected`] carries).
pub const STABLE: &str = "beta (1 - exp(-dt / tau)) / dt <= (1 + exp(-dt / tau)) / 2: thresholds \
     that grow faster with the rate make the exact inverse unstable (or the output fall as \
     the input rises)";

/// The rate-dependent P-I operator or its exact inverse, validated; see the
/// module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct RatePrandtlIshlinskii {
    thresholds: Vec<f64>,
    weights: Vec<f64>,
    k: f64,
    beta: f64,
    tau: f64,
    dt: f64,
    g0: f64,
    g1: f64,
    offset: f64,
    inverse: bool,
    /// `c`, the rate filter's gain.
    c: f64,
    /// `beta c / dt`, the thresholds' slope in the current input.
    s: f64,
    /// `sum_j w_j`.
    w_sum: f64,
}

impl RatePrandtlIshlinskii {
    /// Build the operator: thresholds, weights, `k`, `g0`, `g1` and `offset`
    /// as [`crate::PrandtlIshlinskii::new`] checks them, and further `k > 0`
    /// (`NotPositive("k")`), weights `>= 0` (`Negative("weights")`), `beta >=
    /// 0` and `tau >= 0` finite (`Negative`, `NonFinite`), `dt` a sample time,
    /// and [`STABLE`] (`Expected("beta", ..)`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        thresholds: Vec<f64>,
        weights: Vec<f64>,
        k: f64,
        beta: f64,
        tau: f64,
        dt: f64,
        g0: f64,
        g1: f64,
        offset: f64,
    ) -> Result<Self> {
        PrandtlIshlinskiiRef {
            thresholds: &thresholds,
            weights: &weights,
            k,
            g0,
            g1,
            offset,
        }
        .validate_virgin()?;
        check_finite1("beta", beta)?;
        check_finite1("tau", tau)?;
        let dt = SampleTime::check("dt", dt)?;
        if k <= 0.0 {
            return Err(Error::NotPositive("k"));
        }
        if weights.iter().any(|&w| w < 0.0) {
            return Err(Error::Negative("weights"));
        }
        if beta < 0.0 {
            return Err(Error::Negative("beta"));
        }
        if tau < 0.0 {
            return Err(Error::Negative("tau"));
        }
        let c = -libm::expm1(-dt / tau);
        let s = beta * c / dt;
        if s > 1.0 - 0.5 * c {
            return Err(Error::Expected("beta", STABLE));
        }
        let w_sum = weights.iter().sum();
        Ok(RatePrandtlIshlinskii {
            thresholds,
            weights,
            k,
            beta,
            tau,
            dt,
            g0,
            g1,
            offset,
            inverse: false,
            c,
            s,
            w_sum,
        })
    }

    /// The same parameters as the inverse (`true`) or the model (`false`).
    pub fn with_inverse(self, inverse: bool) -> Self {
        RatePrandtlIshlinskii { inverse, ..self }
    }

    /// The exact inverse of the model, the model of an inverse (every valid
    /// model has one).
    pub fn inverse(&self) -> Result<Self> {
        Ok(self.clone().with_inverse(!self.inverse))
    }

    /// The thresholds at rest.
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }
    /// The plays' weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// The linear gain.
    pub fn k(&self) -> f64 {
        self.k
    }
    /// The thresholds' growth per unit of `|rate|` (seconds).
    pub fn beta(&self) -> f64 {
        self.beta
    }
    /// The rate filter's time constant (seconds).
    pub fn tau(&self) -> f64 {
        self.tau
    }
    /// The sample time (seconds).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Whether this is the inverse.
    pub fn is_inverse(&self) -> bool {
        self.inverse
    }

    /// The rate estimate if the current input is `f`.
    #[inline]
    fn rate(&self, f: f64, f_prev: f64, v_prev: f64) -> f64 {
        (1.0 - self.c) * v_prev + self.c * (f - f_prev) / self.dt
    }

    /// The output (before `offset`) and its slope in `f` if the current input
    /// is `f`, the plays at `plays`.
    #[inline]
    fn eval(&self, plays: &[f64], f: f64, f_prev: f64, v_prev: f64) -> (f64, f64) {
        let v = self.rate(f, f_prev, v_prev);
        let a = self.beta * abs(v);
        // slopes of the edges f - r(f) and f + r(f) in f
        let sv = if v > 0.0 { self.s } else { -self.s };
        let (lo_slope, hi_slope) = (1.0 - sv, 1.0 + sv);
        let mut y = self.k * f;
        let mut slope = self.k;
        for ((&p, &r), &w) in plays.iter().zip(&self.thresholds).zip(&self.weights) {
            let rr = r + a;
            let (lo, hi) = (f - rr, f + rr);
            if p < lo {
                y += w * lo;
                slope += w * lo_slope;
            } else if p > hi {
                y += w * hi;
                slope += w * hi_slope;
            } else {
                y += w * p;
            }
        }
        (y, slope)
    }

    /// The forward step at play input `f`: the plays, `f_prev` and `v`
    /// updated; returns the output.
    #[inline]
    fn advance(&self, state: &mut [f64], f: f64) -> f64 {
        let n = self.thresholds.len();
        let (plays, rest) = state.split_at_mut(n);
        let v = self.rate(f, rest[0], rest[1]);
        let a = self.beta * abs(v);
        let mut y = self.k * f;
        for ((p, &r), &w) in plays.iter_mut().zip(&self.thresholds).zip(&self.weights) {
            let rr = r + a;
            *p = (f - rr).max((f + rr).min(*p));
            y += w * *p;
        }
        rest[0] = f;
        rest[1] = v;
        self.offset + y
    }

    /// The play input `f` whose output is `y` (before `offset`) from the state.
    #[inline]
    fn solve(&self, state: &[f64], y: f64) -> f64 {
        let n = self.thresholds.len();
        let (plays, rest) = state.split_at(n);
        let (f_prev, v_prev) = (rest[0], rest[1]);
        let (y0, _) = self.eval(plays, f_prev, f_prev, v_prev);
        let d = y - y0;
        if d == 0.0 {
            return f_prev;
        }
        // the output's slope in f lies in [k, k + 2 W]
        let (near, far) = (d / (self.k + 2.0 * self.w_sum), d / self.k);
        let (lo, hi) = if d > 0.0 {
            (f_prev + near, f_prev + far)
        } else {
            (f_prev + far, f_prev + near)
        };
        increasing_root(
            |f| {
                let (v, slope) = self.eval(plays, f, f_prev, v_prev);
                (v - y, slope)
            },
            lo,
            hi,
        )
    }
}

impl Operator for RatePrandtlIshlinskii {
    fn state_len(&self) -> usize {
        self.thresholds.len() + 2
    }

    fn init_state(&self, state: &mut [f64]) {
        state.iter_mut().for_each(|x| *x = 0.0);
    }

    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        if state.len() != self.thresholds.len() + 2 {
            return f64::NAN;
        }
        if self.inverse {
            let f = self.solve(state, x - self.offset);
            self.advance(state, f);
            (f - self.g1) / self.g0
        } else {
            self.advance(state, self.g0 * x + self.g1)
        }
    }

    /// Length, finiteness, and each play within its band around the last
    /// input: `f_prev - r_j - beta |v| <= p_j <= f_prev + r_j + beta |v|`, as
    /// the step computes the band.
    fn check_state(&self, state: &[f64]) -> Result<()> {
        let n = self.thresholds.len();
        if state.len() != n + 2 {
            return Err(Error::BadState("state"));
        }
        crate::error::check_finite("state", state)?;
        let (f, a) = (state[n], self.beta * abs(state[n + 1]));
        let inside = state[..n]
            .iter()
            .zip(&self.thresholds)
            .all(|(&p, &r)| p >= f - (r + a) && p <= f + (r + a));
        if inside {
            Ok(())
        } else {
            Err(Error::BadState("state"))
        }
    }
}

operator_kind!(RatePrandtlIshlinskii => RatePrandtlIshlinskii, dt);

// The rate-dependent P-I's model-file params.
model_file_params! {
    use super::RatePrandtlIshlinskii;
    params RatePiParams;

    play_sum_params! {
        /// `"RatePrandtlIshlinskii"`: the P-I's thresholds, weights and affine
        /// maps, the rate law's `beta` and `tau`, the sample time, and what
        /// the operator computes.
        pub struct RatePiParams {
            /// The thresholds' growth per unit of |rate|, seconds (>= 0).
            pub beta: f64,
            /// The rate filter's time constant, seconds (>= 0).
            pub tau: f64,
            /// Sample time in seconds.
            pub dt: f64,
            /// Output offset (default 0).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub offset: Option<f64>,
            /// What the operator computes (default `"forward"`).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub mode: Option<String>,
        }
    }

    impl PlainParams for RatePiParams {
        fn check(&self, kind: &str) -> Result<(), FileError> {
            plays(kind, &self.thresholds)
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let (t, w, k, g0, g1) = self.play_args();
            let offset = self.offset.unwrap_or(0.0);
            let op = inverse_mode(self.mode.as_deref()).and_then(|inverse| {
                RatePrandtlIshlinskii::new(t, w, k, self.beta, self.tau, self.dt, g0, g1, offset)
                    .map(|op| op.with_inverse(inverse))
            });
            Ok(Model::RatePrandtlIshlinskii(op.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::{block_equals_steps, run_steps};
    use proptest::prelude::*;
    use std::vec;

    fn model(beta: f64, tau: f64) -> RatePrandtlIshlinskii {
        RatePrandtlIshlinskii::new(
            vec![0.0, 0.2, 0.5],
            vec![0.5, 0.3, 0.2],
            0.4,
            beta,
            tau,
            1e-3,
            -1.5,
            0.25,
            0.1,
        )
        .unwrap()
    }

    /// The equations of the module documentation, written out with the play
    /// as `max(f - r, min(f + r, p))`.
    fn reference(m: &RatePrandtlIshlinskii, u: &[f64]) -> Vec<f64> {
        let c = 1.0 - (-m.dt / m.tau).exp();
        let (mut fp, mut v) = (0.0, 0.0);
        let mut p = vec![0.0; m.thresholds.len()];
        let mut out = Vec::new();
        for &x in u {
            let f = m.g0 * x + m.g1;
            v = (1.0 - c) * v + c * (f - fp) / m.dt;
            fp = f;
            let mut y = m.offset + m.k * f;
            for (j, pj) in p.iter_mut().enumerate() {
                let r = m.thresholds[j] + m.beta * v.abs();
                *pj = (f - r).max((f + r).min(*pj));
                y += m.weights[j] * *pj;
            }
            out.push(y);
        }
        out
    }

    #[test]
    fn matches_the_equations_and_is_the_pi_at_beta_zero() {
        let u: Vec<f64> = (0..400)
            .map(|i| (i as f64 * 0.05).sin() * (1.0 + i as f64 / 200.0))
            .collect();
        let m = model(2e-3, 5e-3);
        let want = reference(&m, &u);
        for (a, b) in run_steps(&m, &u).iter().zip(&want) {
            assert!((a - b).abs() <= 1e-13, "{a} {b}");
        }
        assert!(block_equals_steps(&m, &u));
        // beta = 0: the rate-independent P-I of the same parameters
        let m0 = model(0.0, 5e-3);
        let pi = crate::PrandtlIshlinskii::new(
            vec![0.0, 0.2, 0.5],
            vec![0.5, 0.3, 0.2],
            0.4,
            -1.5,
            0.25,
            0.1,
        )
        .unwrap();
        for (a, b) in run_steps(&m0, &u).iter().zip(run_steps(&pi, &u)) {
            assert!((a - b).abs() <= 1e-13, "{a} {b}");
        }
    }

    #[test]
    fn refuses_bad_parameters_naming_them() {
        let new = |t: Vec<f64>, w: Vec<f64>, k, beta, tau, dt| {
            RatePrandtlIshlinskii::new(t, w, k, beta, tau, dt, 1.0, 0.0, 0.0)
        };
        let ok = || (vec![0.0, 0.5], vec![1.0, 1.0]);
        let (t, w) = ok();
        assert_eq!(new(t, w, 0.0, 0.0, 0.0, 1e-3), Err(Error::NotPositive("k")));
        assert_eq!(
            new(ok().0, vec![1.0, -1.0], 1.0, 0.0, 0.0, 1e-3),
            Err(Error::Negative("weights"))
        );
        assert_eq!(
            new(ok().0, ok().1, 1.0, -1.0, 0.0, 1e-3),
            Err(Error::Negative("beta"))
        );
        assert_eq!(
            new(ok().0, ok().1, 1.0, 0.0, -1.0, 1e-3),
            Err(Error::Negative("tau"))
        );
        assert_eq!(
            new(ok().0, ok().1, 1.0, f64::NAN, 0.0, 1e-3),
            Err(Error::NonFinite("beta"))
        );
        assert_eq!(
            new(ok().0, ok().1, 1.0, 0.0, 0.0, 0.0),
            Err(Error::NotPositive("dt"))
        );
        assert_eq!(
            new(vec![0.5, 0.0], ok().1, 1.0, 0.0, 0.0, 1e-3),
            Err(Error::NotIncreasing("thresholds"))
        );
        // tau = 0: beta up to dt / 2; about tau for tau >> dt
        assert!(new(ok().0, ok().1, 1.0, 0.5e-3, 0.0, 1e-3).is_ok());
        assert_eq!(
            new(ok().0, ok().1, 1.0, 0.51e-3, 0.0, 1e-3),
            Err(Error::Expected("beta", STABLE))
        );
        assert!(new(ok().0, ok().1, 1.0, 0.0499, 0.05, 1e-3).is_ok());
        assert_eq!(
            new(ok().0, ok().1, 1.0, 0.0501, 0.05, 1e-3),
            Err(Error::Expected("beta", STABLE))
        );
    }

    #[test]
    fn the_registry_gives_its_sample_time_and_inverse() {
        let m = crate::AnyOperator::RatePrandtlIshlinskii(model(1e-3, 2e-3));
        assert_eq!(m.sample_time(), Some(1e-3));
        assert!(!m.is_linear());
        let inv = m.inverse().unwrap();
        assert_eq!(inv.kind_name(), "RatePrandtlIshlinskii");
        assert_eq!(inv.inverse().unwrap(), m);
    }

    proptest! {
        #[test]
        fn forward_after_inverse_is_the_identity(
            ys in proptest::collection::vec(-3.0f64..3.0, 1..200),
            b in 0.0f64..1.0,
            tau in 1e-4f64..1e-1,
        ) {
            let dt = 1e-3;
            let c = 1.0 - (-dt / tau).exp();
            let m = model(b * (1.0 - 0.5 * c) * dt / c, tau);
            let inv = m.inverse().unwrap();
            let u = run_steps(&inv, &ys);
            let back = run_steps(&m, &u);
            for (a, y) in back.iter().zip(&ys) {
                prop_assert!((a - y).abs() <= 1e-10 * (1.0 + y.abs()), "{} {}", a, y);
            }
            // the states stay valid
            let mut s = vec![0.0; m.state_len()];
            for &x in &u {
                m.step(&mut s, x);
                prop_assert!(m.check_state(&s).is_ok());
            }
        }
    }
}
