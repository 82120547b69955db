//! The multi-axis closed loop: a [`MimoController`] around a multi-input
//! plant ([`AnyMimo`]: a state space, or a Hammerstein or LFR model holding
//! its actuators' hysteresis), stepped together with the timing of the
//! single-axis [`ClosedLoop`](crate::closed_loop::ClosedLoop).
//!
//! At sample `k`: the plant's outputs `y_k` (`p` values; they depend only on
//! inputs before `k`, since the plant must have no direct feedthrough), the
//! measurement `y_k + noise_k`, the controller's step (the decoupler, then
//! each axis's own feedback step, [`Controller`](crate::Controller)'s)
//! giving the commands `u_k` (`m` values), and finally the plant advanced
//! with `u_k`. The signals are rows: `y`, the measured tracking error
//! `e = r - (y + noise)` and the reference are `(n, p)`, the commands
//! `(n, m)`, row-major.
//!
//! The plant's `y_k` is read by stepping a copy of its state (kept in the
//! loop's state) with a zero input: without feedthrough that is the output
//! of the real step that follows, which then advances the plant with `u_k`.
//! A plant sample so costs two steps; nothing allocates per sample.
use alloc::vec::Vec;

use super::controller::{MimoController, MimoControllerState};
use super::operator::MimoOperator;
use crate::closed_loop::{check_block, checked_bound, diverged_block, LoopSignals};
use crate::error::{Error, Result};
use crate::AnyMimo;

/// A multi-axis controller around a multi-input plant, borrowed. Build with
/// [`MimoLoop::new`] and the `with_*` methods; run with
/// [`MimoLoop::simulate`] or, block by block, [`MimoLoop::run`].
///
/// cbindgen:ignore
#[derive(Clone, Copy)]
pub struct MimoLoop<'a> {
    controller: &'a MimoController,
    plant: &'a AnyMimo,
    preview: bool,
    bound: f64,
}

/// The states of a [`MimoLoop`]'s blocks (controller, plant) and its
/// scratch, owned; made by [`MimoLoop::state`], advanced by
/// [`MimoLoop::run`]. The default is an empty state that fits no loop.
#[derive(Debug, Clone, Default)]
pub struct MimoLoopState {
    c: MimoControllerState,
    g: Vec<f64>,
    /// The copy of the plant's state a sample reads `y_k` from.
    peek: Vec<f64>,
    /// The measurement (`p`), a zero input (`m`) and the plant's output of
    /// the real step (`p`).
    work: Vec<f64>,
    samples: u64,
    diverged: bool,
}

impl MimoLoopState {
    /// Samples run since rest (up to the divergence, if any).
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The plant's state vector.
    pub fn plant(&self) -> &[f64] {
        &self.g
    }

    /// Whether the loop diverged (every later block is NaN until a reset).
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// The controller's state.
    pub fn controller(&self) -> &MimoControllerState {
        &self.c
    }
}

impl<'a> MimoLoop<'a> {
    /// `controller` around `plant`. The plant takes the controller's `m`
    /// commands and gives its `p` outputs (`Expected("plant", ..)`
    /// otherwise), runs at its sample time (relative 1e-9,
    /// `Expected("plant", ..)`) and has no direct feedthrough
    /// (`NotStrictlyProper("plant")`), so there is no algebraic loop.
    pub fn new(controller: &'a MimoController, plant: &'a AnyMimo) -> Result<Self> {
        if plant.inputs() != controller.outputs() || plant.outputs() != controller.inputs() {
            return Err(Error::Expected(
                "plant",
                "a plant of one input per axis (m) and the controller's p outputs",
            ));
        }
        let (dt, pdt) = (controller.dt(), plant.sample_time());
        if (dt - pdt).abs() > 1e-9 * dt {
            return Err(Error::Expected(
                "plant",
                "a plant at the controller's sample time dt",
            ));
        }
        if plant.feeds_through() {
            return Err(Error::NotStrictlyProper("plant"));
        }
        Ok(MimoLoop {
            controller,
            plant,
            preview: false,
            bound: f64::INFINITY,
        })
    }

    /// Feed each axis's compensator the decoupled reference its own delay
    /// ahead within each block (as [`MimoController::run`] does), instead of
    /// the reference now.
    pub fn with_preview(self, preview: bool) -> Self {
        MimoLoop { preview, ..self }
    }

    /// Stop the simulation as diverged when any `|y_i|` exceeds `bound`
    /// (default: infinity, i.e. only when a signal stops being finite).
    /// `bound` must be positive (`NotPositive`, NaN `NonFinite("bound")`).
    pub fn with_bound(self, bound: f64) -> Result<Self> {
        let bound = checked_bound(bound)?;
        Ok(MimoLoop { bound, ..self })
    }

