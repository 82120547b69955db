//! The controller a user deploys: feedback (PID and repetitive control) on the
//! tracking error, a hysteresis compensator as feedforward, command limits
//! with anti-windup, in one object that one model file holds.
//!
//! ```text
//!  r_ahead ───────────────────────────► H^-1 ──── u_ff ──┐
//!                                                         ▼
//!  r ──►(+)── e ─► F ─ x ─┬──────►(+)── PID ── u_fb ──►(+)──► clamp ──► u
//!   y ──►(-)              └─► RC ──┘                     [u_min, u_max]
//! ```
//!
//! At sample `k`, with the reference `r_k` (where the stage should be now),
//! the measurement `y_k` and the reference `delay` samples ahead,
//! `r_ahead_k = r_{k+delay}` when the caller knows it (`r_k` otherwise):
//!
//! ```text
//! e_k   = r_k - y_k
//! x_k   = F(e)_k                        (the feedback filters; x = e without)
//! c_k   = RC(x)_k                       (strictly causal: earlier errors only)
//! u_ff  = H^-1(r_ahead_k)               (the compensator's own state advances)
//! u_fb  = PID(x_k + c_k)                (Shan & Leang's Gc(z))
//! u_k   = clamp(u_ff + u_fb, u_min, u_max)
//! ```
//!
//! The feedback filters `F` ([`Controller::with_filters`]) are blocks of any
//! linear kind in series, on the error before the RC and the PID: where a
//! notch that keeps the loop off a resonance belongs. The anti-windup below
//! judges with `x`.
//!
//! # Damping loop
//! A damping loop `D` ([`Controller::with_damping`], linear blocks in
//! series, e.g. a positive-position-feedback filter) runs on the raw error
//! and adds to the compensator's input:
//!
//! ```text
//! d_k   = D(e)_k
//! u_ff  = H^-1(r_ahead_k + d_k)          (H^-1(ff[k mod N] + d_k) with a feedforward)
//! ```
//!
//! through the compensator, so that the hysteresis is compensated on this
//! path too and, with `H^-1` exact, the stage's linear part `G` sees the
//! loop `1 + G D` whatever the hysteresis slope: the inner loop that
//! damps a resonance. The feedforward still inverts `G` alone: with
//! `v = R / G` at a harmonic, `v + D e` is the inversion of the damped
//! plant `G / (1 + G D)` rewritten on the error. Without a compensator
//! `d_k` adds to the command; with the compensator on the command (Shan &
//! Leang's Fig. 2(b)) to the PID's output before it.
//!
//! Without an RC `c_k = 0`; without a compensator `u_ff = 0`; without limits
//! nothing is clamped and the feedback is exactly the linear `Gc(z)` (with
//! the RC, Shan & Leang's Fig. 1(a)).
//!
//! # Periodic feedforward
//! For a periodic scan the controller can hold one period of a feedforward
//! sequence `ff` of `N` samples ([`Controller::with_feedforward`]), played
//! back by sample count: a counter `k` in the state, at 0 after a reset,
//! advanced (modulo `N`) by every accepted sample, so that the compensator
//! takes `ff[k mod N]` in place of the previewed reference:
//!
//! ```text
//! u_ff = H^-1(ff[k mod N])              (ff[k mod N] without a compensator)
//! u_k  = clamp(u_ff + PID(x_k + c_k), u_min, u_max)
//! ```
//!
//! `ff` is in the compensator's input units (the reference's: the wanted
//! output of the hysteresis, which the stage's linear dynamics then turn
//! into the position), or in command units without a compensator. It
//! replaces the preview: a design that inverts the stage's dynamics,
//! delay included, already leads the reference by the delay, so `r_ahead`
//! is not read. Sample 0 of `ff` belongs to the first sample after a
//! reset: the caller starts the scan's period there. A refused sample does
//! not advance the counter; a re-zeroed controller maps `ff` through its
//! shifted compensator as it maps a reference. Only with the compensator
//! on the reference.
//!
//! # Preview filter (general references)
//! For references known some samples ahead but not periodic, the controller
//! can hold a preview filter ([`Controller::with_preview_filter`]): FIR taps
//! `h_m` over the references from `past` samples back to `ahead` samples
//! ahead, a stable (non-causal) inversion of the stage's dynamics that the
//! design computes. [`Controller::step_window`] takes the window
//! `w_j = r_{k+j}`, `j = 0..=ahead`, and feeds the compensator
//!
//! ```text
//! v_k = sum_{m=0}^{past+ahead} h_m r_{k+m-past}
//! ```
//!
//! in place of `r_ahead`, the past references from the state (each accepted
//! sample, of any step form, records its `r`). A refused sample records
//! nothing.
//!
//! # Structure
//! Where the compensator sits is data ([`CompensatorAt`]): on the reference,
//! as above (the deployed controller), or on the command, between the PID and
//! the plant as in Shan & Leang's Fig. 2(b), `u_k = H^-1(PID(e_k + c_k))`
//! (no command limits there; the PID's own limits apply). This step is the
//! only feedback step of the crate: the simulated loop
//! ([`crate::closed_loop::ClosedLoop`]) runs it against a plant model.
//!
//! # Several axes
//! The step takes one reference, one measurement and one state and returns
//! one command; parameters and state are apart. A multi-axis controller is an
//! array of these, one per actuator, with one state each, stepped axis by
//! axis on decoupled samples: [`crate::mimo::MimoController`] applies its
//! decoupling matrix `M` to the reference and the measurement (`M r`, `M y`)
//! and runs this step on each axis's row, so there is no second feedback
//! step.
//!
//! # Preview
//! The compensator maps a wanted position to a command, and the stage answers
//! `delay` samples late. Fed with `r_{k+delay}`, the command leads the
//! reference by the delay, so the position arrives on time. The block form
//! [`Controller::run`] takes the whole reference and does this itself
//! (`r_ahead_k = r_{min(k + delay, n - 1)}`: the last sample of the block is
//! held at its end).
//!
//! # Anti-windup
//! With limits the command is clamped to `[u_min, u_max]`, and two memories
//! are kept from winding up while it is:
//! - the PID's integrator uses *conditional integration*: at a sample where
//!   the unclamped command `u_ff + u_fb` is above `u_max` (or the PID's own
//!   upper limit) and `Ki (e + c) > 0`, or below `u_min` and `Ki (e + c) < 0`,
//!   the integral keeps its previous value ([`Pid::step_offset`]);
//! - the RC's memory uses the same rule: at such a sample (judged with the
//!   error `e` and the sign of the PID's low-frequency gain, `Ki`, or `Kp`
//!   when `Ki = 0`), the delay line stores `W_k = A_k` instead of
//!   `e_k + A_k`, i.e. the period's memory is carried on (through `Q`) but
//!   does not learn an error that the actuator cannot remove.
//!
//! Both leave saturation as soon as the error turns back.
//!
//! # State
//! Parameters are immutable; [`ControllerState`] holds the PID's integral
//! and previous error, the RC's delay line and the compensator's state,
//! allocated once by [`Controller::state`]. [`Controller::step`] and
//! [`Controller::run`] never allocate.
use alloc::vec::Vec;

use crate::error::{check_finite, Error, Result};
use crate::operator::Operator;
use crate::pid::{Pid, PidState};
use crate::repetitive::{RcMark, RcState, RepetitiveControl};
use crate::AnyOperator;

/// Longest delay (preview) a controller takes, in samples (2^24, about 28 min
/// at 10 kHz); model files state delays up to the same.
pub const MAX_DELAY: usize = 1 << 24;

/// Most feedback filters a controller takes.
pub const MAX_FILTERS: usize = 16;

/// Longest period of feedforward a controller takes, in samples (2^20, about
/// 52 s at 20 kHz); model files hold periods up to the same.
pub const MAX_FEEDFORWARD: usize = 1 << 20;

/// Most taps of a preview filter (its past and future references together).
pub const MAX_PREVIEW_TAPS: usize = 1 << 12;

/// A deployable controller (immutable once built): PID, optional RC, optional
/// feedforward compensator, sample time, delay and command limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    pid: Pid,
    rc: Option<RepetitiveControl>,
    compensator: Option<AnyOperator>,
    dt: f64,
    delay: usize,
    lo: f64,
    hi: f64,
    /// Sign of the PID's low-frequency gain (`Ki`, or `Kp` when `Ki = 0`):
    /// the direction an error moves the command in.
    gain: f64,
    /// The compensator's state length (0 without one), checked per step.
    ff_len: usize,
    /// Where the compensator acts.
    at: CompensatorAt,
    /// The feedback filters on the error, first to last (linear kinds),
    /// then the damping loop's blocks: one list, so that one state vector
    /// and one check serve both.
    filters: Vec<AnyOperator>,
    /// How many of `filters` are feedback filters (the rest: the damping
    /// loop).
    series: usize,
    /// Their states' total length.
    filt_len: usize,
    /// The feedback filters' part of it.
    series_len: usize,
    /// What replaces the previewed reference as the compensator's input, if
    /// anything (boxed: rarely present, and it keeps the controller small).
    input: Option<alloc::boxed::Box<Input>>,
}

/// The compensator's input in place of the previewed reference.
#[derive(Debug, Clone, PartialEq)]
enum Input {
    /// One period of feedforward, played back by sample count.
    Feedforward(Vec<f64>),
    /// A preview filter: its taps, oldest reference first, and how many of
    /// them weigh past references.
    Preview(Vec<f64>, usize),
}

/// Where a [`Controller`]'s compensator acts: the controller's structure as
/// data, one controller for the deployed form and for Shan & Leang's loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CompensatorAt {
    /// On the (previewed) reference, its output added to the feedback:
    /// `u = clamp(H^-1(r_ahead) + PID(e + c))`, the deployed controller.
    #[default]
    Reference,
    /// On the feedback's output, between the PID and the plant:
    /// `u = H^-1(PID(e + c))`, the loop of Shan & Leang Fig. 2(b). Takes no
    /// command limits (the PID's own limits still apply to its output).
    Command,
}

