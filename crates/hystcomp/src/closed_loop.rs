//! The closed loop of Shan & Leang Fig. 2(b), simulated sample by sample: a
//! [`Controller`] and a plant, stepped together.
//!
//! ```text
//!  r ─►(+)─ e ─►(+)──► PID ─ u_c ─► H^-1 ─ u ─► H ─► G ─┬─► y (+ offset)
//!       ▲-       │ ▲    └──── Controller ───┘   (plant)   │
//!       │        └─► RC ─┘                                │
//!       └──────────────── y + noise ◄─────────────────────┘
//! ```
//!
//! At sample `k`: the plant output `y_k` (it depends only on inputs before `k`,
//! since `G` must be strictly proper), the measurement `y_k + noise_k`, the
//! controller's step ([`Controller::step`]: error, RC, PID, compensator,
//! limits) giving the command `u_k`, and finally `G` advanced with input
//! `H(u_k)`. The feedback step is the controller's own: this module only
//! composes it with the plant. With the compensator on the command
//! ([`CompensatorAt::Command`]) the loop is Fig. 2(b); with it on the
//! reference ([`CompensatorAt::Reference`], the deployed controller) the
//! compensator acts on the reference itself or, [`ClosedLoop::with_preview`],
//! on the reference `delay` samples ahead within each block. Without a
//! compensator, hysteresis and noise the loop is linear and its error is
//! `E/R` of Shan & Leang eq. (4).
//!
//! # Several axes
//! The loop's signals are one value per sample, and every block keeps its
//! parameters apart from its state. A loop over `A` axes is this loop with
//! `[f64; A]` samples: a [`Controller`] and a [`ControllerState`] per axis
//! (one parameter set may serve several), the plant a state per axis, a
//! coupling matrix applied to the commands before the plant (diagonal: none),
//! and the signals written as `A` interleaved channels. That loop is
//! [`MimoLoop`] (in [`crate::mimo`], re-exported here): a
//! [`MimoController`](crate::mimo::MimoController)'s axes, each this
//! controller's step, around a multi-input plant, with this loop's sample
//! timing; the controller's step does not change.
use alloc::vec::Vec;

pub use crate::mimo::{MimoLoop, MimoLoopState};

use crate::controller::{CompensatorAt, Controller, ControllerState};
use crate::discrete_tf::DiscreteTF;
use crate::error::{Error, Result};
use crate::operator::Operator;
use crate::pid::PidState;
use crate::AnyOperator;

/// A controller around a plant, borrowed. Build with [`ClosedLoop::new`] and
/// the `with_*` methods; run with [`ClosedLoop::simulate`] or, block by
/// block, [`ClosedLoop::run`].
///
/// cbindgen:ignore
#[derive(Clone, Copy)]
pub struct ClosedLoop<'a> {
    controller: &'a Controller,
    plant: &'a DiscreteTF,
    hysteresis: Option<&'a AnyOperator>,
    offset: f64,
    preview: bool,
    bound: f64,
}

/// The arrays a simulation writes, each as long as the reference.
pub struct LoopSignals<'b> {
    /// Plant output `y` (noise-free, its output offset included).
    pub y: &'b mut [f64],
    /// Actuator command `u` (the controller's output, before the hysteresis).
    pub u: &'b mut [f64],
    /// Measured tracking error `e = r - (y + noise)`.
    pub e: &'b mut [f64],
}

impl LoopSignals<'_> {
    /// Set `y` from index `y_at`, `u` from `u_at` and `e` from `e_at` on to
    /// NaN: what a loop that stops writes after its last sample (a
    /// multi-axis loop's signals are rows of several values).
    pub(crate) fn nan_from(&mut self, y_at: usize, u_at: usize, e_at: usize) {
        for (sig, at) in [
            (&mut *self.y, y_at),
            (&mut *self.u, u_at),
            (&mut *self.e, e_at),
        ] {
            if let Some(rest) = sig.get_mut(at..) {
                rest.fill(f64::NAN);
            }
        }
    }
}

impl<'a> ClosedLoop<'a> {
    /// `controller` around the linear plant `G`, which must be strictly
    /// proper (`NotStrictlyProper("plant")`), so there is no algebraic loop.
    pub fn new(controller: &'a Controller, plant: &'a DiscreteTF) -> Result<Self> {
        if !plant.is_strictly_proper() {
            return Err(Error::NotStrictlyProper("plant"));
        }
        Ok(ClosedLoop {
            controller,
            plant,
            hysteresis: None,
            offset: 0.0,
            preview: false,
            bound: f64::INFINITY,
        })
    }

    /// Put a hysteresis operator `H` in front of `G` (the cascade of Fig. 2(a)).
    pub fn with_hysteresis(self, h: &'a AnyOperator) -> Self {
        ClosedLoop {
            hysteresis: Some(h),
            ..self
        }
    }

    /// Add a constant `offset` to the plant's output (an identified model's
    /// output offset): `y = G[H[u]] + offset`. Must be finite
    /// (`NonFinite("offset")`).
    pub fn with_output_offset(self, offset: f64) -> Result<Self> {
        crate::error::check_finite1("offset", offset)?;
        Ok(ClosedLoop { offset, ..self })
    }

    /// With the compensator on the reference, feed it the reference the
    /// controller's `delay` samples ahead, `r[min(k + delay, n - 1)]` within
    /// each block (as [`Controller::run`] does), instead of `r[k]`.
    pub fn with_preview(self, preview: bool) -> Self {
        ClosedLoop { preview, ..self }
    }

    /// Stop the simulation as diverged when `|y|` exceeds `bound` (default:
    /// infinity, i.e. stop only when a signal becomes NaN/inf). `bound` must be
    /// positive (NaN is refused). The command `u` is only checked for
    /// finiteness: its scale is the plant's inverse gain times the output's,
    /// which the loop cannot know.
    pub fn with_bound(self, bound: f64) -> Result<Self> {
        let bound = checked_bound(bound)?;
        Ok(ClosedLoop { bound, ..self })
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        self.controller
    }

