//! The generalized Duhem model (Coleman-Hodgdon class):
//! `dy = alpha |du| (f(u) - y) + g(u) du`, with `f` and `g` polynomials of
//! degree at most 5, evaluated exactly along the monotone path between two
//! samples (docs/models.md, "Generalized Duhem").
//!
//! Along a step from `u0` to `u1` in the direction `sigma = sign(u1 - u0)` the
//! model reads `dy/du + lam y = q(u)` with `lam = sigma alpha` and
//! `q = lam f + g`: a linear equation with constant `lam`, so its solution is
//! exact for every polynomial `f` and `g`. With `t = u - u0`, `du = u1 - u0`,
//! `x = alpha |du|` and `q(u0 + t) = sum_m c_m t^m`,
//!
//! `y1 = exp(-x) y0 + sum_m c_m m! du^(m+1) phi_(m+1)(-x)`,
//!
//! where `phi_k(z) = sum_i z^i / (i + k)!` are the functions of exponential
//! integrators (`phi_0 = exp`), computed by their series for `x <= 2.5` and
//! by the recurrence `phi_(k+1)(z) = (phi_k(z) - 1/k!) / z` above. No
//! integrator, no allocation: the same few dozen operations on every step.
//!
//! The state is `[y, u]`, starting at `[initial, 0]`. [`Mode::Inverse`] runs
//! the exact inverse: on each step the `u` with `y(u) = y_d` along the path,
//! a safeguarded Newton root on the bracket the slope bounds give. With an
//! input range `u_range`, inputs (and the inverse's outputs) outside it are
//! refused: the step returns NaN and leaves the state unchanged.
use crate::error::{check_finite, check_finite1, Error, Result};
use crate::math::abs;
use crate::monotone_root::{increasing_root, SLOPE_RATIO};
use crate::operator::path_state_operator;

/// Most coefficients of `f` and of `g` (degree at most 5).
pub const MAX_COEFFICIENTS: usize = 6;

/// What the operator computes from the model's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The model: input `u`, output `y`.
    Forward,
    /// The exact inverse: input `y`, output the `u` that gives it.
    Inverse,
}

impl Mode {
    /// The mode's name in model files.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Forward => "forward",
            Mode::Inverse => "inverse",
        }
    }

    /// The mode named `name`.
    pub fn from_name(name: &str) -> Result<Mode> {
        match name {
            "forward" => Ok(Mode::Forward),
            "inverse" => Ok(Mode::Inverse),
            _ => Err(Error::NotOneOf("mode", "\"forward\" or \"inverse\"")),
        }
    }
}

/// No inverse: monotonicity of a non-classical model is only checked over an
/// input range, and none was given.
pub const NEEDS_RANGE: &str =
    "u_range (f is not linear or g not constant: y is checked to be increasing over an \
     input range, and none was given)";

/// No inverse: `min g > max |g - f'|` fails over the range.
pub const SLOPES: &str = "slopes (min g - max |g - f'| > 1e-9 (max g + max |g - f'|) over \
     u_range, which for f = a u, g = b is a > 0 and b > a / 2 with that margin)";

/// No inverse: the initial state is too far from `f(0)`.
pub const INITIAL: &str = "initial (alpha |initial - f(0)| < min g over u_range)";

/// `1 / k!` for `k = 0..=6`.
const INV_FACT: [f64; 7] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
];

/// Below this `x = alpha |du|` the `phi` functions are summed as series.
const SERIES_BELOW: f64 = 2.5;

/// A target beyond the output at the end of `u_range` by at most this (times
/// the target's size) is taken as reached there.
const END_TOLERANCE: f64 = 1e-12;

/// Subintervals of the scan for a polynomial's extremes over the range.
const SCAN: usize = 256;

/// The generalized Duhem model, validated; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Duhem {
    alpha: f64,
    f: [f64; MAX_COEFFICIENTS],
    nf: usize,
    g: [f64; MAX_COEFFICIENTS],
    ng: usize,
    initial: f64,
    range: Option<(f64, f64)>,
    mode: Mode,
    /// Bounds of `dy/du` along every path, or the reason there are none.
    slopes: core::result::Result<(f64, f64), &'static str>,
}

