//! PyO3 bindings of the hystcomp core: convert, call the core, raise. All
//! modelling logic lives in the core crate; all user-facing API in the Python
//! package `hystcomp`, which imports this module as `hystcomp._core`.
use pyo3::prelude::*;

mod arrays;
mod errors;
mod operators;
mod preisach;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<operators::PyOperator>()?;
    m.add_class::<operators::PyStepper>()?;
    preisach::register(m)?;
    Ok(())
}
