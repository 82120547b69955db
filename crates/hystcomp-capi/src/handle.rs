//! Opaque handles: a model whose parameters live on the heap in the core (a
//! Preisach grid and its tables, a repetitive controller's delay line, a
//! transfer function's coefficients) together with one state, created by a
//! `_new` or `_load_*` function and released by the matching `_free`.
use crate::result::Failure;

/// Box a value and hand its pointer to C.
pub(crate) fn into_raw<T>(v: T) -> *mut T {
    Box::into_raw(Box::new(v))
}

/// Write a new handle to `*out` (NULL checked by the caller).
pub(crate) fn publish<T>(out: &mut *mut T, v: T) -> Result<(), Failure> {
    *out = into_raw(v);
    Ok(())
}

/// Release a handle made by [`into_raw`]; NULL is ignored.
///
/// # Safety
/// `p` is NULL or came from [`into_raw`] for the same `T` and was not freed.
pub(crate) unsafe fn free<T>(p: *mut T) {
    if !p.is_null() {
        drop(Box::from_raw(p));
    }
}
