//! Preisach bindings: construction, the numerical inverse, the theory helpers
//! and the Gaussian weights. Simulation goes through the generic `Operator` and
//! `Stepper` classes (`operators.rs`).
use hystcomp::preisach::{Density, GaussianShape, Preisach, PreisachConfig, PreisachInverse};
use hystcomp::AnyOperator;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::arrays::slice;
use crate::errors::{IntoPy, ParameterError};
use crate::operators::{PyOperator, PyStepper};

fn model(op: &PyOperator) -> PyResult<&Preisach> {
    match &*op.op {
        AnyOperator::Preisach(p) => Ok(p),
        AnyOperator::PreisachInverse(p) => Ok(p.forward()),
        _ => Err(ParameterError::new_err(
            "operator: expected a Preisach model",
        )),
    }
}

/// The numerical inverse of a Preisach operator.
#[pyfunction]
fn preisach_inverse(op: &PyOperator) -> PyResult<PyOperator> {
    match &*op.op {
        AnyOperator::Preisach(p) => Ok(PyOperator::wrap(AnyOperator::PreisachInverse(p.inverse()))),
        _ => Err(ParameterError::new_err(
            "operator: expected a Preisach model",
        )),
    }
}

/// The derived properties of a Preisach model, by name: `mu_min`, `mu_max`,
/// `output_range`, `capacity`, `tolerance`, `loop_width`, `loop_width_u`.
#[pyfunction]
fn preisach_properties<'py>(
    py: Python<'py>,
    op: &PyOperator,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let p = model(op)?;
    let (w, u) = p.major_loop_width();
    let d = pyo3::types::PyDict::new(py);
    d.set_item("mu_min", p.mu_min())?;
    d.set_item("mu_max", p.mu_max())?;
    d.set_item("output_range", p.output_range())?;
    d.set_item("capacity", p.capacity())?;
    d.set_item("tolerance", p.tolerance())?;
    d.set_item("loop_width", w)?;
    d.set_item("loop_width_u", u)?;
    Ok(d)
}

/// The Everett function at each `(alpha[k], beta[k])`.
#[pyfunction]
fn preisach_everett<'py>(
    py: Python<'py>,
    op: &PyOperator,
    alpha: PyReadonlyArray1<'py, f64>,
    beta: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = model(op)?;
    let a = slice("alpha", &alpha)?;
    let b = slice("beta", &beta)?;
    if a.len() != b.len() {
        return Err(ParameterError::new_err(
            "beta: expected as many values as alpha",
        ));
    }
    let out: Vec<f64> = a.iter().zip(b).map(|(&x, &y)| p.everett(x, y)).collect();
    Ok(out.into_pyarray(py))
}

/// Flat Gaussian weights with the requested output range and loop width.
#[pyfunction]
#[pyo3(signature = (levels, u_min, u_max, output_range, hysteresis_percent, density_name, center=None, center_spread=None))]
#[allow(clippy::too_many_arguments)]
fn preisach_gaussian_weights<'py>(
    py: Python<'py>,
    levels: usize,
    u_min: f64,
    u_max: f64,
    output_range: f64,
    hysteresis_percent: f64,
    density_name: &str,
    center: Option<f64>,
    center_spread: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let config = PreisachConfig {
        density: Density::from_name(density_name).py()?,
        capacity: Some(8),
        ..PreisachConfig::default()
    };
    let shape = GaussianShape {
        center,
        center_spread,
    };
    let p = py
        .detach(|| {
            Preisach::gaussian(
                levels,
                u_min,
                u_max,
                output_range,
                hysteresis_percent,
                shape,
                config,
            )
        })
        .py()?;
    Ok(p.weights().to_vec().into_pyarray(py))
}

/// The saturation code (-1, 0, +1) of the last step of an inverse stepper.
#[pyfunction]
fn inverse_saturation(stepper: &PyStepper) -> PyResult<i64> {
    match &*stepper.op {
        AnyOperator::PreisachInverse(_) => {
            Ok(PreisachInverse::saturation(&stepper.state).code() as i64)
        }
        _ => Err(ParameterError::new_err(
            "stepper: expected a stepper of a Preisach inverse",
        )),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(preisach_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(preisach_properties, m)?)?;
    m.add_function(wrap_pyfunction!(preisach_everett, m)?)?;
    m.add_function(wrap_pyfunction!(preisach_gaussian_weights, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_saturation, m)?)?;
    Ok(())
}
