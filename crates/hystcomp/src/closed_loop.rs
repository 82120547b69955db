//! The closed loop of Shan & Leang Fig. 2(b), simulated sample by sample:
//!
//! ```text
//!  r ─►(+)─ e ─►(+)──► PID ─ u_c ─► feedforward ─ u ─► H ─► G ─┬─► y
//!       ▲-       │ ▲                (e.g. H^-1)        (plant)  │
//!       │        └─► RC ─┘                                      │
//!       └──────────────── y + noise ◄───────────────────────────┘
//! ```
//!
//! At sample `k`: the plant output `y_k` (it depends only on inputs before `k`,
//! since `G` must be strictly proper), the measured error
//! `e_k = r_k - (y_k + noise_k)`, the RC output `c_k` (strictly causal in `e`),
//! the controller output `u_c = PID(e_k + c_k)`, the actuator command
//! `u_k = feedforward(u_c)` and finally `G` advanced with input `H(u_k)`.
//! The feedforward and the hysteresis are optional [`Operator`]s; without them
//! and without noise the loop is linear and its error is `E/R` of Shan & Leang
//! eq. (4).
use alloc::vec::Vec;

use crate::discrete_tf::DiscreteTF;
use crate::error::{Error, Result};
use crate::operator::Operator;
use crate::pid::{Pid, PidState};
use crate::repetitive::{RcState, RepetitiveControl};
use crate::AnyOperator;

/// The pieces of the loop, borrowed. Build with [`ClosedLoop::new`] and the
/// `with_*` methods; run with [`ClosedLoop::simulate`].
///
/// `O` is the operator type of the feedforward and the hysteresis: `dyn
/// Operator` by default; a concrete type (e.g. [`crate::AnyOperator`], which the
/// bindings use) lets the compiler inline both operators' steps into the loop.
///
/// cbindgen:ignore
pub struct ClosedLoop<'a, O: Operator + ?Sized = dyn Operator> {
    plant: &'a DiscreteTF,
    pid: &'a Pid,
    rc: Option<&'a RepetitiveControl>,
    feedforward: Option<&'a O>,
    hysteresis: Option<&'a O>,
    bound: f64,
}

impl<O: Operator + ?Sized> Clone for ClosedLoop<'_, O> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<O: Operator + ?Sized> Copy for ClosedLoop<'_, O> {}

/// The arrays a simulation writes, each as long as the reference.
pub struct LoopSignals<'b> {
    /// Plant output `y` (noise-free).
    pub y: &'b mut [f64],
    /// Actuator command `u` (after the feedforward, before the hysteresis).
    pub u: &'b mut [f64],
    /// Measured tracking error `e = r - (y + noise)`.
    pub e: &'b mut [f64],
}

impl<'a> ClosedLoop<'a> {
    /// A PID loop around the linear plant `G`, which must be strictly proper
    /// (`NotStrictlyProper("plant")`), so there is no algebraic loop. Its
    /// operators are `dyn Operator`; see [`ClosedLoop::new_typed`].
    pub fn new(plant: &'a DiscreteTF, pid: &'a Pid) -> Result<Self> {
        Self::new_typed(plant, pid)
    }
}

impl<'a, O: Operator + ?Sized> ClosedLoop<'a, O> {
    /// As [`ClosedLoop::new`], for a concrete operator type `O`
    /// (`ClosedLoop::<AnyOperator>::new_typed`): the compiler then inlines the
    /// operators' steps into the loop (about 10 % faster than `dyn`).
    pub fn new_typed(plant: &'a DiscreteTF, pid: &'a Pid) -> Result<Self> {
        if !plant.is_strictly_proper() {
            return Err(Error::NotStrictlyProper("plant"));
        }
        Ok(ClosedLoop {
            plant,
            pid,
            rc: None,
            feedforward: None,
            hysteresis: None,
            bound: f64::INFINITY,
        })
    }