/// `p(x)` for coefficients in increasing powers.
#[inline]
fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// The Taylor coefficients of `p` at `x` (`p(x + t) = sum_m t_m t^m`).
#[inline]
fn taylor(c: &[f64], x: f64) -> [f64; MAX_COEFFICIENTS] {
    let n = c.len();
    let mut t = [0.0; MAX_COEFFICIENTS];
    t[..n].copy_from_slice(c);
    for i in 0..n {
        for j in (i..n - 1).rev() {
            t[j] += x * t[j + 1];
        }
    }
    t
}

/// `phi_k(-x)` for `k = 0..=6`, `x >= 0`.
#[inline]
fn phis(x: f64) -> [f64; 7] {
    let mut p = [0.0; 7];
    p[0] = libm::exp(-x);
    if x <= SERIES_BELOW {
        for (k, out) in p.iter_mut().enumerate().skip(1) {
            let mut term = INV_FACT[k];
            let mut sum = term;
            for i in 1..64 {
                term *= -x / (i + k) as f64;
                sum += term;
                if abs(term) <= 1e-17 * abs(sum) {
                    break;
                }
            }
            *out = sum;
        }
    } else {
        for k in 0..6 {
            p[k + 1] = (INV_FACT[k] - p[k]) / x;
        }
    }
    p
}

/// The smallest and largest values of `p` on `[lo, hi]`: the ends, a scan of
/// [`SCAN`] points, and the zeros of `p'` between them (bisection).
fn extremes(c: &[f64], lo: f64, hi: f64) -> (f64, f64) {
    let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |v: f64| {
        mn = if v < mn { v } else { mn };
        mx = if v > mx { v } else { mx };
    };
    see(eval(c, lo));
    see(eval(c, hi));
    if c.len() <= 2 {
        return (mn, mx);
    }
    let mut dc = [0.0; MAX_COEFFICIENTS];
    for k in 1..c.len() {
        dc[k - 1] = k as f64 * c[k];
    }
    let dc = &dc[..c.len() - 1];
    let step = (hi - lo) / SCAN as f64;
    let (mut a, mut da) = (lo, eval(dc, lo));
    for i in 1..=SCAN {
        let b = if i == SCAN { hi } else { lo + i as f64 * step };
        see(eval(c, b));
        let db = eval(dc, b);
        if (da < 0.0) != (db < 0.0) && da != 0.0 && db != 0.0 {
            let (mut l, mut r) = (a, b);
            for _ in 0..80 {
                let m = 0.5 * (l + r);
                if (eval(dc, m) < 0.0) == (da < 0.0) {
                    l = m;
                } else {
                    r = m;
                }
            }
            see(eval(c, 0.5 * (l + r)));
        }
        a = b;
        da = db;
    }
    (mn, mx)
}