    /// The states of every block at rest, allocated once (the controller's,
    /// the plant's, the hysteresis'). Continue a simulation across calls with
    /// [`ClosedLoop::run`].
    pub fn state(&self) -> LoopState {
        let mut s = LoopState {
            c: self.controller.state(),
            g: alloc::vec![0.0; self.plant.state_len()],
            h: alloc::vec![0.0; self.hysteresis.map_or(0, |h| h.state_len())],
            samples: 0,
            diverged: false,
        };
        self.reset(&mut s);
        s
    }

    /// Return a state to rest (no allocation when it belongs to this loop).
    pub fn reset(&self, s: &mut LoopState) {
        self.controller.reset(&mut s.c);
        s.g.clear();
        s.g.resize(self.plant.state_len(), 0.0);
        s.h.resize(self.hysteresis.map_or(0, |h| h.state_len()), 0.0);
        if let Some(h) = self.hysteresis {
            h.init_state(&mut s.h);
        }
        s.samples = 0;
        s.diverged = false;
    }

    /// Simulate from rest (all states initial) over the reference `r`.
    ///
    /// `noise`, when given, is added to the measured output and must be as long
    /// as `r`, like every array of `out` (`LengthMismatch` naming the array).
    /// States are allocated once here; the per-sample loop does not allocate.
    ///
    /// When `|y|` exceeds the bound or a signal stops being finite at
    /// sample `k`, the outputs from `k` on are set to NaN and
    /// `Err(Diverged("y"))` is returned: the first NaN in `out.y` marks the
    /// divergence.
    pub fn simulate(&self, r: &[f64], noise: Option<&[f64]>, out: LoopSignals<'_>) -> Result<()> {
        let mut s = self.state();
        self.run(&mut s, r, noise, out)
    }

    /// Continue the loop from `s` over the next block of the reference: running
    /// a reference in blocks gives exactly the outputs of one [`simulate`]
    /// over the whole of it (bit for bit; with a preview, the blocks hold
    /// their own last samples). Arguments and divergence as in
    /// [`simulate`]; once a state has diverged every later block is NaN and
    /// `Err(Diverged("y"))` (until [`ClosedLoop::reset`]). A state of another
    /// loop (other orders or operators) is refused with `BadState("loop state")`.
    ///
    /// A hysteresis operator with an [`Operator::input_range`] (a strict
    /// Preisach model) is honoured: the first command `u_k` outside it stops
    /// the loop with `OutOfRange("u")`, `y`, `u`, `e` written up to and
    /// including sample `k` (so `u[k]` is the offending command) and NaN
    /// after it; the state then counts `k + 1` samples and stays stopped, as
    /// after a divergence, until a reset.
    ///
    /// The serial chain per sample is kept short, equal up to rounding to
    /// the textbook order of the equations (tested to 1e-10 of the signals'
    /// range): the controller's step reassociates its sums (see
    /// [`Controller`]'s `advance_with`); a Prandtl-Ishlinskii compensator or
    /// hysteresis forms each play's bounds as `g0 u + (g1 -+ r_j)`, inlined
    /// into the loop (its kind's `step_on_chain`); the plant's state update adds its
    /// input's term last; a plant of order 4 or less keeps its state in
    /// registers; and on x86-64 CPUs with AVX2 and FMA (detected at run time)
    /// the products on the chain are fused with their sums. The numbers can
    /// so differ in the last bits between CPUs; on one CPU a run is
    /// deterministic, and running in blocks gives one run's numbers bit for
    /// bit.
    ///
    /// [`simulate`]: ClosedLoop::simulate
    pub fn run(
        &self,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        if self.has_extras() {
            return self.run_in::<true, false>(s, r, noise, out);
        }
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if fused::available() {
            return fused::run(self, s, r, noise, out);
        }
        self.run_with::<true, false, false>(s, r, noise, out)
    }

    /// Whether the loop has an output offset, feedback filters or a damping
    /// loop.
    fn has_extras(&self) -> bool {
        self.offset != 0.0 || self.controller.has_blocks()
    }

    /// [`ClosedLoop::run_with`] for this loop's extras. An output offset is an
    /// addition on the serial chain, feedback filters are steps on it: `run`
    /// takes this function of its own for them, so that the loops without
    /// either are compiled as if they did not exist.
    #[inline(never)]
    fn run_in<const SHORT: bool, const FUSED: bool>(
        &self,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        if self.has_extras() {
            self.run_with::<SHORT, FUSED, true>(s, r, noise, out)
        } else {
            self.run_with::<SHORT, FUSED, false>(s, r, noise, out)
        }
    }

    /// [`ClosedLoop::run`] in the order `SHORT` and `FUSED` pick (see
    /// [`Controller`]'s `advance_with`; `false, false` is the textbook order
    /// of the equations); `EXTRAS`: the loop may have an output offset or
    /// feedback filters ([`ClosedLoop::run_in`]).
    #[inline(always)]
    fn run_with<const SHORT: bool, const FUSED: bool, const EXTRAS: bool>(
        &self,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        mut out: LoopSignals<'_>,
    ) -> Result<()> {
        let n = r.len();
        check_block(r, noise, &out, n, n)?;
        if !self.controller.fits(&s.c)
            || s.g.len() != self.plant.state_len()
            || s.h.len() != self.hysteresis.map_or(0, |h| h.state_len())
        {
            return Err(Error::BadState("loop state"));
        }
        if s.diverged {
            return diverged_block(&mut out, n);
        }

        // A plant of low order keeps its state in a local array, which the
        // compiler holds in registers: its first element, read back each
        // sample on the serial chain, then costs no store-to-load forwarding
        // through memory.
        let w = Work {
            r,
            noise,
            out: &mut out,
        };
        match s.g.len() {
            1 if SHORT => self.fixed_plant::<1, FUSED, EXTRAS>(s, w),
            2 if SHORT => self.fixed_plant::<2, FUSED, EXTRAS>(s, w),
            3 if SHORT => self.fixed_plant::<3, FUSED, EXTRAS>(s, w),
            4 if SHORT => self.fixed_plant::<4, FUSED, EXTRAS>(s, w),
            _ => self.heap_plant::<SHORT, FUSED, EXTRAS>(s, w),
        }
    }