    /// Plug in a repetitive controller.
    pub fn with_rc(self, rc: &'a RepetitiveControl) -> Self {
        ClosedLoop {
            rc: Some(rc),
            ..self
        }
    }

    /// Put an operator between the controller and the plant (e.g. `H^-1`).
    pub fn with_feedforward(self, ff: &'a O) -> Self {
        ClosedLoop {
            feedforward: Some(ff),
            ..self
        }
    }

    /// Put a hysteresis operator `H` in front of `G` (the cascade of Fig. 2(a)).
    pub fn with_hysteresis(self, h: &'a O) -> Self {
        ClosedLoop {
            hysteresis: Some(h),
            ..self
        }
    }

    /// Stop the simulation as diverged when `|y|` exceeds `bound` (default:
    /// infinity, i.e. stop only when a signal becomes NaN/inf). `bound` must be
    /// positive (NaN is refused). The command `u` is only checked for
    /// finiteness: its scale is the plant's inverse gain times the output's,
    /// which the loop cannot know.
    pub fn with_bound(self, bound: f64) -> Result<Self> {
        if bound.is_nan() {
            return Err(Error::NonFinite("bound"));
        }
        if bound <= 0.0 {
            return Err(Error::NotPositive("bound"));
        }
        Ok(ClosedLoop { bound, ..self })
    }

    /// The states of every block at rest, allocated once (the RC's delay line,
    /// the plant's, the operators' state vectors). Continue a simulation across
    /// calls with [`ClosedLoop::run`].
    pub fn state(&self) -> LoopState {
        let mut s = LoopState {
            g: alloc::vec![0.0; self.plant.state_len()],
            pid: PidState::default(),
            rc: self.rc.map(|rc| rc.state()),
            ff: alloc::vec![0.0; self.feedforward.map_or(0, |f| f.state_len())],
            h: alloc::vec![0.0; self.hysteresis.map_or(0, |h| h.state_len())],
            samples: 0,
            diverged: false,
        };
        self.reset(&mut s);
        s
    }

