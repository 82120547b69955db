//! The deployable controllers, single- and multi-axis: built by the core from
//! their model file, run here with their own state (convert, call the core,
//! raise). Vector samples cross as flat row-major arrays: the Python classes
//! reshape them to `(n, p)` and `(n, m)`.
use hystcomp::any_controller::{AnyController, AnyControllerState};
use hystcomp::controller::{Controller, ControllerState};
use hystcomp::mimo::MimoLoop;
use hystcomp::model_file::Model;
use hystcomp::Error;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::{maybe_detach, slice, F64Array, F64In};
use crate::errors::{IntoPy, ParameterError, StateError};
use crate::feedback::{run_signals, simulate_from_rest, LoopBlock, PyDiscreteTF};
use crate::mimo::PyMimo;
use crate::operators::PyOperator;

/// A controller of the core (either kind) and its state.
#[pyclass(module = "hystcomp._core", name = "Controller")]
#[derive(Clone)]
pub struct PyController {
    c: AnyController,
    state: AnyControllerState,
}

/// `(y, u, e, diverged_at)` of a multi-axis loop, flat row-major.
type MimoLoopBlock<'py> = (F64Array<'py>, F64Array<'py>, F64Array<'py>, Option<usize>);

impl PyController {
    /// The single-axis controller and its state, or the refusal naming the
    /// controller (a multi-axis one steps on vectors).
    fn single(&mut self) -> PyResult<(&Controller, &mut ControllerState)> {
        match (&self.c, &mut self.state) {
            (AnyController::Single(c), AnyControllerState::Single(s)) => Ok((c, s)),
            _ => Err(not_single()),
        }
    }
}

/// The refusal of a scalar call on a multi-axis controller.
fn not_single() -> PyErr {
    ParameterError::new_err(
        "controller: expected a single-axis controller (a multi-axis one takes vectors: \
         step_vec, run, simulate_vec)",
    )
}

/// The refusal of a multi-axis loop around a single-axis controller.
fn not_multi() -> PyErr {
    ParameterError::new_err("controller: expected a multi-axis controller (a \"MimoController\")")
}

#[pymethods]
impl PyController {
    /// The controller (a "Controller" or a "MimoController") from the text of
    /// its model file, read and checked by the core's model-file reader, at
    /// rest.
    #[staticmethod]
    fn from_model(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let c = match crate::model_file::load_model(py, data)? {
            Model::Controller(c) => AnyController::Single(c),
            Model::MimoController(c) => AnyController::Multi(c),
            other => {
                return Err(ParameterError::new_err(format!(
                    "kind: expected \"Controller\" or \"MimoController\", got {:?}",
                    other.kind().name()
                )))
            }
        };
        Ok(PyController {
            state: c.state(),
            c,
        })
    }

    /// The length `p` of a reference and of a measurement (1 for one axis).
    #[getter]
    fn inputs(&self) -> usize {
        self.c.inputs()
    }

    /// The length `m` of a command (1 for one axis).
    #[getter]
    fn outputs(&self) -> usize {
        self.c.outputs()
    }

    /// One sample: the command for `reference` and `measurement`, with
    /// `reference_ahead` NaN for no preview.
    fn step(&mut self, reference: f64, measurement: f64, reference_ahead: f64) -> PyResult<f64> {
        let (c, s) = self.single()?;
        c.step(s, reference, measurement, reference_ahead).py()
    }

