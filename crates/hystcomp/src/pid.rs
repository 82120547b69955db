//! The discrete PID of Shan & Leang section IV-D, exactly
//!
//! ```text
//! Gc(z) = Kp + Ki z/(z - 1) + Kd (z - 1)/z
//! ```
//!
//! so the integral includes the current error and the derivative is a plain
//! backward difference:
//!
//! ```text
//! I_k = I_{k-1} + e_k,   D_k = e_k - e_{k-1},   u_k = Kp e_k + Ki I_k + Kd D_k.
//! ```
//!
//! (No `dt` appears: the paper's gains are per sample.)
//!
//! # Output limits and anti-windup
//!
//! With limits `lo < hi` the output is clamped to `[lo, hi]` and the integrator
//! uses *conditional integration* (clamping): at a sample where the unclamped
//! output `Kp e_k + Ki (I_{k-1} + e_k) + Kd D_k` lies above `hi` and
//! `Ki e_k > 0` (or below `lo` and `Ki e_k < 0`), i.e. where integrating would
//! push the output further into saturation, the integrator keeps `I_{k-1}`.
//! Integration that pulls the output back towards the range always happens, so
//! the controller leaves saturation as soon as the error changes sign. Without
//! limits the controller is exactly the linear `Gc(z)` above.
use crate::error::{check_finite1, Error, Result};

/// The state of a [`Pid`]: the integral and the previous error. Starts at zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidState {
    /// `I_{k-1}`, the running sum of the errors.
    pub integral: f64,
    /// `e_{k-1}`, the previous error.
    pub prev_error: f64,
}

/// PID parameters (immutable once built).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    lo: f64,
    hi: f64,
}

impl Pid {
    /// A PID without output limits. Gains must be finite.
    pub fn new(kp: f64, ki: f64, kd: f64) -> Result<Self> {
        check_finite1("kp", kp)?;
        check_finite1("ki", ki)?;
        check_finite1("kd", kd)?;
        Ok(Pid {
            kp,
            ki,
            kd,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        })
    }

    /// The same gains with output limits `lo < hi` (either may be infinite,
    /// neither NaN) and conditional-integration anti-windup.
    pub fn with_limits(self, lo: f64, hi: f64) -> Result<Self> {
        if lo.is_nan() || hi.is_nan() {
            return Err(Error::NonFinite("limits"));
        }
        if lo >= hi {
            return Err(Error::Expected("limits", "(lo, hi) with lo < hi"));
        }
        Ok(Pid { lo, hi, ..self })
    }

    /// Proportional gain.
    pub fn kp(&self) -> f64 {
        self.kp
    }
    /// Integral gain.
    pub fn ki(&self) -> f64 {
        self.ki
    }
    /// Derivative gain.
    pub fn kd(&self) -> f64 {
        self.kd
    }
    /// Output limits `(lo, hi)`; `(-inf, inf)` when unlimited.
    pub fn limits(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }
    /// `true` when at least one limit is finite.
    pub fn is_limited(&self) -> bool {
        self.lo.is_finite() || self.hi.is_finite()
    }

    /// The transfer function `Gc(z)` in powers of `z^-1` (valid without limits):
    /// `num = [Kp + Ki + Kd, -Kp - 2 Kd, Kd]`, `den = [1, -1, 0]`.
    pub fn tf_coefficients(&self) -> ([f64; 3], [f64; 3]) {
        (
            [
                self.kp + self.ki + self.kd,
                -self.kp - 2.0 * self.kd,
                self.kd,
            ],
            [1.0, -1.0, 0.0],
        )
    }

    /// One sample: consume error `e`, return the control output.
    #[inline(always)]
    pub fn step(&self, s: &mut PidState, e: f64) -> f64 {
        self.step_offset(s, e, 0.0, f64::NEG_INFINITY, f64::INFINITY)
            .0
    }

    /// One sample of the PID inside a larger command: its output `v` (clamped
    /// to the PID's own limits) is added to `offset` (a feedforward) and the
    /// sum clamped to `[lo, hi]` (the actuator's range; `lo <= hi`, neither
    /// NaN). Conditional integration holds the integral when either clamp is
    /// active in the direction `Ki e` pushes. Returns the clamped sum and the
    /// side the unclamped command is on: `1` above a limit, `-1` below, `0`
    /// inside. With `offset = 0` and infinite `lo`, `hi` this is
    /// [`Pid::step`].
    #[inline(always)]
    pub fn step_offset(
        &self,
        s: &mut PidState,
        e: f64,
        offset: f64,
        lo: f64,
        hi: f64,
    ) -> (f64, i8) {
        let d = e - s.prev_error;
        let mut integral = s.integral + e;
        let mut v = self.kp * e + self.ki * integral + self.kd * d;
        let high = v > self.hi || offset + v > hi;
        let low = v < self.lo || offset + v < lo;
        let push = self.ki * e;
        if (high && push > 0.0) || (low && push < 0.0) {
            integral = s.integral;
            v = self.kp * e + self.ki * integral + self.kd * d;
        }
        s.integral = integral;
        s.prev_error = e;
        let side = if high {
            1
        } else if low {
            -1
        } else {
            0
        };
        ((offset + v.clamp(self.lo, self.hi)).clamp(lo, hi), side)
    }

