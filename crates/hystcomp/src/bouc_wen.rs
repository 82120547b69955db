//! The Bouc-Wen model in its piezo form (n = 1): `y = d u - h` with
//! `dh = A du - beta |du| h - gamma du |h|`, evaluated exactly along the
//! monotone path between two samples (docs/models.md, "Bouc-Wen").
//!
//! Along a step from `u0` to `u1` take the path variable `s = |u - u0|` and the
//! direction `sigma = sign(u1 - u0)`: `dh/ds = sigma A - beta h - gamma sigma |h|`.
//! In each sign region of `h` this is `dh/ds = c - lam h` with `c = sigma A` and
//! `lam = beta + gamma sigma sign(h)`, solved in closed form; a zero crossing of
//! `h` inside the step is found in closed form too. Heap-free.
//!
//! The state is `[h, u]`: the hysteretic variable and the last input (the
//! input starts at 0, `h` at `initial`). The same parameters run in three
//! modes ([`Mode`]): the model, its exact inverse (a safeguarded Newton root
//! on each step) and the approximate inverse `u_k = (y_k + h_{k-1}) / d`.
use crate::error::{check_finite1, Error, Result};
use crate::math::abs;
use crate::monotone_root::{increasing_root, SLOPE_RATIO};
use crate::operator::path_state_operator;

/// What the operator computes from the model's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The model: input `u`, output `y = d u - h`.
    Forward,
    /// The exact inverse: input `y`, output the `u` with `d u - h(u) = y`.
    Inverse,
    /// The approximate inverse `u_k = (y_k + h_{k-1}) / d` (then `h` follows `u`).
    ApproximateInverse,
}

impl Mode {
    /// The mode's name in model files.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Forward => "forward",
            Mode::Inverse => "inverse",
            Mode::ApproximateInverse => "approximate_inverse",
        }
    }

    /// The mode named `name`.
    pub fn from_name(name: &str) -> Result<Mode> {
        match name {
            "forward" => Ok(Mode::Forward),
            "inverse" => Ok(Mode::Inverse),
            "approximate_inverse" => Ok(Mode::ApproximateInverse),
            _ => Err(Error::NotOneOf(
                "mode",
                "\"forward\", \"inverse\" or \"approximate_inverse\"",
            )),
        }
    }
}

/// The condition for an exact inverse (the name [`Error::NoInverse`] carries):
/// the smallest slope of `y` along a path, `d - A max(1, 2 beta / (beta +
/// gamma))`, above [`crate::SLOPE_RATIO`] of the largest, `d`.
pub const SLOPES: &str = "slopes (d - A max(1, 2 beta / (beta + gamma)) > 1e-9 d)";

/// The piezo Bouc-Wen model, validated; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoucWen {
    d: f64,
    a: f64,
    beta: f64,
    gamma: f64,
    initial: f64,
    mode: Mode,
}

/// `(1 - exp(-lam s)) / lam`, and `s` for `lam = 0`.
#[inline]
fn phi(lam: f64, s: f64) -> f64 {
    if lam == 0.0 {
        s
    } else {
        -libm::expm1(-lam * s) / lam
    }
}

impl BoucWen {
    /// Build the model. Every value finite, `A > 0`, `beta >= 0`,
    /// `beta + gamma > 0` and `|initial| <= A / (beta + gamma)`.
    pub fn new(d: f64, a: f64, beta: f64, gamma: f64, initial: f64) -> Result<Self> {
        check_finite1("d", d)?;
        check_finite1("A", a)?;
        check_finite1("beta", beta)?;
        check_finite1("gamma", gamma)?;
        check_finite1("initial", initial)?;
        if a <= 0.0 {
            return Err(Error::NotPositive("A"));
        }
        if beta < 0.0 {
            return Err(Error::Negative("beta"));
        }
        if beta + gamma <= 0.0 {
            return Err(Error::Expected("gamma", "beta + gamma > 0"));
        }
        if abs(initial) > a / (beta + gamma) {
            return Err(Error::Expected(
                "initial",
                "|initial| <= A / (beta + gamma) (the bound of h)",
            ));
        }
        Ok(BoucWen {
            d,
            a,
            beta,
            gamma,
            initial,
            mode: Mode::Forward,
        })
    }

