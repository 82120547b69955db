//! A second-order section (biquad) at sample time `dt` (docs/models.md,
//! "Biquad"):
//! `H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)`,
//! run in transposed direct form II,
//! `y = b0 x + s1`, `s1 <- b1 x - a1 y + s2`, `s2 <- b2 x - a2 y`,
//! with state `[s1, s2]` (zero at rest). Linear, heap-free and stepped like an
//! operator, so that it sits in a series or on a controller's feedback path.
//!
//! Its poles are stable iff `|a2| < 1` and `|a1| < 1 + a2` (the Jury
//! conditions of a second-order polynomial). The inverse
//! `(1 + a1 z^-1 + a2 z^-2) / (b0 + b1 z^-1 + b2 z^-2)` is causal iff
//! `b0 != 0` and stable iff the zeros meet the same conditions, `|b2 / b0| < 1`
//! and `|b1 / b0| < 1 + b2 / b0` (the section is minimum phase); the inverse
//! block keeps the section's coefficients and runs those of the inverse, so
//! that inverting it again gives the section exactly.
//!
//! [`Biquad::notch`] designs a notch at `f0` Hz by the bilinear transform with
//! prewarping, from the analog prototype
//! `(s^2 + 2 depth zeta w0 s + w0^2) / (s^2 + 2 zeta w0 s + w0^2)`, `zeta =
//! width / (2 f0)`: its gain is `depth` at `f0` exactly, 1 at DC and at
//! Nyquist. [`Biquad::low_pass`] designs the second-order low pass
//! `gain w0^2 / (s^2 + 2 zeta w0 s + w0^2)` the same way (gain `gain` at DC,
//! `gain / (2 zeta)` at `f0`, 0 at Nyquist): with a negative gain, the
//! positive-position-feedback filter of a damping loop.
use crate::error::{check_finite1, Error, Result, SampleTime};
use crate::operator::Operator;

/// The condition for stable poles (the name [`Error::Expected`] carries).
pub const STABLE_POLES: &str =
    "stable poles: |a2| < 1 and |a1| < 1 + a2 (the roots of 1 + a1 z^-1 + a2 z^-2 inside the unit circle)";

/// The condition for a stable causal inverse (the name [`Error::NoInverse`]
/// carries).
pub const MINIMUM_PHASE: &str = "b0 (b0 != 0, |b2 / b0| < 1 and |b1 / b0| < 1 + b2 / b0: \
     otherwise the section's zeros are not inside the unit circle and its inverse is \
     not causal or not stable)";

/// A second-order section, validated; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    dt: f64,
    inverse: bool,
    /// What [`Operator::step`] runs: `b` and `a`, or those of the inverse.
    run: ([f64; 3], [f64; 2]),
}

