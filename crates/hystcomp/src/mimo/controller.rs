//! The multi-axis controller: a decoupling matrix around one single-axis
//! [`Controller`] per actuator.
//!
//! A square stage has `m` actuators and `p = m` outputs (`p >= m` is
//! allowed: the decoupler is `m x p`). The controller is a matrix `M`
//! (`m x p`, typically the pseudo-inverse of the linear part's DC gain) and
//! `m` axes, axis `j` driving actuator `j`, each a whole [`Controller`] (PID,
//! optional RC, its compensator `H_j^-1` on the reference, feedback filters,
//! periodic feedforward, limits with anti-windup, delay and preview),
//! unchanged. At sample `k`:
//!
//! ```text
//! r~ = M r_k,   y~ = M y_k,   r~_ahead = M r_ahead_k
//! u_j = axis_j.step(s_j, r~_j, y~_j, r~_ahead_j)      j = 0..m
//! ```
//!
//! so each axis tracks its decoupled reference with its decoupled
//! measurement: the single-axis step, axis by axis, and no second feedback
//! step. The tracking error an axis sees is `(M (r - y))_j` up to rounding.
//!
//! # Preview
//! [`MimoController::step_vec`] takes one vector `r_ahead` (the reference
//! some samples ahead, `p` values), decoupled as the reference; it fits axes
//! that share a delay. The block form [`MimoController::run`] previews each
//! axis by its own delay `d_j` on the decoupled reference:
//! `r~_ahead_j,k = (M r_{min(k + d_j, n - 1)})_j` (the last sample of the
//! block held at its end, as [`Controller::run`] does).
//!
//! # Refusals
//! A sample is refused as a whole: every input is checked before any axis
//! steps (lengths, finiteness, the decoupled values within the range of a
//! double), and each axis's state is saved before it steps (in its own
//! scratch, as [`Controller::step`] does for itself), so that when a later
//! axis refuses its sample (its compensator's range, an overflow) the axes
//! stepped before it are restored. On any error every axis's state is as
//! before the call. The state holds the scratch, so a step never allocates.
use alloc::vec::Vec;

use crate::controller::{check_signals, Controller, ControllerState, Kept};
use crate::error::{check_count, check_finite, Error, Result};

use super::linear::MAX_CHANNELS;

/// The refusal of a sample whose decoupled reference or measurement
/// overflows.
const REFUSED_DECOUPLED: Error = Error::Expected(
    "decoupler",
    "a decoupled reference and measurement (M r, M y) within the range of a double; \
     the sample is refused and the state is unchanged",
);

/// A multi-axis controller (immutable once built): the decoupling matrix and
/// one [`Controller`] per axis; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoController {
    /// `M`, row-major `m x p`.
    decoupler: Vec<f64>,
    outputs: usize,
    axes: Vec<Controller>,
}

/// The state of a [`MimoController`]: one [`ControllerState`] per axis and
/// the scratch of a step (made by [`MimoController::state`]). Two states are
/// equal when the axes' states are.
#[derive(Debug, Clone, Default)]
pub struct MimoControllerState {
    pub(crate) axes: Vec<ControllerState>,
    /// What each axis saved before it stepped (to undo a refused sample).
    kept: Vec<Option<Kept>>,
    /// The decoupled reference, measurement and preview, and the commands,
    /// `m` values each.
    pub(crate) work: Vec<f64>,
}

impl PartialEq for MimoControllerState {
    fn eq(&self, other: &Self) -> bool {
        self.axes == other.axes
    }
}

impl MimoControllerState {
    /// The state of axis `j`, if there is one.
    pub fn axis(&self, j: usize) -> Option<&ControllerState> {
        self.axes.get(j)
    }
}

impl MimoController {
    /// The controller of the decoupler `decoupler` (row-major `m x p`: one
    /// row per axis, one entry per output) over `p` outputs and the `m`
    /// `axes`. Errors name the parameter: `Empty`/`AtMost("axes", ..)` (1 to
    /// [`MAX_CHANNELS`] axes), `Empty`/`AtMost("outputs", ..)` for `p`,
    /// `Expected("outputs", ..)` for `p < m`, `Expected("decoupler", ..)`
    /// for a decoupler of another size than `m p`, `NonFinite("decoupler")`,
    /// `Expected("axes", ..)` for axes of different sample times (relative
    /// 1e-9).
    pub fn new(decoupler: Vec<f64>, p: usize, axes: Vec<Controller>) -> Result<MimoController> {
        let m = axes.len();
        check_count("axes", m, MAX_CHANNELS, "axes")?;
        check_count("outputs", p, MAX_CHANNELS, "outputs")?;
        if p < m {
            return Err(Error::Expected(
                "outputs",
                "at least as many outputs p as axes m (the decoupler is m x p)",
            ));
        }
        if decoupler.len() != m * p {
            return Err(Error::Expected(
                "decoupler",
                "an m x p matrix: one row per axis, one entry per output",
            ));
        }
        check_finite("decoupler", &decoupler)?;
        let dt = axes[0].dt();
        if axes.iter().any(|a| (a.dt() - dt).abs() > 1e-9 * dt) {
            return Err(Error::Expected(
                "axes",
                "the same sample time dt on every axis",
            ));
        }
        Ok(MimoController {
            decoupler,
            outputs: p,
            axes,
        })
    }