    /// One sample on vectors: the `m` commands for the `p` values of
    /// `reference` and `measurement`, with `reference_ahead` (`p` values) or
    /// None.
    #[pyo3(signature = (reference, measurement, reference_ahead=None))]
    fn step_vec<'py>(
        &mut self,
        py: Python<'py>,
        reference: F64In<'py>,
        measurement: F64In<'py>,
        reference_ahead: Option<F64In<'py>>,
    ) -> PyResult<F64Array<'py>> {
        let r = slice("reference", &reference)?;
        let y = slice("measurement", &measurement)?;
        let a = match &reference_ahead {
            Some(a) => Some(slice("reference_ahead", a)?),
            None => None,
        };
        let mut u = vec![0.0; self.c.outputs()];
        self.c.step_vec(&mut self.state, r, y, a, &mut u).py()?;
        Ok(u.into_pyarray(py))
    }

    /// One sample with a window of references (`window[0]` the reference
    /// now), through the controller's preview filter.
    fn step_window(
        &mut self,
        window: PyReadonlyArray1<'_, f64>,
        measurement: f64,
    ) -> PyResult<f64> {
        let w = slice("window", &window)?;
        let (c, s) = self.single()?;
        c.step_window(s, w, measurement).py()
    }

    /// A block, the preview taken from `reference` (each axis by its own
    /// delay); continues the state. A multi-axis controller takes flat
    /// `(n, p)` rows and gives flat `(n, m)` commands.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        reference: F64In<'py>,
        measurement: F64In<'py>,
    ) -> PyResult<F64Array<'py>> {
        let r = slice("reference", &reference)?;
        let y = slice("measurement", &measurement)?;
        let mut u = vec![0.0; r.len() / self.c.inputs() * self.c.outputs()];
        let (c, s) = (&self.c, &mut self.state);
        maybe_detach(py, r.len(), || c.run(s, r, y, &mut u)).py()?;
        Ok(u.into_pyarray(py))
    }

    /// The controller around `hysteresis` then `plant` (its output plus
    /// `offset`), from rest, its own state untouched: `(y, u, e,
    /// diverged_at, out_of_range_at)` as `simulate_loop` returns them.
    /// `preview`: the compensator acts on the reference `delay` samples ahead.
    #[pyo3(signature = (plant, reference, hysteresis=None, noise=None, offset=0.0, preview=false, bound=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        plant: PyRef<'py, PyDiscreteTF>,
        reference: PyReadonlyArray1<'py, f64>,
        hysteresis: Option<PyRef<'py, PyOperator>>,
        noise: Option<PyReadonlyArray1<'py, f64>>,
        offset: f64,
        preview: bool,
        bound: f64,
    ) -> PyResult<LoopBlock<'py>> {
        let h = hysteresis.as_ref().map(|o| &*o.op);
        let c = self.c.single().ok_or_else(not_single)?;
        simulate_from_rest(
            py,
            c,
            &plant.tf,
            h,
            offset,
            preview,
            bound,
            &reference,
            noise.as_ref(),
        )
    }

    /// The controller around `plant` from rest (its own state untouched),
    /// over the flat `(n, p)` reference: `(y, u, e, diverged_at)`, flat,
    /// `diverged_at` the first sample of NaN rows or None.
    #[pyo3(signature = (plant, reference, noise=None, preview=false, bound=f64::INFINITY))]
    fn simulate_vec<'py>(
        &self,
        py: Python<'py>,
        plant: PyRef<'py, PyMimo>,
        reference: F64In<'py>,
        noise: Option<F64In<'py>>,
        preview: bool,
        bound: f64,
    ) -> PyResult<MimoLoopBlock<'py>> {
        let c = self.c.multi().ok_or_else(not_multi)?;
        let lp = MimoLoop::new(c, &plant.model)
            .and_then(|lp| lp.with_bound(bound))
            .py()?
            .with_preview(preview);
        let widths = (c.inputs(), c.outputs());
        let ((res, samples), n, y, u, e) =
            run_signals(py, &reference, noise.as_ref(), widths, |r, w, out| {
                let mut s = lp.state();
                (lp.run(&mut s, r, w, out), s.samples())
            })?;
        let diverged_at = match res {
            Ok(()) => None,
            Err(Error::Diverged(_)) => Some(usize::try_from(samples).unwrap_or(n)),
            Err(err) => return Err(crate::errors::to_py(err)),
        };
        Ok((y, u, e, diverged_at))
    }

    /// Back to rest.
    fn reset(&mut self) {
        self.c.reset(&mut self.state);
    }

    /// An independent copy (parameters and state).
    fn copy(&self) -> Self {
        self.clone()
    }

    /// The number of values in the flat state.
    #[getter]
    fn state_len(&self) -> usize {
        self.c.state_len()
    }

    /// A copy of the flat state (a multi-axis one: each axis's, axis 0
    /// first).
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<F64Array<'py>> {
        let mut out = vec![0.0; self.c.state_len()];
        self.c.get_state(&self.state, &mut out).py()?;
        Ok(out.into_pyarray(py))
    }

    /// Restore a flat state (checked by the core).
    #[setter]
    fn set_state(&mut self, state: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let s = slice("state", &state)?;
        self.c
            .set_state(&mut self.state, s)
            .map_err(|e| StateError::new_err(e.to_string()))
    }
}