    /// [`Pid::step`] with the terms that do not depend on `e` summed first,
    /// `(Kp + Ki + Kd) e + (Ki I - Kd e_prev)`: one multiplication and one
    /// addition after `e` instead of four operations on a closed loop's serial
    /// chain, and no clamp without limits; equal to `step` up to rounding.
    /// `FUSED`: the product with `e` and its sum rounded once
    /// ([`crate::math::mul_add`]).
    #[cfg(feature = "alloc")]
    #[inline(always)]
    pub(crate) fn step_short<const FUSED: bool>(&self, s: &mut PidState, e: f64) -> f64 {
        let gain = self.kp + self.ki + self.kd;
        let known = self.ki * s.integral - self.kd * s.prev_error;
        let mut v = crate::math::mul_add::<FUSED>(gain, e, known);
        let mut integral = s.integral + e;
        let push = self.ki * e;
        if (v > self.hi && push > 0.0) || (v < self.lo && push < 0.0) {
            integral = s.integral;
            v = self.kp * e + self.ki * integral + self.kd * (e - s.prev_error);
        }
        s.integral = integral;
        s.prev_error = e;
        if self.lo == f64::NEG_INFINITY && self.hi == f64::INFINITY {
            v
        } else {
            v.clamp(self.lo, self.hi)
        }
    }

    /// [`Pid::step_block`] for callers that refuse what is not a finite
    /// number: `Ok` when every input, output and integral on the way is
    /// finite; else the state as before the block, the outputs unspecified,
    /// and `NonFinite("e")` for a non-finite input or `Expected("e", ..)` for
    /// errors that overflow the output or the integral.
    pub fn step_block_finite(
        &self,
        s: &mut PidState,
        input: &[f64],
        output: &mut [f64],
    ) -> Result<()> {
        crate::error::check_finite("e", input)?;
        let kept = *s;
        for (u, &e) in output.iter_mut().zip(input) {
            *u = self.step(s, e);
            if !(u.is_finite() & s.integral.is_finite()) {
                *s = kept;
                return Err(Error::Expected(
                    "e",
                    "errors whose PID output and integral stay finite (this sample overflows \
                     them); the state is unchanged",
                ));
            }
        }
        Ok(())
    }

    /// Run over a block; `output` must be as long as `input` (extra elements of
    /// the longer slice are left alone).
    pub fn step_block(&self, s: &mut PidState, input: &[f64], output: &mut [f64]) {
        for (u, &e) in output.iter_mut().zip(input) {
            *u = self.step(s, e);
        }
    }
}