    /// The states of every block at rest, allocated once.
    pub fn state(&self) -> MimoLoopState {
        let (m, p, n) = (
            self.controller.outputs(),
            self.controller.inputs(),
            self.plant.state_len(),
        );
        let mut s = MimoLoopState {
            c: self.controller.state(),
            g: alloc::vec![0.0; n],
            peek: alloc::vec![0.0; n],
            work: alloc::vec![0.0; 2 * p + m],
            samples: 0,
            diverged: false,
        };
        self.reset(&mut s);
        s
    }

    /// Return a state to rest (no allocation when it belongs to this loop).
    pub fn reset(&self, s: &mut MimoLoopState) {
        let (m, p, n) = (
            self.controller.outputs(),
            self.controller.inputs(),
            self.plant.state_len(),
        );
        self.controller.reset(&mut s.c);
        s.g.resize(n, 0.0);
        self.plant.init_state(&mut s.g);
        s.peek.resize(n, 0.0);
        s.work.clear();
        s.work.resize(2 * p + m, 0.0);
        s.diverged = false;
        s.samples = 0;
    }

    /// Simulate from rest over the reference `r` (row-major `(n, p)`);
    /// arguments and divergence as in [`MimoLoop::run`].
    pub fn simulate(&self, r: &[f64], noise: Option<&[f64]>, out: LoopSignals<'_>) -> Result<()> {
        self.run(&mut self.state(), r, noise, out)
    }

    /// Continue the loop from `s` over the next block of the reference `r`
    /// (row-major `(n, p)`, whole rows, else `LengthMismatch("reference")`):
    /// `noise`, when given, is added to the measured outputs and is as long
    /// as `r`; `out.y` and `out.e` are `(n, p)`, `out.u` `(n, m)`
    /// (`LengthMismatch` naming the array). Running a reference in blocks
    /// gives the outputs of one run over the whole of it, bit for bit
    /// (with a preview, the blocks hold their own last samples).
    ///
    /// When some `|y_i|` exceeds the bound or a signal stops being finite at
    /// sample `k`, the rows from `k` on are set to NaN and
    /// `Err(Diverged("y"))` is returned; once a state has diverged every
    /// later block is NaN and `Err(Diverged("y"))` (until
    /// [`MimoLoop::reset`]). A state of another loop is refused with
    /// `BadState("loop state")`. As in the single-axis loop, each axis runs
    /// its feedback step without refusing a sample: a non-finite command is
    /// the divergence.
    pub fn run(
        &self,
        s: &mut MimoLoopState,
        r: &[f64],
        noise: Option<&[f64]>,
        mut out: LoopSignals<'_>,
    ) -> Result<()> {
        let (m, p) = (self.controller.outputs(), self.controller.inputs());
        if !r.len().is_multiple_of(p) {
            return Err(Error::LengthMismatch("reference"));
        }
        let n = r.len() / p;
        check_block(r, noise, &out, n * p, n * m)?;
        let ns = self.plant.state_len();
        if !self.controller.fits(&s.c)
            || s.g.len() != ns
            || s.peek.len() != ns
            || s.work.len() != 2 * p + m
        {
            return Err(Error::BadState("loop state"));
        }
        if s.diverged {
            return diverged_block(&mut out, n);
        }
        let mut work = core::mem::take(&mut s.work);
        let res = self.samples(s, &mut work, r, noise, &mut out);
        s.work = work;
        res
    }

