//! The plug-in repetitive controller (RC) of Shan & Leang Fig. 1(a).
//!
//! With the period `N` in samples, the robustness filter `Q(z) = a/(z + b)`,
//! the leads `P1 = z^m1` (inside the loop) and `P2 = z^m2` (on the output) and
//! the gain `k_rc`, the signal generator is
//!
//! ```text
//! A/E = Q z^m1 z^-N / (1 - Q z^m1 z^-N)          (Shan & Leang eq. (1), read as a lead)
//! ```
//!
//! and the RC adds `k_rc z^m2 A` to the error entering the feedback controller.
//! The paper prints the exponent as `-(N + m1)`; its text ("the modified delay
//! z^(-N+m1) is causal") and its choice `m1 = 6` make it a lead, so the loop
//! delay here is `N - m1` samples (see docs/conventions.md).
//!
//! # Causal implementation
//!
//! Let `D = N - m1` and `W = E + A`, the signal that enters the delay line.
//! `Q = a z^-1 / (1 + b z^-1)` holds one more delay, so
//!
//! ```text
//! A_k       = -b A_{k-1}      + a W_{k-D-1}
//! A_{k+m2}  = -b A_{k+m2-1}   + a W_{k-D-1+m2}
//! ```
//!
//! The delay line is a ring buffer of the last `D + 1` values of `W`. Two
//! first-order `Q` sections read it at two taps: the oldest value (giving `A_k`,
//! which closes the loop `W_k = E_k + A_k`) and the value `m2` samples younger
//! (giving `A_{k+m2}`, the lead `z^m2` applied to `A`). Both run the same
//! recursion on the same numbers `m2` samples apart, so the second is the first
//! advanced by exactly `m2` samples. The output `k_rc A_{k+m2}` depends on errors
//! up to `E_{k-(N-m1-m2)-1}` only, so the RC is strictly causal and adds no
//! algebraic loop. Validation asks for `N >= m1 + m2 + 2`, which keeps at least
//! two samples of delay between the error and the RC output besides `Q`'s own.
//!
//! # State
//! [`RcState`] allocates the delay line once on the heap (needs `alloc`);
//! [`RcStateRef`] runs it in a buffer the caller owns (no heap), through the
//! `_ref` methods. Both run the same code, bit for bit.
use crate::error::{check_finite1, Error, Result};
use crate::math;

#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// The largest period accepted (samples): the ring buffer is allocated up front.
pub const MAX_PERIOD: usize = 1 << 26;

/// Parameters of the plug-in repetitive controller (immutable once built).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepetitiveControl {
    period: usize,
    k_rc: f64,
    /// `(a, b)` of `Q(z) = a / (z + b)`.
    q: (f64, f64),
    m1: usize,
    m2: usize,
}

/// The delay line's head and the two `Q` sections: the part of the state both
/// state forms share.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Taps {
    head: usize,
    a_lag: f64,
    a_lead: f64,
}

/// What [`RepetitiveControl::keep`] saved to undo samples: the `Q` sections
/// and the head before them, and how many delay-line values the caller's
/// spare holds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RcMark {
    taps: Taps,
    saved: usize,
}

/// The refusal of an error sequence that overflows the RC's memory.
#[cfg(feature = "alloc")]
const OVERFLOW: Error = Error::Expected(
    "e",
    "errors whose repetitive-control output and memory stay finite (this sample overflows them); \
     the state is unchanged",
);

/// The state of a [`RepetitiveControl`]: the delay line (allocated once by
/// [`RepetitiveControl::state`]) and the two `Q` sections.
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, PartialEq)]
pub struct RcState {
    ring: Vec<f64>,
    taps: Taps,
}

#[cfg(feature = "alloc")]
impl RcState {
    /// Length of the delay line (`N - m1 + 1` of the RC it was made for).
    pub fn ring_len(&self) -> usize {
        self.ring.len()
    }

    /// The delay line, oldest value first (allocates; for inspection and tests).
    pub fn delay_line(&self) -> Vec<f64> {
        let (old, new) = split_ring(&self.ring, self.taps.head);
        let mut v = Vec::with_capacity(self.ring.len());
        v.extend_from_slice(old);
        v.extend_from_slice(new);
        v
    }
}

/// The state of a [`RepetitiveControl`] in a delay line the caller owns (a
/// static array, a buffer from C): made by [`RepetitiveControl::state_ref`],
/// advanced by [`RepetitiveControl::step_ref`]. No heap.
#[derive(Debug, PartialEq)]
pub struct RcStateRef<'a> {
    ring: &'a mut [f64],
    taps: Taps,
}