impl Duhem {
    /// Build the model: `alpha > 0` and finite; `f` and `g` of 1 to
    /// [`MAX_COEFFICIENTS`] finite coefficients in increasing powers;
    /// `initial` finite; `u_range`, when given, `[lo, hi]` finite with
    /// `lo < hi` and containing 0 (the input before the first sample).
    pub fn new(
        alpha: f64,
        f: &[f64],
        g: &[f64],
        initial: f64,
        u_range: Option<(f64, f64)>,
    ) -> Result<Self> {
        check_finite1("alpha", alpha)?;
        if alpha <= 0.0 {
            return Err(Error::NotPositive("alpha"));
        }
        let coefficients = |name: &'static str, c: &[f64]| -> Result<[f64; MAX_COEFFICIENTS]> {
            if c.is_empty() {
                return Err(Error::Empty(name));
            }
            if c.len() > MAX_COEFFICIENTS {
                return Err(Error::AtMost(
                    name,
                    MAX_COEFFICIENTS,
                    "coefficients (degree 5)",
                ));
            }
            check_finite(name, c)?;
            let mut out = [0.0; MAX_COEFFICIENTS];
            out[..c.len()].copy_from_slice(c);
            Ok(out)
        };
        let fa = coefficients("f", f)?;
        let ga = coefficients("g", g)?;
        check_finite1("initial", initial)?;
        if let Some((lo, hi)) = u_range {
            check_finite("u_range", &[lo, hi])?;
            if !(lo < hi && lo <= 0.0 && hi >= 0.0) {
                return Err(Error::Expected(
                    "u_range",
                    "[lo, hi] with lo < hi, containing 0 (the input before the first sample)",
                ));
            }
        }
        let mut model = Duhem {
            alpha,
            f: fa,
            nf: f.len(),
            g: ga,
            ng: g.len(),
            initial,
            range: u_range,
            mode: Mode::Forward,
            slopes: Err(NEEDS_RANGE),
        };
        model.slopes = model.slope_bounds();
        Ok(model)
    }

    /// The same parameters in another mode; [`Mode::Inverse`] needs `y`
    /// strictly increasing along every path ([`Error::NoInverse`] naming
    /// [`NEEDS_RANGE`], [`SLOPES`] or [`INITIAL`] otherwise).
    pub fn with_mode(self, mode: Mode) -> Result<Self> {
        if mode == Mode::Inverse {
            self.slopes.map_err(Error::NoInverse)?;
        }
        Ok(Duhem { mode, ..self })
    }

    /// The exact inverse of the model, or the model of its inverse.
    pub fn inverse(&self) -> Result<Self> {
        match self.mode {
            Mode::Forward => self.with_mode(Mode::Inverse),
            Mode::Inverse => self.with_mode(Mode::Forward),
        }
    }

    /// `f`'s coefficients, in increasing powers.
    pub fn f(&self) -> &[f64] {
        &self.f[..self.nf]
    }

    /// `g`'s coefficients, in increasing powers.
    pub fn g(&self) -> &[f64] {
        &self.g[..self.ng]
    }

    /// `(alpha, initial, u_range)`.
    pub fn parameters(&self) -> (f64, f64, Option<(f64, f64)>) {
        (self.alpha, self.initial, self.range)
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The smallest and largest `dy/du` along any path from the initial state
    /// (within `u_range`), or the condition that fails for `y` to be strictly
    /// increasing (the name [`Error::NoInverse`] would carry).
    ///
    /// With `w = y - f(u)` and the path variable `s`, `dw/ds = -alpha w +
    /// sigma (g - f')(u)`, so `|w| <= W = max(|initial - f(0)|, D / alpha)`,
    /// `D = max |g - f'|`, along every path; the slopes `g -+ alpha w` lie in
    /// `[min g - alpha W, max g + alpha W]`. For `f = a0 + a u`, `g = b` this
    /// is exact (the band edge is approached) and gives the classical
    /// condition `b > |b - a|`, i.e. `a > 0` and `b > a / 2`.
    pub fn slope_bounds(&self) -> core::result::Result<(f64, f64), &'static str> {
        let (f, g) = (self.f(), self.g());
        let mut gf = [0.0; MAX_COEFFICIENTS];
        for (m, out) in gf.iter_mut().enumerate() {
            let df = if m + 1 < f.len() {
                (m + 1) as f64 * f[m + 1]
            } else {
                0.0
            };
            *out = g.get(m).copied().unwrap_or(0.0) - df;
        }
        let n = if f.len() > g.len() { f.len() } else { g.len() };
        let gf = &gf[..n];
        let (gmin, gmax, d) = match self.range {
            Some((lo, hi)) => {
                let (gmin, gmax) = extremes(g, lo, hi);
                let (dmin, dmax) = extremes(gf, lo, hi);
                let d = if -dmin > dmax { -dmin } else { dmax };
                (gmin, gmax, d)
            }
            None if f.len() <= 2 && g.len() == 1 => (g[0], g[0], abs(gf[0])),
            None => return Err(NEEDS_RANGE),
        };
        let w0 = self.alpha * abs(self.initial - f[0]);
        let aw = if w0 > d { w0 } else { d };
        let above = |x: f64| gmin.partial_cmp(&x) == Some(core::cmp::Ordering::Greater);
        // the smallest slope above SLOPE_RATIO of the largest (NaN fails)
        let margin = gmin - d > SLOPE_RATIO * (gmax + d);
        if !above(d) || !margin {
            Err(SLOPES)
        } else if !above(w0) {
            Err(INITIAL)
        } else {
            Ok((gmin - aw, gmax + aw))
        }
    }

    /// `y` after the input moves from `u0` to `u1` from `y0`: the exact
    /// solution of the path equation.
    pub fn y_after(&self, y0: f64, u0: f64, u1: f64) -> f64 {
        let du = u1 - u0;
        if du == 0.0 {
            return y0;
        }
        let lam = if du > 0.0 { self.alpha } else { -self.alpha };
        let tf = taylor(self.f(), u0);
        let tg = taylor(self.g(), u0);
        let p = phis(self.alpha * abs(du));
        let n = if self.nf > self.ng { self.nf } else { self.ng };
        let mut y = y0 * p[0];
        let mut power = du; // du^(m+1)
        let mut fact = 1.0; // m!
        for m in 0..n {
            y += (lam * tf[m] + tg[m]) * fact * power * p[m + 1];
            power *= du;
            fact *= (m + 1) as f64;
        }
        y
    }

    /// `dy/du` at `(u, y)` moving in the direction `sigma` (+1 or -1).
    #[inline]
    fn path_slope(&self, u: f64, y: f64, sigma: f64) -> f64 {
        sigma * self.alpha * (eval(self.f(), u) - y) + eval(self.g(), u)
    }

    /// Whether `u` is an input the model takes.
    #[inline]
    fn admits(&self, u: f64) -> bool {
        u.is_finite()
            && match self.range {
                Some((lo, hi)) => lo <= u && u <= hi,
                None => true,
            }
    }

    /// The exact inverse's step from state `(y, u)` to target `y_d`: the new
    /// `(u, y)`, or `None` when `y_d` is not finite or needs an input outside
    /// `u_range`.
    fn invert(&self, y: f64, u: f64, target: f64) -> Option<(f64, f64)> {
        let (smin, smax) = self.slopes.ok()?;
        let dy = target - y;
        if !dy.is_finite() {
            return None;
        }
        if dy == 0.0 {
            return Some((u, y));
        }
        let sign = if dy > 0.0 { 1.0 } else { -1.0 };
        // |du| lies in [|dy| / smax, |dy| / smin]; the range may end it sooner.
        let mut lo = abs(dy) / smax;
        let mut hi = abs(dy) / smin;
        let (rlo, rhi) = self.range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let room = if sign > 0.0 { rhi - u } else { u - rlo };
        if room < hi {
            let end = if sign > 0.0 { rhi } else { rlo };
            let y_end = self.y_after(y, u, end);
            let short = sign * (target - y_end);
            if short >= 0.0 {
                // beyond the range, unless only by rounding (the target was
                // made by the model at the end of the range)
                let tol = END_TOLERANCE * (abs(target) + abs(dy));
                return if short <= tol {
                    Some((end, y_end))
                } else {
                    None
                };
            }
            hi = room;
            lo = if lo < hi { lo } else { hi };
        }
        let clamp = |u1: f64| u1.clamp(rlo, rhi);
        if !hi.is_finite() {
            return None;
        }
        let m = increasing_root(
            |m| {
                let u1 = clamp(u + sign * m);
                let y1 = self.y_after(y, u, u1);
                (sign * (y1 - target), self.path_slope(u1, y1, sign))
            },
            lo,
            hi,
        );
        let u1 = clamp(u + sign * m);
        Some((u1, self.y_after(y, u, u1)))
    }
}

