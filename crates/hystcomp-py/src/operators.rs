//! Rate-independent operators: one Python class over the core's `AnyOperator`,
//! and a stepper that owns a state vector.
use std::sync::Arc;

use hystcomp::preisach::{Density, Initial, Preisach, PreisachConfig};
use hystcomp::{AnyOperator, Operator, Play, PrandtlIshlinskii};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::{map_block, slice, to_vec, F64Array};
use crate::errors::{IntoPy, ParameterError, StateError};

/// An operator of the core (immutable, shareable between threads and steppers).
#[pyclass(frozen, module = "hystcomp._core", name = "Operator")]
pub struct PyOperator {
    pub op: Arc<AnyOperator>,
}

impl PyOperator {
    pub(crate) fn wrap(op: AnyOperator) -> Self {
        PyOperator { op: Arc::new(op) }
    }
}

/// Run `op` over `u` from `state`, with the GIL released for long inputs.
/// The output is a numpy array from the start ([`output_array`]: no copy
/// and, for long inputs, no zero-filling pass before the run).
fn run<'py>(
    py: Python<'py>,
    op: &AnyOperator,
    state: &mut [f64],
    u: &PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    map_block(py, "u", u, |x, y| op.step_block(state, x, y)).map(|((), out)| out)
}

/// [`run`] for callers that refuse non-finite numbers: the output, and
/// whether every input and output sample is finite. On `false` the state is
/// left as it was (the output is then meaningless).
fn run_finite<'py>(
    py: Python<'py>,
    op: &AnyOperator,
    state: &mut [f64],
    u: &PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
    let saved = state.to_vec();
    let mut ok = false;
    let ((), out) = map_block(py, "u", u, |x, y| ok = op.step_block_finite(state, x, y))?;
    if !ok {
        state.copy_from_slice(&saved);
    }
    Ok((out, ok))
}

/// The thresholds and weights of a sum of plays, copied for the core.
fn plays(
    thresholds: &PyReadonlyArray1<'_, f64>,
    weights: &PyReadonlyArray1<'_, f64>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    Ok((
        to_vec("thresholds", thresholds)?,
        to_vec("weights", weights)?,
    ))
}

#[pymethods]
impl PyOperator {
    /// Any operator kind from the text of its model file, read and checked by
    /// the core's model-file reader: the one constructor a new operator kind
    /// needs (its Python class passes its own `to_dict()`). Value errors raise
    /// the core's `ParameterError` (with `.parameter`), file errors
    /// `ModelFileError`.
    #[staticmethod]
    fn from_model(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let model = crate::model_file::load_model(py, data)?;
        let kind = model.kind();
        match model.into_operator() {
            Some(op) => Ok(Self::wrap(op)),
            None => Err(crate::errors::ParameterError::new_err(format!(
                "kind: {:?} is not an operator",
                kind.name()
            ))),
        }
    }

    /// The re-zeroing offset (`series::rest_offset`): `y_rest` minus the
    /// output at rest under `u_rest`; of the model this operator inverts
    /// when `inverse` (`series::compensator_rest_offset`).
    fn rest_offset(&self, y_rest: f64, u_rest: f64, inverse: bool) -> PyResult<f64> {
        if inverse {
            hystcomp::series::compensator_rest_offset(&self.op, y_rest, u_rest).py()
        } else {
            hystcomp::series::rest_offset(&self.op, y_rest, u_rest).py()
        }
    }

    /// A Preisach operator from flat row-major `levels x levels` weights, the
    /// input range, the density and initial-state names, the options, and an
    /// optional recorded initial state.
    #[staticmethod]
    #[pyo3(signature = (weights, levels, u_min, u_max, density, initial, capacity, tolerance, strict, state=None))]
    #[allow(clippy::too_many_arguments)]
    fn preisach(
        weights: PyReadonlyArray1<'_, f64>,
        levels: usize,
        u_min: f64,
        u_max: f64,
        density: &str,
        initial: &str,
        capacity: Option<usize>,
        tolerance: Option<f64>,
        strict: bool,
        state: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let config = PreisachConfig {
            density: Density::from_name(density).py()?,
            initial: Initial::from_name(initial).py()?,
            capacity,
            tolerance,
            strict,
        };
        let w = slice("weights", &weights)?;
        let mut p = Preisach::new(w, levels, u_min, u_max, config).py()?;
        if let Some(s) = state {
            let s = slice("initial", &s)?;
            let n = p.state_len();
            p = p.with_initial_state(s).map_err(|_| {
                ParameterError::new_err(format!(
                    "initial: expected a state vector recorded from this model ({n} values, \
                     alternating nested extrema), got one that does not fit"
                ))
            })?;
        }
        Ok(Self::wrap(AnyOperator::Preisach(p)))
    }