    /// The same parameters in another mode. [`Mode::Inverse`] needs `y`
    /// strictly increasing along every path, with a margin: `d - A max(1, 2
    /// beta / (beta + gamma)) > 1e-9 d` ([`crate::SLOPE_RATIO`];
    /// [`Error::NoInverse`] naming [`SLOPES`] otherwise);
    /// [`Mode::ApproximateInverse`] needs `d > 0`.
    pub fn with_mode(self, mode: Mode) -> Result<Self> {
        match mode {
            Mode::Inverse if !self.invertible() => return Err(Error::NoInverse(SLOPES)),
            Mode::ApproximateInverse if self.d <= 0.0 => return Err(Error::NoInverse("d")),
            _ => {}
        }
        Ok(BoucWen { mode, ..self })
    }

    /// The inverse operator: the exact inverse of the model, the model of
    /// either inverse. [`Error::NoInverse`] as for [`BoucWen::with_mode`].
    pub fn inverse(&self) -> Result<Self> {
        match self.mode {
            Mode::Forward => self.with_mode(Mode::Inverse),
            _ => self.with_mode(Mode::Forward),
        }
    }

    /// Whether `y = d u - h` is strictly increasing along every path, with its
    /// smallest slope above [`crate::SLOPE_RATIO`] of its largest:
    /// `d - A max(1, 2 beta / (beta + gamma)) > 1e-9 d`.
    pub fn invertible(&self) -> bool {
        self.d - self.max_slope() > SLOPE_RATIO * self.d
    }

    /// The largest `dh/du` along any path from an admissible state,
    /// `A max(1, 2 beta / (beta + gamma))` (the smallest is 0).
    pub fn max_slope(&self) -> f64 {
        let r = 2.0 * self.beta / (self.beta + self.gamma);
        self.a * if r > 1.0 { r } else { 1.0 }
    }

    /// The bound of `|h|`, `A / (beta + gamma)`.
    pub fn bound(&self) -> f64 {
        self.a / (self.beta + self.gamma)
    }

    /// `(d, A, beta, gamma, initial)`.
    pub fn parameters(&self) -> (f64, f64, f64, f64, f64) {
        (self.d, self.a, self.beta, self.gamma, self.initial)
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// `h` after the input moves by `du` from a state with `h = h0`: the exact
    /// solution of the path ODE, across a zero of `h` when there is one.
    pub fn h_after(&self, h0: f64, du: f64) -> f64 {
        let len = abs(du);
        if len == 0.0 || len.is_nan() {
            return if len == 0.0 { h0 } else { f64::NAN };
        }
        let sigma = if du > 0.0 { 1.0 } else { -1.0 };
        let c = sigma * self.a;
        // The region h enters: its sign, or sigma at h = 0 (dh/ds = c there).
        let sh = if h0 > 0.0 {
            1.0
        } else if h0 < 0.0 {
            -1.0
        } else {
            sigma
        };
        let lam = self.beta + self.gamma * sigma * sh;
        if sh != sigma {
            // h moves towards zero: it reaches it at s* = log(1 - lam h0 / c) / lam.
            let q = -lam * h0 / c;
            let s_star = if lam == 0.0 {
                -h0 / c
            } else if q > -1.0 {
                libm::log1p(q) / lam
            } else {
                f64::INFINITY
            };
            if s_star < len {
                let lam2 = self.beta + self.gamma;
                return c * phi(lam2, len - s_star);
            }
        }
        let drive = c - lam * h0;
        if drive == 0.0 {
            return h0;
        }
        h0 + drive * phi(lam, len)
    }

    /// The output `u` of the exact inverse for target `y` from state `(h, u0)`,
    /// and `h` there: a safeguarded Newton root on the bracket the slopes give
    /// (the derivative of the closed-form path solution is exact).
    fn invert(&self, h: f64, u0: f64, y: f64) -> (f64, f64) {
        let dy = y - (self.d * u0 - h);
        if dy == 0.0 || dy.is_nan() {
            return if dy == 0.0 { (u0, h) } else { (f64::NAN, h) };
        }
        // |du| lies in [|dy| / d, |dy| / (d - max_slope)] (slopes in [d - max_slope, d]).
        let sign = if dy > 0.0 { 1.0 } else { -1.0 };
        let lo = abs(dy) / self.d;
        let mut hi = abs(dy) / (self.d - self.max_slope());
        if !hi.is_finite() {
            hi = f64::MAX;
        }
        let m = increasing_root(
            |m| {
                let h1 = self.h_after(h, sign * m);
                // dy/du along the path: d - (A - beta sigma h - gamma |h|)
                let slope = self.d - self.a + self.beta * sign * h1 + self.gamma * abs(h1);
                (sign * (self.d * sign * m - h1 + h) - abs(dy), slope)
            },
            lo,
            hi,
        );
        (u0 + sign * m, self.h_after(h, sign * m))
    }
}

impl BoucWen {
    /// One sample from the state `(h, u)`: the output, the state advanced.
    #[inline]
    fn path_step(&self, h: &mut f64, u: &mut f64, x: f64) -> f64 {
        match self.mode {
            Mode::Forward => {
                *h = self.h_after(*h, x - *u);
                *u = x;
                self.d * x - *h
            }
            Mode::Inverse => {
                let (un, hn) = self.invert(*h, *u, x);
                *h = hn;
                *u = un;
                un
            }
            Mode::ApproximateInverse => {
                let un = (x + *h) / self.d;
                *h = self.h_after(*h, un - *u);
                *u = un;
                un
            }
        }
    }