/// A design's arguments checked: `f0` and the two values that shape it
/// (`shape`, each named) finite, the sample time, and `f0` inside `(0, 1 / (2
/// dt))`; returns the sample time.
fn design_frequency(f0: f64, shape: [(&'static str, f64); 2], dt: f64) -> Result<f64> {
    check_finite1("f0", f0)?;
    for (name, x) in shape {
        check_finite1(name, x)?;
    }
    let dt = SampleTime::check("dt", dt)?;
    if f0 <= 0.0 {
        return Err(Error::NotPositive("f0"));
    }
    if f0 * dt >= 0.5 {
        return Err(Error::Expected(
            "f0",
            "a frequency below the Nyquist frequency 1 / (2 dt)",
        ));
    }
    Ok(dt)
}

/// The bilinear transform prewarped at `f0` of the poles of damping ratio
/// `zeta`: with `K = tan(pi f0 dt)`, `(K, K^2, d0, a)`, `d0 = 1 + 2 zeta K +
/// K^2` and `a = [2 (K^2 - 1), 1 - 2 zeta K + K^2] / d0`.
fn prewarped_poles(f0: f64, zeta: f64, dt: f64) -> (f64, f64, f64, [f64; 2]) {
    let k = libm::tan(core::f64::consts::PI * f0 * dt);
    let k2 = k * k;
    let d0 = 1.0 + 2.0 * zeta * k + k2;
    (
        k,
        k2,
        d0,
        [2.0 * (k2 - 1.0) / d0, (1.0 - 2.0 * zeta * k + k2) / d0],
    )
}

/// Whether `1 + c1 z^-1 + c2 z^-2` has both roots inside the unit circle.
fn schur_stable(c1: f64, c2: f64) -> bool {
    c2.abs() < 1.0 && c1.abs() < 1.0 + c2
}

impl Biquad {
    /// Build the section `(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2
    /// z^-2)` at sample time `dt`: every coefficient finite, the poles stable
    /// ([`STABLE_POLES`], named `"a2"` or `"a1"`), `dt` a sample time
    /// ([`SampleTime::check`]).
    pub fn new(b: [f64; 3], a: [f64; 2], dt: f64) -> Result<Self> {
        for (name, v) in ["b0", "b1", "b2"].into_iter().zip(b) {
            check_finite1(name, v)?;
        }
        check_finite1("a1", a[0])?;
        check_finite1("a2", a[1])?;
        let dt = SampleTime::check("dt", dt)?;
        if a[1].abs() >= 1.0 {
            return Err(Error::Expected("a2", STABLE_POLES));
        }
        if !schur_stable(a[0], a[1]) {
            return Err(Error::Expected("a1", STABLE_POLES));
        }
        Ok(Biquad {
            b,
            a,
            dt,
            inverse: false,
            run: (b, a),
        })
    }

    /// A notch at `f0` Hz (`0 < f0 < 1 / (2 dt)`) of bandwidth `width` Hz
    /// (`> 0`; the quality factor is `f0 / width`) and gain `depth` (`>= 0`)
    /// at `f0`, designed by the bilinear transform prewarped at `f0`. With `K
    /// = tan(pi f0 dt)`, `zeta = width / (2 f0)` and `d0 = 1 + 2 zeta K + K^2`:
    /// `b = [1 + 2 depth zeta K + K^2, 2 (K^2 - 1), 1 - 2 depth zeta K + K^2]
    /// / d0`, `a = [2 (K^2 - 1), 1 - 2 zeta K + K^2] / d0`. `depth > 1` gives
    /// a peak instead of a notch.
    pub fn notch(f0: f64, width: f64, depth: f64, dt: f64) -> Result<Self> {
        let dt = design_frequency(f0, [("width", width), ("depth", depth)], dt)?;
        if width <= 0.0 {
            return Err(Error::NotPositive("width"));
        }
        if depth < 0.0 {
            return Err(Error::Negative("depth"));
        }
        let zeta = width / (2.0 * f0);
        let (k, k2, d0, a) = prewarped_poles(f0, zeta, dt);
        let b = [
            (1.0 + 2.0 * depth * zeta * k + k2) / d0,
            a[0],
            (1.0 - 2.0 * depth * zeta * k + k2) / d0,
        ];
        Biquad::new(b, a, dt)
    }

    /// The second-order low pass `gain w0^2 / (s^2 + 2 zeta w0 s + w0^2)`
    /// (`w0 = 2 pi f0`, `0 < f0 < 1 / (2 dt)`, `zeta > 0`, `gain` finite) by
    /// the bilinear transform prewarped at `f0`. With `K = tan(pi f0 dt)` and
    /// `d0 = 1 + 2 zeta K + K^2`: `b = gain K^2 [1, 2, 1] / d0`, `a = [2 (K^2 -
    /// 1), 1 - 2 zeta K + K^2] / d0`: gain `gain` at DC, `gain / (2 zeta)` at
    /// `f0` exactly.
    pub fn low_pass(f0: f64, zeta: f64, gain: f64, dt: f64) -> Result<Self> {
        let dt = design_frequency(f0, [("zeta", zeta), ("gain", gain)], dt)?;
        if zeta <= 0.0 {
            return Err(Error::NotPositive("zeta"));
        }
        let (_, k2, d0, a) = prewarped_poles(f0, zeta, dt);
        let g = gain * k2 / d0;
        Biquad::new([g, 2.0 * g, g], a, dt)
    }

    /// The section's numerator `[b0, b1, b2]` (also of its inverse block).
    pub fn b(&self) -> [f64; 3] {
        self.b
    }

    /// The section's denominator `[a1, a2]` (`a0 = 1`; also of its inverse block).
    pub fn a(&self) -> [f64; 2] {
        self.a
    }

    /// The sample time (seconds).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Whether the section has a stable causal inverse ([`MINIMUM_PHASE`]).
    pub fn minimum_phase(&self) -> bool {
        let [b0, b1, b2] = self.b;
        b0 != 0.0 && schur_stable(b1 / b0, b2 / b0)
    }

    /// Whether this is the inverse block.
    pub fn is_inverse(&self) -> bool {
        self.inverse
    }

    /// The same section as its inverse (`true`) or as the section (`false`):
    /// the inverse runs `(1 + a1 z^-1 + a2 z^-2) / (b0 + b1 z^-1 + b2 z^-2)`,
    /// normalised by `b0`, and needs [`Biquad::minimum_phase`]
    /// ([`Error::NoInverse`] naming [`MINIMUM_PHASE`] otherwise).
    pub fn with_inverse(self, inverse: bool) -> Result<Self> {
        if !inverse {
            return Ok(Biquad {
                inverse,
                run: (self.b, self.a),
                ..self
            });
        }
        if !self.minimum_phase() {
            return Err(Error::NoInverse(MINIMUM_PHASE));
        }
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let run = ([1.0 / b0, a1 / b0, a2 / b0], [b1 / b0, b2 / b0]);
        Ok(Biquad {
            inverse,
            run,
            ..self
        })
    }

    /// The inverse block: the inverse of the section, the section of an
    /// inverse (the coefficients stay those of the section).
    pub fn inverse(&self) -> Result<Self> {
        self.with_inverse(!self.inverse)
    }

    /// One sample in transposed direct form II on the state `[s1, s2]`.
    #[inline(always)]
    fn tick(&self, s: &mut [f64; 2], x: f64) -> f64 {
        let ([b0, b1, b2], [a1, a2]) = self.run;
        let y = b0 * x + s[0];
        s[0] = b1 * x - a1 * y + s[1];
        s[1] = b2 * x - a2 * y;
        y
    }
}

impl Operator for Biquad {
    fn state_len(&self) -> usize {
        2
    }

    fn init_state(&self, state: &mut [f64]) {
        state.iter_mut().take(2).for_each(|s| *s = 0.0);
    }

    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        let Some(s) = state.first_chunk_mut::<2>() else {
            return f64::NAN;
        };
        self.tick(s, x)
    }

    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        let Some(s) = state.first_chunk_mut::<2>() else {
            output.iter_mut().for_each(|y| *y = f64::NAN);
            return;
        };
        let mut local = *s;
        for (y, &x) in output.iter_mut().zip(input) {
            *y = self.tick(&mut local, x);
        }
        *s = local;
    }
}