    /// Return a state to rest (no allocation when it belongs to this loop).
    pub fn reset(&self, s: &mut LoopState) {
        s.g.clear();
        s.g.resize(self.plant.state_len(), 0.0);
        s.pid = PidState::default();
        s.rc = self.rc.map(|rc| rc.state());
        s.ff.resize(self.feedforward.map_or(0, |f| f.state_len()), 0.0);
        if let Some(ff) = self.feedforward {
            ff.init_state(&mut s.ff);
        }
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
    /// over the whole of it (bit for bit). Arguments and divergence as in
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
    /// [`simulate`]: ClosedLoop::simulate
    pub fn run(
        &self,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        let (ff, hyst) = (&self.feedforward, &self.hysteresis);
        self.run_with::<false, false>(
            s,
            Work {
                r,
                noise,
                out,
                ff,
                hyst,
            },
        )
    }

    /// [`ClosedLoop::run`] with the feedforward's and the hysteresis' steps
    /// given; `SHORT` shortens the serial chain by reassociating sums (see
    /// [`ClosedLoop::run_typed`]), `FUSED` (with `SHORT`) by rounding the
    /// products on it and their sums once ([`crate::math::mul_add`]).
    #[inline(always)]
    fn run_with<const SHORT: bool, const FUSED: bool>(
        &self,
        s: &mut LoopState,
        mut w: Work<'_, impl LoopOperator, impl LoopOperator>,
    ) -> Result<()> {
        let (r, noise, out) = (w.r, w.noise, &mut w.out);
        let n = r.len();
        if let Some(v) = noise {
            if v.len() != n {
                return Err(Error::LengthMismatch("noise"));
            }
            crate::error::check_finite("noise", v)?;
        }
        crate::error::check_finite("reference", r)?;
        if out.y.len() != n {
            return Err(Error::LengthMismatch("y"));
        }
        if out.u.len() != n {
            return Err(Error::LengthMismatch("u"));
        }
        if out.e.len() != n {
            return Err(Error::LengthMismatch("e"));
        }
        let rc_ok = match (self.rc, s.rc.as_ref()) {
            (Some(rc), Some(st)) => st.ring_len() == rc.ring_len(),
            (None, None) => true,
            _ => false,
        };
        if !rc_ok
            || s.g.len() != self.plant.state_len()
            || s.ff.len() != self.feedforward.map_or(0, |f| f.state_len())
            || s.h.len() != self.hysteresis.map_or(0, |h| h.state_len())
        {
            return Err(Error::BadState("loop state"));
        }
        if s.diverged {
            out.y.iter_mut().for_each(|v| *v = f64::NAN);
            out.u.iter_mut().for_each(|v| *v = f64::NAN);
            out.e.iter_mut().for_each(|v| *v = f64::NAN);
            return if n == 0 {
                Ok(())
            } else {
                Err(Error::Diverged("y"))
            };
        }

        // A plant of low order keeps its state in a local array, which the
        // compiler holds in registers: its first element, read back each
        // sample on the serial chain, then costs no store-to-load forwarding
        // through memory.
        match s.g.len() {
            1 if SHORT => self.fixed_plant::<1, FUSED>(s, w),
            2 if SHORT => self.fixed_plant::<2, FUSED>(s, w),
            3 if SHORT => self.fixed_plant::<3, FUSED>(s, w),
            4 if SHORT => self.fixed_plant::<4, FUSED>(s, w),
            _ => {
                let mut g = core::mem::take(&mut s.g);
                let res = self.samples::<SHORT, FUSED>(s, &mut g, w);
                s.g = g;
                res
            }
        }
    }

    /// [`ClosedLoop::samples`] with the plant's state (`N` values) in a
    /// local array.
    #[inline(always)]
    fn fixed_plant<const N: usize, const FUSED: bool>(
        &self,
        s: &mut LoopState,
        w: Work<'_, impl LoopOperator, impl LoopOperator>,
    ) -> Result<()> {
        let mut g = [0.0; N];
        g.copy_from_slice(&s.g);
        let res = self.samples::<true, FUSED>(s, &mut g, w);
        s.g.copy_from_slice(&g);
        res
    }

    /// The samples of [`ClosedLoop::run_with`], its arguments checked, with
    /// the plant's state in `g` (`s.g` is not used).
    #[inline(always)]
    fn samples<const SHORT: bool, const FUSED: bool>(
        &self,
        s: &mut LoopState,
        g: &mut [f64],
        w: Work<'_, impl LoopOperator, impl LoopOperator>,
    ) -> Result<()> {
        let Work {
            r,
            noise,
            out,
            ff,
            hyst,
        } = w;
        let n = r.len();
        let h_range = self.hysteresis.and_then(|h| h.input_range());
        for k in 0..n {
            // Strictly proper: the output does not depend on this sample's
            // input, and it is the first state (`peek(state, 0.0)` is `0 * 0 +
            // state[0]`, the same number; reading it directly takes an addition
            // off the per-sample dependency chain).
            let yk = g.first().copied().unwrap_or(0.0);
            let meas = match noise {
                Some(v) => yk + v[k],
                None => yk,
            };
            let ek = r[k] - meas;
            let ck = match (self.rc, s.rc.as_mut()) {
                (Some(rc), Some(st)) => rc.step(st, ek),
                _ => 0.0,
            };
            let uc = if SHORT {
                // the RC output is strictly causal: r + c is known before y
                self.pid.step_short::<FUSED>(&mut s.pid, (r[k] + ck) - meas)
            } else {
                self.pid.step(&mut s.pid, ek + ck)
            };
            let uk = ff.step::<FUSED>(&mut s.ff, uc);
            let hk = hyst.step::<FUSED>(&mut s.h, uk);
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

impl ClosedLoop<'_, AnyOperator> {
    /// [`ClosedLoop::run`] with a shorter serial chain per sample, equal up to
    /// rounding (tested to 1e-12 of the signals' range): a Prandtl-Ishlinskii
    /// feedforward or hysteresis of 8 plays is stepped by a copy of its block
    /// kernel that keeps the parameters and the sum in registers (the
    /// operator's step goes through its state slice and spills the weighted
    /// plays to the stack) and forms each play's bounds as `g0 u + (g1 -+ r)`;
    /// the PID's and the plant's sums add the
    /// terms known early first ([`Pid`]'s `step_short`, the RC output added
    /// to the reference before the measurement is subtracted); the plant's
    /// state update adds its input's term last; a plant of order 4 or less
    /// keeps its state in registers; and on x86-64 CPUs with AVX2 and FMA
    /// (detected at run time) the products on the chain are fused with
    /// their sums. The numbers can so differ in the last bits between CPUs;
    /// on one CPU a run is deterministic, and running in blocks gives one
    /// run's numbers bit for bit.
    pub fn run_typed(
        &self,
        s: &mut LoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        out: LoopSignals<'_>,
    ) -> Result<()> {
        let ff = Typed::of(self.feedforward);
        let h = Typed::of(self.hysteresis);
        let w = Work {
            r,
            noise,
            out,
            ff: &ff,
            hyst: &h,
        };
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if fused::available() {
            return fused::run(self, s, w);
        }
        self.run_with::<true, false>(s, w)
    }
}

/// The typed run compiled for CPUs with fused multiply-add, which shortens
/// its serial chain (a product and its sum in 4 cycles instead of 6, at the
/// PID, at each P-I's bounds and at the plant's update; 29.3 -> 25.2 ns a
/// sample on a Zen 3, `docs/performance.md`). Calling a `#[target_feature]` function is `unsafe` (the caller
/// must make sure the CPU has the features): `run` is called only after
/// `available` has detected them on the running CPU. With
/// `time_parallel::isa`, the only `unsafe` of the core.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod fused {
    #![allow(unsafe_code)]
    use super::{ClosedLoop, LoopState, Typed, Work};
    use crate::error::Result;
    use crate::AnyOperator;

    /// Whether the running CPU has AVX2 and FMA (detected once, by `std`).
    pub(super) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }

    /// `run_with::<true, true>`; only after [`available`].
    pub(super) fn run(
        lp: &ClosedLoop<'_, AnyOperator>,
        s: &mut LoopState,
        w: Slots<'_, '_>,
    ) -> Result<()> {
        // SAFETY: `available()` found AVX2 and FMA on this CPU.
        unsafe { run_fma(lp, s, w) }
    }

    /// A typed run's work.
    type Slots<'b, 'o> = Work<'b, Typed<'o>, Typed<'o>>;

    #[target_feature(enable = "avx2,fma")]
    fn run_fma(
        lp: &ClosedLoop<'_, AnyOperator>,
        s: &mut LoopState,
        w: Slots<'_, '_>,
    ) -> Result<()> {
        lp.run_with::<true, true>(s, w)
    }
}

/// One call's work: the reference, the noise, the signals to write, and the
/// slots of the feedforward and the hysteresis.
struct Work<'b, F, H> {
    r: &'b [f64],
    noise: Option<&'b [f64]>,
    out: LoopSignals<'b>,
    ff: &'b F,
    hyst: &'b H,
}

