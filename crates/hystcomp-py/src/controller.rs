//! The deployable controller: built by the core from its model file, run here
//! with its own state (convert, call the core, raise).
use hystcomp::controller::{Controller, ControllerState};
use hystcomp::model_file::Model;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::{maybe_detach, slice, F64Array, F64In};
use crate::errors::{IntoPy, ParameterError, StateError};
use crate::feedback::{simulate_from_rest, LoopBlock, PyDiscreteTF};
use crate::operators::PyOperator;

/// A controller of the core and its state.
#[pyclass(module = "hystcomp._core", name = "Controller")]
#[derive(Clone)]
pub struct PyController {
    c: Controller,
    state: ControllerState,
}

#[pymethods]
impl PyController {
    /// The controller from the text of its model file, read and checked by
    /// the core's model-file reader, at rest.
    #[staticmethod]
    fn from_model(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let model = crate::model_file::load_model(py, data)?;
        match model {
            Model::Controller(c) => Ok(PyController {
                state: c.state(),
                c,
            }),
            other => Err(ParameterError::new_err(format!(
                "kind: expected \"Controller\", got {:?}",
                other.kind().name()
            ))),
        }
    }

    /// One sample: the command for `reference` and `measurement`, with
    /// `reference_ahead` NaN for no preview.
    fn step(&mut self, reference: f64, measurement: f64, reference_ahead: f64) -> PyResult<f64> {
        self.c
            .step(&mut self.state, reference, measurement, reference_ahead)
            .py()
    }

    /// One sample with a window of references (`window[0]` the reference
    /// now), through the controller's preview filter.
    fn step_window(
        &mut self,
        window: PyReadonlyArray1<'_, f64>,
        measurement: f64,
    ) -> PyResult<f64> {
        let w = slice("window", &window)?;
        self.c.step_window(&mut self.state, w, measurement).py()
    }

    /// A block, the preview taken from `reference`; continues the state.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        reference: F64In<'py>,
        measurement: F64In<'py>,
    ) -> PyResult<F64Array<'py>> {
        let r = slice("reference", &reference)?;
        let y = slice("measurement", &measurement)?;
        let mut u = vec![0.0; r.len()];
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
        simulate_from_rest(
            py,
            &self.c,
            &plant.tf,
            h,
            offset,
            preview,
            bound,
            &reference,
            noise.as_ref(),
        )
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

    /// A copy of the flat state.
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