    /// The samples of [`MimoLoop::run`], its arguments checked, with the
    /// loop's scratch in `work`.
    fn samples(
        &self,
        s: &mut MimoLoopState,
        work: &mut [f64],
        r: &[f64],
        noise: Option<&[f64]>,
        out: &mut LoopSignals<'_>,
    ) -> Result<()> {
        let c = self.controller;
        let (m, p) = (c.outputs(), c.inputs());
        let n = r.len() / p;
        let (meas, rest) = work.split_at_mut(p);
        let (zero, y_next) = rest.split_at_mut(m);
        for k in 0..n {
            let rk = &r[k * p..(k + 1) * p];
            let yk = &mut out.y[k * p..(k + 1) * p];
            // y_k from the state before u_k: a step of a copy, any input.
            s.peek.copy_from_slice(&s.g);
            zero.fill(0.0);
            self.plant.step_vec(&mut s.peek, zero, yk);
            for (i, v) in meas.iter_mut().enumerate() {
                *v = yk[i] + noise.map_or(0.0, |w| w[k * p + i]);
            }
            let uk = &mut out.u[k * m..(k + 1) * m];
            for (j, (a, st)) in c.axes().iter().zip(&mut s.c.axes).enumerate() {
                let lead = if self.preview { a.delay() } else { 0 };
                let ahead = k.saturating_add(lead).min(n - 1);
                let rd = c.decouple_row(j, rk);
                let yd = c.decouple_row(j, meas);
                let ad = c.decouple_row(j, &r[ahead * p..(ahead + 1) * p]);
                uk[j] = a.advance_with::<false, false, true>(st, rd, yd, ad).0;
            }
            for (i, e) in out.e[k * p..(k + 1) * p].iter_mut().enumerate() {
                *e = rk[i] - meas[i];
            }
            let bounded = yk.iter().all(|v| crate::math::abs(*v) <= self.bound);
            if !(bounded && uk.iter().all(|v| v.is_finite())) {
                out.nan_from(k * p, k * m, k * p);
                s.diverged = true;
                s.samples += k as u64;
                return Err(Error::Diverged("y"));
            }
            self.plant.step_vec(&mut s.g, uk, y_next);
        }
        s.samples += n as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::ClosedLoop;
    use crate::controller::Controller;
    use crate::discrete_tf::DiscreteTF;
    use crate::mimo::controller::tests::{axes, rows};
    use crate::mimo::{Hammerstein, StateSpace};
    use crate::pid::Pid;
    use crate::{AnyOperator, Play, PrandtlIshlinskii};
    use std::{vec, vec::Vec};

    /// Two first-order lags `b_j z^-1 / (1 - a_j z^-1)`, uncoupled.
    fn diagonal(a: [f64; 2], b: [f64; 2]) -> AnyMimo {
        AnyMimo::StateSpace(
            StateSpace::new(
                &[vec![a[0], 0.0], vec![0.0, a[1]]],
                &[vec![b[0], 0.0], vec![0.0, b[1]]],
                &[vec![1.0, 0.0], vec![0.0, 1.0]],
                &[vec![0.0, 0.0], vec![0.0, 0.0]],
                &[],
                1e-3,
            )
            .unwrap(),
        )
    }

    /// A coupled stage: a play and a P-I operator as actuators, then a
    /// coupled second-order linear part with a delayed second input (and
    /// `d` from the first input straight to the second output).
    fn coupled(d: f64) -> AnyMimo {
        let pi =
            PrandtlIshlinskii::new(vec![0.0, 0.1, 0.3], vec![0.6, 0.2, 0.1], 1.0, 1.0, 0.0, 0.0)
                .unwrap();
        let linear = StateSpace::new(
            &[vec![0.8, 0.1], vec![-0.1, 0.85]],
            &[vec![0.2, 0.05], vec![0.04, 0.15]],
            &[vec![1.0, 0.2], vec![0.1, 1.0]],
            &[vec![0.0, 0.0], vec![d, 0.0]],
            &[0, 1],
            1e-3,
        )
        .unwrap();
        let acts = vec![
            AnyOperator::Play(Play::new(0.02, 0.0).unwrap()),
            AnyOperator::PrandtlIshlinskii(pi),
        ];
        AnyMimo::Hammerstein(Hammerstein::new(acts, linear).unwrap())
    }

    fn signals(n: usize, m: usize, p: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        (vec![0.0; n * p], vec![0.0; n * m], vec![0.0; n * p])
    }

    fn simulate(
        lp: &MimoLoop<'_>,
        s: &mut MimoLoopState,
        r: &[f64],
        w: Option<&[f64]>,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Result<()>) {
        let n = r.len() / 2;
        let (mut y, mut u, mut e) = signals(n, 2, 2);
        let res = lp.run(
            s,
            r,
            w,
            LoopSignals {
                y: &mut y,
                u: &mut u,
                e: &mut e,
            },
        );
        (y, u, e, res)
    }

    #[test]
    fn uncoupled_axes_are_two_single_axis_loops() {
        let axes = axes();
        let c = MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, axes.clone()).unwrap();
        let plant = diagonal([0.9, 0.8], [0.1, 0.2]);
        let lp = MimoLoop::new(&c, &plant).unwrap();
        let n = 400;
        let r = rows(n, 2, 0.0);
        let (y, u, e, res) = simulate(&lp, &mut lp.state(), &r, None);
        res.unwrap();
        for (j, (a, b)) in [(0.9, 0.1), (0.8, 0.2)].into_iter().enumerate() {
            let g = DiscreteTF::new(&[0.0, b], &[1.0, -a]).unwrap();
            let one = ClosedLoop::new(&axes[j], &g).unwrap();
            let rj: Vec<f64> = (0..n).map(|k| r[2 * k + j]).collect();
            let (mut ys, mut us, mut es) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            one.simulate(
                &rj,
                None,
                crate::closed_loop::LoopSignals {
                    y: &mut ys,
                    u: &mut us,
                    e: &mut es,
                },
            )
            .unwrap();
            for k in 0..n {
                // the single-axis loop reassociates its sums: equal to rounding
                for (got, want) in [
                    (y[2 * k + j], ys[k]),
                    (u[2 * k + j], us[k]),
                    (e[2 * k + j], es[k]),
                ] {
                    assert!(
                        (got - want).abs() <= 1e-10,
                        "axis {j}, sample {k}: {got} vs {want}"
                    );
                }
            }
        }
    }

