//! PyO3 bindings of the hystcomp core: convert, call the core, raise. All
//! modelling logic lives in the core crate; all user-facing API in the Python
//! package `hystcomp`, which imports this module as `hystcomp._core`.
use pyo3::prelude::*;

mod arrays;
mod errors;
mod feedback;
mod operators;
mod preisach;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<operators::PyOperator>()?;
    m.add_class::<operators::PyStepper>()?;
    m.add_class::<feedback::PyDiscreteTF>()?;
    m.add_class::<feedback::PyPid>()?;
    m.add_class::<feedback::PyRepetitive>()?;
    m.add_class::<feedback::PyLoopStepper>()?;
    m.add_function(wrap_pyfunction!(feedback::py_q_from_cutoff, m)?)?;
    m.add_function(wrap_pyfunction!(feedback::py_simulate_loop, m)?)?;
    preisach::register(m)?;
    Ok(())
}