impl RcStateRef<'_> {
    /// Length of the delay line (`N - m1 + 1` of the RC it was made for).
    pub fn ring_len(&self) -> usize {
        self.ring.len()
    }

    /// The delay line, oldest value first, as two slices (older part first).
    pub fn delay_line(&self) -> (&[f64], &[f64]) {
        split_ring(self.ring, self.taps.head)
    }
}

/// A ring buffer read from `head`: the part from `head` to the end (the older
/// values), then the part before it. Never panics (`head` is clamped).
fn split_ring(ring: &[f64], head: usize) -> (&[f64], &[f64]) {
    let (new, old) = ring.split_at(head.min(ring.len()));
    (old, new)
}

impl RepetitiveControl {
    /// Build the RC.
    ///
    /// * `period` (N, samples) must satisfy `N >= m1 + m2 + 2`
    ///   (`Expected("period", ..)`) and `N <= MAX_PERIOD` (`AtMost("period", ..)`);
    /// * `k_rc` finite and `>= 0` (`NonFinite`/`Negative("k_rc")`);
    /// * `q = (a, b)` finite with `|a| + |b| <= 1` and `|b| < 1`
    ///   (`NonFinite("q")`, `Expected("q", ..)`), so `|Q(e^jw)| <= 1` and `Q` is stable.
    pub fn new(period: usize, k_rc: f64, q: (f64, f64), m1: usize, m2: usize) -> Result<Self> {
        let (a, b) = q;
        check_finite1("k_rc", k_rc)?;
        if k_rc < 0.0 {
            return Err(Error::Negative("k_rc"));
        }
        check_finite1("q", a)?;
        check_finite1("q", b)?;
        if math::abs(a) + math::abs(b) > 1.0 + 1e-12 || math::abs(b) >= 1.0 {
            return Err(Error::Expected(
                "q",
                "(a, b) with |a| + |b| <= 1 and |b| < 1 (so |Q| <= 1 and Q is stable)",
            ));
        }
        if period > MAX_PERIOD {
            return Err(Error::AtMost("period", MAX_PERIOD, "samples"));
        }
        // m1, m2 <= MAX_PERIOD is implied below; compare without overflow.
        if m1 > period || m2 > period || period - m1 < m2 + 2 {
            return Err(Error::Expected(
                "period",
                "N >= m1 + m2 + 2 samples (the leads z^m1, z^m2 must stay causal)",
            ));
        }
        Ok(RepetitiveControl {
            period,
            k_rc,
            q,
            m1,
            m2,
        })
    }

    /// The period N in samples.
    pub fn period(&self) -> usize {
        self.period
    }
    /// The RC gain.
    pub fn k_rc(&self) -> f64 {
        self.k_rc
    }
    /// `Q(z) = a / (z + b)` as `(a, b)`.
    pub fn q(&self) -> (f64, f64) {
        self.q
    }
    /// The lead inside the loop, `P1 = z^m1`.
    pub fn m1(&self) -> usize {
        self.m1
    }
    /// The lead on the output, `P2 = z^m2`.
    pub fn m2(&self) -> usize {
        self.m2
    }
    /// The same RC with another gain (for gain sweeps).
    pub fn with_k_rc(self, k_rc: f64) -> Result<Self> {
        Self::new(self.period, k_rc, self.q, self.m1, self.m2)
    }

    /// Length of the delay line: `N - m1 + 1`.
    pub fn ring_len(&self) -> usize {
        self.period - self.m1 + 1
    }

    /// A fresh (zero) state; allocates the delay line once.
    #[cfg(feature = "alloc")]
    pub fn state(&self) -> RcState {
        RcState {
            ring: alloc::vec![0.0; self.ring_len()],
            taps: Taps::default(),
        }
    }

    /// Zero a state in place (no allocation when it already has the right size).
    #[cfg(feature = "alloc")]
    pub fn reset(&self, s: &mut RcState) {
        s.ring.clear();
        s.ring.resize(self.ring_len(), 0.0);
        s.taps = Taps::default();
    }

    /// One sample: consume the tracking error `e_k`, return the RC output
    /// `k_rc (z^m2 A)_k` to add to the error entering the feedback controller.
    /// Returns NaN (state unchanged) for a state of another RC.
    #[cfg(feature = "alloc")]
    #[inline(always)]
    pub fn step(&self, s: &mut RcState, e: f64) -> f64 {
        self.advance(&mut s.ring, &mut s.taps, e)
    }