    /// The loop written out: `y_k` from a copy of the plant stepped with
    /// zeros, the controller's public step, then the plant's real step.
    fn slow_loop(
        c: &MimoController,
        plant: &AnyMimo,
        r: &[f64],
        w: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let n = r.len() / 2;
        let mut g = vec![0.0; plant.state_len()];
        plant.init_state(&mut g);
        let mut s = c.state();
        let (mut ys, mut us) = (vec![], vec![]);
        for k in 0..n {
            let mut copy = g.clone();
            let mut y = [0.0; 2];
            plant.step_vec(&mut copy, &[0.0, 0.0], &mut y);
            let meas = [y[0] + w[2 * k], y[1] + w[2 * k + 1]];
            let mut u = [0.0; 2];
            c.step_vec(&mut s, &r[2 * k..2 * k + 2], &meas, None, &mut u)
                .unwrap();
            plant.step_vec(&mut g, &u, &mut [0.0; 2]);
            ys.extend(y);
            us.extend(u);
        }
        (ys, us)
    }

    #[test]
    fn a_coupled_stage_follows_the_loop_written_out() {
        let c = MimoController::new(vec![0.95, -0.2, -0.1, 1.1], 2, axes()).unwrap();
        let plant = coupled(0.0);
        let lp = MimoLoop::new(&c, &plant).unwrap();
        let n = 500;
        let r = rows(n, 2, 0.0);
        let w: Vec<f64> = (0..2 * n)
            .map(|i| 1e-3 * ((i * 7919) % 13) as f64 - 6e-3)
            .collect();
        let (y, u, e, res) = simulate(&lp, &mut lp.state(), &r, Some(&w));
        res.unwrap();
        let (ys, us) = slow_loop(&c, &plant, &r, &w);
        assert_eq!(y, ys);
        assert_eq!(u, us);
        for i in 0..2 * n {
            assert_eq!(e[i], r[i] - (y[i] + w[i]));
        }
        // Blocks continue one another, bit for bit.
        let mut s = lp.state();
        let (y1, u1, _, r1) = simulate(&lp, &mut s, &r[..300], Some(&w[..300]));
        let (y2, u2, _, r2) = simulate(&lp, &mut s, &r[300..], Some(&w[300..]));
        r1.unwrap();
        r2.unwrap();
        assert_eq!([y1, y2].concat(), y);
        assert_eq!([u1, u2].concat(), u);
        assert_eq!(s.samples(), n as u64);
    }

    #[test]
    fn a_preview_leads_each_axis_by_its_delay() {
        let c = MimoController::new(vec![1.0, 0.1, 0.0, 1.0], 2, axes()).unwrap();
        let plant = coupled(0.0);
        let lp = MimoLoop::new(&c, &plant).unwrap().with_preview(true);
        let n = 200;
        let r = rows(n, 2, 0.0);
        let (y, u, _, res) = simulate(&lp, &mut lp.state(), &r, None);
        res.unwrap();
        // Written out: each axis's compensator takes the decoupled
        // reference its own delay ahead.
        let mut g = vec![0.0; plant.state_len()];
        plant.init_state(&mut g);
        let mut s = c.state();
        for k in 0..n {
            let mut copy = g.clone();
            let mut yk = [0.0; 2];
            plant.step_vec(&mut copy, &[0.0, 0.0], &mut yk);
            assert_eq!(&yk[..], &y[2 * k..2 * k + 2]);
            let mut uk = [0.0; 2];
            for (j, a) in c.axes().iter().enumerate() {
                let ahead = (k + a.delay()).min(n - 1);
                let rd = c.decouple_row(j, &r[2 * k..2 * k + 2]);
                let yd = c.decouple_row(j, &yk);
                let ad = c.decouple_row(j, &r[2 * ahead..2 * ahead + 2]);
                uk[j] = a.step(&mut s.axes[j], rd, yd, ad).unwrap();
            }
            assert_eq!(&uk[..], &u[2 * k..2 * k + 2], "sample {k}");
            plant.step_vec(&mut g, &uk, &mut [0.0; 2]);
        }
    }

