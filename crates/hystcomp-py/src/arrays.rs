//! Borrowing numpy arrays as slices. The Python side hands over contiguous
//! float64 arrays (`np.ascontiguousarray`); anything else is refused here.
use numpy::PyReadonlyArray1;
use pyo3::PyResult;

use crate::errors::ParameterError;

/// Borrow a contiguous 1-D float64 array as a slice, naming it in the error.
pub fn slice<'a>(name: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        ParameterError::new_err(format!("{name}: expected a contiguous 1-D float64 array"))
    })
}

/// Copy a contiguous 1-D float64 array into a Vec (for parameters, which the
/// core owns).
pub fn to_vec(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    slice(name, a).map(<[f64]>::to_vec)
}
