//! Linear systems, controllers and the closed loop: convert, call the core, raise.
use std::sync::Arc;

use hystcomp::closed_loop::{ClosedLoop, LoopSignals, LoopState};
use hystcomp::controller::{CompensatorAt, Controller};
use hystcomp::discrete_tf::DiscreteTF;
use hystcomp::pid::{Pid, PidState};
use hystcomp::repetitive::{q_from_cutoff, RepetitiveControl};
use hystcomp::{AnyOperator, Error};
use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::{map_block, maybe_detach, output_array, slice, writable, F64Array, F64In};
use crate::errors::IntoPy;
use crate::operators::PyOperator;

/// A discrete transfer function in powers of z^-1 (scipy.signal convention).
#[pyclass(frozen, module = "hystcomp._core", name = "DiscreteTF")]
pub struct PyDiscreteTF {
    pub(crate) tf: DiscreteTF,
}

#[pymethods]
impl PyDiscreteTF {
    #[new]
    fn new(num: PyReadonlyArray1<'_, f64>, den: PyReadonlyArray1<'_, f64>) -> PyResult<Self> {
        let tf = DiscreteTF::new(slice("num", &num)?, slice("den", &den)?).py()?;
        Ok(PyDiscreteTF { tf })
    }

    /// Normalised numerator (den[0] = 1), padded to the common length.
    #[getter]
    fn num<'py>(&self, py: Python<'py>) -> F64Array<'py> {
        self.tf.num().to_vec().into_pyarray(py)
    }

    /// Normalised denominator, padded to the common length.
    #[getter]
    fn den<'py>(&self, py: Python<'py>) -> F64Array<'py> {
        self.tf.den().to_vec().into_pyarray(py)
    }

    /// Filter `u` from rest (as `lfilter(num, den, u)`).
    fn simulate<'py>(&self, py: Python<'py>, u: F64In<'py>) -> PyResult<F64Array<'py>> {
        let tf = &self.tf;
        let (res, y) = map_block(py, "u", &u, |x, y| tf.simulate(x, y))?;
        res.py()?;
        Ok(y)
    }
}

/// The PID of Shan & Leang with optional output limits.
#[pyclass(frozen, module = "hystcomp._core", name = "Pid")]
pub struct PyPid {
    pid: Pid,
}

#[pymethods]
impl PyPid {
    #[new]
    fn new(kp: f64, ki: f64, kd: f64, lo: f64, hi: f64) -> PyResult<Self> {
        let mut pid = Pid::new(kp, ki, kd).py()?;
        if lo.is_finite() || hi.is_finite() || lo.is_nan() || hi.is_nan() {
            pid = pid.with_limits(lo, hi).py()?;
        }
        Ok(PyPid { pid })
    }

    /// The controller output for the error sequence `e`, from rest.
    fn simulate<'py>(&self, py: Python<'py>, e: F64In<'py>) -> PyResult<F64Array<'py>> {
        let pid = &self.pid;
        let (res, u) = map_block(py, "e", &e, |x, u| {
            pid.step_block_finite(&mut PidState::default(), x, u)
        })?;
        res.py()?;
        Ok(u)
    }
}

/// The plug-in repetitive controller of Shan & Leang Fig. 1(a).
#[pyclass(frozen, module = "hystcomp._core", name = "Repetitive")]
pub struct PyRepetitive {
    rc: RepetitiveControl,
}

#[pymethods]
impl PyRepetitive {
    #[new]
    fn new(period: usize, k_rc: f64, a: f64, b: f64, m1: usize, m2: usize) -> PyResult<Self> {
        let rc = RepetitiveControl::new(period, k_rc, (a, b), m1, m2).py()?;
        Ok(PyRepetitive { rc })
    }

    /// The RC output for the error sequence `e`, from rest.
    fn simulate<'py>(&self, py: Python<'py>, e: F64In<'py>) -> PyResult<F64Array<'py>> {
        let rc = &self.rc;
        let mut spare = vec![0.0; rc.ring_len()];
        let (res, o) = map_block(py, "e", &e, |x, o| {
            rc.step_block_finite(&mut rc.state(), &mut spare, x, o)
        })?;
        res.py()?;
        Ok(o)
    }
}

/// `(a, b)` of Q(z) = a/(z+b): unit DC gain, |a|+|b| = 1, -3 dB at `cutoff_hz`.
#[pyfunction(name = "q_from_cutoff")]
pub fn py_q_from_cutoff(cutoff_hz: f64, dt: f64) -> PyResult<(f64, f64)> {
    q_from_cutoff(cutoff_hz, dt).py()
}

/// Shan & Leang's Fig. 2(b) controller over the loop's pieces: the PID, the
/// RC and the feedforward between the PID and the plant, no command limits.
/// `simulate_loop` and `LoopStepper` build it here.
fn fig2b(
    pid: &Pid,
    rc: Option<&RepetitiveControl>,
    ff: Option<&AnyOperator>,
    dt: f64,
) -> hystcomp::error::Result<Controller> {
    Controller::new(
        *pid,
        rc.copied(),
        ff.cloned(),
        dt,
        0,
        f64::NEG_INFINITY,
        f64::INFINITY,
    )?
    .with_compensator_at(CompensatorAt::Command)
}