/// An operator slot of the loop, stepped inline.
trait LoopOperator {
    /// One sample (the identity for an empty slot); `FUSED` as in
    /// [`ClosedLoop::run_with`], for the kernels that take it.
    fn step<const FUSED: bool>(&self, state: &mut [f64], u: f64) -> f64;
}

impl<O: Operator + ?Sized> LoopOperator for Option<&O> {
    #[inline(always)]
    fn step<const FUSED: bool>(&self, state: &mut [f64], u: f64) -> f64 {
        match self {
            Some(o) => o.step(state, u),
            None => u,
        }
    }
}

/// An operator slot of a typed loop: an 8-play P-I by value (on the stack of
/// one run, not boxed: its parameters stay in registers), another
/// operator, or none.
#[allow(clippy::large_enum_variant)]
enum Typed<'a> {
    Pi8(Pi8),
    Other(&'a AnyOperator),
    Identity,
}

impl<'a> Typed<'a> {
    fn of(op: Option<&'a AnyOperator>) -> Self {
        match op {
            None => Typed::Identity,
            Some(o) => Pi8::of(o).map_or(Typed::Other(o), Typed::Pi8),
        }
    }
}

impl LoopOperator for Typed<'_> {
    #[inline(always)]
    fn step<const FUSED: bool>(&self, state: &mut [f64], u: f64) -> f64 {
        match self {
            Typed::Pi8(p) => p.step::<FUSED>(state, u),
            Typed::Other(o) => o.step(state, u),
            Typed::Identity => u,
        }
    }
}

