//! The one mapping from core errors to the Python exception hierarchy, which
//! lives in `hystcomp._errors` (each class also derives from ValueError).
use hystcomp::Error;
use pyo3::prelude::*;
use pyo3::PyErr;

pyo3::import_exception!(hystcomp._errors, ParameterError);
pyo3::import_exception!(hystcomp._errors, NoInverseError);
pyo3::import_exception!(hystcomp._errors, StateError);

/// Convert a core error into the matching Python exception, with the
/// parameter's name as `.parameter` beside the message.
pub fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    let err = match e {
        Error::NoInverse(_) => NoInverseError::new_err(msg),
        Error::BadState(_) => StateError::new_err(msg),
        _ => ParameterError::new_err(msg),
    };
    Python::attach(|py| {
        let _ = err.value(py).setattr("parameter", e.parameter());
    });
    err
}

/// `?`-friendly conversion of a core result.
pub trait IntoPy<T> {
    /// Map the error into a Python exception.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPy<T> for hystcomp::error::Result<T> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}