    /// The play operator with threshold `r` and initial output.
    #[staticmethod]
    fn play(r: f64, initial: f64) -> PyResult<Self> {
        Ok(Self::wrap(AnyOperator::Play(Play::new(r, initial).py()?)))
    }

    /// A Prandtl-Ishlinskii operator.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn prandtl_ishlinskii(
        thresholds: PyReadonlyArray1<'_, f64>,
        weights: PyReadonlyArray1<'_, f64>,
        k: f64,
        g0: f64,
        g1: f64,
        offset: f64,
        initial: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let (t, w) = plays(&thresholds, &weights)?;
        let initial = to_vec("initial", &initial)?;
        let op = PrandtlIshlinskii::with_initial(t, w, k, g0, g1, offset, initial).py()?;
        Ok(Self::wrap(AnyOperator::PrandtlIshlinskii(op)))
    }

    /// Parameters of a P-I operator, or of the P-I operator an inverse-play
    /// model is (weights negated, by the play's odd symmetry), as
    /// (thresholds, weights, k, g0, g1, offset).
    #[allow(clippy::type_complexity)]
    fn pi_parameters(&self) -> PyResult<(Vec<f64>, Vec<f64>, f64, f64, f64, f64)> {
        let p = match &*self.op {
            AnyOperator::PrandtlIshlinskii(p) => p,
            AnyOperator::InversePlay(p) => p.as_prandtl_ishlinskii(),
            _ => {
                return Err(crate::errors::ParameterError::new_err(
                    "operator: expected a P-I or inverse-play operator",
                ))
            }
        };
        Ok(pi_tuple(p))
    }

    /// Parameters of the exact inverse of a P-I or inverse-play operator, as
    /// (thresholds, weights, k, g0, g1, offset).
    #[allow(clippy::type_complexity)]
    fn pi_inverse_parameters(&self) -> PyResult<(Vec<f64>, Vec<f64>, f64, f64, f64, f64)> {
        let inv =
            match &*self.op {
                AnyOperator::PrandtlIshlinskii(p) => p.inverse().py()?,
                AnyOperator::InversePlay(p) => p.inverse().py()?,
                _ => return Err(crate::errors::NoInverseError::new_err(
                    "operator: no exact P-I inverse (only P-I and inverse-play operators have one)",
                )),
            };
        Ok(pi_tuple(&inv))
    }

    /// The number of values in the state vector.
    #[getter]
    fn state_len(&self) -> usize {
        self.op.state_len()
    }

    /// The initial state vector.
    fn initial_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let mut s = vec![0.0; self.op.state_len()];
        self.op.init_state(&mut s);
        s.into_pyarray(py)
    }

    /// Simulate `u` from the initial state; returns the output array.
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut s = vec![0.0; self.op.state_len()];
        self.op.init_state(&mut s);
        run(py, &self.op, &mut s, &u)
    }

    /// `simulate`, and whether every input and output sample is finite
    /// (checked within the run where the operator can, else by a scan).
    fn simulate_finite<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
        let mut s = vec![0.0; self.op.state_len()];
        self.op.init_state(&mut s);
        run_finite(py, &self.op, &mut s, &u)
    }

    /// A new stepper at the initial state.
    fn stepper(&self) -> PyStepper {
        let mut state = vec![0.0; self.op.state_len()];
        self.op.init_state(&mut state);
        PyStepper {
            spare: vec![0.0; state.len()],
            op: Arc::clone(&self.op),
            state,
        }
    }
}