/// A Prandtl-Ishlinskii operator of 8 plays, its parameters by value.
struct Pi8 {
    /// `g1 + r_j` and `g1 - r_j`.
    hi: [f64; 8],
    lo: [f64; 8],
    w: [f64; 8],
    k: f64,
    g0: f64,
    g1: f64,
    offset: f64,
}

impl Pi8 {
    fn of(op: &AnyOperator) -> Option<Pi8> {
        let AnyOperator::PrandtlIshlinskii(p) = op else {
            return None;
        };
        let r: [f64; 8] = p.thresholds().try_into().ok()?;
        Some(Pi8 {
            hi: r.map(|r| p.g1() + r),
            lo: r.map(|r| p.g1() - r),
            w: p.weights().try_into().ok()?,
            k: p.k(),
            g0: p.g0(),
            g1: p.g1(),
            offset: p.offset(),
        })
    }

    /// One sample, as `PrandtlIshlinskii::step` for 8 plays (play by `min`
    /// then `max`, the weighted plays summed pairwise) with the bounds
    /// `f -+ r_j` formed as `g0 u + (g1 -+ r_j)`: one addition less after `u`,
    /// equal up to rounding. `FUSED`: each bound as one `mul_add` of `u`.
    #[inline(always)]
    fn step<const FUSED: bool>(&self, state: &mut [f64], u: f64) -> f64 {
        let Ok(p) = <&mut [f64; 8]>::try_from(state) else {
            return f64::NAN;
        };
        let gu = self.g0 * u;
        let f = gu + self.g1;
        let mut acc = [0.0; 8];
        for j in 0..8 {
            let (hi, lo) = if FUSED {
                let m = crate::math::mul_add::<true>;
                (m(self.g0, u, self.hi[j]), m(self.g0, u, self.lo[j]))
            } else {
                (gu + self.hi[j], gu + self.lo[j])
            };
            let t = if p[j] < hi { p[j] } else { hi };
            p[j] = if t > lo { t } else { lo };
            acc[j] = self.w[j] * p[j];
        }
        for half in [4, 2, 1] {
            for j in 0..half {
                acc[j] += acc[j + half];
            }
        }
        self.offset + self.k * f + acc[0]
    }
}

/// Stop a run at sample `k` of the block: the signals NaN from `k` on, the
/// state stopped after `k` samples, `err` returned.
fn stop(s: &mut LoopState, out: LoopSignals<'_>, k: usize, err: Error) -> Result<()> {
    for sig in [out.y, out.u, out.e] {
        for v in sig[k..].iter_mut() {
            *v = f64::NAN;
        }
    }
    s.diverged = true;
    s.samples += k as u64;
    Err(err)
}