impl Duhem {
    /// One sample from the state `(y, u)`: the output, the state advanced (NaN
    /// and the state unchanged for an input outside `u_range`).
    #[inline]
    fn path_step(&self, y: &mut f64, u: &mut f64, x: f64) -> f64 {
        match self.mode {
            Mode::Forward => {
                if !self.admits(x) {
                    return f64::NAN;
                }
                *y = self.y_after(*y, *u, x);
                *u = x;
                *y
            }
            Mode::Inverse => match self.invert(*y, *u, x) {
                Some((un, yn)) => {
                    *y = yn;
                    *u = un;
                    un
                }
                None => f64::NAN,
            },
        }
    }

    fn admits_state(&self, _y: f64, u: f64) -> bool {
        self.admits(u)
    }
}

path_state_operator!(
    Duhem,
    /// Length 2, finite, and `u` inside `u_range` when there is one.
    {
        fn input_range(&self) -> Option<(f64, f64)> {
            match self.mode {
                Mode::Forward => self.range,
                Mode::Inverse => None,
            }
        }
    }
);

#[cfg(feature = "serde")]
pub use self::file::DuhemParams;

#[cfg(feature = "alloc")]
impl crate::OperatorKind for Duhem {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::Duhem(self.inverse()?))
    }
}

/// The Duhem model's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::{Duhem, Mode};
    use crate::model_file::kit::*;

    /// `"Duhem"`: `{"alpha": number, "f", "g": [number], "initial": number = 0,
    /// "u_range": [lo, hi] = none, "mode": "forward" | "inverse" = "forward"}`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DuhemParams {
        /// `alpha > 0` (per input unit).
        pub alpha: f64,
        /// `f`'s coefficients in increasing powers (1 to 6).
        pub f: Vec<f64>,
        /// `g`'s coefficients in increasing powers (1 to 6).
        pub g: Vec<f64>,
        /// `y` before the first sample (the input is 0 there).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub initial: Option<f64>,
        /// The inputs the model takes, `[lo, hi]` with `lo <= 0 <= hi`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub u_range: Option<[f64; 2]>,
        /// What the operator computes (default `"forward"`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub mode: Option<String>,
    }

    impl KindParams for DuhemParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            typed(kind, raw)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("alpha", Field::Number(self.alpha));
            f("f", Field::Array(&self.f));
            f("g", Field::Array(&self.g));
            opt(f, "initial", self.initial);
            if let Some(r) = self.u_range {
                f("u_range", Field::Pair(r));
            }
            if let Some(m) = &self.mode {
                f("mode", Field::Str(m));
            }
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let mode = Mode::from_name(self.mode.as_deref().unwrap_or("forward"));
            let range = self.u_range.map(|[lo, hi]| (lo, hi));
            let m = Duhem::new(
                self.alpha,
                &self.f,
                &self.g,
                self.initial.unwrap_or(0.0),
                range,
            )
            .and_then(|m| m.with_mode(mode?));
            Ok(Model::Duhem(m.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    use crate::operator::{run_block as run, Operator};

    /// The path equation integrated by classical RK4 in many small steps.
    fn rk4(p: &Duhem, y0: f64, u0: f64, u1: f64) -> f64 {
        let sigma = (u1 - u0).signum();
        let rhs = |u: f64, y: f64| p.path_slope(u, y, sigma);
        let n = 20000;
        let h = (u1 - u0) / n as f64;
        let (mut u, mut y) = (u0, y0);
        for _ in 0..n {
            let k1 = rhs(u, y);
            let k2 = rhs(u + 0.5 * h, y + 0.5 * h * k1);
            let k3 = rhs(u + 0.5 * h, y + 0.5 * h * k2);
            let k4 = rhs(u + h, y + h * k3);
            y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            u += h;
        }
        y
    }

    #[test]
    fn hand_worked_values() {
        // f = a u, g = b rising from (0, 0): y = a u + (b - a)(1 - e^{-alpha u}) / alpha.
        let (alpha, a, b) = (2.0, 1.0, 0.7);
        let p = Duhem::new(alpha, &[0.0, a], &[b], 0.0, None).unwrap();
        for u in [0.01, 0.3, 1.0, 4.0] {
            let want = a * u + (b - a) * (1.0 - (-alpha * u).exp()) / alpha;
            assert!((p.y_after(0.0, 0.0, u) - want).abs() < 1e-15, "{u}");
        }
        // the phi functions on both sides of the switch to the recurrence
        for x in [1e-9, 0.5, 2.5, 2.5000001, 7.0, 40.0] {
            let p = phis(x);
            let e = (-x).exp();
            assert_eq!(p[0], e);
            assert!((p[1] + (-x).exp_m1() / x).abs() < 1e-15);
            if x >= 0.5 {
                assert!((p[2] - ((-x).exp_m1() + x) / (x * x)).abs() < 1e-14);
            }
        }
        assert_eq!(taylor(&[1.0, 2.0, 3.0], 2.0)[..3], [17.0, 14.0, 3.0]);
    }

    #[test]
    fn rejects_bad_parameters() {
        let ok = [0.0, 1.0];
        assert_eq!(
            Duhem::new(0.0, &ok, &[1.0], 0.0, None),
            Err(Error::NotPositive("alpha"))
        );
        assert_eq!(
            Duhem::new(1.0, &[], &[1.0], 0.0, None),
            Err(Error::Empty("f"))
        );
        assert_eq!(
            Duhem::new(1.0, &ok, &[1.0; 7], 0.0, None)
                .unwrap_err()
                .parameter(),
            "g"
        );
        assert_eq!(
            Duhem::new(1.0, &ok, &[1.0], f64::NAN, None),
            Err(Error::NonFinite("initial"))
        );
        assert_eq!(
            Duhem::new(1.0, &ok, &[1.0], 0.0, Some((1.0, 2.0)))
                .unwrap_err()
                .parameter(),
            "u_range"
        );
        // classical conditions: a > 0, b > a / 2, alpha |initial| < b
        let inv = |f: &[f64], g: &[f64], initial: f64, r: Option<(f64, f64)>| {
            Duhem::new(1.0, f, g, initial, r)
                .unwrap()
                .inverse()
                .map(|_| ())
        };
        assert_eq!(
            inv(&[0.0, 1.0], &[0.5], 0.0, None),
            Err(Error::NoInverse(SLOPES))
        );
        assert_eq!(
            inv(&[0.0, -1.0], &[1.0], 0.0, None),
            Err(Error::NoInverse(SLOPES))
        );
        assert!(inv(&[0.0, 1.0], &[0.51], 0.0, None).is_ok());
        // the margin: slopes 1e-10 and 1 apart refused, 2e-9 taken
        assert_eq!(
            inv(&[0.0, 1.0], &[0.5 * (1.0 + 1e-10)], 0.0, None),
            Err(Error::NoInverse(SLOPES))
        );
        assert!(inv(&[0.0, 1.0], &[0.5 * (1.0 + 2e-9)], 0.0, None).is_ok());
        assert_eq!(
            inv(&[0.0, 1.0], &[0.8], 0.9, None),
            Err(Error::NoInverse(INITIAL))
        );
        assert_eq!(
            inv(&[0.0, 1.0, 0.1], &[0.8], 0.0, None),
            Err(Error::NoInverse(NEEDS_RANGE))
        );
        assert!(inv(&[0.0, 1.0, 0.1], &[0.8], 0.0, Some((-1.0, 1.0))).is_ok());
    }

    #[test]
    fn extremes_of_a_quartic() {
        // (u^2 - 1)^2 on [-2, 1.5]: minima 0 at -1 and 1, maximum 9 at -2.
        let c = [1.0, 0.0, -2.0, 0.0, 1.0];
        let (mn, mx) = extremes(&c, -2.0, 1.5);
        assert!(mn.abs() < 1e-15 && (mx - 9.0).abs() < 1e-12);
        // an interior maximum between scan points: -(u - 0.3)^2 on [-1, 1]
        let (_, mx) = extremes(&[-0.09, 0.6, -1.0], -1.0, 1.0);
        assert!(mx.abs() < 1e-15);
    }

    fn general() -> Duhem {
        Duhem::new(
            1.5,
            &[0.1, 1.0, 0.02, -0.005],
            &[0.9, 0.0, 0.02],
            0.2,
            Some((-3.0, 3.0)),
        )
        .unwrap()
    }

    proptest! {
        #[test]
        fn matches_rk4(y0 in -2.0f64..2.0, u0 in -3.0f64..3.0, u1 in -3.0f64..3.0) {
            let p = general();
            let want = rk4(&p, y0, u0, u1);
            prop_assert!((p.y_after(y0, u0, u1) - want).abs() < 1e-10);
        }

        #[test]
        fn block_equals_steps(u in prop::collection::vec(-3.0f64..3.0, 1..50)) {
            for mode in [Mode::Forward, Mode::Inverse] {
                let p = general().with_mode(mode).unwrap();
                prop_assert!(crate::operator::block_equals_steps(&p, &u));
            }
        }

        #[test]
        fn inverse_round_trip(u in prop::collection::vec(-3.0f64..3.0, 1..50)) {
            let p = general();
            let y = run(&p, &u);
            let back = run(&p.inverse().unwrap(), &y);
            for (a, b) in u.iter().zip(&back) {
                prop_assert!((a - b).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn out_of_range_is_refused_and_the_state_kept() {
        let p = general();
        let mut s = [0.0; 2];
        p.init_state(&mut s);
        p.step(&mut s, 1.0);
        let before = s;
        assert!(p.step(&mut s, 3.5).is_nan());
        assert!(p.step(&mut s, f64::NAN).is_nan());
        assert_eq!(s, before);
        assert_eq!(p.input_range(), Some((-3.0, 3.0)));
        // the inverse refuses a target beyond y(4) from here
        let inv = p.inverse().unwrap();
        let mut s = [0.0; 2];
        inv.init_state(&mut s);
        assert!(inv.step(&mut s, 100.0).is_nan());
        assert_eq!(s, [0.2, 0.0]);
        assert!(inv.check_state(&[0.0, 3.5]).is_err());
    }
}