    #[test]
    fn a_plant_with_feedthrough_or_other_shape_is_refused_naming_it() {
        let c = MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, axes()).unwrap();
        let err = MimoLoop::new(&c, &coupled(0.1)).err().unwrap();
        assert_eq!(err, Error::NotStrictlyProper("plant"));
        let three = AnyMimo::StateSpace(crate::mimo::state_space::tests::example(&[]));
        let err = MimoLoop::new(&c, &three).err().unwrap();
        assert_eq!(err.parameter(), "plant");
        let slow = AnyMimo::StateSpace(
            StateSpace::new(
                &[],
                &[],
                &[vec![], vec![]],
                &[vec![0.0, 0.0], vec![0.0, 0.0]],
                &[],
                2e-3,
            )
            .unwrap(),
        );
        assert_eq!(MimoLoop::new(&c, &slow).err().unwrap().parameter(), "plant");
        let plant = coupled(0.0);
        let lp = MimoLoop::new(&c, &plant).unwrap();
        assert_eq!(
            lp.with_bound(0.0).err().unwrap(),
            Error::NotPositive("bound")
        );
        assert_eq!(
            lp.with_bound(f64::NAN).err().unwrap(),
            Error::NonFinite("bound")
        );
        let mut s = lp.state();
        let r = rows(10, 2, 0.0);
        let (mut y, mut u, mut e) = signals(10, 2, 2);
        type Case<'c> = (
            &'c [f64],
            Option<&'c [f64]>,
            usize,
            usize,
            usize,
            &'static str,
        );
        let cases: [Case<'_>; 5] = [
            (&r[..19], None, 20, 20, 20, "reference"),
            (&r, Some(&r[..18]), 20, 20, 20, "noise"),
            (&r, None, 18, 20, 20, "y"),
            (&r, None, 20, 18, 20, "u"),
            (&r, None, 20, 20, 18, "e"),
        ];
        for (rr, w, ny, nu, ne, name) in cases {
            let out = LoopSignals {
                y: &mut y[..ny],
                u: &mut u[..nu],
                e: &mut e[..ne],
            };
            assert_eq!(
                lp.run(&mut s, rr, w, out).unwrap_err(),
                Error::LengthMismatch(name)
            );
        }
        let mut wrong = MimoLoopState::default();
        let out = LoopSignals {
            y: &mut y,
            u: &mut u,
            e: &mut e,
        };
        assert_eq!(
            lp.run(&mut wrong, &r, None, out).unwrap_err(),
            Error::BadState("loop state")
        );
    }

    #[test]
    fn a_diverging_loop_stops_with_nan_rows() {
        // Positive feedback: a PID of negative gain around the lags.
        let bad = Controller::new(
            Pid::new(-3.0, 0.0, 0.0).unwrap(),
            None,
            None,
            1e-3,
            0,
            f64::NEG_INFINITY,
            f64::INFINITY,
        )
        .unwrap();
        let c = MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, vec![bad.clone(), bad]).unwrap();
        let plant = diagonal([0.9, 0.8], [0.5, 0.5]);
        let lp = MimoLoop::new(&c, &plant).unwrap().with_bound(10.0).unwrap();
        let r = vec![1.0; 200];
        let mut s = lp.state();
        let (y, u, e, res) = simulate(&lp, &mut s, &r, None);
        assert_eq!(res.unwrap_err(), Error::Diverged("y"));
        let k = (0..100).find(|&k| y[2 * k].is_nan()).unwrap();
        assert!(k > 1);
        assert!(y[2 * (k - 1)].abs() <= 10.0 && y[2 * (k - 1) + 1].abs() <= 10.0);
        assert!(y[2 * k..]
            .iter()
            .chain(&u[2 * k..])
            .chain(&e[2 * k..])
            .all(|v| v.is_nan()));
        assert!(s.diverged());
        assert_eq!(s.samples(), k as u64);
        let (y2, _, _, res) = simulate(&lp, &mut s, &r[..4], None);
        assert_eq!(res.unwrap_err(), Error::Diverged("y"));
        assert!(y2.iter().all(|v| v.is_nan()));
        lp.reset(&mut s);
        assert!(!s.diverged() && s.samples() == 0);
    }
}