    /// [`ClosedLoop::samples`] with the plant's state where it is.
    #[inline(always)]
    fn heap_plant<const SHORT: bool, const FUSED: bool, const EXTRAS: bool>(
        &self,
        s: &mut LoopState,
        w: Work<'_, '_>,
    ) -> Result<()> {
        let mut g = core::mem::take(&mut s.g);
        let res = self.samples::<SHORT, FUSED, EXTRAS>(s, &mut g, w);
        s.g = g;
        res
    }

    /// [`ClosedLoop::samples`] with the plant's state (`N` values) in a
    /// local array.
    #[inline(always)]
    fn fixed_plant<const N: usize, const FUSED: bool, const EXTRAS: bool>(
        &self,
        s: &mut LoopState,
        w: Work<'_, '_>,
    ) -> Result<()> {
        let mut g = [0.0; N];
        g.copy_from_slice(&s.g);
        let res = self.samples::<true, FUSED, EXTRAS>(s, &mut g, w);
        s.g.copy_from_slice(&g);
        res
    }

    /// The samples of [`ClosedLoop::run_with`], its arguments checked, with
    /// the plant's state in `g` (`s.g` is not used); `EXTRAS`: the output
    /// offset is added and the controller's filters run.
    #[inline(always)]
    fn samples<const SHORT: bool, const FUSED: bool, const EXTRAS: bool>(
        &self,
        s: &mut LoopState,
        g: &mut [f64],
        w: Work<'_, '_>,
    ) -> Result<()> {
        let Work { r, noise, out } = w;
        let n = r.len();
        let h_range = self.hysteresis.and_then(|h| h.input_range());
        let offset = self.offset;
        let lead = match self.controller.compensator_at() {
            CompensatorAt::Reference if self.preview => self.controller.delay(),
            _ => 0,
        };
        for k in 0..n {
            // Strictly proper: the output does not depend on this sample's
            // input, and it is the first state (`peek(state, 0.0)` is `0 * 0 +
            // state[0]`, the same number; reading it directly takes an addition
            // off the per-sample dependency chain).
            let mut yk = g.first().copied().unwrap_or(0.0);
            if EXTRAS {
                yk += offset;
            }
            let meas = match noise {
                Some(v) => yk + v[k],
                None => yk,
            };
            let ahead = if lead > 0 {
                r[k.saturating_add(lead).min(n - 1)]
            } else {
                r[k]
            };
            let (uk, ek, _) = self
                .controller
                .advance_with::<SHORT, FUSED, EXTRAS>(&mut s.c, r[k], meas, ahead);
            let hk = match self.hysteresis {
                Some(h) => crate::controller::step_inline::<SHORT, FUSED>(h, &mut s.h, uk),
                None => uk,
            };
            // An operator may refuse an input outside its range with NaN (a Duhem
            // model): that is the range error below, not a divergence.
            let refused = matches!(h_range, Some((lo, hi)) if uk < lo || uk > hi);
            if !(crate::math::abs(yk) <= self.bound
                && uk.is_finite()
                && (hk.is_finite() || refused))
            {
                return stop(s, out, k, Error::Diverged("y"));
            }
            out.y[k] = yk;
            out.u[k] = uk;
            out.e[k] = ek;
            if let Some((lo, hi)) = h_range {
                if uk < lo || uk > hi {
                    return stop(s, out, k + 1, Error::OutOfRange("u"));
                }
            }
            if SHORT {
                crate::discrete_tf::df2t_update_short::<FUSED>(
                    self.plant.num(),
                    self.plant.den(),
                    g,
                    hk,
                );
            } else {
                self.plant.step(g, hk);
            }
        }
        s.samples += n as u64;
        Ok(())
    }
}

/// The loop compiled for CPUs with fused multiply-add, which shortens its
/// serial chain (a product and its sum rounded once, at the PID and at the
/// plant's update). Calling a `#[target_feature]` function is `unsafe` (the
/// caller must make sure the CPU has the features): `run` is called only
/// after `available` has detected them on the running CPU. With
/// `time_parallel::isa`, the only `unsafe` of the core.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod fused {
    #![allow(unsafe_code)]
    use super::{ClosedLoop, LoopSignals, LoopState};
    use crate::error::Result;

    /// Whether the running CPU has AVX2 and FMA (detected once, by `std`).
    pub(super) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }

    /// `run_with::<true, true, false>`; only after [`available`].
    pub(super) fn run(
        lp: &ClosedLoop<'_>,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        // SAFETY: `available()` found AVX2 and FMA on this CPU.
        unsafe { run_fma(lp, s, r, noise, out) }
    }

    #[target_feature(enable = "avx2,fma")]
    fn run_fma(
        lp: &ClosedLoop<'_>,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        lp.run_with::<true, true, false>(s, r, noise, out)
    }
}

/// A loop's divergence bound: positive (`NotPositive`), not NaN
/// (`NonFinite("bound")`).
pub(crate) fn checked_bound(bound: f64) -> Result<f64> {
    if bound.is_nan() {
        return Err(Error::NonFinite("bound"));
    }
    if bound <= 0.0 {
        return Err(Error::NotPositive("bound"));
    }
    Ok(bound)
}

/// A block's arguments: the `noise` as long as the reference `r` and both
/// finite, `out.y` and `out.e` of `ny` values and `out.u` of `nu`
/// (`LengthMismatch` naming the array).
pub(crate) fn check_block(
    r: &[f64],
    noise: Option<&[f64]>,
    out: &LoopSignals<'_>,
    ny: usize,
    nu: usize,
) -> Result<()> {
    if let Some(v) = noise {
        if v.len() != r.len() {
            return Err(Error::LengthMismatch("noise"));
        }
        crate::error::check_finite("noise", v)?;
    }
    crate::error::check_finite("reference", r)?;
    if out.y.len() != ny {
        return Err(Error::LengthMismatch("y"));
    }
    if out.u.len() != nu {
        return Err(Error::LengthMismatch("u"));
    }
    if out.e.len() != ny {
        return Err(Error::LengthMismatch("e"));
    }
    Ok(())
}

/// The block of a loop that has diverged: every signal NaN, and
/// `Diverged("y")` unless the block is empty (`n` samples).
pub(crate) fn diverged_block(out: &mut LoopSignals<'_>, n: usize) -> Result<()> {
    out.nan_from(0, 0, 0);
    if n == 0 {
        Ok(())
    } else {
        Err(Error::Diverged("y"))
    }
}