    /// Run over a block; `output` must be as long as `input` (extra elements of
    /// the longer slice are left alone).
    #[cfg(feature = "alloc")]
    pub fn step_block(&self, s: &mut RcState, input: &[f64], output: &mut [f64]) {
        for (o, &e) in output.iter_mut().zip(input) {
            *o = self.step(s, e);
        }
    }

    /// A fresh (zero) state whose delay line is the first [`ring_len`] values of
    /// `ring`, a buffer the caller owns (so one buffer sized for the longest
    /// period serves any RC). Fails with `LengthMismatch("ring")` when `ring` is
    /// shorter than [`ring_len`]. No heap.
    ///
    /// [`ring_len`]: RepetitiveControl::ring_len
    pub fn state_ref<'a>(&self, ring: &'a mut [f64]) -> Result<RcStateRef<'a>> {
        let Some(ring) = ring.get_mut(..self.ring_len()) else {
            return Err(Error::LengthMismatch("ring"));
        };
        ring.iter_mut().for_each(|w| *w = 0.0);
        Ok(RcStateRef {
            ring,
            taps: Taps::default(),
        })
    }

    /// Zero a state in its buffer (its length stays; a state of another RC
    /// keeps giving NaN).
    pub fn reset_ref(&self, s: &mut RcStateRef<'_>) {
        s.ring.iter_mut().for_each(|w| *w = 0.0);
        s.taps = Taps::default();
    }

    /// [`RepetitiveControl::step`] on a state in the caller's buffer.
    #[inline]
    pub fn step_ref(&self, s: &mut RcStateRef<'_>, e: f64) -> f64 {
        self.advance(s.ring, &mut s.taps, e)
    }

    /// [`RepetitiveControl::step_block`] on a state in the caller's buffer.
    pub fn step_block_ref(&self, s: &mut RcStateRef<'_>, input: &[f64], output: &mut [f64]) {
        for (o, &e) in output.iter_mut().zip(input) {
            *o = self.step_ref(s, e);
        }
    }

    /// The first half of [`RepetitiveControl::step`]: advance the two `Q`
    /// sections and return the RC output `k_rc (z^m2 A)_k`, which depends only
    /// on earlier errors; the delay line is not written yet. Follow it with
    /// [`RepetitiveControl::store`] before the next call, so that a caller (an
    /// anti-windup scheme) can decide what enters the memory after seeing the
    /// command. `output` then `store(e)` is exactly `step(e)`, bit for bit.
    /// NaN for a state of another RC.
    #[cfg(feature = "alloc")]
    #[inline]
    pub fn output(&self, s: &mut RcState) -> f64 {
        self.read(&s.ring, &mut s.taps)
    }

    /// The second half of [`RepetitiveControl::step`]: write `W_k = e + A_k`
    /// into the delay line and move on one sample (nothing for a state of
    /// another RC).
    #[cfg(feature = "alloc")]
    #[inline]
    pub fn store(&self, s: &mut RcState, e: f64) {
        self.write(&mut s.ring, &mut s.taps, e)
    }

    /// Save what the next `n` samples change, for [`RepetitiveControl::restore`]:
    /// the two `Q` sections and the head go into the mark, the delay line's
    /// values that those samples overwrite (the `min(n, ring_len)` from its
    /// head) into `spare`, the caller's scratch (a spare of
    /// [`RepetitiveControl::ring_len`] values covers any `n`; a shorter one
    /// covers as many samples as it holds). A refused sample is undone from
    /// this, without a copy of the whole delay line. No allocation.
    #[cfg(feature = "alloc")]
    #[inline]
    pub fn keep(&self, s: &RcState, n: usize, spare: &mut [f64]) -> RcMark {
        let len = s.ring.len();
        let h = s.taps.head;
        if h >= len {
            return RcMark {
                taps: s.taps,
                saved: 0,
            };
        }
        let m = n.min(len).min(spare.len());
        let first = (len - h).min(m);
        spare[..first].copy_from_slice(&s.ring[h..h + first]);
        spare[first..m].copy_from_slice(&s.ring[..m - first]);
        RcMark {
            taps: s.taps,
            saved: m,
        }
    }

    /// Put back the state [`RepetitiveControl::keep`] saved in `mark` and
    /// `spare`, undoing every sample since (up to the `n` it was asked for).
    #[cfg(feature = "alloc")]
    #[inline]
    pub fn restore(&self, s: &mut RcState, mark: RcMark, spare: &[f64]) {
        let len = s.ring.len();
        let h = mark.taps.head;
        if h < len {
            let m = mark.saved.min(len).min(spare.len());
            let first = (len - h).min(m);
            s.ring[h..h + first].copy_from_slice(&spare[..first]);
            s.ring[..m - first].copy_from_slice(&spare[first..m]);
        }
        s.taps = mark.taps;
    }

    /// Whether the last sample left the state finite: the two `Q` sections
    /// and the value it wrote into the delay line (the rest of a state that
    /// was finite before it did not change).
    #[cfg(feature = "alloc")]
    #[inline(always)]
    pub fn stepped_finite(&self, s: &RcState) -> bool {
        let last = s
            .taps
            .head
            .checked_sub(1)
            .unwrap_or(s.ring.len().wrapping_sub(1));
        let w = s.ring.get(last).copied().unwrap_or(f64::NAN);
        s.taps.a_lag.is_finite() & s.taps.a_lead.is_finite() & w.is_finite()
    }

    /// [`RepetitiveControl::step`] for callers that refuse what is not a
    /// finite number: the output when `e`, the output and the new state are
    /// finite, else `None` with the state as it was. No allocation.
    #[cfg(feature = "alloc")]
    #[inline]
    pub fn step_finite(&self, s: &mut RcState, e: f64) -> Option<f64> {
        if !e.is_finite() {
            return None;
        }
        let mut spare = [0.0];
        let mark = self.keep(s, 1, &mut spare);
        let y = self.step(s, e);
        if y.is_finite() && self.stepped_finite(s) {
            return Some(y);
        }
        self.restore(s, mark, &spare);
        None
    }

    /// [`RepetitiveControl::step_block`] for callers that refuse what is not
    /// a finite number: `Ok` when every input, output and state on the way is
    /// finite; else the state as before the block (`spare`, the caller's
    /// scratch of [`RepetitiveControl::ring_len`] values, holds what the
    /// block overwrites), the outputs unspecified, and `NonFinite("e")` for a
    /// non-finite input or `Expected("e", ..)` for one that overflows the
    /// memory. No allocation.
    #[cfg(feature = "alloc")]
    pub fn step_block_finite(
        &self,
        s: &mut RcState,
        spare: &mut [f64],
        input: &[f64],
        output: &mut [f64],
    ) -> Result<()> {
        crate::error::check_finite("e", input)?;
        let mark = self.keep(s, input.len(), spare);
        for (o, &e) in output.iter_mut().zip(input) {
            *o = self.step(s, e);
            if !(o.is_finite() && self.stepped_finite(s)) {
                self.restore(s, mark, spare);
                return Err(OVERFLOW);
            }
        }
        Ok(())
    }

    /// Values in the flat form of a state ([`RepetitiveControl::export_state`]):
    /// the two `Q` sections and the delay line, `N - m1 + 3` values.
    pub fn flat_len(&self) -> usize {
        self.ring_len() + 2
    }

    /// Write a state into `out` (length [`RepetitiveControl::flat_len`], else
    /// `LengthMismatch("state")`) as `[A_lag, A_lead, W oldest, ..., W newest]`:
    /// the layout does not depend on where the ring's head is. `BadState` for
    /// a state of another RC. No allocation.
    #[cfg(feature = "alloc")]
    pub fn export_state(&self, s: &RcState, out: &mut [f64]) -> Result<()> {
        if s.ring.len() != self.ring_len() || s.taps.head >= s.ring.len() {
            return Err(Error::BadState("state"));
        }
        if out.len() != self.flat_len() {
            return Err(Error::LengthMismatch("state"));
        }
        let (old, new) = split_ring(&s.ring, s.taps.head);
        out[0] = s.taps.a_lag;
        out[1] = s.taps.a_lead;
        out[2..2 + old.len()].copy_from_slice(old);
        out[2 + old.len()..].copy_from_slice(new);
        Ok(())
    }

    /// Restore a state written by [`RepetitiveControl::export_state`]
    /// (`LengthMismatch("state")` for another length, `NonFinite("state")` for
    /// NaN or infinite values; `s` is then unchanged). No allocation when `s`
    /// belongs to this RC.
    #[cfg(feature = "alloc")]
    pub fn import_state(&self, s: &mut RcState, flat: &[f64]) -> Result<()> {
        if flat.len() != self.flat_len() {
            return Err(Error::LengthMismatch("state"));
        }
        crate::error::check_finite("state", flat)?;
        s.ring.clear();
        s.ring.extend_from_slice(&flat[2..]);
        s.taps = Taps {
            head: 0,
            a_lag: flat[0],
            a_lead: flat[1],
        };
        Ok(())
    }

    /// The one step of both state forms.
    #[inline(always)]
    fn advance(&self, ring: &mut [f64], t: &mut Taps, e: f64) -> f64 {
        let out = self.read(ring, t);
        self.write(ring, t, e);
        out
    }

    /// The reading half of a step: the `Q` sections from the two taps.
    #[inline(always)]
    fn read(&self, ring: &[f64], t: &mut Taps) -> f64 {
        let len = ring.len();
        let h = t.head;
        if len != self.ring_len() || h >= len {
            return f64::NAN;
        }
        // m2 <= len - 3 by construction, so the lead tap is a valid index.
        let mut j = h + self.m2;
        if j >= len {
            j -= len;
        }
        let w_old = ring[h];
        let w_lead = ring[j];
        let (a, b) = self.q;
        t.a_lag = a * w_old - b * t.a_lag;
        t.a_lead = a * w_lead - b * t.a_lead;
        self.k_rc * t.a_lead
    }

    /// The writing half of a step: `W = e + A` at the head, head moved on.
    #[inline(always)]
    fn write(&self, ring: &mut [f64], t: &mut Taps, e: f64) {
        let len = ring.len();
        let h = t.head;
        if len != self.ring_len() || h >= len {
            return;
        }
        ring[h] = e + t.a_lag;
        t.head = if h + 1 == len { 0 } else { h + 1 };
    }
}