/// The state of a [`Controller`]: made by [`Controller::state`], advanced by
/// [`Controller::step`] and [`Controller::run`]. Two states are equal when
/// the controller's memories are (the scratch that undoes a refused sample
/// is not compared).
#[derive(Debug, Clone, Default)]
pub struct ControllerState {
    pid: PidState,
    rc: Option<RcState>,
    ff: Vec<f64>,
    filt: Vec<f64>,
    /// The sample of the feedforward's period the next sample plays (0
    /// without a feedforward).
    tick: usize,
    /// The preview filter's past references, newest first (empty without
    /// one).
    past: Vec<f64>,
    /// What undoes a refused sample or block ([`Controller::keep`]): a copy
    /// of the compensator's and the filters' states, then the RC's delay-line
    /// values the samples overwrite.
    spare: Vec<f64>,
}

impl PartialEq for ControllerState {
    fn eq(&self, other: &Self) -> bool {
        self.pid == other.pid
            && self.rc == other.rc
            && self.ff == other.ff
            && self.filt == other.filt
            && self.tick == other.tick
            && self.past == other.past
    }
}

/// What [`Controller::keep`] saved besides the scratch of the state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kept {
    pid: PidState,
    rc: Option<RcMark>,
    tick: usize,
}

/// The refusals of a sample whose command or state would not be finite,
/// naming the first block in signal order that produced a non-finite value.
const REFUSED_ERROR: Error = Error::Expected(
    "error",
    "a tracking error reference - measurement within the range of a double; \
     the sample is refused and the state is unchanged",
);
const REFUSED_FILTERS: Error = Error::Expected(
    "filters",
    "a finite output of the feedback filters (this sample overflows them); \
     the sample is refused and the state is unchanged",
);
const REFUSED_DAMPING: Error = Error::Expected(
    "damping",
    "a finite output of the damping loop (this sample overflows it); \
     the sample is refused and the state is unchanged",
);
const REFUSED_RC: Error = Error::Expected(
    "rc",
    "a finite output and memory of the repetitive controller (this sample overflows them); \
     the sample is refused and the state is unchanged",
);
const REFUSED_COMPENSATOR: Error = Error::Expected(
    "compensator",
    "a finite command from the compensator (this reference is outside its input range, \
     or its command overflows); the sample is refused and the state is unchanged",
);
const REFUSED_PID: Error = Error::Expected(
    "pid",
    "a finite output and state of the PID (this sample overflows its integral or its \
     command); the sample is refused and the state is unchanged",
);

impl ControllerState {
    /// The PID's integral and previous error.
    pub fn pid(&self) -> PidState {
        self.pid
    }
    /// The compensator's state vector (empty without one).
    pub fn compensator(&self) -> &[f64] {
        &self.ff
    }
    /// The sample of the feedforward's period that the next sample plays
    /// (0 without a feedforward).
    pub fn feedforward_position(&self) -> usize {
        self.tick
    }
}

impl Controller {
    /// Build a controller.
    ///
    /// * `dt` (s) finite and `> 0` (`NonFinite`/`NotPositive("dt")`);
    /// * `delay` at most [`MAX_DELAY`] (`AtMost("delay", ..)`);
    /// * `u_min`, `u_max`: the command limits, `-inf`/`inf` for an open side,
    ///   neither NaN (`NonFinite`), `u_min < u_max` (`Expected("u_max", ..)`).
    pub fn new(
        pid: Pid,
        rc: Option<RepetitiveControl>,
        compensator: Option<AnyOperator>,
        dt: f64,
        delay: usize,
        u_min: f64,
        u_max: f64,
    ) -> Result<Self> {
        crate::error::check_finite1("dt", dt)?;
        if dt <= 0.0 {
            return Err(Error::NotPositive("dt"));
        }
        if delay > MAX_DELAY {
            return Err(Error::AtMost("delay", MAX_DELAY, "samples"));
        }
        if u_min.is_nan() || u_min == f64::INFINITY {
            return Err(Error::NonFinite("u_min"));
        }
        if u_max.is_nan() || u_max == f64::NEG_INFINITY {
            return Err(Error::NonFinite("u_max"));
        }
        if u_min >= u_max {
            return Err(Error::Expected("u_max", "u_min < u_max"));
        }
        let gain = if pid.ki() != 0.0 { pid.ki() } else { pid.kp() };
        let ff_len = compensator.as_ref().map_or(0, |c| c.state_len());
        Ok(Controller {
            pid,
            rc,
            compensator,
            dt,
            delay,
            lo: u_min,
            hi: u_max,
            gain: if gain > 0.0 {
                1.0
            } else if gain < 0.0 {
                -1.0
            } else {
                0.0
            },
            ff_len,
            at: CompensatorAt::Reference,
            filters: Vec::new(),
            series: 0,
            filt_len: 0,
            series_len: 0,
            input: None,
        })
    }

    /// The same controller with `filters` on its feedback path: blocks of
    /// linear kinds ([`AnyOperator::is_linear`], e.g. a notch
    /// [`crate::biquad::Biquad`]), run in order on the tracking error before
    /// the RC and the PID (`Expected("filters", ..)` for a kind that is not
    /// linear; at most [`MAX_FILTERS`], `AtMost("filters", ..)`).
    pub fn with_filters(self, filters: Vec<AnyOperator>) -> Result<Self> {
        linear_blocks("filters", &filters)?;
        let series = filters.len();
        let damping = self.damping().to_vec();
        Ok(self.with_blocks(filters, series, damping))
    }

    /// The same controller with the damping loop `damping` (module docs,
    /// "Damping loop"): blocks of linear kinds run in order on the raw
    /// error, their output added to the compensator's input; the same
    /// checks as [`Controller::with_filters`], naming `damping`.
    pub fn with_damping(self, damping: Vec<AnyOperator>) -> Result<Self> {
        linear_blocks("damping", &damping)?;
        let filters = self.filters().to_vec();
        let series = filters.len();
        Ok(self.with_blocks(filters, series, damping))
    }

    /// The controller with `filters` then `damping` as its blocks.
    fn with_blocks(
        self,
        mut filters: Vec<AnyOperator>,
        series: usize,
        damping: Vec<AnyOperator>,
    ) -> Self {
        filters.extend(damping);
        let lens = filters.iter().map(|f| f.state_len());
        let series_len = lens.clone().take(series).sum();
        let filt_len = lens.sum();
        Controller {
            filters,
            series,
            filt_len,
            series_len,
            ..self
        }
    }

    /// The feedback filters, first to last (empty without any).
    pub fn filters(&self) -> &[AnyOperator] {
        &self.filters[..self.series]
    }

    /// The damping loop's blocks, first to last (empty without one).
    pub fn damping(&self) -> &[AnyOperator] {
        &self.filters[self.series..]
    }

    /// Whether the controller has feedback filters or a damping loop (a
    /// loop without either may skip their branch).
    pub(crate) fn has_blocks(&self) -> bool {
        !self.filters.is_empty()
    }

    /// The same controller with one period of feedforward, played back by
    /// sample count in place of the previewed reference (see the module's
    /// "Periodic feedforward"). `feedforward` holds 1 to
    /// [`MAX_FEEDFORWARD`] finite samples (`Empty`, `AtMost`,
    /// `NonFinite("feedforward")`); the compensator must act on the
    /// reference (`Expected("feedforward", ..)` otherwise).
    pub fn with_feedforward(self, feedforward: Vec<f64>) -> Result<Self> {
        if feedforward.is_empty() {
            return Err(Error::Empty("feedforward"));
        }
        if feedforward.len() > MAX_FEEDFORWARD {
            return Err(Error::AtMost("feedforward", MAX_FEEDFORWARD, "samples"));
        }
        check_finite("feedforward", &feedforward)?;
        if self.at != CompensatorAt::Reference {
            return Err(Error::Expected(
                "feedforward",
                "the compensator on the reference (a feedforward replaces the reference it takes)",
            ));
        }
        if self.preview_filter().is_some() {
            return Err(Error::Expected(
                "feedforward",
                "a controller without a preview filter (each replaces the compensator's input)",
            ));
        }
        Ok(Controller {
            input: Some(alloc::boxed::Box::new(Input::Feedforward(feedforward))),
            ..self
        })
    }

    /// The same controller with a preview filter (see the module's "Preview
    /// filter"): `taps` (1 to [`MAX_PREVIEW_TAPS`] finite values, `Empty`,
    /// `AtMost`, `NonFinite("preview_taps")`) weigh the references from
    /// `past` samples back (`taps[0]`) to `taps.len() - 1 - past` ahead
    /// (`past < taps.len()`, `Expected("preview_past", ..)`). The compensator
    /// must act on the reference and there is no feedforward
    /// (`Expected("preview_taps", ..)`).
    pub fn with_preview_filter(self, taps: Vec<f64>, past: usize) -> Result<Self> {
        if taps.is_empty() {
            return Err(Error::Empty("preview_taps"));
        }
        if taps.len() > MAX_PREVIEW_TAPS {
            return Err(Error::AtMost("preview_taps", MAX_PREVIEW_TAPS, "taps"));
        }
        check_finite("preview_taps", &taps)?;
        if past >= taps.len() {
            return Err(Error::Expected(
                "preview_past",
                "fewer past taps than taps (at least the current reference's tap)",
            ));
        }
        if self.at != CompensatorAt::Reference || !self.feedforward().is_empty() {
            return Err(Error::Expected(
                "preview_taps",
                "the compensator on the reference and no feedforward (each replaces its input)",
            ));
        }
        Ok(Controller {
            input: Some(alloc::boxed::Box::new(Input::Preview(taps, past))),
            ..self
        })
    }

    /// The preview filter's taps (oldest reference first) and how many weigh
    /// past references, if any.
    pub fn preview_filter(&self) -> Option<(&[f64], usize)> {
        match self.input.as_deref() {
            Some(Input::Preview(t, p)) => Some((t.as_slice(), *p)),
            _ => None,
        }
    }

    /// The references [`Controller::step_window`] takes: the current one and
    /// those the preview filter looks ahead to (0 without a preview filter).
    pub fn window_len(&self) -> usize {
        self.preview_filter().map_or(0, |(t, p)| t.len() - p)
    }

    /// How many past references the state keeps.
    fn past_len(&self) -> usize {
        self.preview_filter().map_or(0, |(_, p)| p)
    }

    /// The period of feedforward (empty without one).
    pub fn feedforward(&self) -> &[f64] {
        match self.input.as_deref() {
            Some(Input::Feedforward(ff)) => ff,
            _ => &[],
        }
    }

