//! Parametric weights: a Gaussian density in the coordinates
//! `r = alpha - beta` (loop width of a relay) and `c = (alpha + beta) / 2` (its
//! centre),
//!
//! ```text
//! mu(alpha, beta) = exp(-r^2 / (2 sigma_r^2) - (c - c0)^2 / (2 sigma_c^2)),
//! ```
//!
//! sampled at each relay, times the area of its cell (`d^2`, `d^2 / 2` on the
//! diagonal). [`Preisach::gaussian`] picks `sigma_r` so that the major loop has
//! a requested width, and scales the weights so that the output swing between
//! the saturations is a requested range:
//!
//! * `output_range` = `v(u_max) - v(u_min)` between the saturations = `2 W`;
//! * `hysteresis_percent` = the largest vertical width of the major loop (the
//!   descending branch from positive saturation minus the ascending branch from
//!   negative saturation, at the same input) in percent of `output_range`, as
//!   Leang & Devasia section VI measures its stage (12.26 %).
//!
//! The width grows with `sigma_r` (more weight on wide relays), from about
//! `50 / L` % (all weight on the diagonal) to about 50 % (flat in `r`); `sigma_r`
//! is found by bisection on `log sigma_r`. `c0` defaults to the middle of the
//! input range and `sigma_c` to the input span (a nearly linear major loop, as on
//! a piezo stage).
use alloc::vec::Vec;

use super::grid::Grid;
use super::model::{Preisach, PreisachConfig};
use crate::error::{check_finite1, Error, Result};

/// Shape options of [`Preisach::gaussian`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GaussianShape {
    /// Centre `c0` of the Gaussian in `(alpha + beta) / 2` (`None`: mid-range).
    pub center: Option<f64>,
    /// Spread `sigma_c` in `(alpha + beta) / 2` (`None`: `u_max - u_min`).
    pub center_spread: Option<f64>,
}

/// Unscaled Gaussian weights on an `L x L` grid (row-major, lower-triangular).
pub fn gaussian_weights(
    levels: usize,
    u_min: f64,
    u_max: f64,
    sigma_r: f64,
    center: f64,
    sigma_c: f64,
) -> Vec<f64> {
    let l = levels;
    let d = (u_max - u_min) / l as f64;
    let mut w = alloc::vec![0.0; l * l];
    for i in 0..l {
        let a = u_min + (i as f64 + 0.5) * d;
        for j in 0..=i {
            let bt = u_min + (j as f64 + 0.5) * d;
            let r = a - bt;
            let c = 0.5 * (a + bt) - center;
            let mu =
                libm::exp(-r * r / (2.0 * sigma_r * sigma_r) - c * c / (2.0 * sigma_c * sigma_c));
            w[i * l + j] = mu * d * d * if i == j { 0.5 } else { 1.0 };
        }
    }
    w
}

impl Preisach {
    /// A model with Gaussian weights whose output swing between the saturations
    /// is `output_range` and whose major loop is `hysteresis_percent` % of it wide
    /// (to the bisection's precision, ~1e-6 relative). Errors name
    /// `hysteresis_percent` when the width is not reachable on this grid.
    pub fn gaussian(
        levels: usize,
        u_min: f64,
        u_max: f64,
        output_range: f64,
        hysteresis_percent: f64,
        shape: GaussianShape,
        config: PreisachConfig,
    ) -> Result<Preisach> {
        check_finite1("u_min", u_min)?;
        check_finite1("u_max", u_max)?;
        check_finite1("output_range", output_range)?;
        check_finite1("hysteresis_percent", hysteresis_percent)?;
        if u_min >= u_max {
            return Err(Error::Expected("u_max", "u_min < u_max"));
        }
        if levels == 0 {
            return Err(Error::Empty("levels"));
        }
        if levels > super::grid::MAX_LEVELS {
            return Err(Error::TooLarge("levels"));
        }
        if !(output_range > 0.0) {
            return Err(Error::NotPositive("output_range"));
        }
        if !(hysteresis_percent > 0.0 && hysteresis_percent < 100.0) {
            return Err(Error::OutOfRange("hysteresis_percent"));
        }
        let span = u_max - u_min;
        let center = shape.center.unwrap_or(0.5 * (u_min + u_max));
        check_finite1("center", center)?;
        let sigma_c = shape.center_spread.unwrap_or(span);
        check_finite1("center_spread", sigma_c)?;
        if !(sigma_c > 0.0) {
            return Err(Error::NotPositive("center_spread"));
        }
        let density = config.density;
        let width = |sigma_r: f64| -> Result<f64> {
            let w = gaussian_weights(levels, u_min, u_max, sigma_r, center, sigma_c);
            let g = Grid::new(&w, levels, u_min, u_max)?;
            if !(g.total > 0.0) {
                return Err(Error::NotPositive("center_spread"));
            }
            Ok(100.0 * g.major_loop_width(density).0 / (2.0 * g.total))
        };
        let d = span / levels as f64;
        let (mut lo, mut hi) = (libm::log(d * 1e-3), libm::log(span * 1e3));
        let (w_lo, w_hi) = (width(libm::exp(lo))?, width(libm::exp(hi))?);
        if !(hysteresis_percent > w_lo && hysteresis_percent < w_hi) {
            return Err(Error::OutOfRange("hysteresis_percent"));
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            let wm = width(libm::exp(mid))?;
            if wm < hysteresis_percent {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-10 {
                break;
            }
        }
        let sigma_r = libm::exp(0.5 * (lo + hi));
        let mut w = gaussian_weights(levels, u_min, u_max, sigma_r, center, sigma_c);
        let total: f64 = w.iter().sum();
        let scale = output_range / (2.0 * total);
        for x in &mut w {
            *x *= scale;
        }
        Preisach::new(&w, levels, u_min, u_max, config)
    }
}