/// `(a, b)` of `Q(z) = a/(z + b)` with unit DC gain, `|a| + |b| = 1` and a -3 dB
/// frequency of `cutoff_hz` at sample time `dt`.
///
/// With `b = -p`, `a = 1 - p` (`0 <= p < 1`), `Q(1) = 1` and
/// `|Q(e^jw)|^2 = (1 - p)^2 / (1 - 2 p cos w + p^2)`. Setting this to 1/2 at
/// `w_c = 2 pi cutoff_hz dt` gives `p^2 - 2 (2 - c) p + 1 = 0`, `c = cos w_c`,
/// whose root inside the unit circle is
///
/// ```text
/// p = (2 - c) - sqrt((2 - c)^2 - 1).
/// ```
///
/// A -3 dB point exists for `0 < cutoff_hz < 1 / (2 dt)` (Nyquist); otherwise
/// `OutOfRange("cutoff")`. For Shan & Leang's 250 Hz at 10 kHz: `p = 0.85492`.
pub fn q_from_cutoff(cutoff_hz: f64, dt: f64) -> Result<(f64, f64)> {
    check_finite1("cutoff", cutoff_hz)?;
    check_finite1("dt", dt)?;
    if dt <= 0.0 {
        return Err(Error::NotPositive("dt"));
    }
    if cutoff_hz <= 0.0 {
        return Err(Error::NotPositive("cutoff"));
    }
    let wc = 2.0 * core::f64::consts::PI * cutoff_hz * dt;
    if wc >= core::f64::consts::PI {
        return Err(Error::OutOfRange("cutoff"));
    }
    let c = libm::cos(wc);
    let g = 2.0 - c;
    let p = g - libm::sqrt(g * g - 1.0);
    Ok((1.0 - p, -p))
}