    /// The same controller with its compensator at `at`.
    /// [`CompensatorAt::Command`] takes no command limits
    /// (`Expected("u_min", ..)` when either is finite).
    pub fn with_compensator_at(self, at: CompensatorAt) -> Result<Self> {
        if at == CompensatorAt::Command && self.preview_filter().is_some() {
            return Err(Error::Expected(
                "preview_taps",
                "the compensator on the reference (a preview filter replaces the reference it takes)",
            ));
        }
        if at == CompensatorAt::Command && !self.feedforward().is_empty() {
            return Err(Error::Expected(
                "feedforward",
                "the compensator on the reference (a feedforward replaces the reference it takes)",
            ));
        }
        if at == CompensatorAt::Command && (self.lo.is_finite() || self.hi.is_finite()) {
            return Err(Error::Expected(
                "u_min",
                "no command limits (u_min = -inf, u_max = inf) with the compensator on the command",
            ));
        }
        Ok(Controller { at, ..self })
    }

    /// The same controller re-zeroed at start-up: `y_rest` is the position
    /// measured at rest with the command `u_rest` (0 when the stage is just
    /// powered), and the compensator's input is shifted by the distance from
    /// the rest position its model predicts
    /// ([`crate::series::rezero_compensator`]), so that it maps a reference
    /// measured from the sensor's new zero to the command that reaches it.
    /// The feedback takes the measurement as it is (reference and
    /// measurement share the sensor's zero). The state's layout is unchanged
    /// (the shift is a memoryless block), so a running state carries over.
    /// `Expected("compensator", ..)` without a compensator, `NonFinite`
    /// naming `y_rest` or `u_rest`, and the errors of the re-zeroing.
    pub fn rezeroed(&self, y_rest: f64, u_rest: f64) -> Result<Controller> {
        let Some(comp) = &self.compensator else {
            return Err(Error::Expected(
                "compensator",
                "a controller with a compensator to re-zero (without one, the feedback takes \
                 the measurement as it is and has no zero of its own)",
            ));
        };
        let comp = crate::series::rezero_compensator(comp, y_rest, u_rest)?;
        if comp.state_len() != self.ff_len {
            return Err(Error::BadState("compensator"));
        }
        Ok(Controller {
            compensator: Some(comp),
            ..self.clone()
        })
    }

    /// Where the compensator acts.
    pub fn compensator_at(&self) -> CompensatorAt {
        self.at
    }

    /// The PID.
    pub fn pid(&self) -> &Pid {
        &self.pid
    }
    /// The repetitive controller, if any.
    pub fn rc(&self) -> Option<&RepetitiveControl> {
        self.rc.as_ref()
    }
    /// The feedforward compensator, if any.
    pub fn compensator(&self) -> Option<&AnyOperator> {
        self.compensator.as_ref()
    }
    /// The sample time, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The plant's delay in samples (the preview of the block form).
    pub fn delay(&self) -> usize {
        self.delay
    }
    /// The command limits `(u_min, u_max)`, infinite for an open side.
    pub fn limits(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }

    /// A state at rest (allocates the RC's delay line and the compensator's
    /// state once).
    pub fn state(&self) -> ControllerState {
        let mut s = ControllerState {
            pid: PidState::default(),
            rc: self.rc.as_ref().map(|rc| rc.state()),
            ff: alloc::vec![0.0; self.ff_len],
            filt: alloc::vec![0.0; self.filt_len],
            tick: 0,
            past: alloc::vec![0.0; self.past_len()],
            spare: alloc::vec![0.0; self.spare_len()],
        };
        self.reset(&mut s);
        s
    }

    /// Return a state to rest (no allocation when it belongs to this
    /// controller).
    pub fn reset(&self, s: &mut ControllerState) {
        s.pid = PidState::default();
        s.tick = 0;
        s.past.clear();
        s.past.resize(self.past_len(), 0.0);
        match (&self.rc, &mut s.rc) {
            (Some(rc), Some(st)) => rc.reset(st),
            (Some(rc), none) => *none = Some(rc.state()),
            (None, st) => *st = None,
        }
        s.ff.resize(self.ff_len, 0.0);
        if let Some(c) = &self.compensator {
            c.init_state(&mut s.ff);
        }
        s.filt.resize(self.filt_len, 0.0);
        s.spare.resize(self.spare_len(), 0.0);
        let mut at = 0;
        for f in &self.filters {
            let n = f.state_len();
            f.init_state(&mut s.filt[at..at + n]);
            at += n;
        }
    }

    /// The feedback filters run on the error `e` (their states in `state`).
    #[inline(always)]
    fn filtered(&self, state: &mut [f64], e: f64) -> f64 {
        let (series, _) = state.split_at_mut(self.series_len.min(state.len()));
        chain(self.filters(), series, e)
    }

    /// The damping loop run on the error `e` (its states after the
    /// filters' in `state`).
    #[inline(always)]
    fn damped(&self, state: &mut [f64], e: f64) -> f64 {
        let (_, damping) = state.split_at_mut(self.series_len.min(state.len()));
        chain(self.damping(), damping, e)
    }

    /// Whether `s` has the shape of this controller's states.
    #[inline]
    pub(crate) fn fits(&self, s: &ControllerState) -> bool {
        let rc_ok = match (&self.rc, &s.rc) {
            (Some(rc), Some(st)) => st.ring_len() == rc.ring_len(),
            (None, None) => true,
            _ => false,
        };
        rc_ok
            && (s.tick < self.feedforward().len() || s.tick == 0)
            && s.past.len() == self.past_len()
            && s.ff.len() == self.ff_len
            && s.filt.len() == self.filt_len
            && s.spare.len() == self.spare_len()
    }

    /// The length of a state's scratch: the compensator's and the filters'
    /// states, the past references and the RC's delay line.
    fn spare_len(&self) -> usize {
        self.ff_len
            + self.filt_len
            + self.past_len()
            + self.rc.as_ref().map_or(0, |rc| rc.ring_len())
    }

    /// Save what the next `n` samples change, so that [`Controller::restore`]
    /// undoes them: the PID's and the RC's taps (returned), the compensator's
    /// and the filters' states and the RC's delay-line values those samples
    /// overwrite (at most `n`) into the state's scratch. A copy of small
    /// state, never of the whole delay line; no allocation.
    #[inline(always)]
    pub(crate) fn keep(&self, s: &mut ControllerState, n: usize) -> Kept {
        let at = self.ff_len.min(s.spare.len());
        let (ff, rest) = s.spare.split_at_mut(at);
        ff.copy_from_slice(&s.ff[..ff.len()]);
        let (filt, rest) = rest.split_at_mut(self.filt_len.min(rest.len()));
        filt.copy_from_slice(&s.filt[..filt.len()]);
        let (past, ring) = rest.split_at_mut(s.past.len().min(rest.len()));
        past.copy_from_slice(&s.past[..past.len()]);
        Kept {
            pid: s.pid,
            tick: s.tick,
            rc: match (&self.rc, &s.rc) {
                (Some(rc), Some(st)) => Some(rc.keep(st, n, ring)),
                _ => None,
            },
        }
    }

    /// Undo every sample since [`Controller::keep`] made `kept`.
    #[cold]
    pub(crate) fn restore(&self, s: &mut ControllerState, kept: Kept) {
        s.pid = kept.pid;
        s.tick = kept.tick;
        let (ff, rest) = s.spare.split_at(self.ff_len.min(s.spare.len()));
        s.ff[..ff.len()].copy_from_slice(ff);
        let (filt, rest) = rest.split_at(self.filt_len.min(rest.len()));
        s.filt[..filt.len()].copy_from_slice(filt);
        let (past, ring) = rest.split_at(s.past.len().min(rest.len()));
        s.past[..past.len()].copy_from_slice(past);
        if let (Some(rc), Some(st), Some(mark)) = (&self.rc, &mut s.rc, kept.rc) {
            rc.restore(st, mark, ring);
        }
    }

    /// `None` when a sample that gave command `u` (and `mid`, the
    /// compensator's output on the reference or the PID's output on the
    /// command) left everything finite; else the refusal naming the first
    /// block in signal order that did not.
    #[inline(always)]
    fn refused(&self, s: &ControllerState, u: f64, mid: f64) -> Option<Error> {
        let pid = s.pid.integral.is_finite() & s.pid.prev_error.is_finite();
        let rc = match (&self.rc, &s.rc) {
            (Some(rc), Some(st)) => rc.stepped_finite(st),
            _ => true,
        };
        let filt = s.filt.iter().fold(true, |ok, v| ok & v.is_finite());
        if u.is_finite() & mid.is_finite() & pid & rc & filt {
            return None;
        }
        let (series, _) = s.filt.split_at(self.series_len.min(s.filt.len()));
        let series_ok = series.iter().all(|v| v.is_finite());
        Some(if !series_ok {
            REFUSED_FILTERS
        } else if !filt {
            REFUSED_DAMPING
        } else if !rc {
            REFUSED_RC
        } else {
            match self.at {
                CompensatorAt::Reference if !mid.is_finite() => REFUSED_COMPENSATOR,
                CompensatorAt::Reference => REFUSED_PID,
                CompensatorAt::Command if pid && mid.is_finite() => REFUSED_COMPENSATOR,
                CompensatorAt::Command => REFUSED_PID,
            }
        })
    }

    /// One sample: the command for reference `r` and measurement `y`, with
    /// `r_ahead` the reference `delay` samples ahead, or NaN when the caller
    /// does not know it (then the compensator acts on `r`). With a
    /// feedforward the compensator takes its next sample instead (`r_ahead`
    /// is checked but not used).
    ///
    /// `NonFinite("reference")`, `("measurement")` (NaN or infinite) and
    /// `NonFinite("reference_ahead")` (infinite) leave the state unchanged, as
    /// does `BadState("state")` for a state of another controller. A sample
    /// whose command or new state would not be finite is refused the same
    /// way, with `Expected` naming the first block in signal order that gave
    /// a non-finite value: `"error"` (`r - y` overflows), `"filters"`,
    /// `"damping"`, `"rc"`, `"compensator"` (a reference outside its input range) or
    /// `"pid"`. Never allocates: the state is kept in its own scratch.
    #[inline]
    pub fn step(&self, s: &mut ControllerState, r: f64, y: f64, r_ahead: f64) -> Result<f64> {
        if !r.is_finite() {
            return Err(Error::NonFinite("reference"));
        }
        if !y.is_finite() {
            return Err(Error::NonFinite("measurement"));
        }
        let ahead = if r_ahead.is_nan() {
            r
        } else if r_ahead.is_finite() {
            r_ahead
        } else {
            return Err(Error::NonFinite("reference_ahead"));
        };
        self.checked_step(s, r, y, ahead)
    }