/// `(y, u, e, diverged_at, out_of_range_at)` of one block of the loop.
pub(crate) type LoopBlock<'py> = (
    F64Array<'py>,
    F64Array<'py>,
    F64Array<'py>,
    Option<usize>,
    Option<usize>,
);

/// A loop's run over `reference` (and `noise`), each borrowed and named in
/// an error: new arrays for its signals, `p` values of `y` and `e` and `m` of
/// `u` for each of the `reference.len() / p` samples, handed to `run` as
/// [`LoopSignals`] (with the GIL released for long references); returns what
/// `run` returns, the number of samples and the three arrays `(y, u, e)`.
/// The single-axis loop is `p = m = 1`.
pub(crate) fn run_signals<'py, T: Send>(
    py: Python<'py>,
    reference: &F64In<'py>,
    noise: Option<&F64In<'py>>,
    (p, m): (usize, usize),
    run: impl FnOnce(&[f64], Option<&[f64]>, LoopSignals<'_>) -> T + Send,
) -> PyResult<(T, usize, F64Array<'py>, F64Array<'py>, F64Array<'py>)> {
    let r = slice("reference", reference)?;
    let w = match noise {
        Some(a) => Some(slice("noise", a)?),
        None => None,
    };
    let n = r.len() / p;
    let (y, u, e) = (
        output_array(py, n * p)?,
        output_array(py, n * m)?,
        output_array(py, n * p)?,
    );
    let t = {
        let (mut yw, mut uw, mut ew) = (y.readwrite(), u.readwrite(), e.readwrite());
        let signals = LoopSignals {
            y: writable("y", &mut yw)?,
            u: writable("u", &mut uw)?,
            e: writable("e", &mut ew)?,
        };
        maybe_detach(py, r.len(), || run(r, w, signals))
    };
    Ok((t, n, y, u, e))
}

/// One block of the loop: borrow `reference` and `noise`, let `run` fill the
/// signals (with the GIL released for long blocks) and return its outcome
/// with the samples it advanced, and turn a divergence into `diverged_at`
/// (the first sample whose `y` is NaN) and a command outside a strict
/// hysteresis model's input range into `out_of_range_at` (the sample whose
/// `u` is outside); other errors raise.
pub(crate) fn loop_block<'py>(
    py: Python<'py>,
    reference: &PyReadonlyArray1<'py, f64>,
    noise: Option<&PyReadonlyArray1<'py, f64>>,
    run: impl FnOnce(&[f64], Option<&[f64]>, LoopSignals<'_>) -> (hystcomp::error::Result<()>, u64)
        + Send,
) -> PyResult<LoopBlock<'py>> {
    let ((outcome, advanced), n, y, u, e) = run_signals(py, reference, noise, (1, 1), run)?;
    let at = usize::try_from(advanced).unwrap_or(n);
    let (diverged_at, out_of_range_at) = match outcome {
        Ok(()) => (None, None),
        Err(Error::Diverged(_)) => (Some(at), None),
        Err(Error::OutOfRange("u")) => (None, Some(at.saturating_sub(1))),
        Err(err) => return Err(crate::errors::to_py(err)),
    };
    Ok((y, u, e, diverged_at, out_of_range_at))
}

/// Simulate the loop of Shan & Leang Fig. 2(b). Returns `(y, u, e,
/// diverged_at, out_of_range_at)`; `diverged_at` is the first sample past the
/// bound (outputs NaN from there), or None; `out_of_range_at` the sample whose
/// command `u` left a strict hysteresis model's input range (outputs NaN
/// after it), or None. `dt` is the controller's sample time (the loop's
/// numbers do not depend on it).
#[pyfunction(name = "simulate_loop")]
#[pyo3(signature = (plant, pid, reference, rc=None, feedforward=None, hysteresis=None, noise=None, bound=f64::INFINITY, dt=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn py_simulate_loop<'py>(
    py: Python<'py>,
    plant: PyRef<'py, PyDiscreteTF>,
    pid: PyRef<'py, PyPid>,
    reference: PyReadonlyArray1<'py, f64>,
    rc: Option<PyRef<'py, PyRepetitive>>,
    feedforward: Option<PyRef<'py, PyOperator>>,
    hysteresis: Option<PyRef<'py, PyOperator>>,
    noise: Option<PyReadonlyArray1<'py, f64>>,
    bound: f64,
    dt: f64,
) -> PyResult<LoopBlock<'py>> {
    let rc: Option<&RepetitiveControl> = rc.as_ref().map(|r| &r.rc);
    let ff: Option<&AnyOperator> = feedforward.as_ref().map(|o| &*o.op);
    let c = fig2b(&pid.pid, rc, ff, dt).py()?;
    let h: Option<&AnyOperator> = hysteresis.as_ref().map(|o| &*o.op);
    simulate_from_rest(
        py,
        &c,
        &plant.tf,
        h,
        0.0,
        false,
        bound,
        &reference,
        noise.as_ref(),
    )
}

