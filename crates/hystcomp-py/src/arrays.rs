//! Borrowing numpy arrays as slices. The Python side hands over contiguous
//! float64 arrays (`np.ascontiguousarray`); anything else is refused here.
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::prelude::*;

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

/// A numpy float64 array handed in by Python.
pub type F64In<'py> = PyReadonlyArray1<'py, f64>;

/// A numpy float64 array returned to Python.
pub type F64Array<'py> = Bound<'py, PyArray1<f64>>;

/// Inputs at least this long run with the GIL released.
pub const DETACH_LEN: usize = 4096;

/// Run `f` with the GIL released when the work covers at least `DETACH_LEN`
/// samples (below that, releasing costs more than it frees).
pub fn maybe_detach<T: Send>(py: Python<'_>, n: usize, f: impl FnOnce() -> T + Send) -> T {
    if n >= DETACH_LEN {
        py.detach(f)
    } else {
        f()
    }
}

/// Borrow `input` (named in the error), let `f` write an output as long as it
/// (with the GIL released for long inputs) and return that output beside what
/// `f` returns: the one shape of every `simulate` method.
pub fn map_block<'py, T: Send>(
    py: Python<'py>,
    name: &str,
    input: &PyReadonlyArray1<'py, f64>,
    f: impl FnOnce(&[f64], &mut [f64]) -> T + Send,
) -> PyResult<(T, F64Array<'py>)> {
    let x = slice(name, input)?;
    let out = output_array(py, x.len())?;
    let t = {
        let mut rw = out.readwrite();
        let y = writable(name, &mut rw)?;
        maybe_detach(py, x.len(), || f(x, y))
    };
    Ok((t, out))
}

/// Borrow an output array made by [`output_array`] as a mutable slice, naming
/// it in the error.
pub fn writable<'a>(name: &str, rw: &'a mut PyReadwriteArray1<'_, f64>) -> PyResult<&'a mut [f64]> {
    rw.as_slice_mut()
        .map_err(|e| ParameterError::new_err(format!("{name}: {e}")))
}

/// A new float64 array of `n` elements for a block's output, which writes
/// every element. Long ones come from `numpy.empty`: zero-filled memory
/// (`calloc`) would cost a pass as long as a fast operator's own run, and this
/// crate writes no `unsafe` to skip it.
pub fn output_array(py: Python<'_>, n: usize) -> PyResult<F64Array<'_>> {
    if n < DETACH_LEN {
        return Ok(PyArray1::<f64>::zeros(py, n, false));
    }
    let a = py
        .import("numpy")?
        .getattr("empty")?
        .call1((n,))?
        .cast_into::<PyArray1<f64>>()?;
    Ok(a)
}

/// Index of the first element of the contiguous 1-D float64 array `a` that
/// is NaN or infinite, or None: the finiteness check of every input and
/// output (`hystcomp._validate`), one read of the array (the GIL released
/// for long ones).
#[pyfunction]
pub fn first_nonfinite(py: Python<'_>, a: PyReadonlyArray1<'_, f64>) -> PyResult<Option<usize>> {
    let x = slice("a", &a)?;
    Ok(maybe_detach(py, x.len(), || {
        hystcomp::error::first_nonfinite(x)
    }))
}