operator_kind!(Biquad => Biquad, dt);

// The biquad's model-file params.
model_file_params! {
    use super::Biquad;

    /// `"Biquad"`: `{"b0", "b1", "b2", "a1", "a2", "dt": number, "mode":
    /// "forward" | "inverse" = "forward"}`, the section `(b0 + b1 z^-1 + b2
    /// z^-2) / (1 + a1 z^-1 + a2 z^-2)` or its inverse.
    pub struct BiquadParams {
        /// Numerator coefficient of `z^0`.
        pub b0: f64,
        /// Numerator coefficient of `z^-1`.
        pub b1: f64,
        /// Numerator coefficient of `z^-2`.
        pub b2: f64,
        /// Denominator coefficient of `z^-1` (that of `z^0` is 1).
        pub a1: f64,
        /// Denominator coefficient of `z^-2`.
        pub a2: f64,
        /// Sample time in seconds.
        pub dt: f64,
        /// What the block computes (default `"forward"`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub mode: Option<String>,
    }

    impl PlainParams for BiquadParams {
        /// `"notch"`: [`Biquad::notch`] of `[f0, width, depth, dt]`;
        /// `"low_pass"`: [`Biquad::low_pass`] of `[f0, zeta, gain, dt]`.
        fn design(name: &str, args: &[f64]) -> Option<crate::error::Result<Self>> {
            let made = match (name, args) {
                ("notch", &[f0, width, depth, dt]) => Biquad::notch(f0, width, depth, dt),
                ("low_pass", &[f0, zeta, gain, dt]) => Biquad::low_pass(f0, zeta, gain, dt),
                _ => return None,
            };
            Some(made.map(|q| {
                let ([b0, b1, b2], [a1, a2]) = (q.b(), q.a());
                BiquadParams {
                    b0,
                    b1,
                    b2,
                    a1,
                    a2,
                    dt: q.dt(),
                    mode: None,
                }
            }))
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let p = self;
            let q =
                Biquad::new([p.b0, p.b1, p.b2], [p.a1, p.a2], p.dt).and_then(
                    |q| match inverse_mode(p.mode.as_deref())? {
                        true => q.inverse(),
                        false => Ok(q),
                    },
                );
            Ok(Model::Biquad(q.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::{block_equals_steps, run_steps};
    use std::vec::Vec;

    /// `H(e^{jw})` evaluated directly from the coefficients (complex arithmetic
    /// by hand): the reference for the gains below.
    fn gain(q: &Biquad, f: f64) -> f64 {
        let w = 2.0 * core::f64::consts::PI * f * q.dt();
        let (c1, s1, c2, s2) = (w.cos(), -w.sin(), (2.0 * w).cos(), -(2.0 * w).sin());
        let [b0, b1, b2] = q.b();
        let [a1, a2] = q.a();
        let (nr, ni) = (b0 + b1 * c1 + b2 * c2, b1 * s1 + b2 * s2);
        let (dr, di) = (1.0 + a1 * c1 + a2 * c2, a1 * s1 + a2 * s2);
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }

    #[test]
    fn notch_gain_is_depth_at_f0_and_one_far_away() {
        for (f0, width, depth, dt) in [
            (300.0, 30.0, 0.1, 1e-4),
            (1234.0, 200.0, 0.0, 1e-4),
            (40.0, 5.0, 0.5, 1e-3),
        ] {
            let q = Biquad::notch(f0, width, depth, dt).unwrap();
            assert!(
                (gain(&q, f0) - depth).abs() < 1e-9,
                "{f0}: {}",
                gain(&q, f0)
            );
            assert!((gain(&q, 0.0) - 1.0).abs() < 1e-12);
            assert!((gain(&q, 0.5 / dt) - 1.0).abs() < 1e-9);
            assert!((gain(&q, f0 / 20.0) - 1.0).abs() < 1e-2);
        }
    }

    #[test]
    fn low_pass_gains_at_dc_f0_and_nyquist() {
        for (f0, zeta, g, dt) in [
            (800.0, 0.5, -0.3, 5e-5),
            (120.0, 0.05, 2.0, 1e-3),
            (4000.0, 1.2, 1.0, 1e-4),
        ] {
            let q = Biquad::low_pass(f0, zeta, g, dt).unwrap();
            assert!((gain(&q, 0.0) - g.abs()).abs() < 1e-9 * g.abs());
            let at = gain(&q, f0);
            assert!(
                (at - g.abs() / (2.0 * zeta)).abs() < 1e-9 * at,
                "{f0}: {at}"
            );
            assert!(gain(&q, 0.5 / dt) < 1e-9);
            assert_eq!(q.b()[0].signum(), g.signum());
        }
        let n = |f0, zeta, g, dt| Biquad::low_pass(f0, zeta, g, dt).unwrap_err().parameter();
        assert_eq!(n(0.0, 0.5, 1.0, 1e-3), "f0");
        assert_eq!(n(500.0, 0.5, 1.0, 1e-3), "f0");
        assert_eq!(n(100.0, 0.0, 1.0, 1e-3), "zeta");
        assert_eq!(n(100.0, 0.5, f64::NAN, 1e-3), "gain");
        assert_eq!(n(100.0, 0.5, 1.0, -1.0), "dt");
    }

    #[test]
    fn step_is_the_difference_equation_and_block_equals_steps() {
        let q = Biquad::new([0.5, -0.2, 0.1], [-1.2, 0.5], 1e-3).unwrap();
        let u: Vec<f64> = (0..300)
            .map(|k| ((k * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        // y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2]
        let mut want = std::vec![0.0; u.len()];
        for k in 0..u.len() {
            let at = |v: &[f64], i: usize| if k >= i { v[k - i] } else { 0.0 };
            want[k] = 0.5 * u[k] - 0.2 * at(&u, 1) + 0.1 * at(&u, 2) + 1.2 * at(&want, 1)
                - 0.5 * at(&want, 2);
        }
        let got = run_steps(&q, &u);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12);
        }
        assert!(block_equals_steps(&q, &u));
    }

    #[test]
    fn inverse_undoes_the_section_and_refuses_non_minimum_phase() {
        let q = Biquad::new([1.0, -0.5, 0.2], [-1.2, 0.5], 1e-3).unwrap();
        let u: Vec<f64> = (0..200).map(|k| (k as f64 * 0.1).sin()).collect();
        let y = run_steps(&q, &u);
        let back = run_steps(&q.inverse().unwrap(), &y);
        for (a, b) in back.iter().zip(&u) {
            assert!((a - b).abs() < 1e-9);
        }
        assert_eq!(q.inverse().unwrap().inverse().unwrap(), q);
        let notch = Biquad::notch(100.0, 10.0, 0.0, 1e-3).unwrap();
        assert_eq!(notch.inverse(), Err(Error::NoInverse(MINIMUM_PHASE)));
        let zero_b0 = Biquad::new([0.0, 1.0, 0.0], [0.0, 0.0], 1e-3).unwrap();
        assert!(zero_b0.inverse().is_err());
    }

    #[test]
    fn bad_parameters_are_named() {
        let p = |b, a, dt| Biquad::new(b, a, dt).unwrap_err().parameter();
        assert_eq!(p([f64::NAN, 0.0, 0.0], [0.0, 0.0], 1e-3), "b0");
        assert_eq!(p([1.0, 0.0, f64::INFINITY], [0.0, 0.0], 1e-3), "b2");
        assert_eq!(p([1.0, 0.0, 0.0], [0.0, 1.0], 1e-3), "a2");
        assert_eq!(p([1.0, 0.0, 0.0], [1.6, 0.5], 1e-3), "a1");
        assert_eq!(p([1.0, 0.0, 0.0], [0.0, 0.0], 0.0), "dt");
        let n = |f0, width, depth, dt| Biquad::notch(f0, width, depth, dt).unwrap_err().parameter();
        assert_eq!(n(0.0, 1.0, 0.1, 1e-3), "f0");
        assert_eq!(n(500.0, 1.0, 0.1, 1e-3), "f0");
        assert_eq!(n(100.0, 0.0, 0.1, 1e-3), "width");
        assert_eq!(n(100.0, 1.0, -0.1, 1e-3), "depth");
        assert_eq!(n(100.0, 1.0, 0.1, f64::NAN), "dt");
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn the_registry_marks_it_linear_with_its_sample_time() {
        let q = crate::AnyOperator::Biquad(Biquad::notch(50.0, 5.0, 0.1, 1e-3).unwrap());
        assert!(q.is_linear());
        assert_eq!(q.sample_time(), Some(1e-3));
        assert_eq!(q.kind_name(), "Biquad");
        let creep = crate::Creep::new(std::vec![0.1], std::vec![0.2], 1.0, 1e-3).unwrap();
        assert!(crate::AnyOperator::Creep(creep).is_linear());
        let play = crate::AnyOperator::Play(crate::Play::new(0.1, 0.0).unwrap());
        assert!(!play.is_linear());
    }

    #[cfg(feature = "serde")]
    #[test]
    fn its_file_design_is_the_notch() {
        use crate::model_file::{Model, Params};
        use crate::Kind;
        let args = [120.0, 15.0, 0.05, 1e-4];
        let p = Params::design(Kind::Biquad, "notch", &args)
            .unwrap()
            .unwrap();
        let Ok(Model::Biquad(q)) = p.build() else {
            panic!("not a biquad");
        };
        assert_eq!(q, Biquad::notch(120.0, 15.0, 0.05, 1e-4).unwrap());
        assert!(Params::design(Kind::Biquad, "notch", &args[..3]).is_none());
        assert!(Params::design(Kind::Play, "notch", &args).is_none());
        let bad = Params::design(Kind::Biquad, "notch", &[0.0, 15.0, 0.05, 1e-4]);
        assert_eq!(bad.unwrap().unwrap_err().parameter(), "f0");
    }
}