/// One call's work: the reference, the noise and the signals to write.
struct Work<'b, 'o> {
    r: &'b [f64],
    noise: Option<&'b [f64]>,
    out: &'b mut LoopSignals<'o>,
}

/// Stop a run at sample `k` of the block: the signals NaN from `k` on, the
/// state stopped after `k` samples, `err` returned.
fn stop(s: &mut LoopState, out: &mut LoopSignals<'_>, k: usize, err: Error) -> Result<()> {
    out.nan_from(k, k, k);
    s.diverged = true;
    s.samples += k as u64;
    Err(err)
}

/// The states of a [`ClosedLoop`]'s blocks (controller, plant, hysteresis),
/// owned; made by [`ClosedLoop::state`], advanced by [`ClosedLoop::run`].
/// The default is an empty state that fits no loop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopState {
    c: ControllerState,
    g: Vec<f64>,
    h: Vec<f64>,
    samples: u64,
    diverged: bool,
}

impl LoopState {
    /// Samples run since rest (up to the divergence, if any).
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Whether the loop diverged (every later block is NaN until a reset).
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// The plant's state vector.
    pub fn plant(&self) -> &[f64] {
        &self.g
    }

    /// The controller's state.
    pub fn controller(&self) -> &ControllerState {
        &self.c
    }

    /// The compensator's state vector (empty without one).
    pub fn feedforward(&self) -> &[f64] {
        self.c.compensator()
    }

    /// The hysteresis operator's state vector (empty without one).
    pub fn hysteresis(&self) -> &[f64] {
        &self.h
    }

    /// The PID's state.
    pub fn pid(&self) -> PidState {
        self.c.pid()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pid::Pid;
    use crate::play::Play;
    use crate::repetitive::q_from_cutoff;
    use crate::repetitive::RepetitiveControl;
    use proptest::prelude::*;
    use std::vec;

    // Polynomials in z^-1, lowest power first.
    pub(super) fn conv(p: &[f64], q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; p.len() + q.len() - 1];
        for (i, &a) in p.iter().enumerate() {
            for (j, &b) in q.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        out
    }

    fn add(p: &[f64], q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; p.len().max(q.len())];
        for (i, &a) in p.iter().enumerate() {
            out[i] += a;
        }
        for (i, &b) in q.iter().enumerate() {
            out[i] += b;
        }
        out
    }

    fn scale(p: &[f64], k: f64) -> Vec<f64> {
        p.iter().map(|x| x * k).collect()
    }

    fn delay(p: &[f64], d: usize) -> Vec<f64> {
        let mut out = vec![0.0; d];
        out.extend_from_slice(p);
        out
    }

    /// Direct form I, independent of `DiscreteTF`.
    fn filter(num: &[f64], den: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for k in 0..x.len() {
            let mut acc = 0.0;
            for (j, &b) in num.iter().enumerate().take(k + 1) {
                acc += b * x[k - j];
            }
            for (j, &a) in den.iter().enumerate().skip(1).take(k) {
                acc -= a * y[k - j];
            }
            y[k] = acc / den[0];
        }
        y
    }

    /// E/R of Shan & Leang eq. (4), built by polynomial algebra in z^-1:
    /// G = Bg/Ag, Gc = Bc/Ac, F = Q z^m1 z^-N = a z^-L/(1 + b z^-1) = Fn/Fd,
    /// P2 F = a z^-(L-m2)/Fd = Pn/Fd, L = N - m1 + 1;
    /// E/R = (1 - F) S / (1 - F + k P2 F T) =
    ///   (Fd - Fn) Ac Ag / [ (Fd - Fn)(Ac Ag + Bc Bg) + k Pn Bc Bg ].
    fn error_tf(
        bg: &[f64],
        ag: &[f64],
        pid: &Pid,
        rc: Option<&RepetitiveControl>,
    ) -> (Vec<f64>, Vec<f64>) {
        let (kp, ki, kd) = (pid.kp(), pid.ki(), pid.kd());
        // Gc = Kp + Ki / (1 - z^-1) + Kd (1 - z^-1), over Ac = 1 - z^-1.
        let ac = vec![1.0, -1.0];
        let bc = add(&add(&scale(&ac, kp), &[ki]), &scale(&conv(&ac, &ac), kd));
        let acag = conv(&ac, ag);
        let bcbg = conv(&bc, bg);
        let char_poly = add(&acag, &bcbg);
        match rc {
            None => (acag, char_poly),
            Some(rc) => {
                let (a, b) = rc.q();
                let l = rc.period() - rc.m1() + 1;
                let fd = vec![1.0, b];
                let fn_ = delay(&[a], l);
                let pn = delay(&[a], l - rc.m2());
                let one_minus_f = add(&fd, &scale(&fn_, -1.0));
                let num = conv(&one_minus_f, &acag);
                let den = add(
                    &conv(&one_minus_f, &char_poly),
                    &scale(&conv(&pn, &bcbg), rc.k_rc()),
                );
                (num, den)
            }
        }
    }

