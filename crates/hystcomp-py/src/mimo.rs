//! Multi-input multi-output models: one Python class over the core's
//! `AnyMimo`, and a stepper that owns a state vector. Inputs arrive as
//! contiguous row-major `(n, m)` float64 arrays, outputs leave as `(n, p)`.
use std::sync::Arc;

use hystcomp::mimo::MimoOperator;
use hystcomp::AnyMimo;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::arrays::{maybe_detach, slice};
use crate::errors::{ParameterError, StateError};

/// A multi-input multi-output model of the core (immutable, shareable).
#[pyclass(frozen, module = "hystcomp._core", name = "MimoOperator")]
pub struct PyMimo {
    pub(crate) model: Arc<AnyMimo>,
}

/// The rows of the row-major `(n, m)` input `u`, named in the error when its
/// width is not the model's `m` or it is not contiguous.
fn rows<'a>(model: &AnyMimo, u: &'a PyReadonlyArray2<'_, f64>) -> PyResult<(&'a [f64], usize)> {
    let shape = u.shape();
    let m = model.inputs();
    if shape[1] != m {
        return Err(ParameterError::new_err(format!(
            "u: expected an (n, {m}) array (one column per input), got shape ({}, {})",
            shape[0], shape[1]
        )));
    }
    let x = u
        .as_slice()
        .map_err(|_| ParameterError::new_err("u: expected a contiguous 2-D float64 array"))?;
    Ok((x, shape[0]))
}

/// Run `model` over `u` from `state` into a new `(n, p)` array; with
/// `finite`, whether every input and output sample is finite (the state
/// put back when not).
fn run<'py>(
    py: Python<'py>,
    model: &AnyMimo,
    state: &mut [f64],
    u: &PyReadonlyArray2<'py, f64>,
    finite: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
    let (x, n) = rows(model, u)?;
    let p = model.outputs();
    let out = PyArray2::<f64>::zeros(py, [n, p], false);
    let ok = {
        let mut rw = out.readwrite();
        let y = rw
            .as_slice_mut()
            .map_err(|e| ParameterError::new_err(format!("u: {e}")))?;
        maybe_detach(py, n * model.inputs(), || {
            if finite {
                let saved = state.to_vec();
                let ok = model.step_block_vec_finite(state, x, y);
                if !ok {
                    state.copy_from_slice(&saved);
                }
                ok
            } else {
                model.step_block_vec(state, x, y);
                true
            }
        })
    };
    Ok((out, ok))
}

impl PyMimo {
    fn initial(&self) -> Vec<f64> {
        let mut s = vec![0.0; self.model.state_len()];
        self.model.init_state(&mut s);
        s
    }
}

#[pymethods]
impl PyMimo {
    /// Any multi-input kind from the text of its model file, read and
    /// checked by the core (value errors raise `ParameterError` naming the
    /// parameter, file errors `ModelFileError`).
    #[staticmethod]
    fn from_model(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let model = crate::model_file::load_model(py, data)?;
        let kind = model.kind();
        match model.into_mimo() {
            Some(m) => Ok(PyMimo { model: Arc::new(m) }),
            None => Err(ParameterError::new_err(format!(
                "kind: {:?} is not a multi-input multi-output model",
                kind.name()
            ))),
        }
    }

    /// The number of inputs `m`.
    #[getter]
    fn inputs(&self) -> usize {
        self.model.inputs()
    }

    /// The number of outputs `p`.
    #[getter]
    fn outputs(&self) -> usize {
        self.model.outputs()
    }

    /// The number of values in the state vector.
    #[getter]
    fn state_len(&self) -> usize {
        self.model.state_len()
    }

    /// The sample time in seconds.
    #[getter]
    fn dt(&self) -> f64 {
        self.model.sample_time()
    }

    /// The initial state vector.
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.initial().into_pyarray(py)
    }

    /// Simulate the `(n, m)` input from `state` (the initial state when
    /// None): the `(n, p)` output and whether every sample is finite.
    #[pyo3(signature = (u, state=None))]
    fn simulate_finite<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
        state: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
        let mut s = match state {
            Some(s) => checked_state(&self.model, &s)?,
            None => self.initial(),
        };
        run(py, &self.model, &mut s, &u, true)
    }

    /// A new stepper at the initial state.
    fn stepper(&self) -> PyMimoStepper {
        let state = self.initial();
        PyMimoStepper {
            spare: vec![0.0; state.len()],
            y: vec![0.0; self.model.outputs()],
            model: Arc::clone(&self.model),
            state,
        }
    }
}

/// A copy of `state` once the model has checked it (`StateError` if not).
fn checked_state(model: &AnyMimo, state: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let s = slice("state", state)?;
    model
        .check_state(s)
        .map_err(|e| StateError::new_err(format!("{e} (expected {} values)", model.state_len())))?;
    Ok(s.to_vec())
}

/// A stateful runner of a multi-input model: `step`, `simulate`
/// (continuing), `reset`.
#[pyclass(module = "hystcomp._core", name = "MimoStepper")]
pub struct PyMimoStepper {
    model: Arc<AnyMimo>,
    state: Vec<f64>,
    spare: Vec<f64>,
    y: Vec<f64>,
}

#[pymethods]
impl PyMimoStepper {
    /// One sample: the input vector (`m` values) in, the output vector (`p`
    /// values) out. A vector that is not finite, or whose output would not
    /// be, is refused with the state as it was.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = slice("u", &u)?;
        let m = self.model.inputs();
        if x.len() != m {
            return Err(ParameterError::new_err(format!(
                "u: expected {m} values (one per input), got {}",
                x.len()
            )));
        }
        if !self
            .model
            .step_vec_finite(&mut self.state, &mut self.spare, x, &mut self.y)
        {
            let why = if x.iter().all(|v| v.is_finite()) {
                "an input whose output is finite (this one is outside what the model takes, \
                 or its output overflows)"
            } else {
                "finite values"
            };
            return Err(ParameterError::new_err(format!(
                "u: expected {why}; the state is unchanged"
            )));
        }
        Ok(PyArray1::from_slice(py, &self.y))
    }

    /// A block `(n, m)` of samples, continuing from the current state: the
    /// `(n, p)` output and whether every sample is finite (on `False` the
    /// state is left as it was).
    fn simulate_finite<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
        run(py, &self.model, &mut self.state, &u, true)
    }

    /// An independent copy: the same (shared, immutable) model and a copy of
    /// the state vector.
    fn copy(&self) -> PyMimoStepper {
        PyMimoStepper {
            model: Arc::clone(&self.model),
            state: self.state.clone(),
            spare: self.spare.clone(),
            y: self.y.clone(),
        }
    }

    /// Back to the model's initial state.
    fn reset(&mut self) {
        self.model.init_state(&mut self.state);
    }

    /// A copy of the state vector.
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.state.clone().into_pyarray(py)
    }

    /// Restore a state vector (checked against the model).
    #[setter]
    fn set_state(&mut self, state: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        self.state = checked_state(&self.model, &state)?;
        Ok(())
    }
}