// The PID's model-file params.
model_file_params! {
    use super::Pid;

    /// `"PID"`: gains per sample, sample time and optional output limits.
    pub struct PidParams {
        /// Proportional gain.
        pub kp: f64,
        /// Integral gain (per sample).
        pub ki: f64,
        /// Derivative gain (per sample).
        pub kd: f64,
        /// Sample time in seconds.
        pub dt: f64,
        /// `[lo, hi]`, either `null` for an open side.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub limits: Option<[Option<f64>; 2]>,
    }

    impl PlainParams for PidParams {
        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let dt = SampleTime::check("dt", self.dt).map_err(core(kind))?;
            let [lo, hi] = self.limits.unwrap_or([None, None]);
            let lo = lo.unwrap_or(f64::NEG_INFINITY);
            let hi = hi.unwrap_or(f64::INFINITY);
            let pid = Pid::new(self.kp, self.ki, self.kd)
                .and_then(|c| c.with_limits(lo, hi))
                .map_err(core(kind))?;
            Ok(Model::Pid(pid, dt))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete_tf::FixedDiscreteTF;
    use proptest::prelude::*;
    use std::{vec, vec::Vec};

    fn run(p: &Pid, e: &[f64]) -> Vec<f64> {
        let mut s = PidState::default();
        let mut u = vec![0.0; e.len()];
        p.step_block(&mut s, e, &mut u);
        u
    }

    /// A PID with its output limited to `[-1, 1]`.
    fn limited(kp: f64, ki: f64, kd: f64) -> Pid {
        Pid::new(kp, ki, kd)
            .unwrap()
            .with_limits(-1.0, 1.0)
            .unwrap()
    }

    #[test]
    fn hand_worked_impulse_and_step() {
        let p = Pid::new(2.0, 0.5, 3.0).unwrap();
        // impulse: Kp + Ki + Kd, Ki - Kd, Ki, Ki, ...
        assert_eq!(run(&p, &[1.0, 0.0, 0.0, 0.0]), vec![5.5, -2.5, 0.5, 0.5]);
        // step: Kp + Ki + Kd, Kp + 2 Ki, Kp + 3 Ki
        assert_eq!(run(&p, &[1.0, 1.0, 1.0]), vec![5.5, 3.0, 3.5]);
    }

    #[test]
    fn anti_windup_leaves_saturation_at_once() {
        // Pure integrator limited to [-1, 1]: 50 samples of e = 1 saturate it.
        let p = limited(0.0, 1.0, 0.0);
        let mut s = PidState::default();
        for _ in 0..50 {
            assert_eq!(p.step(&mut s, 1.0), 1.0);
        }
        assert_eq!(s.integral, 1.0, "integrator froze at the limit");
        // The first negative error brings the output back inside the range.
        assert_eq!(p.step(&mut s, -0.5), 0.5);
        // Without limits the integral would have wound up to 50.
        let q = Pid::new(0.0, 1.0, 0.0).unwrap();
        let mut t = PidState::default();
        for _ in 0..50 {
            q.step(&mut t, 1.0);
        }
        assert_eq!(q.step(&mut t, -0.5), 49.5);
    }

    #[test]
    fn integration_towards_range_is_allowed() {
        // Saturated low by a large proportional kick, but the error is positive:
        // the integral must keep accumulating.
        let p = limited(10.0, 1.0, 0.0);
        let mut s = PidState {
            integral: -100.0,
            prev_error: 0.0,
        };
        let u = p.step(&mut s, 0.5);
        assert_eq!(u, -1.0);
        assert_eq!(s.integral, -99.5);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(Pid::new(f64::NAN, 0.0, 0.0), Err(Error::NonFinite("kp")));
        assert_eq!(
            Pid::new(0.0, f64::INFINITY, 0.0),
            Err(Error::NonFinite("ki"))
        );
        assert_eq!(Pid::new(0.0, 0.0, f64::NAN), Err(Error::NonFinite("kd")));
        let p = Pid::new(1.0, 1.0, 1.0).unwrap();
        assert_eq!(
            p.with_limits(1.0, 1.0),
            Err(Error::Expected("limits", "(lo, hi) with lo < hi"))
        );
        assert_eq!(
            p.with_limits(f64::NAN, 1.0),
            Err(Error::NonFinite("limits"))
        );
        assert!(p.with_limits(f64::NEG_INFINITY, 2.0).is_ok());
    }

    proptest! {
        #[test]
        fn equals_its_transfer_function(
            kp in -10.0f64..10.0, ki in -2.0f64..2.0, kd in -5.0f64..5.0,
            e in prop::collection::vec(-1.0f64..1.0, 1..100),
        ) {
            let p = Pid::new(kp, ki, kd).unwrap();
            let (num, den) = p.tf_coefficients();
            let tf = FixedDiscreteTF::<3>::new(&num, &den).unwrap();
            let mut want = vec![0.0; e.len()];
            tf.simulate(&e, &mut want).unwrap();
            for (g, w) in run(&p, &e).iter().zip(&want) {
                prop_assert!((g - w).abs() <= 1e-9 * (1.0 + w.abs()));
            }
        }

        #[test]
        fn limited_output_stays_in_range(
            kp in -10.0f64..10.0, ki in -2.0f64..2.0, kd in -5.0f64..5.0,
            lo in -3.0f64..0.0, width in 0.1f64..5.0,
            e in prop::collection::vec(-2.0f64..2.0, 1..100),
        ) {
            let p = Pid::new(kp, ki, kd).unwrap().with_limits(lo, lo + width).unwrap();
            for u in run(&p, &e) {
                prop_assert!(u >= lo && u <= lo + width);
            }
        }

        #[test]
        fn block_equals_steps(
            kp in -10.0f64..10.0, ki in -2.0f64..2.0, kd in -5.0f64..5.0,
            e in prop::collection::vec(-2.0f64..2.0, 1..60),
        ) {
            let p = Pid::new(kp, ki, kd).unwrap().with_limits(-1.0, 1.5).unwrap();
            let mut s = PidState::default();
            let stepped: Vec<f64> = e.iter().map(|&x| p.step(&mut s, x)).collect();
            prop_assert_eq!(stepped, run(&p, &e));
        }
    }
}