// Tests of the state in a caller's buffer: no heap in the code under test (the
// test code itself uses std), so they run under every feature set.
// The repetitive controller's model-file params.
model_file_params! {
    use super::RepetitiveControl;

    /// `"RepetitiveControl"`: period, gain, `Q(z) = a/(z + b)` and leads.
    pub struct RcParams {
        /// Period N in samples.
        pub period: u64,
        /// RC gain.
        pub k_rc: f64,
        /// `(a, b)` of `Q(z) = a/(z + b)`.
        pub q: [f64; 2],
        /// Lead inside the loop, samples (default 0).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub m1: Option<u64>,
        /// Lead on the output, samples (default 0).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub m2: Option<u64>,
        /// The sample time the RC was designed for (optional).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub dt: Option<f64>,
    }

    impl PlainParams for RcParams {
        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let core = core(kind);
            let dt = match self.dt {
                Some(dt) => Some(SampleTime::check("dt", dt).map_err(&core)?),
                None => None,
            };
            let count = |name: &'static str, v: u64| {
                usize::try_from(v).map_err(|_| core(Error::TooLarge(name)))
            };
            let rc = RepetitiveControl::new(
                count("period", self.period)?,
                self.k_rc,
                (self.q[0], self.q[1]),
                count("m1", self.m1.unwrap_or(0))?,
                count("m2", self.m2.unwrap_or(0))?,
            )
            .map_err(&core)?;
            Ok(Model::RepetitiveControl(rc, dt))
        }
    }
}