    fn triangle(n: usize, period: usize) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let ph = (k % period) as f64 / period as f64;
                if ph < 0.5 {
                    4.0 * ph - 1.0
                } else {
                    3.0 - 4.0 * ph
                }
            })
            .collect()
    }

    /// Shan & Leang's Fig. 2(b) controller: `pid`, `rc` and the feedforward
    /// `ff` between the PID and the plant, no limits.
    pub(super) fn fig2b(
        pid: Pid,
        rc: Option<RepetitiveControl>,
        ff: Option<AnyOperator>,
    ) -> Controller {
        Controller::new(pid, rc, ff, 1e-4, 0, f64::NEG_INFINITY, f64::INFINITY)
            .unwrap()
            .with_compensator_at(CompensatorAt::Command)
            .unwrap()
    }

    fn run(
        lp: &ClosedLoop<'_>,
        r: &[f64],
        noise: Option<&[f64]>,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = r.len();
        let (mut y, mut u, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        lp.simulate(
            r,
            noise,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e,
            },
        )
        .unwrap();
        (y, u, e)
    }

    #[test]
    fn hand_worked_proportional_loop() {
        // G = z^-1 (y_k = u_{k-1}), Kp = 0.5: e_k = r - y_k, y_{k+1} = 0.5 e_k.
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(0.5, 0.0, 0.0).unwrap();
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap();
        let (y, u, e) = run(&lp, &[1.0; 4], None);
        assert_eq!(y, vec![0.0, 0.5, 0.25, 0.375]);
        assert_eq!(e, vec![1.0, 0.5, 0.75, 0.625]);
        assert_eq!(u, vec![0.5, 0.25, 0.375, 0.3125]);
    }

    #[test]
    fn noise_enters_the_measurement_only() {
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(0.5, 0.0, 0.0).unwrap();
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap();
        let (y, _, e) = run(&lp, &[0.0; 3], Some(&[0.2, 0.0, 0.0]));
        // e_0 = -(0 + 0.2); y_1 = 0.5 e_0 = -0.1; e_1 = 0.1
        assert_eq!(y, vec![0.0, -0.1, 0.05]);
        assert_eq!(e, vec![-0.2, 0.1, -0.05]);
    }

    #[test]
    fn pid_rc_error_equals_eq4_on_a_flexure() {
        // A second-order plant at 10 kHz (poles 0.9 e^{+-0.2j}) with Shan & Leang's
        // RC settings (m1 = 6, 250 Hz cut-off) and m2 = 1; 25 Hz triangle
        // (N = 400). Here max |Q| |1 - k z T| = 0.74 < 1: eq. (5) holds.
        let (zr, th) = (0.9f64, 0.2f64);
        let ag = [1.0, -2.0 * zr * th.cos(), zr * zr];
        let dc = ag.iter().sum::<f64>();
        let bg = [0.0, 0.5 * dc, 0.5 * dc];
        let g = DiscreteTF::new(&bg, &ag).unwrap();
        let pid = Pid::new(0.3, 0.05, 0.0).unwrap();
        let q = q_from_cutoff(250.0, 1e-4).unwrap();
        let rc = RepetitiveControl::new(400, 0.5, q, 6, 1).unwrap();
        let r = triangle(4000, 400);
        let c = fig2b(pid, Some(rc), None);
        let lp = ClosedLoop::new(&c, &g).unwrap();
        let (_, _, e) = run(&lp, &r, None);
        let (num, den) = error_tf(&bg, &ag, &pid, Some(&rc));
        let want = filter(&num, &den, &r);
        for (k, (g, w)) in e.iter().zip(&want).enumerate() {
            assert!((g - w).abs() < 1e-9, "k = {k}: {g} vs {w}");
        }
        // The RC learns: after ten periods its error is well below PID alone's
        // and still shrinking.
        let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let c_pid = fig2b(pid, None, None);
        let pid_only = ClosedLoop::new(&c_pid, &g).unwrap();
        let (_, _, e_pid) = run(&pid_only, &r, None);
        let (with, without) = (peak(&e[3600..]), peak(&e_pid[3600..]));
        assert!(with < 0.35 * without, "{with} vs {without}");
        let peaks: Vec<f64> = (1..10).map(|p| peak(&e[p * 400..(p + 1) * 400])).collect();
        assert!(
            peaks.windows(2).all(|w| w[1] < w[0]),
            "still converging: {peaks:?}"
        );
    }

    #[test]
    fn identity_feedforward_pair_is_transparent() {
        // Play(0) is the identity: feedforward + hysteresis change nothing.
        let g = DiscreteTF::new(&[0.0, 0.2], &[1.0, -0.8]).unwrap();
        let pid = Pid::new(1.0, 0.1, 0.2).unwrap();
        let id = AnyOperator::Play(Play::new(0.0, 0.0).unwrap());
        let c = fig2b(pid, None, None);
        let c_id = fig2b(pid, None, Some(id.clone()));
        let plain = ClosedLoop::new(&c, &g).unwrap();
        let wrapped = ClosedLoop::new(&c_id, &g).unwrap().with_hysteresis(&id);
        let r = triangle(500, 100);
        assert_eq!(run(&plain, &r, None), run(&wrapped, &r, None));
        // A real play in front of G changes the response.
        let h = AnyOperator::Play(Play::new(0.3, 0.0).unwrap());
        let hyst = plain.with_hysteresis(&h);
        assert_ne!(run(&plain, &r, None).2, run(&hyst, &r, None).2);
    }

    #[test]
    fn divergence_stops_with_an_error() {
        // Kp = 3 around z^-1: y_{k+1} = 3 (1 - y_k) grows without bound.
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(3.0, 0.0, 0.0).unwrap();
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap().with_bound(1e3).unwrap();
        let n = 50;
        let (mut y, mut u, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let res = lp.simulate(
            &vec![1.0; n],
            None,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e,
            },
        );
        assert_eq!(res, Err(Error::Diverged("y")));
        let first_nan = y.iter().position(|v| v.is_nan()).unwrap();
        assert!(first_nan > 3 && first_nan < n);
        assert!(y[..first_nan].iter().all(|v| v.abs() <= 1e3));
        assert!(u[first_nan..].iter().all(|v| v.is_nan()));
    }

    #[test]
    fn blocks_continue_bit_for_bit() {
        // PID + RC + H^-1 + H + G, run in uneven blocks, equals one simulate.
        let g = DiscreteTF::new(&[0.0, 0.1, 0.05], &[1.0, -1.2, 0.45]).unwrap();
        let pid = Pid::new(0.2, 0.05, 0.1).unwrap();
        let q = q_from_cutoff(250.0, 1e-4).unwrap();
        let rc = RepetitiveControl::new(100, 0.5, q, 3, 1).unwrap();
        let h = AnyOperator::Play(Play::new(0.05, 0.0).unwrap());
        let ff = AnyOperator::Play(Play::new(0.02, 0.0).unwrap());
        let c = fig2b(pid, Some(rc), Some(ff));
        let lp = ClosedLoop::new(&c, &g).unwrap().with_hysteresis(&h);
        let r = triangle(1000, 100);
        let noise: Vec<f64> = (0..1000).map(|k| 1e-3 * ((k * 7919) % 13) as f64).collect();
        let whole = run(&lp, &r, Some(&noise));
        let mut s = lp.state();
        let (mut y, mut u, mut e) = (vec![0.0; 1000], vec![0.0; 1000], vec![0.0; 1000]);
        let mut at = 0;
        for len in [1usize, 0, 99, 250, 7, 643] {
            let end = at + len;
            lp.run(
                &mut s,
                &r[at..end],
                Some(&noise[at..end]),
                LoopSignals {
                    y: &mut y[at..end],
                    u: &mut u[at..end],
                    e: &mut e[at..end],
                },
            )
            .unwrap();
            at = end;
        }
        assert_eq!(at, 1000);
        assert_eq!(s.samples(), 1000);
        assert_eq!((y, u, e), whole);
        // reset returns to rest: the same blocks again give the same outputs.
        lp.reset(&mut s);
        assert_eq!(s, lp.state());
        // A state of another loop is refused, not indexed out of bounds.
        let c_other = fig2b(pid, None, None);
        let other = ClosedLoop::new(&c_other, &g).unwrap();
        let mut foreign = other.state();
        let (mut y1, mut u1, mut e1) = ([0.0; 1], [0.0; 1], [0.0; 1]);
        let res = lp.run(
            &mut foreign,
            &[1.0],
            None,
            LoopSignals {
                y: &mut y1,
                u: &mut u1,
                e: &mut e1,
            },
        );
        assert_eq!(res, Err(Error::BadState("loop state")));
    }

    #[test]
    fn a_strict_hysteresis_stops_the_loop_at_its_range() {
        use crate::preisach::{Preisach, PreisachConfig};
        // G = z^-1, Kp = 0.5, r = 4: u_0 = 2 is outside the strict model's
        // [-1, 1] at once; a non-strict model saturates and runs on.
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(0.5, 0.0, 0.0).unwrap();
        let strict = PreisachConfig {
            strict: true,
            ..PreisachConfig::default()
        };
        let w = [1.0, 0.0, 0.5, 1.0];
        let h = AnyOperator::Preisach(Preisach::new(&w, 2, -1.0, 1.0, strict).unwrap());
        let loose = AnyOperator::Preisach(
            Preisach::new(&w, 2, -1.0, 1.0, PreisachConfig::default()).unwrap(),
        );
        assert_eq!(h.input_range(), Some((-1.0, 1.0)));
        assert_eq!(loose.input_range(), None);
        let r = [0.5, 0.5, 4.0, 4.0];
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap().with_hysteresis(&h);
        let mut s = lp.state();
        let (mut y, mut u, mut e) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        let res = lp.run(
            &mut s,
            &r,
            None,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e,
            },
        );
        assert_eq!(res, Err(Error::OutOfRange("u")));
        assert!(u[2] > 1.0 && u[..2].iter().all(|v| v.abs() <= 1.0));
        assert!(y[3].is_nan() && u[3].is_nan() && e[3].is_nan() && y[2].is_finite());
        assert!(s.diverged() && s.samples() == 3);
        let lp = ClosedLoop::new(&c, &g).unwrap().with_hysteresis(&loose);
        assert!(run(&lp, &r, None).1[2] > 1.0);
    }

    #[test]
    fn a_diverged_state_stays_diverged() {
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(3.0, 0.0, 0.0).unwrap();
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap().with_bound(1e3).unwrap();
        let mut s = lp.state();
        let (mut y, mut u, mut e) = (vec![0.0; 50], vec![0.0; 50], vec![0.0; 50]);
        let mut block = |s: &mut LoopState| {
            lp.run(
                s,
                &[1.0; 50],
                None,
                LoopSignals {
                    y: &mut y,
                    u: &mut u,
                    e: &mut e,
                },
            )
        };
        assert_eq!(block(&mut s), Err(Error::Diverged("y")));
        assert!(s.diverged() && s.samples() < 50);
        assert_eq!(block(&mut s), Err(Error::Diverged("y")));
        lp.reset(&mut s);
        assert!(!s.diverged());
    }

    #[test]
    fn rejects_bad_inputs() {
        let biproper = DiscreteTF::new(&[1.0, 0.5], &[1.0, -0.5]).unwrap();
        let pid = Pid::new(1.0, 0.0, 0.0).unwrap();
        assert!(matches!(
            ClosedLoop::new(&fig2b(pid, None, None), &biproper),
            Err(Error::NotStrictlyProper("plant"))
        ));
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0, -0.5]).unwrap();
        let c = fig2b(pid, None, None);
        let lp = ClosedLoop::new(&c, &g).unwrap();
        assert!(matches!(
            lp.with_bound(0.0),
            Err(Error::NotPositive("bound"))
        ));
        let (mut y, mut u, mut e) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 2]);
        let res = lp.simulate(
            &[1.0; 3],
            None,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e,
            },
        );
        assert_eq!(res, Err(Error::LengthMismatch("e")));
        let mut e3 = vec![0.0; 3];
        let res = lp.simulate(
            &[1.0; 3],
            Some(&[0.0; 2]),
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e3,
            },
        );
        assert_eq!(res, Err(Error::LengthMismatch("noise")));
        let res = lp.simulate(
            &[1.0, f64::NAN, 0.0],
            None,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e3,
            },
        );
        assert_eq!(res, Err(Error::NonFinite("reference")));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn linear_error_equals_eq4(
            zr in 0.3f64..0.95, th in 0.05f64..1.0, b2 in -0.5f64..0.5,
            kp in 0.0f64..0.3, ki in 0.0f64..0.05, kd in 0.0f64..0.2,
            with_rc in any::<bool>(),
            n in 8usize..60, m1 in 0usize..6, m2 in 0usize..4,
            p in 0.3f64..0.9, k_rc in 0.0f64..1.0,
            periods in 2usize..6,
        ) {
            prop_assume!(n >= m1 + m2 + 2);
            let ag = [1.0, -2.0 * zr * th.cos(), zr * zr];
            let dc = ag.iter().sum::<f64>();
            let bg = [0.0, dc / (1.0 + b2), dc * b2 / (1.0 + b2)];
            let g = DiscreteTF::new(&bg, &ag).unwrap();
            let pid = Pid::new(kp, ki, kd).unwrap();
            let rc = RepetitiveControl::new(n, k_rc, (1.0 - p, -p), m1, m2).unwrap();
            let rc_opt = if with_rc { Some(&rc) } else { None };
            let c = fig2b(pid, with_rc.then_some(rc), None);
            let lp = ClosedLoop::new(&c, &g).unwrap();
            let r = triangle(n * periods, n);
            let (_, _, e) = run(&lp, &r, None);
            let (num, den) = error_tf(&bg, &ag, &pid, rc_opt);
            let want = filter(&num, &den, &r);
            let scale_ = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (g, w) in e.iter().zip(&want) {
                prop_assert!((g - w).abs() <= 1e-9 * scale_, "{} vs {}", g, w);
            }
        }
    }
}