    /// The number of outputs `p`: the length of a reference and of a
    /// measurement vector.
    pub fn inputs(&self) -> usize {
        self.outputs
    }

    /// The number of axes `m`: the length of a command vector.
    pub fn outputs(&self) -> usize {
        self.axes.len()
    }

    /// The decoupler `M`, row-major `m x p`.
    pub fn decoupler(&self) -> &[f64] {
        &self.decoupler
    }

    /// The axes, axis `j` driving actuator `j`.
    pub fn axes(&self) -> &[Controller] {
        &self.axes
    }

    /// The sample time, seconds (every axis's).
    pub fn dt(&self) -> f64 {
        self.axes[0].dt()
    }

    /// A state at rest (allocates every axis's state and the scratch once).
    pub fn state(&self) -> MimoControllerState {
        MimoControllerState {
            axes: self.axes.iter().map(Controller::state).collect(),
            kept: alloc::vec![None; self.axes.len()],
            work: alloc::vec![0.0; 4 * self.axes.len()],
        }
    }

    /// Return a state to rest (no allocation when it belongs to this
    /// controller).
    pub fn reset(&self, s: &mut MimoControllerState) {
        if !self.shaped(s) {
            *s = self.state();
            return;
        }
        for (a, st) in self.axes.iter().zip(&mut s.axes) {
            a.reset(st);
        }
    }

    /// Whether `s` has one state per axis and the scratch of a step.
    fn shaped(&self, s: &MimoControllerState) -> bool {
        let m = self.axes.len();
        s.axes.len() == m && s.kept.len() == m && s.work.len() == 4 * m
    }

    /// Whether every part of `s` belongs to this controller.
    pub(crate) fn fits(&self, s: &MimoControllerState) -> bool {
        self.shaped(s) && self.axes.iter().zip(&s.axes).all(|(a, st)| a.fits(st))
    }

    /// Row `j` of `M` times `x` (`p` values), summed in column order.
    #[inline(always)]
    pub(crate) fn decouple_row(&self, j: usize, x: &[f64]) -> f64 {
        let p = self.outputs;
        let row = &self.decoupler[j * p..(j + 1) * p];
        let mut v = 0.0;
        for (a, b) in row.iter().zip(x) {
            v += a * b;
        }
        v
    }