#[cfg(test)]
mod ref_tests {
    use super::*;
    use proptest::prelude::*;
    use std::{vec, vec::Vec};

    fn run(rc: &RepetitiveControl, e: &[f64]) -> Vec<f64> {
        let mut ring = vec![f64::NAN; rc.ring_len() + 5];
        let mut s = rc.state_ref(&mut ring).unwrap();
        let mut o = vec![0.0; e.len()];
        rc.step_block_ref(&mut s, e, &mut o);
        o
    }

    /// The RC as a transfer function from e to its output, expanded by a slow
    /// explicit recursion with delays, independent of the ring buffer:
    /// `k z^m2 F / (1 - F)`, `F = Q z^m1 z^-N = a z^-L / (1 + b z^-1)`,
    /// `L = N - m1 + 1`, i.e.
    /// `o_k = -b o_{k-1} + a o_{k-L} + k a x_{k-L+m2}`.
    pub(super) fn reference(rc: &RepetitiveControl, x: &[f64]) -> Vec<f64> {
        let (a, b) = rc.q();
        let k = rc.k_rc();
        let l = rc.period() - rc.m1() + 1;
        let lag_in = l - rc.m2();
        let mut o = vec![0.0; x.len()];
        for i in 0..x.len() {
            let mut v = 0.0;
            if i >= 1 {
                v -= b * o[i - 1];
            }
            if i >= l {
                v += a * o[i - l];
            }
            if i >= lag_in {
                v += k * a * x[i - lag_in];
            }
            o[i] = v;
        }
        o
    }

    /// A way of running an RC from rest over a block: the buffer state here,
    /// the heap state in `tests`; both go through the checks below.
    pub(super) type Run = fn(&RepetitiveControl, &[f64]) -> Vec<f64>;

    /// The ideal generator's output at sample `k` for an impulse at 0
    /// (`N = 10`, `m2 = 3`, `k_rc = 0.5`): the impulse comes back every N
    /// samples, m2 early, with gain k_rc.
    pub(super) fn ideal_output(k: usize) -> f64 {
        if k >= 7 && (k - 7).is_multiple_of(10) {
            0.5
        } else {
            0.0
        }
    }

    /// Shan & Leang's RC (250 Hz Q at 10 kHz, N = 400, m1 = 6, m2 = 2): the
    /// impulse response of `run` is the series expansion.
    pub(super) fn check_impulse_response(run: Run) {
        let (a, b) = q_from_cutoff(250.0, 1e-4).unwrap();
        let rc = RepetitiveControl::new(400, 1.5, (a, b), 6, 2).unwrap();
        let mut e = vec![0.0; 2000];
        e[0] = 1.0;
        let got = run(&rc, &e);
        let want = reference(&rc, &e);
        // The first non-zero sample: N - m1 - m2 + 1 samples after the impulse.
        assert!(got[..393].iter().all(|&v| v == 0.0));
        assert!((got[393] - 1.5 * a).abs() < 1e-15);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
    }

    /// `((N, m1, m2), p, k_rc, x)`: an RC with `Q = (1 - p)/(z - p)` and an
    /// input for [`check_series`].
    pub(super) type SeriesCase = ((usize, usize, usize), f64, f64, Vec<f64>);

    pub(super) fn series_case() -> impl Strategy<Value = SeriesCase> {
        (
            (3usize..60, 0usize..8, 0usize..8),
            0.0f64..0.95,
            0.0f64..2.0,
            prop::collection::vec(-1.0f64..1.0, 1..300),
        )
    }