    fn admits_state(&self, h: f64, _u: f64) -> bool {
        abs(h) <= self.bound() * (1.0 + 1e-12)
    }
}

path_state_operator!(
    BoucWen,
    /// Length 2, finite, and `|h| <= A / (beta + gamma)` (within rounding).
    {}
);

#[cfg(feature = "serde")]
pub use self::file::BoucWenParams;

#[cfg(feature = "alloc")]
impl crate::OperatorKind for BoucWen {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::BoucWen(self.inverse()?))
    }
}

/// The Bouc-Wen model's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::{BoucWen, Mode};
    use crate::model_file::kit::*;

    /// `"BoucWen"`: `{"d", "A", "beta", "gamma": number, "initial": number = 0,
    /// "mode": "forward" | "inverse" | "approximate_inverse" = "forward"}`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct BoucWenParams {
        /// Piezo gain `d` (output units per input unit).
        pub d: f64,
        /// `A > 0`, the slope of `h` from `h = 0`.
        #[serde(rename = "A")]
        pub a: f64,
        /// `beta >= 0` (per input unit).
        pub beta: f64,
        /// `gamma`, with `beta + gamma > 0` (per input unit).
        pub gamma: f64,
        /// `h` before the first sample.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub initial: Option<f64>,
        /// What the operator computes (default `"forward"`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub mode: Option<String>,
    }

    impl KindParams for BoucWenParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            typed(kind, raw)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("d", Field::Number(self.d));
            f("A", Field::Number(self.a));
            f("beta", Field::Number(self.beta));
            f("gamma", Field::Number(self.gamma));
            opt(f, "initial", self.initial);
            if let Some(m) = &self.mode {
                f("mode", Field::Str(m));
            }
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let mode = Mode::from_name(self.mode.as_deref().unwrap_or("forward"));
            let bw = BoucWen::new(
                self.d,
                self.a,
                self.beta,
                self.gamma,
                self.initial.unwrap_or(0.0),
            )
            .and_then(|m| m.with_mode(mode?));
            Ok(Model::BoucWen(bw.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    use crate::operator::{run_block as run, Operator};

    /// The path ODE integrated by classical RK4 in many small steps.
    fn rk4(p: &BoucWen, h0: f64, du: f64) -> f64 {
        let (_, a, beta, gamma, _) = p.parameters();
        let sigma = du.signum();
        let f = |h: f64| sigma * a - beta * h - gamma * sigma * h.abs();
        let rk4_step = |h: f64, ds: f64| {
            let k1 = f(h);
            let k2 = f(h + 0.5 * ds * k1);
            let k3 = f(h + 0.5 * ds * k2);
            let k4 = f(h + ds * k3);
            h + ds / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        };
        // RK4 is only second-order accurate across the kink of f at h = 0, so a
        // step that changes the sign of h is redone in 1000 sub-steps.
        let n = 20000;
        let ds = du.abs() / n as f64;
        let mut h = h0;
        for _ in 0..n {
            let next = rk4_step(h, ds);
            h = if (next > 0.0) != (h > 0.0) {
                (0..1000).fold(h, |x, _| rk4_step(x, ds / 1000.0))
            } else {
                next
            };
        }
        h
    }

    #[test]
    fn hand_worked_values() {
        // beta = 1, gamma = 0: dh/ds = sigma A - h, so from 0 up by 1: A (1 - e^-1).
        let p = BoucWen::new(2.0, 1.0, 1.0, 0.0, 0.0).unwrap();
        let h = p.h_after(0.0, 1.0);
        assert!((h - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        // beta = 0, gamma = 1 from h = -0.5 up: lam = -1 until h = 0 at
        // s* = ln(1 - 0.5) / -1 = ln 2, then h = 1 - e^{-(s - ln 2)}.
        let p = BoucWen::new(2.0, 1.0, 0.0, 1.0, -0.5).unwrap();
        let s = 1.0;
        let want = 1.0 - (-(s - 2.0f64.ln())).exp();
        assert!((p.h_after(-0.5, s) - want).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(
            BoucWen::new(f64::NAN, 1.0, 1.0, 0.0, 0.0),
            Err(Error::NonFinite("d"))
        );
        assert_eq!(
            BoucWen::new(1.0, 0.0, 1.0, 0.0, 0.0),
            Err(Error::NotPositive("A"))
        );
        assert_eq!(
            BoucWen::new(1.0, 1.0, -0.1, 1.0, 0.0),
            Err(Error::Negative("beta"))
        );
        assert_eq!(
            BoucWen::new(1.0, 1.0, 0.5, -0.5, 0.0)
                .unwrap_err()
                .parameter(),
            "gamma"
        );
        assert_eq!(
            BoucWen::new(1.0, 1.0, 0.5, 0.5, 1.5)
                .unwrap_err()
                .parameter(),
            "initial"
        );
        let p = BoucWen::new(1.0, 1.0, 0.5, 0.5, 0.0).unwrap();
        assert_eq!(p.with_mode(Mode::Inverse), Err(Error::NoInverse(SLOPES)));
    }

    proptest! {
        #[test]
        fn matches_rk4(beta in 0.0f64..2.0, gamma in -0.9f64..2.0, h0 in -1.0f64..1.0,
                       du in -3.0f64..3.0) {
            let gamma = if beta + gamma <= 0.05 { 0.05 - beta + gamma.abs() } else { gamma };
            let p = BoucWen::new(3.0, 1.0, beta, gamma, 0.0).unwrap();
            let h0 = h0 * p.bound();
            prop_assert!((p.h_after(h0, du) - rk4(&p, h0, du)).abs() < 1e-9);
        }

        #[test]
        fn block_equals_steps(u in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            for mode in [Mode::Forward, Mode::Inverse, Mode::ApproximateInverse] {
                let p = BoucWen::new(3.0, 1.0, 0.4, 0.6, 0.2).unwrap().with_mode(mode).unwrap();
                prop_assert!(crate::operator::block_equals_steps(&p, &u));
            }
        }

        #[test]
        fn inverse_round_trip(y in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            let p = BoucWen::new(2.5, 1.0, 0.8, 0.2, 0.0).unwrap();
            let u = run(&p.with_mode(Mode::Inverse).unwrap(), &y);
            let back = run(&p, &u);
            for (a, b) in y.iter().zip(&back) {
                prop_assert!((a - b).abs() < 1e-10);
            }
        }

        #[test]
        fn h_stays_bounded(beta in 0.0f64..2.0, gamma in -0.9f64..2.0,
                           u in prop::collection::vec(-10.0f64..10.0, 1..50)) {
            let gamma = if beta + gamma <= 0.05 { 0.05 - beta + gamma.abs() } else { gamma };
            let p = BoucWen::new(3.0, 1.0, beta, gamma, -1.0 / (beta + gamma)).unwrap();
            let mut s = [0.0; 2];
            p.init_state(&mut s);
            for &x in &u {
                p.step(&mut s, x);
                prop_assert!(p.check_state(&s).is_ok());
            }
        }
    }
}