/// The states of a [`ClosedLoop`]'s blocks (plant, PID, RC, feedforward,
/// hysteresis), owned; made by [`ClosedLoop::state`], advanced by
/// [`ClosedLoop::run`]. The default is an empty state that fits no loop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopState {
    g: Vec<f64>,
    pid: PidState,
    rc: Option<RcState>,
    ff: Vec<f64>,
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

    /// The feedforward operator's state vector (empty without one).
    pub fn feedforward(&self) -> &[f64] {
        &self.ff
    }

    /// The hysteresis operator's state vector (empty without one).
    pub fn hysteresis(&self) -> &[f64] {
        &self.h
    }

    /// The PID's state.
    pub fn pid(&self) -> PidState {
        self.pid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::play::Play;
    use crate::repetitive::q_from_cutoff;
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

    fn run<O: Operator + ?Sized>(
        lp: &ClosedLoop<'_, O>,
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
        let lp = ClosedLoop::new(&g, &pid).unwrap();
        let (y, u, e) = run(&lp, &[1.0; 4], None);
        assert_eq!(y, vec![0.0, 0.5, 0.25, 0.375]);
        assert_eq!(e, vec![1.0, 0.5, 0.75, 0.625]);
        assert_eq!(u, vec![0.5, 0.25, 0.375, 0.3125]);
    }

    #[test]
    fn noise_enters_the_measurement_only() {
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(0.5, 0.0, 0.0).unwrap();
        let lp = ClosedLoop::new(&g, &pid).unwrap();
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
        let lp = ClosedLoop::new(&g, &pid).unwrap().with_rc(&rc);
        let (_, _, e) = run(&lp, &r, None);
        let (num, den) = error_tf(&bg, &ag, &pid, Some(&rc));
        let want = filter(&num, &den, &r);
        for (k, (g, w)) in e.iter().zip(&want).enumerate() {
            assert!((g - w).abs() < 1e-9, "k = {k}: {g} vs {w}");
        }
        // The RC learns: after ten periods its error is well below PID alone's
        // and still shrinking.
        let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let pid_only = ClosedLoop::new(&g, &pid).unwrap();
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
        let id = Play::new(0.0, 0.0).unwrap();
        let plain = ClosedLoop::new(&g, &pid).unwrap();
        let wrapped = plain.with_feedforward(&id).with_hysteresis(&id);
        let r = triangle(500, 100);
        assert_eq!(run(&plain, &r, None), run(&wrapped, &r, None));
        // A real play in front of G changes the response.
        let h = Play::new(0.3, 0.0).unwrap();
        let hyst = plain.with_hysteresis(&h);
        assert_ne!(run(&plain, &r, None).2, run(&hyst, &r, None).2);
    }

    #[test]
    fn divergence_stops_with_an_error() {
        // Kp = 3 around z^-1: y_{k+1} = 3 (1 - y_k) grows without bound.
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(3.0, 0.0, 0.0).unwrap();
        let lp = ClosedLoop::new(&g, &pid).unwrap().with_bound(1e3).unwrap();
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
        let h = Play::new(0.05, 0.0).unwrap();
        let ff = Play::new(0.02, 0.0).unwrap();
        let lp = ClosedLoop::new(&g, &pid)
            .unwrap()
            .with_rc(&rc)
            .with_feedforward(&ff)
            .with_hysteresis(&h);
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
        let other = ClosedLoop::new(&g, &pid).unwrap();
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
        let h = Preisach::new(&w, 2, -1.0, 1.0, strict).unwrap();
        let loose = Preisach::new(&w, 2, -1.0, 1.0, PreisachConfig::default()).unwrap();
        assert_eq!(h.input_range(), Some((-1.0, 1.0)));
        assert_eq!(loose.input_range(), None);
        let r = [0.5, 0.5, 4.0, 4.0];
        let lp = ClosedLoop::new(&g, &pid).unwrap().with_hysteresis(&h);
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
        let lp = ClosedLoop::new(&g, &pid).unwrap().with_hysteresis(&loose);
        assert!(run(&lp, &r, None).1[2] > 1.0);
    }

    #[test]
    fn a_diverged_state_stays_diverged() {
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0]).unwrap();
        let pid = Pid::new(3.0, 0.0, 0.0).unwrap();
        let lp = ClosedLoop::new(&g, &pid).unwrap().with_bound(1e3).unwrap();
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
            ClosedLoop::new(&biproper, &pid),
            Err(Error::NotStrictlyProper("plant"))
        ));
        let g = DiscreteTF::new(&[0.0, 1.0], &[1.0, -0.5]).unwrap();
        let lp = ClosedLoop::new(&g, &pid).unwrap();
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
            let mut lp = ClosedLoop::new(&g, &pid).unwrap();
            if with_rc {
                lp = lp.with_rc(&rc);
            }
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
mod typed_tests {
    use super::*;
    use crate::prandtl_ishlinskii::PrandtlIshlinskii;
    use crate::repetitive::q_from_cutoff;
    use proptest::prelude::*;
    use std::vec;
    use std::vec::Vec;