    /// `out = M x` (`x` of `p`, `out` of `m` values).
    #[inline(always)]
    pub(crate) fn decouple(&self, x: &[f64], out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.decouple_row(j, x);
        }
    }

    /// One sample: the commands `u` (`m` values) for the reference `r` and
    /// the measurement `y` (`p` values each) and, when the caller knows it,
    /// `r_ahead`, the reference the axes' delay ahead (`p` values; without
    /// it each compensator acts on its decoupled reference). Errors, each
    /// leaving every axis's state unchanged: `LengthMismatch` naming
    /// `"reference"`, `"measurement"`, `"reference_ahead"` or `"command"`,
    /// `NonFinite` naming the first three, `BadState("state")` for a state
    /// of another controller, [`Expected("decoupler", ..)`](Error::Expected)
    /// when `M r` or `M y` overflows, and an axis's refusal as
    /// [`Controller::step`] names it. `u` is written only on success. Never
    /// allocates.
    pub fn step_vec(
        &self,
        s: &mut MimoControllerState,
        r: &[f64],
        y: &[f64],
        r_ahead: Option<&[f64]>,
        u: &mut [f64],
    ) -> Result<()> {
        let (m, p) = (self.axes.len(), self.outputs);
        if r.len() != p {
            return Err(Error::LengthMismatch("reference"));
        }
        check_signals(r, y, u, p, m)?;
        if let Some(a) = r_ahead {
            if a.len() != p {
                return Err(Error::LengthMismatch("reference_ahead"));
            }
            check_finite("reference_ahead", a)?;
        }
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        let mut work = core::mem::take(&mut s.work);
        let (rd, rest) = work.split_at_mut(m);
        let (yd, rest) = rest.split_at_mut(m);
        let (ad, ud) = rest.split_at_mut(m);
        self.decouple(r, rd);
        self.decouple(y, yd);
        match r_ahead {
            Some(a) => self.decouple(a, ad),
            None => ad.copy_from_slice(rd),
        }
        let res = self.step_decoupled(s, rd, yd, ad, ud);
        if res.is_ok() {
            u.copy_from_slice(ud);
        }
        s.work = work;
        res
    }

    /// One sample on decoupled values (`m` each) into `u`: every axis
    /// stepped, or on a refusal every axis restored (`u` then unspecified).
    #[inline]
    pub(crate) fn step_decoupled(
        &self,
        s: &mut MimoControllerState,
        rd: &[f64],
        yd: &[f64],
        ad: &[f64],
        u: &mut [f64],
    ) -> Result<()> {
        let finite = |x: &[f64]| x.iter().fold(true, |ok, v| ok & v.is_finite());
        if !(finite(rd) & finite(yd) & finite(ad)) {
            return Err(REFUSED_DECOUPLED);
        }
        for (j, a) in self.axes.iter().enumerate() {
            let st = &mut s.axes[j];
            s.kept[j] = Some(a.keep(st, 1));
            match a.advance_checked(st, rd[j], yd[j], ad[j]) {
                Ok(v) => u[j] = v,
                Err(err) => {
                    self.undo(s, j + 1);
                    return Err(err);
                }
            }
        }
        Ok(())
    }

    /// Restore the first `stepped` axes to what they saved before their
    /// sample.
    #[cold]
    fn undo(&self, s: &mut MimoControllerState, stepped: usize) {
        for j in 0..stepped {
            if let Some(kept) = s.kept[j].take() {
                self.axes[j].restore(&mut s.axes[j], kept);
            }
        }
    }

    /// Run over a block of `n` samples: `r` and `y` row-major `(n, p)` (one
    /// vector after another), `u` row-major `(n, m)`; row `k` of `u` is
    /// [`MimoController::step_vec`]'s commands for row `k` of `r` and `y`,
    /// each axis previewed by its own delay on the decoupled reference
    /// (module docs, "Preview"). `LengthMismatch("reference")` when `r` is
    /// not whole rows, `("measurement")`, `("command")` when `y` or `u` does
    /// not match it; `r` and `y` are checked finite before any sample runs;
    /// a sample refused as by `step_vec` undoes the whole block. On any
    /// error every axis's state is as before the call (the commands then
    /// unspecified). Never allocates.
    pub fn run(
        &self,
        s: &mut MimoControllerState,
        r: &[f64],
        y: &[f64],
        u: &mut [f64],
    ) -> Result<()> {
        let (m, p) = (self.axes.len(), self.outputs);
        if !r.len().is_multiple_of(p) {
            return Err(Error::LengthMismatch("reference"));
        }
        let n = r.len() / p;
        check_signals(r, y, u, r.len(), n * m)?;
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        for (j, a) in self.axes.iter().enumerate() {
            s.kept[j] = Some(a.keep(&mut s.axes[j], n));
        }
        for k in 0..n {
            let (rk, yk) = (&r[k * p..(k + 1) * p], &y[k * p..(k + 1) * p]);
            for (j, a) in self.axes.iter().enumerate() {
                let ahead = (k.saturating_add(a.delay())).min(n - 1);
                let rd = self.decouple_row(j, rk);
                let yd = self.decouple_row(j, yk);
                let ad = self.decouple_row(j, &r[ahead * p..(ahead + 1) * p]);
                let res = if (rd.is_finite() & yd.is_finite()) & ad.is_finite() {
                    a.advance_checked(&mut s.axes[j], rd, yd, ad)
                } else {
                    Err(REFUSED_DECOUPLED)
                };
                match res {
                    Ok(v) => u[k * m + j] = v,
                    Err(err) => {
                        self.undo(s, m);
                        return Err(err);
                    }
                }
            }
        }
        Ok(())
    }

    /// Values in the flat form of a state: every axis's
    /// [`Controller::state_len`], axis after axis.
    pub fn state_len(&self) -> usize {
        self.axes.iter().map(Controller::state_len).sum()
    }

    /// Write a state into `out` (length [`MimoController::state_len`], else
    /// `LengthMismatch("state")`): each axis's flat state
    /// ([`Controller::get_state`]), axis 0 first. No allocation.
    pub fn get_state(&self, s: &MimoControllerState, out: &mut [f64]) -> Result<()> {
        if !self.fits(s) {
            return Err(Error::BadState("state"));
        }
        if out.len() != self.state_len() {
            return Err(Error::LengthMismatch("state"));
        }
        let mut at = 0;
        for (a, st) in self.axes.iter().zip(&s.axes) {
            let n = a.state_len();
            a.get_state(st, &mut out[at..at + n])?;
            at += n;
        }
        Ok(())
    }

    /// Restore a state written by [`MimoController::get_state`]: the length
    /// (`LengthMismatch("state")`), then every axis's part checked as
    /// [`Controller::set_state`] checks it, before anything changes (on a
    /// copy of each axis's state: this allocates, so restore a state outside
    /// the real-time loop).
    pub fn set_state(&self, s: &mut MimoControllerState, values: &[f64]) -> Result<()> {
        if values.len() != self.state_len() {
            return Err(Error::LengthMismatch("state"));
        }
        if !self.fits(s) {
            *s = self.state();
        }
        // Checked on a copy of each axis's state first, so that a part
        // refused after others were taken leaves the whole state alone.
        let mut at = 0;
        for (a, st) in self.axes.iter().zip(&s.axes) {
            let n = a.state_len();
            a.set_state(&mut st.clone(), &values[at..at + n])?;
            at += n;
        }
        let mut at = 0;
        for (a, st) in self.axes.iter().zip(&mut s.axes) {
            let n = a.state_len();
            a.set_state(st, &values[at..at + n])?;
            at += n;
        }
        Ok(())
    }
}