    /// One sample on finite inputs: the state's shape and the sample's
    /// refusals checked, as [`Controller::step`] describes.
    #[inline(always)]
    fn checked_step(&self, s: &mut ControllerState, r: f64, y: f64, ahead: f64) -> Result<f64> {
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        let kept = self.keep(s, 1);
        self.advance_checked(s, r, y, ahead)
            .inspect_err(|_| self.restore(s, kept))
    }

    /// One sample on finite inputs and a state that fits, refused as
    /// [`Controller::step`] describes; on a refusal the state is partly
    /// advanced: the caller undoes it with what [`Controller::keep`] saved
    /// before (the block forms keep once for all their samples).
    #[inline(always)]
    pub(crate) fn advance_checked(
        &self,
        s: &mut ControllerState,
        r: f64,
        y: f64,
        ahead: f64,
    ) -> Result<f64> {
        if !(r - y).is_finite() {
            return Err(REFUSED_ERROR);
        }
        let (u, _, mid) = self.advance_with::<false, false, true>(s, r, y, ahead);
        match self.refused(s, u, mid) {
            Some(err) => Err(err),
            None => Ok(u),
        }
    }

    /// One sample with a window of references: `window[j]` is the reference
    /// `j` samples from now (`window[0]` where the stage should be now), at
    /// least [`Controller::window_len`] of them (the rest are not read). The
    /// compensator takes the preview filter's output over the window and the
    /// past references (module docs, "Preview filter") in place of
    /// `r_ahead`; otherwise as [`Controller::step`]. `Expected("preview_taps",
    /// ..)` for a controller without a preview filter, `Expected("window",
    /// ..)` for a short window, `NonFinite("window")`, and the refusals of
    /// [`Controller::step`], all leaving the state unchanged. Never
    /// allocates.
    pub fn step_window(&self, s: &mut ControllerState, window: &[f64], y: f64) -> Result<f64> {
        let Some((taps, past)) = self.preview_filter() else {
            return Err(Error::Expected(
                "preview_taps",
                "a controller with a preview filter (step_window feeds its compensator)",
            ));
        };
        let ahead = taps.len() - past;
        let Some(w) = window.get(..ahead) else {
            return Err(Error::Expected(
                "window",
                "at least window_len() references, the first the reference now",
            ));
        };
        check_finite("window", w)?;
        if !y.is_finite() {
            return Err(Error::NonFinite("measurement"));
        }
        if s.past.len() != past {
            return Err(Error::BadState("state"));
        }
        let (old, new) = taps.split_at(past);
        let mut v = 0.0;
        for (h, x) in new.iter().zip(w) {
            v += h * x;
        }
        for (h, x) in old.iter().rev().zip(&s.past) {
            v += h * x;
        }
        if !v.is_finite() {
            return Err(REFUSED_COMPENSATOR);
        }
        self.checked_step(s, w[0], y, v)
    }

    /// The feedback step, the only one of the crate (the closed loop runs
    /// it too): the command and the error `r - y` for reference `r`,
    /// measurement `y` and preview `ahead`, on checked inputs. `SHORT`
    /// shortens the serial chain from `y` to the command by reassociating
    /// sums, equal up to rounding: with the compensator on the command, the
    /// RC output, known before `y`, is added to the reference before `y` is
    /// subtracted, and the PID sums the terms it knows first (`step_short`);
    /// a Prandtl-Ishlinskii compensator takes its kind's chain form
    /// ([`step_inline`]). `FUSED` (with `SHORT`) rounds the products on the
    /// chain and their sums once ([`crate::math::mul_add`]). `FILTERED`:
    /// run the feedback filters (`false` only for a controller without any,
    /// so that a loop without them does not carry their branch). The third
    /// value is the one between the blocks, for [`Controller::refused`]: the
    /// compensator's output on the reference, the PID's output on the
    /// command (a caller that does not check it pays nothing for it).
    #[inline(always)]
    pub(crate) fn advance_with<const SHORT: bool, const FUSED: bool, const FILTERED: bool>(
        &self,
        s: &mut ControllerState,
        r: f64,
        y: f64,
        ahead: f64,
    ) -> (f64, f64, f64) {
        let e = r - y;
        // The error the RC and the PID see: `e` through the filters.
        let filtered = FILTERED && self.series > 0;
        let x = if filtered {
            self.filtered(&mut s.filt, e)
        } else {
            e
        };
        // The damping loop's term of the compensator's input (the loops
        // without one add nothing: not even `+ 0.0` on their chain).
        let damped = FILTERED && self.series < self.filters.len();
        let d = if damped {
            self.damped(&mut s.filt, e)
        } else {
            0.0
        };
        let plus_d = |v: f64| if damped { v + d } else { v };
        match self.at {
            CompensatorAt::Reference => {
                let c = match (&self.rc, &mut s.rc) {
                    (Some(rc), Some(st)) => rc.output(st),
                    _ => 0.0,
                };
                // A feedforward's sample replaces the previewed reference.
                let ff_period = self.feedforward();
                let (wanted, played) = match ff_period.get(s.tick) {
                    Some(&v) => {
                        let next = s.tick + 1;
                        s.tick = if next == ff_period.len() { 0 } else { next };
                        (plus_d(v), plus_d(v))
                    }
                    None => (plus_d(ahead), d),
                };
                let ff = match &self.compensator {
                    Some(op) => step_inline::<SHORT, FUSED>(op, &mut s.ff, wanted),
                    None => played,
                };
                let (u, side) = self
                    .pid
                    .step_offset(&mut s.pid, x + c, ff, self.lo, self.hi);
                if let Some(last) = s.past.len().checked_sub(1) {
                    // The preview filter's past references, newest first.
                    s.past.copy_within(..last, 1);
                    s.past[0] = r;
                }
                if let (Some(rc), Some(st)) = (&self.rc, &mut s.rc) {
                    let push = self.gain * x;
                    let hold = (side > 0 && push > 0.0) || (side < 0 && push < 0.0);
                    rc.store(st, if hold { 0.0 } else { x });
                }
                (u, e, ff)
            }
            CompensatorAt::Command => {
                // Nothing is held back here, so the RC learns `x` at once
                // (`step` is its `output` then `store(x)`).
                let c = match (&self.rc, &mut s.rc) {
                    (Some(rc), Some(st)) => rc.step(st, x),
                    _ => 0.0,
                };
                let uc = if SHORT && !filtered {
                    self.pid.step_short::<FUSED>(&mut s.pid, (r + c) - y)
                } else if SHORT {
                    self.pid.step_short::<FUSED>(&mut s.pid, x + c)
                } else {
                    self.pid.step(&mut s.pid, x + c)
                };
                let uc = plus_d(uc);
                let u = match &self.compensator {
                    Some(op) => step_inline::<SHORT, FUSED>(op, &mut s.ff, uc),
                    None => uc,
                };
                (u, e, uc)
            }
        }
    }

    /// Run over a block: `u[k]` is the command for `r[k]` and `y[k]`, with the
    /// preview taken from `r` itself (`r[min(k + delay, n - 1)]`). All three
    /// arrays must have the same length (`LengthMismatch("measurement")`,
    /// `("command")`); `r` and `y` are checked finite before any sample runs
    /// (`NonFinite("reference")`, `("measurement")`); a sample refused as by
    /// [`Controller::step`] undoes the whole block. So on any error the state
    /// is as before the call (the commands are then unspecified). Equals
    /// [`Controller::step`] with that preview, bit for bit. Never allocates.
    pub fn run(&self, s: &mut ControllerState, r: &[f64], y: &[f64], u: &mut [f64]) -> Result<()> {
        let n = r.len();
        check_signals(r, y, u, n, n)?;
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        let kept = self.keep(s, n);
        for k in 0..n {
            let ahead = r[(k.saturating_add(self.delay)).min(n - 1)];
            match self.advance_checked(s, r[k], y[k], ahead) {
                Ok(uk) => u[k] = uk,
                Err(err) => {
                    self.restore(s, kept);
                    return Err(err);
                }
            }
        }
        Ok(())
    }

    /// Values in the flat form of a state: the PID's 2, the RC's
    /// [`RepetitiveControl::flat_len`] (none without an RC), the
    /// compensator's state, the filters' then the damping loop's and, with a
    /// feedforward, its position (one value).
    pub fn state_len(&self) -> usize {
        2 + self.rc.as_ref().map_or(0, |rc| rc.flat_len())
            + self.ff_len
            + self.filt_len
            + usize::from(!self.feedforward().is_empty())
            + self.past_len()
    }

    /// Write a state into `out` (length [`Controller::state_len`], else
    /// `LengthMismatch("state")`): `[integral, previous error, RC state
    /// (A_lag, A_lead, delay line oldest first), compensator state, the
    /// filters' states in order then the damping loop's, the feedforward's position (with one: the
    /// sample of its period the next sample plays), the preview filter's past
    /// references (with one: newest first)]`. No allocation.
    pub fn get_state(&self, s: &ControllerState, out: &mut [f64]) -> Result<()> {
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        if out.len() != self.state_len() {
            return Err(Error::LengthMismatch("state"));
        }
        out[0] = s.pid.integral;
        out[1] = s.pid.prev_error;
        let mut at = 2;
        if let (Some(rc), Some(st)) = (&self.rc, &s.rc) {
            let n = rc.flat_len();
            rc.export_state(st, &mut out[at..at + n])?;
            at += n;
        }
        out[at..at + self.ff_len].copy_from_slice(&s.ff);
        at += self.ff_len;
        out[at..at + self.filt_len].copy_from_slice(&s.filt);
        at += self.filt_len;
        if !self.feedforward().is_empty() {
            out[at] = s.tick as f64;
            at += 1;
        }
        out[at..].copy_from_slice(&s.past);
        Ok(())
    }