    /// How a test runs the loop.
    #[derive(Clone, Copy)]
    enum Run {
        Generic,
        /// `run_typed`: fused on CPUs with FMA.
        Typed,
        /// The typed run without fused multiply-adds, whatever the CPU.
        TypedUnfused,
    }

    fn signals(
        lp: &ClosedLoop<'_, AnyOperator>,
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
        let res = match how {
            Run::Generic => lp.run(&mut s, r, noise, out),
            Run::Typed => lp.run_typed(&mut s, r, noise, out),
            Run::TypedUnfused => {
                let ff = Typed::of(lp.feedforward);
                let h = Typed::of(lp.hysteresis);
                let (ff, hyst) = (&ff, &h);
                lp.run_with::<true, false>(
                    &mut s,
                    Work {
                        r,
                        noise,
                        out,
                        ff,
                        hyst,
                    },
                )
            }
        };
        let _ = res;
        let all = y.iter().chain(&u).chain(&e).copied().collect();
        (all, s)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(40))]

        /// The typed run (8-play P-I operators stepped in registers, sums
        /// reassociated, products fused where the CPU can, the plant's
        /// state in a local array up to order 4) gives the generic run's
        /// numbers to 1e-12 of their range, fused or not, with every
        /// combination of operators (P-I of 8 plays, of 5, none) and plants
        /// of order 3, 1 and 6.
        #[test]
        fn typed_run_is_the_generic_run(
            rho in 0.05f64..0.3,
            lam in 0.1f64..0.6,
            delta in -2.0f64..2.0,
            amp in 0.5f64..8.0,
            n_ff in prop_oneof![Just(8usize), Just(5), Just(0)],
            n_h in prop_oneof![Just(8usize), Just(5), Just(0)],
            noisy in any::<bool>(),
            extra_poles in prop_oneof![Just(0usize), Just(3)],
            first_order in any::<bool>(),
        ) {
            let h_of = |n: usize| {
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
            let mut lp = ClosedLoop::<AnyOperator>::new_typed(&g, &pid)
                .unwrap()
                .with_rc(&rc)
                .with_bound(1e3)
                .unwrap();
            if let Some(ff) = &ops[0] {
                lp = lp.with_feedforward(ff);
            }
            if let Some(h) = &ops[1] {
                lp = lp.with_hysteresis(h);
            }
            let r: Vec<f64> = (0..1500).map(|k| amp * libm::sin(k as f64 * 0.0628)).collect();
            let w: Vec<f64> = (0..1500).map(|k| 1e-3 * libm::sin(k as f64 * 1.7)).collect();
            let noise = noisy.then_some(&w[..]);
            let (a, sa) = signals(&lp, &r, noise, Run::Generic);
            let scale = a.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for how in [Run::Typed, Run::TypedUnfused] {
                let (b, sb) = signals(&lp, &r, noise, how);
                let worst = a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                prop_assert!(worst <= 1e-12 * scale, "{} of {}", worst, scale);
                prop_assert_eq!(sa.samples(), sb.samples());
            }
            if n_ff == n_h && !first_order && extra_poles == 0 {
                // an exact inverse pair (or none): the linear loop, which is stable
                prop_assert_eq!(sa.samples(), r.len() as u64);
            }
        }
    }
}