// The multi-axis controller's params: its decoupler row by row and its
// axes, each a whole "Controller" model file.
model_file_params! {
    use super::MimoController;
    params MimoControllerParams;

    /// `"MimoController"`: `{"decoupler": [[number]] (m x p, one row per
    /// axis), "axes": [model, ...]}`, the axes `m` whole `"Controller"` model
    /// files (axis `j` drives actuator `j`).
    #[derive(Debug, Clone, PartialEq)]
    pub struct MimoControllerParams {
        /// `M`, row by row.
        pub decoupler: Vec<Vec<f64>>,
        /// The axes' params, one `"Controller"` per axis.
        pub axes: Vec<Params>,
        /// The axes' `meta` blocks, one per axis.
        pub metas: Vec<Option<Meta>>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct MimoControllerRaw<'a> {
        decoupler: Vec<Vec<f64>>,
        #[serde(borrow)]
        axes: Vec<&'a RawValue>,
    }

    impl KindParams for MimoControllerParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let r: MimoControllerRaw<'_> = typed(kind, raw)?;
            let max = crate::mimo::MAX_CHANNELS;
            let d = &r.decoupler;
            crate::error::check_count("decoupler", d.len(), max, "rows (axes)")
                .and_then(|()| {
                    let cols = d.iter().map(Vec::len).max().unwrap_or(0);
                    crate::error::check_count("decoupler", cols, max, "columns (outputs)")
                })
                .and_then(|()| crate::mimo::linear::rectangular("decoupler", d))
                .map_err(core(kind))?;
            let (axes, metas) = nested_models(kind, "axes", &r.axes, max, "axes")?;
            if let Some(other) = axes.iter().find(|a| a.kind() != Kind::Controller) {
                return Err(FileError::new(
                    FileErrorCode::WrongKind,
                    "axes",
                    format!(
                        "{kind}: axes: expected \"Controller\" models, got kind {:?}",
                        other.kind().name()
                    ),
                ));
            }
            Ok(MimoControllerParams { decoupler: r.decoupler, axes, metas })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("decoupler", Field::Grid(&self.decoupler));
            f("axes", Field::Models(&self.axes, &self.metas));
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let axes = self
                .axes
                .iter()
                .map(|a| match a.build().map_err(|e| e.context(&format!("{kind}: axes")))? {
                    Model::Controller(c) => Ok(c),
                    _ => Err(FileError::from_core(kind, Error::Invalid("axes"))),
                })
                .collect::<Result<Vec<_>, _>>()?;
            let p = self.decoupler.first().map_or(0, Vec::len);
            if self.decoupler.len() != axes.len() {
                return Err(FileError::from_core(
                    kind,
                    Error::Expected("decoupler", "one row per axis (as many rows as axes)"),
                ));
            }
            let flat = self.decoupler.concat();
            let c = MimoController::new(flat, p, axes).map_err(core(kind))?;
            Ok(Model::MimoController(c))
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pid::Pid;
    use crate::play::Play;
    use crate::repetitive::{q_from_cutoff, RepetitiveControl};
    use crate::AnyOperator;
    use std::{vec, vec::Vec};

    /// Two different axes: a PID with an RC and a play compensator previewed
    /// by 2 samples, limited; a PI without, previewed by 1.
    pub(crate) fn axes() -> Vec<Controller> {
        let rc =
            RepetitiveControl::new(20, 0.5, q_from_cutoff(300.0, 1e-3).unwrap(), 2, 0).unwrap();
        let play = AnyOperator::Play(Play::new(0.05, 0.0).unwrap());
        vec![
            Controller::new(
                Pid::new(0.3, 0.1, 0.01).unwrap(),
                Some(rc),
                Some(play),
                1e-3,
                2,
                -3.0,
                3.0,
            )
            .unwrap(),
            Controller::new(
                Pid::new(0.2, 0.05, 0.0).unwrap(),
                None,
                None,
                1e-3,
                1,
                f64::NEG_INFINITY,
                f64::INFINITY,
            )
            .unwrap(),
        ]
    }

    /// `n` rows of `p` values: sines of different frequencies and phases.
    pub(crate) fn rows(n: usize, p: usize, phase: f64) -> Vec<f64> {
        (0..n * p)
            .map(|i| {
                let (k, c) = ((i / p) as f64, (i % p) as f64);
                (0.02 * (c + 1.0) * k + phase * (c + 1.0)).sin()
            })
            .collect()
    }

    fn flat(c: &MimoController, s: &MimoControllerState) -> Vec<u64> {
        let mut v = vec![0.0; c.state_len()];
        c.get_state(s, &mut v).unwrap();
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn the_identity_is_each_axis_on_its_own() {
        let axes = axes();
        let c = MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, axes.clone()).unwrap();
        let (r, y) = (rows(300, 2, 0.0), rows(300, 2, 0.3));
        let mut s = c.state();
        let mut each: Vec<_> = axes.iter().map(Controller::state).collect();
        let mut u = [0.0; 2];
        for k in 0..300 {
            let (rk, yk) = (&r[2 * k..2 * k + 2], &y[2 * k..2 * k + 2]);
            c.step_vec(&mut s, rk, yk, None, &mut u).unwrap();
            for j in 0..2 {
                let want = axes[j].step(&mut each[j], rk[j], yk[j], f64::NAN).unwrap();
                assert_eq!(u[j].to_bits(), want.to_bits(), "sample {k}, axis {j}");
            }
        }
    }

    #[test]
    fn a_coupled_decoupler_feeds_each_axis_its_row() {
        // p = 3 outputs, m = 2 axes: each axis gets row j of M times r, y
        // and r_ahead (written out here term by term).
        let m_ = [0.9, -0.2, 0.1, 0.3, 1.1, -0.4];
        let axes = axes();
        let c = MimoController::new(m_.to_vec(), 3, axes.clone()).unwrap();
        assert_eq!((c.inputs(), c.outputs()), (3, 2));
        let (r, y, a) = (rows(200, 3, 0.0), rows(200, 3, 0.2), rows(200, 3, 0.1));
        let row =
            |j: usize, x: &[f64]| m_[3 * j] * x[0] + m_[3 * j + 1] * x[1] + m_[3 * j + 2] * x[2];
        let mut s = c.state();
        let mut each: Vec<_> = axes.iter().map(Controller::state).collect();
        let mut u = [0.0; 2];
        for k in 0..200 {
            let (rk, yk, ak) = (
                &r[3 * k..3 * k + 3],
                &y[3 * k..3 * k + 3],
                &a[3 * k..3 * k + 3],
            );
            c.step_vec(&mut s, rk, yk, Some(ak), &mut u).unwrap();
            for j in 0..2 {
                let want = axes[j]
                    .step(&mut each[j], row(j, rk), row(j, yk), row(j, ak))
                    .unwrap();
                assert!((u[j] - want).abs() <= 1e-12 * (1.0 + want.abs()), "{k} {j}");
            }
        }
    }

    #[test]
    fn a_block_previews_each_axis_by_its_own_delay() {
        let m_ = vec![1.0, 0.2, -0.3, 0.8];
        let c = MimoController::new(m_, 2, axes()).unwrap();
        let n = 120;
        let (r, y) = (rows(n, 2, 0.0), rows(n, 2, 0.4));
        let mut u = vec![0.0; 2 * n];
        let mut s = c.state();
        c.run(&mut s, &r, &y, &mut u).unwrap();
        // The same by steps, each axis with its own preview: r_ahead of axis
        // j is the reference d_j ahead, so step the axes apart.
        let mut t = c.state();
        for k in 0..n {
            for (j, a) in c.axes().iter().enumerate() {
                let ahead = (k + a.delay()).min(n - 1);
                let rd = c.decouple_row(j, &r[2 * k..2 * k + 2]);
                let yd = c.decouple_row(j, &y[2 * k..2 * k + 2]);
                let ad = c.decouple_row(j, &r[2 * ahead..2 * ahead + 2]);
                let want = a.step(&mut t.axes[j], rd, yd, ad).unwrap();
                assert_eq!(u[2 * k + j].to_bits(), want.to_bits(), "{k} {j}");
            }
        }
        assert_eq!(s, t);
        // Blocks continue one another: two halves give the whole.
        let mut v = vec![0.0; 2 * n];
        let mut h = c.state();
        c.run(&mut h, &r[..2 * n], &y[..2 * n], &mut v).unwrap();
        assert_eq!(v, u);
    }

    #[test]
    fn a_refused_axis_leaves_every_axis_unchanged() {
        // Axis 1's compensator (a limited Duhem model's inverse) has no
        // command for a decoupled reference of 5: axis 0, stepped first, is
        // restored too.
        let duhem = crate::duhem::Duhem::new(2.0, &[0.0, 1.0], &[0.8], 0.0, Some((-1.0, 1.0)))
            .unwrap()
            .inverse()
            .unwrap();
        let mut axes = axes();
        axes[1] = Controller::new(
            Pid::new(1.0, 1.0, 0.0).unwrap(),
            None,
            Some(AnyOperator::Duhem(duhem)),
            1e-3,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap();
        let c = MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, axes).unwrap();
        let mut s = c.state();
        let mut u = [0.0; 2];
        for k in 0..30 {
            let r = [0.01 * k as f64, 0.01 * k as f64];
            c.step_vec(&mut s, &r, &[0.0, 0.0], None, &mut u).unwrap();
        }
        let before = flat(&c, &s);
        let u_before = u;
        let err = c
            .step_vec(&mut s, &[0.1, 5.0], &[0.0, 0.0], None, &mut u)
            .unwrap_err();
        assert_eq!(err.parameter(), "compensator");
        assert_eq!(flat(&c, &s), before);
        assert_eq!(u, u_before, "the commands are written only on success");
        let mut ub = [0.0; 6];
        let err = c
            .run(&mut s, &[0.1, 0.1, 0.1, 5.0, 0.1, 0.1], &[0.0; 6], &mut ub)
            .unwrap_err();
        assert_eq!(err.parameter(), "compensator");
        assert_eq!(flat(&c, &s), before);
    }

    #[test]
    fn bad_inputs_are_refused_by_name_and_change_nothing() {
        let c = MimoController::new(vec![1.0, 0.5, 0.0, 1.0], 2, axes()).unwrap();
        let mut s = c.state();
        let mut u = [0.0; 2];
        c.step_vec(&mut s, &[0.1, 0.2], &[0.0, 0.0], None, &mut u)
            .unwrap();
        let before = flat(&c, &s);
        let nan = f64::NAN;
        type Case<'c> = (&'c [f64], &'c [f64], Option<&'c [f64]>, usize, &'static str);
        let cases: [Case<'_>; 9] = [
            (&[0.1], &[0.0, 0.0], None, 2, "reference"),
            (&[0.1, 0.2], &[0.0], None, 2, "measurement"),
            (&[0.1, 0.2], &[0.0, 0.0], None, 3, "command"),
            (&[0.1, 0.2], &[0.0, 0.0], Some(&[0.0]), 2, "reference_ahead"),
            (&[nan, 0.2], &[0.0, 0.0], None, 2, "reference"),
            (&[0.1, 0.2], &[0.0, f64::INFINITY], None, 2, "measurement"),
            (
                &[0.1, 0.2],
                &[0.0, 0.0],
                Some(&[nan, 0.0]),
                2,
                "reference_ahead",
            ),
            (&[1.5e308, 1.5e308], &[0.0, 0.0], None, 2, "decoupler"),
            // an axis's own refusal: its decoupled error r - y overflows
            (&[1e308, 0.0], &[-1e308, 0.0], None, 2, "error"),
        ];
        for (r, y, a, m, name) in cases {
            let mut u = vec![7.0; m];
            let err = c.step_vec(&mut s, r, y, a, &mut u).unwrap_err();
            assert_eq!(err.parameter(), name, "{r:?} {y:?} {a:?}");
            assert_eq!(flat(&c, &s), before);
            assert!(u.iter().all(|&v| v == 7.0));
        }
        let other = MimoController::new(vec![1.0], 1, vec![axes()[1].clone()]).unwrap();
        let mut wrong = other.state();
        let err = c.step_vec(&mut wrong, &[0.1, 0.2], &[0.0, 0.0], None, &mut u);
        assert_eq!(err.unwrap_err(), Error::BadState("state"));
        let mut ub = vec![0.0; 4];
        let bad_runs: [(&[f64], &[f64], usize, &str); 4] = [
            (&[0.1, 0.2, 0.3], &[0.0; 3], 2, "reference"),
            (&[0.1, 0.2, 0.3, 0.4], &[0.0; 2], 4, "measurement"),
            (&[0.1, 0.2, 0.3, 0.4], &[0.0; 4], 2, "command"),
            (&[0.1, 0.2, nan, 0.4], &[0.0; 4], 4, "reference"),
        ];
        for (r, y, m, name) in bad_runs {
            ub.resize(m, 0.0);
            assert_eq!(c.run(&mut s, r, y, &mut ub).unwrap_err().parameter(), name);
            assert_eq!(flat(&c, &s), before);
        }
    }

    #[test]
    fn parameters_are_checked_by_name() {
        let a = axes();
        let slow = Controller::new(
            Pid::new(0.1, 0.0, 0.0).unwrap(),
            None,
            None,
            2e-3,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap();
        let cases: [(Vec<f64>, usize, Vec<Controller>, Error); 7] = [
            (vec![], 1, vec![], Error::Empty("axes")),
            (vec![1.0, 0.0], 0, a.clone(), Error::Empty("outputs")),
            (vec![1.0, 0.0], 1, a.clone(), Error::Expected("outputs", "")),
            (
                vec![1.0, 0.0, 0.0],
                2,
                a.clone(),
                Error::Expected("decoupler", ""),
            ),
            (
                vec![1.0, 0.0, f64::NAN, 1.0],
                2,
                a.clone(),
                Error::NonFinite("decoupler"),
            ),
            (
                vec![1.0, 0.0, 0.0, 1.0],
                2,
                vec![a[0].clone(), slow],
                Error::Expected("axes", ""),
            ),
            (
                vec![1.0; 65 * 65],
                65,
                vec![a[1].clone(); 65],
                Error::AtMost("axes", 64, "axes"),
            ),
        ];
        for (m_, p, axes, want) in cases {
            let err = MimoController::new(m_, p, axes).unwrap_err();
            assert_eq!(err.parameter(), want.parameter(), "{err}");
            assert_eq!(
                core::mem::discriminant(&err),
                core::mem::discriminant(&want)
            );
        }
    }

    #[test]
    fn a_state_round_trips_and_a_bad_one_changes_nothing() {
        let c = MimoController::new(vec![1.0, 0.2, -0.3, 0.8], 2, axes()).unwrap();
        let n = 50;
        let (r, y) = (rows(n, 2, 0.0), rows(n, 2, 0.4));
        let mut s = c.state();
        let mut u = vec![0.0; 2 * n];
        c.run(&mut s, &r, &y, &mut u).unwrap();
        let mut v = vec![0.0; c.state_len()];
        c.get_state(&s, &mut v).unwrap();
        assert_eq!(
            c.state_len(),
            c.axes()[0].state_len() + c.axes()[1].state_len()
        );
        // The flat state is the axes' flat states, axis 0 first.
        let mut a0 = vec![0.0; c.axes()[0].state_len()];
        c.axes()[0].get_state(s.axis(0).unwrap(), &mut a0).unwrap();
        assert_eq!(&v[..a0.len()], &a0[..]);
        let mut t = c.state();
        c.set_state(&mut t, &v).unwrap();
        assert_eq!(flat(&c, &t), flat(&c, &s));
        // A state whose second axis's part is refused leaves all alone.
        let mut bad = v.clone();
        *bad.last_mut().unwrap() = f64::NAN;
        let before = flat(&c, &t);
        assert!(c.set_state(&mut t, &bad).is_err());
        assert_eq!(flat(&c, &t), before);
        assert_eq!(
            c.set_state(&mut t, &v[1..]).unwrap_err(),
            Error::LengthMismatch("state")
        );
        c.reset(&mut t);
        assert_eq!(t, c.state());
    }

    #[cfg(feature = "serde")]
    mod file {
        use crate::model_file::{load, FileErrorCode, Model};
        use std::format;

        fn axis(kp: f64, dt: f64) -> std::string::String {
            format!(
                r#"{{"schema": 1, "kind": "Controller", "params": {{"pid": {{"schema": 1,
                "kind": "PID", "params": {{"kp": {kp}, "ki": 0.1, "kd": 0, "dt": {dt}}}}},
                "dt": {dt}, "delay": 2}}}}"#
            )
        }

        fn file(decoupler: &str, axes: &str) -> std::string::String {
            format!(
                r#"{{"schema": 1, "kind": "MimoController", "params":
                {{"decoupler": {decoupler}, "axes": [{axes}]}}}}"#
            )
        }

        #[test]
        fn a_file_builds_the_decoupler_and_its_axes() {
            let text = file(
                "[[1.0, 0.2, 0.0], [-0.1, 0.9, 0.3]]",
                &format!("{}, {}", axis(0.5, 1e-3), axis(0.7, 1e-3)),
            );
            let Model::MimoController(c) = load(text.as_bytes()).unwrap() else {
                panic!("not a MimoController")
            };
            assert_eq!((c.inputs(), c.outputs()), (3, 2));
            assert_eq!(c.decoupler(), &[1.0, 0.2, 0.0, -0.1, 0.9, 0.3]);
            assert_eq!(c.axes()[1].pid().kp(), 0.7);
            assert_eq!(c.axes()[0].delay(), 2);
        }

        #[test]
        fn bad_files_are_refused_naming_the_field() {
            let two = format!("{}, {}", axis(0.5, 1e-3), axis(0.7, 1e-3));
            let bad = |text: std::string::String| load(text.as_bytes()).unwrap_err();
            let pid = r#"{"schema": 1, "kind": "PID", "params": {"kp": 1, "ki": 0, "kd": 0, "dt": 0.001}}"#;
            let rows = std::vec!["[1.0]"; crate::mimo::MAX_CHANNELS + 1].join(", ");
            let many = std::vec![axis(0.5, 1e-3); crate::mimo::MAX_CHANNELS + 1].join(", ");
            let cases = [
                (
                    file("[[1.0, 0.0], [0.0]]", &two),
                    FileErrorCode::Invalid,
                    "decoupler",
                ),
                (
                    file("[[1.0, 0.0]]", &two),
                    FileErrorCode::Invalid,
                    "decoupler",
                ),
                (
                    file("[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]", &axis(0.5, 1e-3)),
                    FileErrorCode::Invalid,
                    "decoupler",
                ),
                (file("[]", &two), FileErrorCode::Invalid, "decoupler"),
                (
                    file(&format!("[{rows}]"), &two),
                    FileErrorCode::TooLarge,
                    "decoupler",
                ),
                (
                    file(
                        "[[1.0, 0.0], [0.0, 1.0]]",
                        &format!("{}, {pid}", axis(0.5, 1e-3)),
                    ),
                    FileErrorCode::WrongKind,
                    "axes",
                ),
                (
                    file(
                        "[[1.0, 0.0], [0.0, 1.0]]",
                        &format!("{}, {}", axis(0.5, 1e-3), axis(0.5, 2e-3)),
                    ),
                    FileErrorCode::Invalid,
                    "axes",
                ),
                (
                    file("[[1.0, 0.0], [0.0, 1.0]]", &many),
                    FileErrorCode::TooLarge,
                    "axes",
                ),
                (
                    file("[[1.0, 0.0], [0.0, 1.0]]", ""),
                    FileErrorCode::Invalid,
                    "axes",
                ),
            ];
            for (text, code, name) in cases {
                let e = bad(text.clone());
                assert_eq!((e.code, e.parameter), (code, name), "{e:?}\n{text}");
            }
            // a bad nested axis names its own field, within the axes
            let broken =
                axis(0.5, 1e-3).replace(r#""delay": 2"#, r#""delay": 2, "u_min": 1, "u_max": 0"#);
            let e = bad(file(
                "[[1.0, 0.0], [0.0, 1.0]]",
                &format!("{}, {broken}", axis(0.5, 1e-3)),
            ));
            assert_eq!(e.parameter, "u_max");
            assert!(e.message.contains("MimoController: axes"), "{}", e.message);
            let extra = file("[[1.0]]", &axis(0.5, 1e-3)).replace(r#""axes""#, r#""x": 1, "axes""#);
            let e = bad(extra);
            assert_eq!(e.parameter, "params");
            assert!(e.message.contains("unknown key `x`"), "{}", e.message);
        }
    }
}