    /// Restore a state written by [`Controller::get_state`]. Checked before
    /// anything changes: the length (`LengthMismatch("state")`), finiteness
    /// (`NonFinite("state")`), the compensator's own check of its part
    /// (`BadState`) and the feedforward's position (a whole number below its
    /// period, `BadState("feedforward")`). No allocation when `s` belongs to
    /// this controller.
    pub fn set_state(&self, s: &mut ControllerState, values: &[f64]) -> Result<()> {
        if values.len() != self.state_len() {
            return Err(Error::LengthMismatch("state"));
        }
        check_finite("state", values)?;
        let rc_len = self.rc.as_ref().map_or(0, |rc| rc.flat_len());
        let ff = &values[2 + rc_len..2 + rc_len + self.ff_len];
        let filt_at = 2 + rc_len + self.ff_len;
        let filt = &values[filt_at..filt_at + self.filt_len];
        let mut at = filt_at + self.filt_len;
        let tick = if self.feedforward().is_empty() {
            0
        } else {
            at += 1;
            match values[at - 1] {
                t if t >= 0.0
                    && t < self.feedforward().len() as f64
                    && (t as usize) as f64 == t =>
                {
                    t as usize
                }
                _ => return Err(Error::BadState("feedforward")),
            }
        };
        let past = &values[at..];
        if let Some(c) = &self.compensator {
            c.check_state(ff)?;
        }
        let mut at = 0;
        for f in &self.filters {
            let n = f.state_len();
            f.check_state(&filt[at..at + n])?;
            at += n;
        }
        if !self.fits(s) {
            *s = self.state();
        }
        s.pid = PidState {
            integral: values[0],
            prev_error: values[1],
        };
        if let (Some(rc), Some(st)) = (&self.rc, &mut s.rc) {
            rc.import_state(st, &values[2..2 + rc_len])?;
        }
        s.ff.copy_from_slice(ff);
        s.filt.copy_from_slice(filt);
        s.tick = tick;
        s.past.copy_from_slice(past);
        Ok(())
    }
}

/// Blocks for a controller's `field` (its feedback filters or its damping
/// loop): at most [`MAX_FILTERS`] (`AtMost`), of linear kinds (`Expected`).
fn linear_blocks(field: &'static str, blocks: &[AnyOperator]) -> Result<()> {
    if blocks.len() > MAX_FILTERS {
        return Err(Error::AtMost(field, MAX_FILTERS, "blocks"));
    }
    if !blocks.iter().all(AnyOperator::is_linear) {
        return Err(Error::Expected(
            field,
            "blocks of linear kinds (e.g. a Biquad)",
        ));
    }
    Ok(())
}

/// `x` through `blocks` in order, their states one after the other in
/// `state`.
#[inline(always)]
fn chain(blocks: &[AnyOperator], state: &mut [f64], x: f64) -> f64 {
    let mut x = x;
    let mut at = 0;
    for f in blocks {
        let n = f.state_len();
        if let Some(st) = state.get_mut(at..at + n) {
            x = f.step(st, x);
        }
        at += n;
    }
    x
}

/// `op`'s step inside the feedback step. `SHORT` (a closed loop's short
/// chain, equal up to rounding) takes the Prandtl-Ishlinskii kind's
/// chain form, inlined into the caller with `FUSED` as there (the
/// compensator and the stage model of Shan & Leang's loop); otherwise, and
/// for other kinds, the kind's step (the dispatch over the kinds is a call).
#[inline(always)]
pub(crate) fn step_inline<const SHORT: bool, const FUSED: bool>(
    op: &AnyOperator,
    state: &mut [f64],
    x: f64,
) -> f64 {
    match op {
        AnyOperator::PrandtlIshlinskii(p) if SHORT => p.step_on_chain::<FUSED>(state, x),
        other => other.step(state, x),
    }
}