/// The parameters of a P-I operator as a tuple.
fn pi_tuple(p: &PrandtlIshlinskii) -> (Vec<f64>, Vec<f64>, f64, f64, f64, f64) {
    (
        p.thresholds().to_vec(),
        p.weights().to_vec(),
        p.k(),
        p.g0(),
        p.g1(),
        p.offset(),
    )
}

/// Thresholds and weights of the exponential density (Shan & Leang's form,
/// with the quadrature factor of docs/conventions.md), checked by the core.
#[pyfunction]
pub fn exponential_density<'py>(
    py: Python<'py>,
    n: usize,
    rho: f64,
    lam: f64,
    delta: f64,
) -> PyResult<(F64Array<'py>, F64Array<'py>)> {
    let (t, w) = hystcomp::prandtl_ishlinskii::exponential_density(n, rho, lam, delta).py()?;
    Ok((t.into_pyarray(py), w.into_pyarray(py)))
}

/// Check a sample time (seconds) as model files and every constructor do.
#[pyfunction]
pub fn check_sample_time(dt: f64) -> PyResult<f64> {
    hystcomp::model_file::SampleTime::check("dt", dt).py()
}

/// A stateful runner of an operator: `step`, `simulate` (continuing), `reset`.
#[pyclass(module = "hystcomp._core", name = "Stepper")]
pub struct PyStepper {
    pub(crate) op: Arc<AnyOperator>,
    pub(crate) state: Vec<f64>,
    /// Scratch for a refused step's state (as long as `state`).
    pub(crate) spare: Vec<f64>,
}

#[pymethods]
impl PyStepper {
    /// One sample. A sample that is not finite, or whose output would not be
    /// (outside the model's input range, or beyond the range of a double), is
    /// refused with the state as it was.
    fn step(&mut self, x: f64) -> PyResult<f64> {
        if let Some(y) = self.op.step_finite(&mut self.state, &mut self.spare, x) {
            return Ok(y);
        }
        let why = match self.op.input_range() {
            _ if !x.is_finite() => "a finite sample".to_string(),
            Some((lo, hi)) if !(lo..=hi).contains(&x) => {
                format!("a sample inside the model's input range [{lo}, {hi}]")
            }
            _ => "a sample whose output is a finite number (this one is outside what the \
                  model takes, the input range of a block, or its output overflows)"
                .to_string(),
        };
        Err(ParameterError::new_err(format!(
            "x: expected {why}, got {x}; the state is unchanged"
        )))
    }

    /// A block of samples, continuing from the current state.
    fn simulate<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        run(py, &self.op, &mut self.state, &u)
    }

    /// `simulate`, and whether every input and output sample is finite; on
    /// `False` the state is left as it was.
    fn simulate_finite<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
        run_finite(py, &self.op, &mut self.state, &u)
    }

    /// An independent copy: the same (shared, immutable) operator and a copy
    /// of the state vector.
    fn copy(&self) -> PyStepper {
        PyStepper {
            op: Arc::clone(&self.op),
            state: self.state.clone(),
            spare: self.spare.clone(),
        }
    }

    /// Back to the operator's initial state.
    fn reset(&mut self) {
        self.op.init_state(&mut self.state);
    }

    /// A copy of the state vector.
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.state.clone().into_pyarray(py)
    }

    /// Restore a state vector (checked against the operator).
    #[setter]
    fn set_state(&mut self, state: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let s = slice("state", &state)?;
        self.op
            .check_state(s)
            .map_err(|e| StateError::new_err(e.to_string()))?;
        self.state.copy_from_slice(s);
        Ok(())
    }
}

/// Set the thread count of long simulations (1 to `MAX_THREADS`).
#[pyfunction]
pub fn set_threads(n: i64) -> PyResult<()> {
    let n = usize::try_from(n).unwrap_or(0);
    hystcomp::time_parallel::set_threads(n).py()
}

/// The thread count of long simulations.
#[pyfunction]
pub fn get_threads() -> usize {
    hystcomp::time_parallel::threads()
}

/// The instruction set of the time-parallel kernels on this CPU.
#[pyfunction]
pub fn simd() -> &'static str {
    hystcomp::time_parallel::simd()
}