    /// `run` over `x` equals the series expansion.
    pub(super) fn check_series(
        run: Run,
        ((n, m1, m2), p, k, x): SeriesCase,
    ) -> core::result::Result<(), TestCaseError> {
        prop_assume!(n >= m1 + m2 + 2);
        let rc = RepetitiveControl::new(n, k, (1.0 - p, -p), m1, m2).unwrap();
        let got = run(&rc, &x);
        let want = reference(&rc, &x);
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((g - w).abs() <= 1e-9 * (1.0 + w.abs()), "{} vs {}", g, w);
        }
        Ok(())
    }

    #[test]
    fn ideal_generator_repeats_every_period_in_a_static_buffer() {
        // Q = z^-1 (a = 1, b = 0) and m1 = 1 cancel: A/E = z^-N / (1 - z^-N).
        // An impulse comes back every N samples, m2 early, with gain k_rc.
        let rc = RepetitiveControl::new(10, 0.5, (1.0, 0.0), 1, 3).unwrap();
        let mut ring = [f64::NAN; 16];
        let mut s = rc.state_ref(&mut ring).unwrap();
        assert_eq!(s.ring_len(), 10);
        for k in 0..40 {
            let e = if k == 0 { 1.0 } else { 0.0 };
            assert_eq!(rc.step_ref(&mut s, e), ideal_output(k), "sample {k}");
        }
        // After 40 samples the head is back at 0: the line holds W = E + A,
        // whose impulse went round four times (A = 1 at samples 10, 20, 30).
        let (old, new) = s.delay_line();
        assert_eq!((old.len(), new.len()), (10, 0));
        assert_eq!(old[0], 1.0, "the impulse re-entered at sample 30");
        assert!(old[1..].iter().all(|&w| w == 0.0));
        // Only the first ring_len values of the buffer are used.
        assert!(ring[10..].iter().all(|w| w.is_nan()));
    }

    #[test]
    fn impulse_response_equals_series_expansion() {
        check_impulse_response(run);
    }

    #[test]
    fn buffer_checks_and_foreign_states() {
        let a = RepetitiveControl::new(20, 1.0, (0.2, -0.8), 2, 0).unwrap();
        let b = RepetitiveControl::new(30, 1.0, (0.2, -0.8), 2, 0).unwrap();
        let mut short = [0.0; 18];
        assert_eq!(
            a.state_ref(&mut short).unwrap_err(),
            Error::LengthMismatch("ring")
        );
        let mut ring = [0.0; 29];
        let mut s = b.state_ref(&mut ring).unwrap();
        assert!(a.step_ref(&mut s, 1.0).is_nan());
        a.reset_ref(&mut s);
        assert!(a.step_ref(&mut s, 1.0).is_nan(), "reset keeps the length");
        assert!(b.step_ref(&mut s, 1.0).is_finite());
        b.step_ref(&mut s, 2.0);
        b.reset_ref(&mut s);
        let (old, new) = s.delay_line();
        assert!(old.iter().chain(new).all(|&w| w == 0.0));
        assert_eq!(new.len(), 0, "head back at 0");
    }

    proptest! {
        #[test]
        fn response_equals_series_expansion(case in series_case()) {
            check_series(run, case)?;
        }
    }
}

/// Tests of the heap state form.
#[cfg(all(test, feature = "alloc"))]
mod tests {
    use super::ref_tests::{check_impulse_response, check_series, ideal_output, series_case};
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    fn run(rc: &RepetitiveControl, e: &[f64]) -> Vec<f64> {
        let mut s = rc.state();
        let mut o = vec![0.0; e.len()];
        rc.step_block(&mut s, e, &mut o);
        o
    }

    #[test]
    fn ideal_generator_repeats_every_period() {
        // Q = z^-1 (a = 1, b = 0) and m1 = 1 cancel: A/E = z^-N / (1 - z^-N).
        // An impulse comes back every N samples, m2 early, with gain k_rc.
        let rc = RepetitiveControl::new(10, 0.5, (1.0, 0.0), 1, 3).unwrap();
        let mut e = vec![0.0; 40];
        e[0] = 1.0;
        let o = run(&rc, &e);
        for (k, &v) in o.iter().enumerate() {
            assert_eq!(v, ideal_output(k), "sample {k}");
        }
    }

    #[test]
    fn impulse_response_equals_series_expansion() {
        check_impulse_response(run);
    }

    #[test]
    fn q_helper_meets_its_specification() {
        let (a, b) = q_from_cutoff(250.0, 1e-4).unwrap();
        assert!((a + b.abs() - 1.0).abs() < 1e-15);
        assert!((a / (1.0 + b) - 1.0).abs() < 1e-12, "unit DC gain");
        assert!((b + 0.854_92).abs() < 1e-5);
        // |Q(e^jw)|^2 at the cut-off is one half.
        let w = 2.0 * core::f64::consts::PI * 250.0 * 1e-4;
        let (re, im) = (libm::cos(w) + b, libm::sin(w));
        let mag2 = a * a / (re * re + im * im);
        assert!((mag2 - 0.5).abs() < 1e-12);
        assert_eq!(
            q_from_cutoff(5000.0, 1e-4),
            Err(Error::OutOfRange("cutoff"))
        );
        assert_eq!(q_from_cutoff(0.0, 1e-4), Err(Error::NotPositive("cutoff")));
        assert_eq!(q_from_cutoff(10.0, 0.0), Err(Error::NotPositive("dt")));
    }

