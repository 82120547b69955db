//! PyO3 bindings of the hystcomp core: convert, call the core, raise. All
//! modelling logic lives in the core crate; all user-facing API in the Python
//! package `hystcomp`, which imports this module as `hystcomp._core`.
use pyo3::prelude::*;

mod arrays;
mod controller;
mod errors;
mod feedback;
mod fitting;
mod mimo;
mod model_file;
mod operators;
mod preisach;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<operators::PyOperator>()?;
    m.add_class::<operators::PyStepper>()?;
    m.add_class::<mimo::PyMimo>()?;
    m.add_class::<mimo::PyMimoStepper>()?;
    m.add_class::<feedback::PyDiscreteTF>()?;
    m.add_class::<feedback::PyPid>()?;
    m.add_class::<feedback::PyRepetitive>()?;
    m.add_class::<feedback::PyLoopStepper>()?;
    m.add_class::<controller::PyController>()?;
    m.add_function(wrap_pyfunction!(feedback::py_q_from_cutoff, m)?)?;
    m.add_function(wrap_pyfunction!(feedback::py_simulate_loop, m)?)?;
    preisach::register(m)?;
    model_file::register(m)?;
    m.add(
        "SHAN_LEANG_PI",
        papers(m.py(), &hystcomp::papers::SHAN_LEANG_PI)?,
    )?;
    // The core's limits, so that Python states them without copying them.
    m.add("MAX_PLAYS", hystcomp::prandtl_ishlinskii::MAX_PLAYS)?;
    m.add("MAX_LEVELS", hystcomp::preisach::MAX_LEVELS)?;
    m.add("MIN_CAPACITY", hystcomp::preisach::MIN_CAPACITY)?;
    m.add("MAX_CAPACITY", hystcomp::preisach::MAX_CAPACITY)?;
    m.add("MAX_PERIOD", hystcomp::repetitive::MAX_PERIOD)?;
    m.add("DT_MIN", hystcomp::model_file::SampleTime::MIN)?;
    m.add("DT_MAX", hystcomp::model_file::SampleTime::MAX)?;
    m.add("MAX_DELAY", hystcomp::model_file::MAX_DELAY)?;
    m.add("MAX_CHANNELS", hystcomp::mimo::MAX_CHANNELS)?;
    m.add("MAX_STATES", hystcomp::mimo::MAX_STATES)?;
    m.add("MAX_INPUT_DELAY", hystcomp::mimo::MAX_INPUT_DELAY)?;
    m.add_function(wrap_pyfunction!(operators::exponential_density, m)?)?;
    m.add_function(wrap_pyfunction!(operators::check_sample_time, m)?)?;
    m.add_function(wrap_pyfunction!(fitting::exponential_pi_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(fitting::exponential_pi_reduced, m)?)?;
    m.add_function(wrap_pyfunction!(operators::set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(operators::get_threads, m)?)?;
    m.add_function(wrap_pyfunction!(operators::simd, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::first_nonfinite, m)?)?;
    m.add("MAX_THREADS", hystcomp::time_parallel::MAX_THREADS)?;
    m.add("BLOCKED_MIN", hystcomp::time_parallel::BLOCKED_MIN)?;
    m.add("PARALLEL_MIN", hystcomp::time_parallel::PARALLEL_MIN)?;
    Ok(())
}

/// A paper's exponential P-I parameters as a dict of the keyword arguments of
/// `PrandtlIshlinskii.exponential`.
fn papers<'py>(
    py: Python<'py>,
    p: &hystcomp::papers::ExponentialPi,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("n", p.n)?;
    d.set_item("rho", p.rho)?;
    d.set_item("lam", p.lam)?;
    d.set_item("delta", p.delta)?;
    d.set_item("k", p.k)?;
    d.set_item("g0", p.g0)?;
    d.set_item("g1", p.g1)?;
    Ok(d)
}