/// `controller` around `h` then `g` (output offset `offset`, preview as
/// `ClosedLoop::with_preview`), from rest, over one block: the outcome as
/// `loop_block` returns it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_from_rest<'py>(
    py: Python<'py>,
    controller: &Controller,
    g: &DiscreteTF,
    h: Option<&AnyOperator>,
    offset: f64,
    preview: bool,
    bound: f64,
    reference: &PyReadonlyArray1<'py, f64>,
    noise: Option<&PyReadonlyArray1<'py, f64>>,
) -> PyResult<LoopBlock<'py>> {
    let mut lp = ClosedLoop::new(controller, g)
        .and_then(|lp| lp.with_bound(bound))
        .and_then(|lp| lp.with_output_offset(offset))
        .py()?
        .with_preview(preview);
    if let Some(h) = h {
        lp = lp.with_hysteresis(h);
    }
    loop_block(py, reference, noise, |r, w, out| {
        let mut s = lp.state();
        (lp.run(&mut s, r, w, out), s.samples())
    })
}

/// A closed loop that keeps its state between blocks: `run(r, noise)` continues
/// where the last block stopped (bit for bit what one `simulate_loop` over the
/// concatenated reference gives). The pieces are copied in (parameters are
/// immutable); operators are shared.
#[pyclass(module = "hystcomp._core", name = "LoopStepper")]
#[derive(Clone)]
pub struct PyLoopStepper {
    plant: DiscreteTF,
    controller: Arc<Controller>,
    h: Option<Arc<AnyOperator>>,
    bound: f64,
    state: LoopState,
}

impl PyLoopStepper {
    /// The loop over the stored pieces.
    fn with_loop<T>(&self, f: impl FnOnce(&ClosedLoop<'_>) -> T) -> hystcomp::error::Result<T> {
        let mut lp = ClosedLoop::new(&self.controller, &self.plant)?.with_bound(self.bound)?;
        if let Some(h) = self.h.as_deref() {
            lp = lp.with_hysteresis(h);
        }
        Ok(f(&lp))
    }
}

#[pymethods]
impl PyLoopStepper {
    #[new]
    #[pyo3(signature = (plant, pid, rc=None, feedforward=None, hysteresis=None, bound=f64::INFINITY, dt=1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        plant: PyRef<'_, PyDiscreteTF>,
        pid: PyRef<'_, PyPid>,
        rc: Option<PyRef<'_, PyRepetitive>>,
        feedforward: Option<PyRef<'_, PyOperator>>,
        hysteresis: Option<PyRef<'_, PyOperator>>,
        bound: f64,
        dt: f64,
    ) -> PyResult<Self> {
        let rc: Option<&RepetitiveControl> = rc.as_ref().map(|r| &r.rc);
        let ff: Option<&AnyOperator> = feedforward.as_ref().map(|o| &*o.op);
        let mut me = PyLoopStepper {
            plant: plant.tf.clone(),
            controller: Arc::new(fig2b(&pid.pid, rc, ff, dt).py()?),
            h: hysteresis.as_ref().map(|o| Arc::clone(&o.op)),
            bound,
            state: LoopState::default(),
        };
        me.state = me.with_loop(|lp| lp.state()).py()?;
        Ok(me)
    }

    /// The next block: `(y, u, e, diverged_at, out_of_range_at)` as
    /// `simulate_loop` returns them (both index this block).
    #[pyo3(signature = (reference, noise=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        reference: PyReadonlyArray1<'py, f64>,
        noise: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<LoopBlock<'py>> {
        let mut state = core::mem::take(&mut self.state);
        let me = &*self;
        let start = state.samples();
        let block = loop_block(py, &reference, noise.as_ref(), |r, w, out| {
            let res = me
                .with_loop(|lp| lp.run(&mut state, r, w, out))
                .and_then(|x| x);
            (res, state.samples() - start)
        });
        self.state = state;
        block
    }

    /// An independent copy: the same pieces (operators shared, being
    /// immutable) and a copy of the state.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// Back to rest.
    fn reset(&mut self) -> PyResult<()> {
        let mut state = core::mem::take(&mut self.state);
        let res = self.with_loop(|lp| lp.reset(&mut state));
        self.state = state;
        res.py()
    }

    /// Samples run since rest.
    #[getter]
    fn samples(&self) -> u64 {
        self.state.samples()
    }

    /// Whether the loop has diverged (every later block is NaN until reset).
    #[getter]
    fn diverged(&self) -> bool {
        self.state.diverged()
    }

    /// Copies of the state vectors of the plant, the feedforward and the
    /// hysteresis operator, and the PID's `(integral, previous error)`.
    #[allow(clippy::type_complexity)]
    fn states(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, (f64, f64)) {
        let p = self.state.pid();
        (
            self.state.plant().to_vec(),
            self.state.feedforward().to_vec(),
            self.state.hysteresis().to_vec(),
            (p.integral, p.prev_error),
        )
    }
}