    #[test]
    fn rejects_bad_parameters() {
        let q = (0.2, -0.8);
        assert_eq!(
            RepetitiveControl::new(7, 1.0, q, 6, 0).map_err(|e| e.parameter()),
            Err("period")
        );
        assert!(RepetitiveControl::new(8, 1.0, q, 6, 0).is_ok());
        assert_eq!(
            RepetitiveControl::new(10, 1.0, q, 6, 3).map_err(|e| e.parameter()),
            Err("period")
        );
        assert_eq!(
            RepetitiveControl::new(10, 1.0, q, 20, 0).map_err(|e| e.parameter()),
            Err("period")
        );
        assert_eq!(
            RepetitiveControl::new(10, 1.0, (0.5, 0.6), 0, 0).map_err(|e| e.parameter()),
            Err("q")
        );
        assert_eq!(
            RepetitiveControl::new(10, 1.0, (0.0, 1.0), 0, 0).map_err(|e| e.parameter()),
            Err("q")
        );
        assert_eq!(
            RepetitiveControl::new(10, 1.0, (f64::NAN, 0.0), 0, 0),
            Err(Error::NonFinite("q"))
        );
        assert_eq!(
            RepetitiveControl::new(10, -1.0, q, 0, 0),
            Err(Error::Negative("k_rc"))
        );
        assert_eq!(
            RepetitiveControl::new(10, f64::INFINITY, q, 0, 0),
            Err(Error::NonFinite("k_rc"))
        );
        assert_eq!(
            RepetitiveControl::new(MAX_PERIOD + 1, 1.0, q, 0, 0),
            Err(Error::AtMost("period", MAX_PERIOD, "samples"))
        );
        assert_eq!(
            RepetitiveControl::new(usize::MAX, 1.0, q, usize::MAX, usize::MAX),
            Err(Error::AtMost("period", MAX_PERIOD, "samples"))
        );
    }

    /// An RC with `N < 40` and leads below 4, and an input.
    fn small_rc() -> impl Strategy<Value = (RepetitiveControl, Vec<f64>)> {
        let parts = (0usize..4, 0usize..4, 3usize..40);
        let x = prop::collection::vec(-1.0f64..1.0, 1..120);
        (parts, x).prop_filter_map("N >= m1 + m2 + 2", |((m1, m2, n), x)| {
            let rc = RepetitiveControl::new(n, 1.3, (0.3, -0.7), m1, m2).ok()?;
            Some((rc, x))
        })
    }

    #[test]
    fn foreign_state_gives_nan() {
        let a = RepetitiveControl::new(20, 1.0, (0.2, -0.8), 2, 0).unwrap();
        let b = RepetitiveControl::new(30, 1.0, (0.2, -0.8), 2, 0).unwrap();
        let mut s = b.state();
        assert!(a.step(&mut s, 1.0).is_nan());
        a.reset(&mut s);
        assert_eq!(s, a.state());
        assert!(a.step(&mut s, 1.0).is_finite());
    }

    proptest! {
        #[test]
        fn response_equals_series_expansion(case in series_case()) {
            check_series(run, case)?;
        }

        #[test]
        fn buffer_state_equals_heap_state_bitwise((rc, x) in small_rc()) {
            let heap = run(&rc, &x);
            let mut ring = vec![0.0; rc.ring_len()];
            let mut s = rc.state_ref(&mut ring).unwrap();
            let buf: Vec<f64> = x.iter().map(|&v| rc.step_ref(&mut s, v)).collect();
            use crate::operator::bits;
            prop_assert_eq!(bits(&heap), bits(&buf));
            let mut h = rc.state();
            rc.step_block(&mut h, &x, &mut vec![0.0; x.len()]);
            let (old, new) = s.delay_line();
            prop_assert_eq!(h.delay_line(), [old, new].concat());
        }

        #[test]
        fn block_equals_steps((rc, x) in small_rc()) {
            let mut s = rc.state();
            let stepped: Vec<f64> = x.iter().map(|&v| rc.step(&mut s, v)).collect();
            prop_assert_eq!(stepped, run(&rc, &x));
        }
    }
}