/// What every controller's step and block run checks of its signals once the
/// reference's length is known: `y` of `y_len` values
/// (`LengthMismatch("measurement")`), `u` of `u_len` (`LengthMismatch
/// ("command")`), then `r` and `y` finite (`NonFinite("reference")`,
/// `NonFinite("measurement")`).
pub(crate) fn check_signals(
    r: &[f64],
    y: &[f64],
    u: &[f64],
    y_len: usize,
    u_len: usize,
) -> Result<()> {
    if y.len() != y_len {
        return Err(Error::LengthMismatch("measurement"));
    }
    if u.len() != u_len {
        return Err(Error::LengthMismatch("command"));
    }
    check_finite("reference", r)?;
    check_finite("measurement", y)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::play::Play;
    use crate::prandtl_ishlinskii::PrandtlIshlinskii;
    use crate::repetitive::q_from_cutoff;
    use proptest::prelude::*;
    use std::{vec, vec::Vec};

    fn pi_inverse() -> AnyOperator {
        let pi = PrandtlIshlinskii::new(
            vec![0.0, 0.1, 0.2, 0.4],
            vec![0.5, 0.2, 0.1, 0.05],
            1.0,
            1.0,
            0.0,
            0.1,
        )
        .unwrap();
        AnyOperator::PrandtlIshlinskii(pi.inverse().unwrap())
    }

    fn rc() -> RepetitiveControl {
        RepetitiveControl::new(40, 0.7, q_from_cutoff(800.0, 1e-4).unwrap(), 3, 1).unwrap()
    }

    /// The controller written out sample by sample from its equations, with
    /// the PID, the RC and the compensator as separate pieces (no limits).
    fn reference_run(
        pid: &Pid,
        rc: Option<&RepetitiveControl>,
        ff: Option<&AnyOperator>,
        delay: usize,
        r: &[f64],
        y: &[f64],
    ) -> Vec<f64> {
        let n = r.len();
        let e: Vec<f64> = r.iter().zip(y).map(|(a, b)| a - b).collect();
        let c = match rc {
            Some(rc) => {
                let mut o = vec![0.0; n];
                rc.step_block(&mut rc.state(), &e, &mut o);
                o
            }
            None => vec![0.0; n],
        };
        let ahead: Vec<f64> = (0..n).map(|k| r[(k + delay).min(n - 1)]).collect();
        let uff = match ff {
            Some(op) => {
                let mut s = vec![0.0; op.state_len()];
                op.init_state(&mut s);
                let mut o = vec![0.0; n];
                op.step_block(&mut s, &ahead, &mut o);
                o
            }
            None => vec![0.0; n],
        };
        // Gc(z) as the difference equation of its coefficients.
        let (num, _) = pid.tf_coefficients();
        let x: Vec<f64> = e.iter().zip(&c).map(|(a, b)| a + b).collect();
        let mut u = vec![0.0; n];
        let mut prev = 0.0;
        for k in 0..n {
            let mut v = prev + num[0] * x[k];
            if k >= 1 {
                v += num[1] * x[k - 1];
            }
            if k >= 2 {
                v += num[2] * x[k - 2];
            }
            prev = v;
            u[k] = v + uff[k];
        }
        u
    }

    fn signals(n: usize) -> (Vec<f64>, Vec<f64>) {
        let r: Vec<f64> = (0..n).map(|k| (k as f64 * 0.03).sin()).collect();
        let y: Vec<f64> = (0..n)
            .map(|k| 0.8 * (k as f64 * 0.03 - 0.2).sin())
            .collect();
        (r, y)
    }

    #[test]
    fn equals_its_pieces_without_limits() {
        let pid = Pid::new(0.3, 0.05, 0.02).unwrap();
        let (r, y) = signals(500);
        for (with_rc, with_ff, delay) in [
            (false, false, 0),
            (true, false, 0),
            (false, true, 4),
            (true, true, 2),
        ] {
            let rc_ = with_rc.then(rc);
            let ff = with_ff.then(pi_inverse);
            let c = Controller::new(
                pid,
                rc_,
                ff.clone(),
                1e-4,
                delay,
                f64::NEG_INFINITY,
                f64::INFINITY,
            )
            .unwrap();
            let mut s = c.state();
            let mut u = vec![0.0; r.len()];
            c.run(&mut s, &r, &y, &mut u).unwrap();
            let want = reference_run(&pid, rc_.as_ref(), ff.as_ref(), delay, &r, &y);
            for (k, (g, w)) in u.iter().zip(&want).enumerate() {
                assert!((g - w).abs() <= 1e-9 * (1.0 + w.abs()), "{k}: {g} vs {w}");
            }
        }
    }

    #[test]
    fn feedforward_leads_the_reference_by_the_delay() {
        // Zero gains: the command is the compensator on the reference ahead.
        let pid = Pid::new(0.0, 0.0, 0.0).unwrap();
        let op = AnyOperator::Play(Play::new(0.1, 0.0).unwrap());
        let c = Controller::new(pid, None, Some(op.clone()), 1e-4, 3, -5.0, 5.0).unwrap();
        let (r, y) = signals(100);
        let mut u = vec![0.0; r.len()];
        c.run(&mut c.state(), &r, &y, &mut u).unwrap();
        let mut st = vec![0.0; 1];
        op.init_state(&mut st);
        for k in 0..r.len() {
            let want = op.step(&mut st, r[(k + 3).min(r.len() - 1)]);
            assert_eq!(u[k], want, "sample {k}");
        }
        // step() with the same preview gives the same commands, bit for bit.
        let mut s = c.state();
        for k in 0..r.len() {
            let got = c.step(&mut s, r[k], y[k], r[(k + 3).min(99)]).unwrap();
            assert_eq!(got.to_bits(), u[k].to_bits());
        }
        // Without a preview (NaN) the compensator acts on the reference.
        let mut s = c.state();
        op.init_state(&mut st);
        for k in 0..r.len() {
            let got = c.step(&mut s, r[k], y[k], f64::NAN).unwrap();
            assert_eq!(got, op.step(&mut st, r[k]));
        }
    }

    #[test]
    fn limits_hold_both_memories() {
        // A pure integrator with an RC, limited to [-1, 1], and a constant
        // error of 1 it cannot remove: the command stays at the limit, the
        // integral does not wind up and the RC's memory stores nothing.
        let pid = Pid::new(0.0, 0.5, 0.0).unwrap();
        let rc = RepetitiveControl::new(10, 1.0, (1.0, 0.0), 1, 0).unwrap();
        let c = Controller::new(pid, Some(rc), None, 1e-3, 0, -1.0, 1.0).unwrap();
        let mut s = c.state();
        assert_eq!(c.step(&mut s, 1.0, 0.0, f64::NAN).unwrap(), 0.5);
        for _ in 1..200 {
            assert_eq!(c.step(&mut s, 1.0, 0.0, f64::NAN).unwrap(), 1.0);
        }
        let mut flat = vec![0.0; c.state_len()];
        c.get_state(&s, &mut flat).unwrap();
        assert_eq!(
            flat[0], 2.0,
            "integral held where 0.5 * 2 + ... reaches the limit"
        );
        assert!(flat[2..].iter().all(|&v| v.abs() < 10.0), "{flat:?}");
        // The first error of the other sign brings the command off the limit.
        let u = c.step(&mut s, 0.0, 3.0, f64::NAN).unwrap();
        assert!(u < 1.0, "{u}");
        // Without limits the same run winds both memories up.
        let free = Controller::new(
            pid,
            Some(rc),
            None,
            1e-3,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap();
        let mut t = free.state();
        for _ in 0..200 {
            free.step(&mut t, 1.0, 0.0, f64::NAN).unwrap();
        }
        free.get_state(&t, &mut flat).unwrap();
        assert!(flat[0] > 100.0 && flat[2..].iter().any(|&v| v > 10.0));
    }

    /// PID, RC and compensator, limited to `[-2, 2]`.
    fn limited(delay: usize) -> Controller {
        let pid = Pid::new(1.0, 0.1, 0.0).unwrap();
        Controller::new(pid, Some(rc()), Some(pi_inverse()), 1e-4, delay, -2.0, 2.0).unwrap()
    }

    #[test]
    fn bad_inputs_leave_the_state_alone() {
        let c = limited(1);
        let mut s = c.state();
        c.step(&mut s, 0.3, 0.1, f64::NAN).unwrap();
        let before = s.clone();
        assert_eq!(
            c.step(&mut s, f64::NAN, 0.0, f64::NAN),
            Err(Error::NonFinite("reference"))
        );
        assert_eq!(
            c.step(&mut s, 0.0, f64::INFINITY, f64::NAN),
            Err(Error::NonFinite("measurement"))
        );
        assert_eq!(
            c.step(&mut s, 0.0, 0.0, f64::INFINITY),
            Err(Error::NonFinite("reference_ahead"))
        );
        let mut u = [0.0; 3];
        assert_eq!(
            c.run(&mut s, &[0.0; 3], &[0.0; 2], &mut u),
            Err(Error::LengthMismatch("measurement"))
        );
        assert_eq!(
            c.run(&mut s, &[0.0; 3], &[0.0, f64::NAN, 0.0], &mut u),
            Err(Error::NonFinite("measurement"))
        );
        assert_eq!(s, before);
        let other = Controller::new(
            Pid::new(1.0, 0.1, 0.0).unwrap(),
            None,
            None,
            1e-4,
            0,
            -2.0,
            2.0,
        )
        .unwrap();
        assert_eq!(
            other.step(&mut s, 0.0, 0.0, f64::NAN),
            Err(Error::BadState("state"))
        );
    }

    #[test]
    fn rejects_bad_parameters() {
        let p = Pid::new(1.0, 0.0, 0.0).unwrap();
        let inf = f64::INFINITY;
        let new = |dt, delay, lo, hi| Controller::new(p, None, None, dt, delay, lo, hi);
        assert_eq!(new(0.0, 0, -inf, inf), Err(Error::NotPositive("dt")));
        assert_eq!(new(f64::NAN, 0, -inf, inf), Err(Error::NonFinite("dt")));
        assert_eq!(
            new(1e-4, MAX_DELAY + 1, -inf, inf),
            Err(Error::AtMost("delay", MAX_DELAY, "samples"))
        );
        assert_eq!(new(1e-4, 0, f64::NAN, inf), Err(Error::NonFinite("u_min")));
        assert_eq!(new(1e-4, 0, -inf, f64::NAN), Err(Error::NonFinite("u_max")));
        assert_eq!(
            new(1e-4, 0, 1.0, 1.0),
            Err(Error::Expected("u_max", "u_min < u_max"))
        );
        assert!(new(1e-4, MAX_DELAY, -inf, 3.0).is_ok());
    }

    /// `u = e` limited to `[-1, 1]`, nothing else.
    pub(crate) fn proportional() -> Controller {
        let p = Pid::new(1.0, 0.0, 0.0).unwrap();
        Controller::new(p, None, None, 1e-4, 0, -1.0, 1.0).unwrap()
    }

    fn notch() -> AnyOperator {
        AnyOperator::Biquad(crate::biquad::Biquad::notch(700.0, 150.0, 0.05, 1e-4).unwrap())
    }

    #[test]
    fn a_notch_in_the_feedback_is_the_error_filtered_first() {
        // The controller with a notch on its error equals the controller
        // without one fed the error filtered by the notch's difference
        // equation, written here (measurement r - F(e)), with limits, RC,
        // compensator and preview.
        let f = notch();
        let pid = Pid::new(0.3, 0.05, 0.02).unwrap();
        let plain =
            Controller::new(pid, Some(rc()), Some(pi_inverse()), 1e-4, 2, -0.7, 0.9).unwrap();
        let c = plain
            .clone()
            .with_filters(vec![f.clone(), f.clone()])
            .unwrap();
        let (r, y) = signals(600);
        let mut u = vec![0.0; r.len()];
        c.run(&mut c.state(), &r, &y, &mut u).unwrap();
        let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
        let ef = biquad_reference(&f, &biquad_reference(&f, &e));
        let mut s = plain.state();
        let n = r.len();
        let mut clamped = 0;
        for k in 0..n {
            let want = plain
                .step(&mut s, r[k], r[k] - ef[k], r[(k + 2).min(n - 1)])
                .unwrap();
            assert!((u[k] - want).abs() <= 1e-9, "{k}: {} vs {want}", u[k]);
            clamped += usize::from(u[k] == 0.9 || u[k] == -0.7);
        }
        assert!(clamped > 0, "the limits act");
        // The notch changes the commands.
        let mut u0 = vec![0.0; n];
        plain.run(&mut plain.state(), &r, &y, &mut u0).unwrap();
        assert!(u.iter().zip(&u0).any(|(a, b)| (a - b).abs() > 1e-3));
        // Its state is part of the flat state, after the compensator's.
        assert_eq!(c.state_len(), plain.state_len() + 4);
    }

    fn low_pass(gain: f64) -> AnyOperator {
        AnyOperator::Biquad(crate::biquad::Biquad::low_pass(800.0, 0.5, gain, 1e-4).unwrap())
    }

    /// The difference equation of a biquad block on `x`, written here.
    fn biquad_reference(q: &AnyOperator, x: &[f64]) -> Vec<f64> {
        let AnyOperator::Biquad(q) = q else {
            unreachable!()
        };
        let (b, a) = (q.b(), q.a());
        let mut out = vec![0.0; x.len()];
        for k in 0..x.len() {
            let at = |v: &[f64], d: usize| if k >= d { v[k - d] } else { 0.0 };
            out[k] = b[0] * x[k] + b[1] * at(x, 1) + b[2] * at(x, 2)
                - a[0] * at(&out, 1)
                - a[1] * at(&out, 2);
        }
        out
    }

    #[test]
    fn a_damping_loop_adds_its_filtered_error_to_the_compensator_input() {
        // The controller with a damping loop equals the controller without it
        // fed the previewed reference plus D(e), D's difference equation
        // written here on the raw error, with a notch on the feedback path,
        // limits, RC and compensator; and with a feedforward, its sample plus
        // D(e).
        let pid = Pid::new(0.3, 0.05, 0.02).unwrap();
        let d = low_pass(-0.4);
        let (r, y) = signals(600);
        let n = r.len();
        let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
        let de = biquad_reference(&d, &e);
        let base = Controller::new(pid, Some(rc()), Some(pi_inverse()), 1e-4, 2, -0.7, 0.9)
            .unwrap()
            .with_filters(vec![notch()])
            .unwrap();
        let ff: Vec<f64> = (0..50)
            .map(|k| 0.4 + 0.3 * (k as f64 / 8.0).sin())
            .collect();
        for with_ff in [false, true] {
            let plain = if with_ff {
                base.clone().with_feedforward(ff.clone()).unwrap()
            } else {
                base.clone()
            };
            // built in either order, the same controller
            let c = plain.clone().with_damping(vec![d.clone()]).unwrap();
            let c2 = Controller::new(pid, Some(rc()), Some(pi_inverse()), 1e-4, 2, -0.7, 0.9)
                .unwrap()
                .with_damping(vec![d.clone()])
                .and_then(|c| c.with_filters(vec![notch()]))
                .and_then(|c| {
                    if with_ff {
                        c.with_feedforward(ff.clone())
                    } else {
                        Ok(c)
                    }
                })
                .unwrap();
            assert_eq!(c, c2);
            assert_eq!(c.damping().len(), 1);
            assert_eq!(c.filters().len(), 1);
            let mut u = vec![0.0; n];
            c.run(&mut c.state(), &r, &y, &mut u).unwrap();
            // the reference: a controller without the loop whose compensator
            // is fed the same input (without a feedforward, the preview plus
            // D(e); with one, a controller without it fed ff + D(e))
            let plain_ref = if with_ff { base.clone() } else { plain.clone() };
            let mut s = plain_ref.state();
            let mut clamped = 0;
            for k in 0..n {
                let wanted = if with_ff {
                    ff[k % ff.len()]
                } else {
                    r[(k + 2).min(n - 1)]
                };
                let want = plain_ref.step(&mut s, r[k], y[k], wanted + de[k]).unwrap();
                assert!(
                    (u[k] - want).abs() <= 1e-9,
                    "{with_ff} {k}: {} vs {want}",
                    u[k]
                );
                clamped += usize::from(u[k] == 0.9 || u[k] == -0.7);
            }
            assert!(clamped > 0, "the limits act");
            // Its state follows the filters' in the flat state.
            assert_eq!(c.state_len(), plain.state_len() + 2);
        }
        // Without a compensator D(e) adds to the command.
        let plain = Controller::new(pid, None, None, 1e-4, 0, -50.0, 50.0).unwrap();
        let c = plain.clone().with_damping(vec![d.clone()]).unwrap();
        let mut u = vec![0.0; n];
        c.run(&mut c.state(), &r, &y, &mut u).unwrap();
        let mut u0 = vec![0.0; n];
        plain.run(&mut plain.state(), &r, &y, &mut u0).unwrap();
        for k in 0..n {
            assert!((u[k] - (u0[k] + de[k])).abs() <= 1e-9, "{k}");
        }
    }

    #[test]
    fn a_damping_loop_is_checked_and_refused_by_name() {
        let c = proportional();
        let play = AnyOperator::Play(Play::new(0.1, 0.0).unwrap());
        assert!(matches!(
            c.clone().with_damping(vec![low_pass(1.0), play]),
            Err(Error::Expected("damping", _))
        ));
        assert_eq!(
            c.clone().with_damping(vec![low_pass(1.0); MAX_FILTERS + 1]),
            Err(Error::AtMost("damping", MAX_FILTERS, "blocks"))
        );
        // a loop that overflows is refused naming it, the state unchanged
        let c = c.with_damping(vec![low_pass(1e300)]).unwrap();
        let mut s = c.state();
        let before = s.clone();
        assert!(matches!(
            c.step(&mut s, 1e10, -1e10, f64::NAN),
            Err(Error::Expected("damping", _))
        ));
        assert_eq!(s, before);
    }

    #[test]
    fn filters_are_linear_blocks() {
        let c = proportional();
        let play = AnyOperator::Play(Play::new(0.1, 0.0).unwrap());
        assert!(matches!(
            c.clone().with_filters(vec![notch(), play]),
            Err(Error::Expected("filters", _))
        ));
        assert_eq!(
            c.with_filters(vec![notch(); MAX_FILTERS + 1]),
            Err(Error::AtMost("filters", MAX_FILTERS, "blocks"))
        );
    }

    fn flat(c: &Controller, s: &ControllerState) -> Vec<u64> {
        let mut out = vec![0.0; c.state_len()];
        c.get_state(s, &mut out).unwrap();
        crate::operator::bits(&out)
    }

    #[test]
    fn a_reference_outside_the_compensator_range_is_refused_naming_it() {
        // A Duhem model limited to u in [-1, 1]: its inverse has no command
        // for a reference of 5, so the sample is refused and nothing moves.
        let duhem = crate::duhem::Duhem::new(2.0, &[0.0, 1.0], &[0.8], 0.0, Some((-1.0, 1.0)))
            .unwrap()
            .inverse()
            .unwrap();
        let c = Controller::new(
            Pid::new(1.0, 1.0, 0.0).unwrap(),
            Some(rc()),
            Some(AnyOperator::Duhem(duhem)),
            1e-3,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap()
        .with_filters(vec![notch()])
        .unwrap();
        let mut s = c.state();
        for k in 0..30 {
            c.step(&mut s, 0.01 * k as f64, 0.0, f64::NAN).unwrap();
        }
        let before = flat(&c, &s);
        let err = c.step(&mut s, 5.0, 0.0, f64::NAN).unwrap_err();
        assert_eq!(err.parameter(), "compensator");
        assert_eq!(flat(&c, &s), before);
        let mut u = [0.0; 3];
        let err = c
            .run(&mut s, &[0.1, 5.0, 0.1], &[0.0; 3], &mut u)
            .unwrap_err();
        assert_eq!(err.parameter(), "compensator");
        assert_eq!(flat(&c, &s), before);
    }

    #[test]
    fn a_limited_pid_never_takes_an_infinite_state() {
        let pid = Pid::new(1.0, 1.0, 0.0)
            .unwrap()
            .with_limits(-1.0, 1.0)
            .unwrap();
        let c =
            Controller::new(pid, None, None, 1e-3, 0, f64::NEG_INFINITY, f64::INFINITY).unwrap();
        let mut s = c.state();
        assert_eq!(c.step(&mut s, 1e308, -1e308, f64::NAN), Err(REFUSED_ERROR));
        assert_eq!(s, c.state());
        let hostile = [1e308, -1e307, -1e308, 1e307, 1.7e308, -1.7e308, 0.1, 0.0];
        for &r in &hostile {
            for &y in &hostile {
                if let Ok(u) = c.step(&mut s, r, y, f64::NAN) {
                    assert!((-1.0..=1.0).contains(&u), "{r} {y}: {u}");
                }
                let mut v = vec![0.0; c.state_len()];
                c.get_state(&s, &mut v).unwrap();
                assert!(v.iter().all(|x| x.is_finite()), "{v:?}");
                c.set_state(&mut c.state(), &v).unwrap();
            }
        }
        assert!(c.step(&mut s, 0.1, 0.0, f64::NAN).unwrap().is_finite());
    }

    #[test]
    fn on_the_command_the_refusal_names_the_pid_or_the_compensator() {
        // The compensator on the PID's output (Shan & Leang Fig. 2(b)): a PID
        // output beyond the Duhem inverse's range names the compensator, an
        // integral that would overflow names the PID.
        let duhem = crate::duhem::Duhem::new(2.0, &[0.0, 1.0], &[0.8], 0.0, Some((-1.0, 1.0)))
            .unwrap()
            .inverse()
            .unwrap();
        let inf = f64::INFINITY;
        let c = Controller::new(
            Pid::new(1.0, 1.0, 0.0).unwrap(),
            None,
            Some(AnyOperator::Duhem(duhem)),
            1e-3,
            0,
            -inf,
            inf,
        )
        .and_then(|c| c.with_compensator_at(CompensatorAt::Command))
        .unwrap();
        let mut s = c.state();
        c.step(&mut s, 0.01, 0.0, f64::NAN).unwrap();
        let before = s.clone();
        assert_eq!(c.step(&mut s, 5.0, 0.0, f64::NAN), Err(REFUSED_COMPENSATOR));
        assert_eq!(c.step(&mut s, 1.7e308, 0.0, f64::NAN), Err(REFUSED_PID));
        assert_eq!(s, before);
        // Re-zeroing needs a compensator.
        assert_eq!(
            proportional().rezeroed(0.1, 0.0).unwrap_err().parameter(),
            "compensator"
        );
        let again = c.rezeroed(0.2, 0.0).unwrap();
        assert_eq!(again.state_len(), c.state_len());
    }

    /// One sample or block of a hostile run: a block (or a sample when it is
    /// one long) at a magnitude.
    fn hostile_block() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
        let value = prop_oneof![
            4 => -1.0f64..1.0,
            1 => prop::sample::select(vec![1e308, -1e308, 1.7e308, -1.7e308, 1e300, f64::NAN, f64::INFINITY]),
        ];
        (1usize..90).prop_flat_map(move |n| {
            (
                prop::collection::vec(value.clone(), n),
                prop::collection::vec(value.clone(), n),
            )
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn a_refused_sample_or_block_is_as_if_it_never_came(
            blocks in prop::collection::vec(hostile_block(), 1..12),
            limited in any::<bool>(),
        ) {
            // A controller with every block (RC with a delay line shorter than
            // some blocks, compensator, filter), run on hostile blocks, and
            // its twin that only ever sees what the first accepted: the same
            // commands and states, bit for bit, and nothing non-finite.
            let (lo, hi) = if limited { (-2.0, 2.0) } else { (f64::NEG_INFINITY, f64::INFINITY) };
            let small = RepetitiveControl::new(40, 0.7, q_from_cutoff(800.0, 1e-4).unwrap(), 3, 1).unwrap();
            let c = Controller::new(Pid::new(0.8, 0.2, 0.1).unwrap(), Some(small), Some(pi_inverse()), 1e-4, 2, lo, hi)
                .and_then(|c| c.with_filters(vec![notch()]))
                .unwrap();
            let (mut a, mut b) = (c.state(), c.state());
            for (k, (r, y)) in blocks.iter().enumerate() {
                if k % 2 == 1 {
                    // Sample by sample: a refused sample is skipped by the twin.
                    for (&r, &y) in r.iter().zip(y) {
                        if let Ok(u) = c.step(&mut a, r, y, f64::NAN) {
                            prop_assert!(u.is_finite());
                            let w = c.step(&mut b, r, y, f64::NAN).unwrap();
                            prop_assert_eq!(u.to_bits(), w.to_bits());
                        }
                        prop_assert_eq!(flat(&c, &a), flat(&c, &b));
                    }
                    continue;
                }
                // A block: refused whole, or taken whole by both.
                let mut u = vec![0.0; r.len()];
                if c.run(&mut a, r, y, &mut u).is_ok() {
                    prop_assert!(u.iter().all(|v| v.is_finite()));
                    let mut w = vec![0.0; r.len()];
                    c.run(&mut b, r, y, &mut w).unwrap();
                    prop_assert_eq!(bits(&u), bits(&w));
                }
                prop_assert_eq!(flat(&c, &a), flat(&c, &b));
            }
        }
    }

    #[test]
    fn a_feedforward_is_played_by_sample_count_through_the_compensator() {
        // u = clamp(H^-1(ff[k mod N]) + PID(e + c)): the PID written as its
        // difference equation, the compensator stepped on its own, over more
        // than two periods (the counter wraps) and with the preview ignored.
        let pid = Pid::new(0.3, 0.05, 0.02).unwrap();
        let ff: Vec<f64> = (0..37).map(|k| 0.4 * (k as f64 * 0.17).sin()).collect();
        let inf = f64::INFINITY;
        for with_comp in [true, false] {
            let comp = with_comp.then(pi_inverse);
            let c = Controller::new(pid, None, comp.clone(), 1e-4, 3, -inf, inf)
                .and_then(|c| c.with_feedforward(ff.clone()))
                .unwrap();
            let (r, y) = signals(100);
            let mut u = vec![0.0; r.len()];
            c.run(&mut c.state(), &r, &y, &mut u).unwrap();
            let (num, _) = pid.tf_coefficients();
            let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
            let mut st = vec![0.0; comp.as_ref().map_or(0, |o| o.state_len())];
            if let Some(o) = &comp {
                o.init_state(&mut st);
            }
            let mut prev = 0.0;
            for k in 0..r.len() {
                let at = |d: usize| if k >= d { e[k - d] } else { 0.0 };
                prev += num[0] * at(0) + num[1] * at(1) + num[2] * at(2);
                let v = ff[k % ff.len()];
                let uff = comp.as_ref().map_or(v, |o| o.step(&mut st, v));
                let want = uff + prev;
                assert!(
                    (u[k] - want).abs() <= 1e-12,
                    "{with_comp} {k}: {} vs {want}",
                    u[k]
                );
            }
            // step() with any preview gives the same commands, bit for bit.
            let mut s = c.state();
            for k in 0..r.len() {
                let got = c.step(&mut s, r[k], y[k], 1e3).unwrap();
                assert_eq!(got.to_bits(), u[k].to_bits());
            }
            assert_eq!(s.feedforward_position(), 100 % 37);
            c.reset(&mut s);
            assert_eq!(s.feedforward_position(), 0);
        }
    }

    #[test]
    fn a_refused_sample_does_not_advance_the_feedforward() {
        let c = limited(0)
            .with_feedforward(vec![0.1, 0.2, 0.3, 0.4, 0.5])
            .unwrap();
        let mut s = c.state();
        c.step(&mut s, 0.1, 0.0, f64::NAN).unwrap();
        c.step(&mut s, 0.1, 0.0, f64::NAN).unwrap();
        assert_eq!(s.feedforward_position(), 2);
        let before = s.clone();
        assert_eq!(c.step(&mut s, 1e308, -1e308, f64::NAN), Err(REFUSED_ERROR));
        assert_eq!(
            c.step(&mut s, f64::NAN, 0.0, f64::NAN),
            Err(Error::NonFinite("reference"))
        );
        let mut u = [0.0; 3];
        assert!(c
            .run(&mut s, &[0.0, 1.7e308, 0.0], &[0.0, -1.7e308, 0.0], &mut u)
            .is_err());
        assert_eq!(s, before);
        assert_eq!(s.feedforward_position(), 2);
        // The twin that never saw the refusals plays the same next command.
        let mut t = c.state();
        c.step(&mut t, 0.1, 0.0, f64::NAN).unwrap();
        c.step(&mut t, 0.1, 0.0, f64::NAN).unwrap();
        assert_eq!(
            c.step(&mut s, 0.2, 0.1, f64::NAN).unwrap().to_bits(),
            c.step(&mut t, 0.2, 0.1, f64::NAN).unwrap().to_bits()
        );
    }

    #[test]
    fn the_feedforward_position_is_the_last_value_of_the_state() {
        let plain = limited(2).with_filters(vec![notch()]).unwrap();
        let c = plain.clone().with_feedforward(vec![0.3; 7]).unwrap();
        assert_eq!(c.state_len(), plain.state_len() + 1);
        let (r, y) = signals(60);
        let mut s = c.state();
        for k in 0..10 {
            c.step(&mut s, r[k], y[k], f64::NAN).unwrap();
        }
        let mut v = vec![0.0; c.state_len()];
        c.get_state(&s, &mut v).unwrap();
        assert_eq!(v[v.len() - 1], 3.0);
        let mut t = c.state();
        c.set_state(&mut t, &v).unwrap();
        assert_eq!(flat(&c, &t), flat(&c, &s));
        for k in 10..60 {
            let a = c.step(&mut s, r[k], y[k], f64::NAN).unwrap();
            let b = c.step(&mut t, r[k], y[k], f64::NAN).unwrap();
            assert_eq!(a.to_bits(), b.to_bits());
        }
        let n = v.len();
        for bad in [7.0, -1.0, 2.5] {
            v[n - 1] = bad;
            assert_eq!(c.set_state(&mut t, &v), Err(Error::BadState("feedforward")));
        }
        assert_eq!(
            flat(&c, &t),
            flat(&c, &s),
            "a refused state changes nothing"
        );
        // A state partway through the period belongs to no controller
        // without a feedforward.
        assert_eq!(
            plain.step(&mut s, 0.0, 0.0, f64::NAN),
            Err(Error::BadState("state"))
        );
    }

    #[test]
    fn a_feedforward_is_checked() {
        let c = proportional();
        assert_eq!(
            c.clone().with_feedforward(vec![]),
            Err(Error::Empty("feedforward"))
        );
        assert_eq!(
            c.clone().with_feedforward(vec![0.0, f64::NAN]),
            Err(Error::NonFinite("feedforward"))
        );
        assert_eq!(
            c.clone().with_feedforward(vec![0.0; MAX_FEEDFORWARD + 1]),
            Err(Error::AtMost("feedforward", MAX_FEEDFORWARD, "samples"))
        );
        let free = Controller::new(
            Pid::new(1.0, 0.0, 0.0).unwrap(),
            None,
            Some(pi_inverse()),
            1e-4,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap();
        let on_command = free
            .clone()
            .with_compensator_at(CompensatorAt::Command)
            .unwrap();
        assert!(matches!(
            on_command.with_feedforward(vec![0.1]),
            Err(Error::Expected("feedforward", _))
        ));
        let with_ff = free.with_feedforward(vec![0.1]).unwrap();
        assert!(matches!(
            with_ff.clone().with_compensator_at(CompensatorAt::Command),
            Err(Error::Expected("feedforward", _))
        ));
        // Re-zeroing keeps it.
        assert_eq!(with_ff.rezeroed(0.05, 0.0).unwrap().feedforward(), &[0.1]);
    }

    #[test]
    fn a_preview_filter_feeds_the_compensator_the_window_and_the_past() {
        // v_k = sum_m h_m r_{k+m-past}, the references before the first sample
        // at 0, then u = H^-1(v) + PID(e): the compensator stepped on its own,
        // the PID as the controller without a compensator.
        let taps = vec![0.1, -0.3, 1.5, 0.4, -0.2, 0.05];
        let past = 2;
        let ahead = taps.len() - past;
        let pid = Pid::new(0.3, 0.05, 0.02).unwrap();
        let inf = f64::INFINITY;
        let c = Controller::new(pid, None, Some(pi_inverse()), 1e-4, 0, -inf, inf)
            .and_then(|c| c.with_preview_filter(taps.clone(), past))
            .unwrap();
        assert_eq!(c.window_len(), ahead);
        let fb = Controller::new(pid, None, None, 1e-4, 0, -inf, inf).unwrap();
        let (r, y) = signals(120);
        let n = r.len() - ahead;
        let op = pi_inverse();
        let mut st = vec![0.0; op.state_len()];
        op.init_state(&mut st);
        let (mut s, mut t) = (c.state(), fb.state());
        let at = |i: isize| if i < 0 { 0.0 } else { r[i as usize] };
        for k in 0..n {
            let v: f64 = (0..taps.len())
                .map(|m| taps[m] * at(k as isize + m as isize - past as isize))
                .sum();
            let want = op.step(&mut st, v) + fb.step(&mut t, r[k], y[k], f64::NAN).unwrap();
            let got = c.step_window(&mut s, &r[k..], y[k]).unwrap();
            assert!((got - want).abs() <= 1e-12, "{k}: {got} vs {want}");
        }
        // The past references are the state's last values, newest first.
        let mut v = vec![0.0; c.state_len()];
        c.get_state(&s, &mut v).unwrap();
        assert_eq!(&v[v.len() - past..], &[r[n - 1], r[n - 2]]);
        let mut back = c.state();
        c.set_state(&mut back, &v).unwrap();
        assert_eq!(flat(&c, &back), flat(&c, &s));
        // A refused sample records nothing; bad windows are named.
        let before = flat(&c, &s);
        assert_eq!(
            c.step_window(&mut s, &[1e308, 0.0, 0.0, 0.0], -1e308),
            Err(REFUSED_ERROR)
        );
        assert!(matches!(
            c.step_window(&mut s, &r[..ahead - 1], 0.0),
            Err(Error::Expected("window", _))
        ));
        assert_eq!(
            c.step_window(&mut s, &[0.0, f64::NAN, 0.0, 0.0], 0.0),
            Err(Error::NonFinite("window"))
        );
        assert_eq!(flat(&c, &s), before);
        // step() records the reference too, so the forms mix.
        c.step(&mut s, 0.25, 0.2, f64::NAN).unwrap();
        c.get_state(&s, &mut v).unwrap();
        assert_eq!(v[v.len() - past], 0.25);
        // A controller without one refuses the window form.
        assert!(matches!(
            fb.step_window(&mut fb.state(), &r, 0.0),
            Err(Error::Expected("preview_taps", _))
        ));
    }

    #[test]
    fn a_preview_filter_is_checked() {
        let c = proportional();
        assert_eq!(
            c.clone().with_preview_filter(vec![], 0),
            Err(Error::Empty("preview_taps"))
        );
        assert!(matches!(
            c.clone().with_preview_filter(vec![1.0, 2.0], 2),
            Err(Error::Expected("preview_past", _))
        ));
        assert_eq!(
            c.clone().with_preview_filter(vec![f64::NAN], 0),
            Err(Error::NonFinite("preview_taps"))
        );
        assert_eq!(
            c.clone()
                .with_preview_filter(vec![0.0; MAX_PREVIEW_TAPS + 1], 0),
            Err(Error::AtMost("preview_taps", MAX_PREVIEW_TAPS, "taps"))
        );
        let ff = c.clone().with_feedforward(vec![0.1]).unwrap();
        assert!(matches!(
            ff.with_preview_filter(vec![1.0], 0),
            Err(Error::Expected("preview_taps", _))
        ));
        let pf = c.with_preview_filter(vec![1.0], 0).unwrap();
        assert!(matches!(
            pf.with_feedforward(vec![0.1]),
            Err(Error::Expected("feedforward", _))
        ));
    }

    use crate::operator::bits;

    proptest! {
        #[test]
        fn state_round_trips_and_continues_bit_for_bit(
            split in 1usize..150, delay in 0usize..5,
            lo in -3.0f64..-0.5, hi in 0.5f64..3.0,
        ) {
            let c = Controller::new(Pid::new(0.8, 0.2, 0.1).unwrap(), Some(rc()), Some(pi_inverse()), 1e-4, delay, lo, hi)
                .and_then(|c| c.with_filters(vec![notch()]))
                .unwrap();
            let (r, y) = signals(200);
            let step_all = |s: &mut ControllerState, ks: core::ops::Range<usize>| -> Vec<f64> {
                ks.map(|k| c.step(s, r[k], y[k], f64::NAN).unwrap()).collect()
            };
            let mut s = c.state();
            let whole = step_all(&mut s, 0..200);
            let mut s = c.state();
            step_all(&mut s, 0..split);
            let mut flat = vec![0.0; c.state_len()];
            c.get_state(&s, &mut flat).unwrap();
            let mut t = c.state();
            c.set_state(&mut t, &flat).unwrap();
            let rest = step_all(&mut t, split..200);
            prop_assert_eq!(bits(&rest), bits(&whole[split..]));
            prop_assert!(whole.iter().all(|&u| (lo..=hi).contains(&u)));
            // reset returns to rest
            c.reset(&mut t);
            prop_assert_eq!(t, c.state());
        }
    }
}