#[cfg(test)]
mod fast_tests {
    use super::tests::fig2b;
    use super::*;
    use crate::pid::Pid;
    use crate::prandtl_ishlinskii::PrandtlIshlinskii;
    use crate::repetitive::{q_from_cutoff, RepetitiveControl};
    use proptest::prelude::*;
    use std::vec;
    use std::vec::Vec;

    /// How a test runs the loop.
    #[derive(Clone, Copy)]
    enum Run {
        /// The textbook order of the equations.
        Textbook,
        /// `run`: the short chain, fused on CPUs with FMA.
        Fast,
        /// The short chain without fused multiply-adds, whatever the CPU.
        ShortUnfused,
    }

    fn signals(
        lp: &ClosedLoop<'_>,
        r: &[f64],
        noise: Option<&[f64]>,
        how: Run,
    ) -> (Vec<f64>, LoopState) {
        let n = r.len();
        let (mut y, mut u, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut s = lp.state();
        let out = LoopSignals {
            y: &mut y,
            u: &mut u,
            e: &mut e,
        };
        let _ = match how {
            Run::Textbook => lp.run_in::<false, false>(&mut s, r, noise, out),
            Run::Fast => lp.run(&mut s, r, noise, out),
            Run::ShortUnfused => lp.run_in::<true, false>(&mut s, r, noise, out),
        };
        let all = y.iter().chain(&u).chain(&e).copied().collect();
        (all, s)
    }

    /// Shan & Leang's Fig. 2(b) written out sample by sample from its
    /// pieces (no `Controller`): `y` from `G`'s state, `e = r - (y + w)`,
    /// `u = ff(PID(e + RC(e)))`, `G` advanced with `H(u)`. Stops at the
    /// first non-finite or out-of-bound sample, as the loop does.
    #[allow(clippy::too_many_arguments)]
    fn reference_loop(
        g: &DiscreteTF,
        pid: &Pid,
        rc: &RepetitiveControl,
        ff: Option<&AnyOperator>,
        h: Option<&AnyOperator>,
        r: &[f64],
        noise: Option<&[f64]>,
        bound: f64,
    ) -> Vec<f64> {
        let n = r.len();
        let (mut y, mut u, mut e) = (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]);
        let mut gs = vec![0.0; g.state_len()];
        let mut ps = PidState::default();
        let mut rs = rc.state();
        let init = |op: Option<&AnyOperator>| {
            let mut st = vec![0.0; op.map_or(0, |o| o.state_len())];
            if let Some(o) = op {
                o.init_state(&mut st);
            }
            st
        };
        let (mut fs, mut hs) = (init(ff), init(h));
        for k in 0..n {
            let yk = g.peek(&gs, 0.0);
            let ek = r[k] - (yk + noise.map_or(0.0, |w| w[k]));
            let ck = rc.step(&mut rs, ek);
            let uc = pid.step(&mut ps, ek + ck);
            let uk = ff.map_or(uc, |o| o.step(&mut fs, uc));
            let hk = h.map_or(uk, |o| o.step(&mut hs, uk));
            if !(yk.abs() <= bound && uk.is_finite() && hk.is_finite()) {
                break;
            }
            (y[k], u[k], e[k]) = (yk, uk, ek);
            g.step(&mut gs, hk);
        }
        y.iter().chain(&u).chain(&e).copied().collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(40))]

        /// The loop (sums reassociated, products fused where the CPU can, the
        /// plant's state in a local array up to order 4) gives the reference
        /// loop's numbers to 1e-10 of their range (1e-6 in a loop that grows
        /// towards the bound), fused or not, in the
        /// textbook order to the bit, with every combination of operators
        /// (P-I of 8, 16 or 32 plays, of 5, none) and plants of order 3, 1 and 6.
        #[test]
        fn the_loop_is_the_reference_loop(
            rho in 0.05f64..0.3,
            lam in 0.1f64..0.6,
            delta in -2.0f64..2.0,
            amp in 0.5f64..8.0,
            n_ff in prop_oneof![Just(8usize), Just(16), Just(5), Just(0)],
            n_h in prop_oneof![Just(8usize), Just(32), Just(5), Just(0)],
            noisy in any::<bool>(),
            extra_poles in prop_oneof![Just(0usize), Just(3)],
            first_order in any::<bool>(),
        ) {
            // more plays over the same thresholds' span (a finer quadrature of
            // the same operator), as 8 for fewer
            let h_of = |n: usize| {
                let rho = rho * 8.0 / n.max(8) as f64;
                PrandtlIshlinskii::exponential(n, rho, lam, delta, 1.0, 0.9, 0.05, 0.1).unwrap()
            };
            // the feedforward is the inverse of a P-I, the hysteresis a P-I
            let ops: Vec<Option<AnyOperator>> = [n_ff, n_h]
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    (n > 0).then(|| {
                        let h = h_of(n);
                        AnyOperator::PrandtlIshlinskii(if i == 0 { h.inverse().unwrap() } else { h })
                    })
                })
                .collect();
            // the stable flexure loop of `pid_rc_error_equals_eq4_on_a_flexure`,
            // with a third pole
            let (zr, th) = (0.9f64, 0.2f64);
            let ag2 = [1.0, -2.0 * zr * th.cos(), zr * zr];
            let ag = [ag2[0], ag2[1] - 0.3, ag2[2] - 0.3 * ag2[1], -0.3 * ag2[2]];
            let dc: f64 = ag.iter().sum();
            let mut ag = ag.to_vec();
            let mut bg = vec![0.0, 0.3 * dc, 0.4 * dc, 0.3 * dc];
            if first_order {
                // a first-order lag of unit DC gain
                ag = vec![1.0, -0.6];
                bg = vec![0.0, 0.4];
            }
            for _ in 0..extra_poles {
                // fast real poles at 0.1, each of unit DC gain: order 6 (or 4)
                ag = super::tests::conv(&ag, &[1.0, -0.1]);
                bg = super::tests::conv(&bg, &[0.9, 0.0]);
            }
            let g = DiscreteTF::new(&bg, &ag).unwrap();
            let pid = Pid::new(0.3, 0.05, 0.01).unwrap();
            let rc = RepetitiveControl::new(100, 0.5, q_from_cutoff(250.0, 1e-4).unwrap(), 6, 1).unwrap();
            let c = fig2b(pid, Some(rc), ops[0].clone());
            let mut lp = ClosedLoop::new(&c, &g).unwrap().with_bound(1e3).unwrap();
            if let Some(h) = &ops[1] {
                lp = lp.with_hysteresis(h);
            }
            let r: Vec<f64> = (0..1500).map(|k| amp * libm::sin(k as f64 * 0.0628)).collect();
            let w: Vec<f64> = (0..1500).map(|k| 1e-3 * libm::sin(k as f64 * 1.7)).collect();
            let noise = noisy.then_some(&w[..]);
            let want = reference_loop(&g, &pid, &rc, ops[0].as_ref(), ops[1].as_ref(), &r, noise, 1e3);
            let (a, sa) = signals(&lp, &r, noise, Run::Textbook);
            use crate::operator::bits;
            prop_assert_eq!(bits(&a), bits(&want));
            let scale = a.iter().filter(|v| v.is_finite()).fold(1.0f64, |m, v| m.max(v.abs()));
            for how in [Run::Fast, Run::ShortUnfused] {
                let (b, sb) = signals(&lp, &r, noise, how);
                let worst = a.iter().zip(&b).fold(0.0f64, |m, (x, y)| {
                    if x.is_nan() && y.is_nan() { m } else { m.max((x - y).abs()) }
                });
                // Rounding-level differences; in a loop that grows towards the
                // bound they grow with it (a wrong formula is O(1) either way).
                let tol = if scale <= 50.0 * amp { 1e-10 } else { 1e-6 };
                prop_assert!(worst <= tol * scale, "{} of {}", worst, scale);
                prop_assert_eq!(sa.samples(), sb.samples());
            }
            if n_ff == n_h && !first_order && extra_poles == 0 {
                // an exact inverse pair (or none): the linear loop, which is stable
                prop_assert_eq!(sa.samples(), r.len() as u64);
            }
        }
    }

    /// The deployed controller (compensator on the previewed reference,
    /// limits) around a plant with an output offset equals the same
    /// controller stepped by hand against the plant, sample by sample: to
    /// the bit in the textbook order, to 1e-12 in the loop's short chain.
    #[test]
    fn the_deployed_controller_in_the_loop_is_its_steps() {
        let h = PrandtlIshlinskii::exponential(8, 0.15, 0.4, 0.5, 1.0, 1.0, 0.0, 0.0).unwrap();
        let hinv = AnyOperator::PrandtlIshlinskii(h.inverse().unwrap());
        let h = AnyOperator::PrandtlIshlinskii(h);
        let g = DiscreteTF::new(&[0.0, 0.0, 0.3, 0.1], &[1.0, -0.8, 0.2]).unwrap();
        let pid = Pid::new(0.2, 0.08, 0.01).unwrap();
        let rc =
            RepetitiveControl::new(80, 0.6, q_from_cutoff(500.0, 1e-4).unwrap(), 3, 0).unwrap();
        let c = Controller::new(pid, Some(rc), Some(hinv), 1e-4, 2, -0.8, 0.8).unwrap();
        let offset = 0.25;
        let r: Vec<f64> = (0..800)
            .map(|k| 1.2 * libm::sin(k as f64 * 0.0785))
            .collect();
        let w: Vec<f64> = (0..800).map(|k| 1e-3 * libm::cos(k as f64 * 2.3)).collect();
        for preview in [false, true] {
            let lp = ClosedLoop::new(&c, &g)
                .unwrap()
                .with_hysteresis(&h)
                .with_output_offset(offset)
                .unwrap()
                .with_preview(preview);
            let (got, s) = signals(&lp, &r, Some(&w), Run::Textbook);
            assert_eq!(s.samples(), 800);
            let (fast, _) = signals(&lp, &r, Some(&w), Run::Fast);
            let worst = got
                .iter()
                .zip(&fast)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(worst <= 1e-12 * 3.0, "{worst}");
            let (mut cs, mut gs, mut hs) = (c.state(), vec![0.0; g.state_len()], vec![0.0; 8]);
            h.init_state(&mut hs);
            let n = r.len();
            let mut want = vec![0.0; 3 * n];
            for k in 0..n {
                let yk = gs[0] + offset;
                let ahead = if preview {
                    r[(k + 2).min(n - 1)]
                } else {
                    f64::NAN
                };
                let uk = c.step(&mut cs, r[k], yk + w[k], ahead).unwrap();
                (want[k], want[n + k], want[2 * n + k]) = (yk, uk, r[k] - (yk + w[k]));
                g.step(&mut gs, h.step(&mut hs, uk));
            }
            use crate::operator::bits;
            assert_eq!(bits(&got), bits(&want), "preview {preview}");
            assert!(got[n..2 * n].contains(&0.8), "the limit is reached");
        }
    }

    #[test]
    fn command_placement_takes_no_limits() {
        let c = crate::controller::tests::proportional();
        assert!(matches!(
            c.with_compensator_at(CompensatorAt::Command),
            Err(Error::Expected("u_min", _))
        ));
        let lp_c = fig2b(Pid::new(1.0, 0.0, 0.0).unwrap(), None, None);
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        assert!(matches!(
            ClosedLoop::new(&lp_c, &g)
                .unwrap()
                .with_output_offset(f64::NAN),
            Err(Error::NonFinite("offset"))
        ));
    }
}
