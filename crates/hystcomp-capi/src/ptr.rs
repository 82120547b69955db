//! Checked conversions from C pointers: NULL becomes a named failure, a
//! zero-length array may be NULL.
use crate::result::Failure;

/// A shared reference from a C pointer.
///
/// # Safety
/// `p` is NULL or points to a valid, aligned `T` that outlives `'a`.
#[inline(always)]
pub(crate) unsafe fn by_ref<'a, T>(p: *const T, name: &'static str) -> Result<&'a T, Failure> {
    p.as_ref().ok_or(Failure::null(name))
}

/// A mutable reference from a C pointer.
///
/// # Safety
/// `p` is NULL or points to a valid, aligned `T` that outlives `'a` and that
/// nothing else accesses meanwhile.
#[inline(always)]
pub(crate) unsafe fn by_mut<'a, T>(p: *mut T, name: &'static str) -> Result<&'a mut T, Failure> {
    p.as_mut().ok_or(Failure::null(name))
}

/// A slice from a C array; NULL is accepted when `len` is 0.
///
/// # Safety
/// `p` is NULL or points to `len` valid, aligned `f64` that outlive `'a`.
#[inline(always)]
pub(crate) unsafe fn slice<'a>(
    p: *const f64,
    len: usize,
    name: &'static str,
) -> Result<&'a [f64], Failure> {
    if len == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(Failure::null(name))
    } else {
        Ok(std::slice::from_raw_parts(p, len))
    }
}

/// Run `f(input, output)` over C arrays of `len` samples. `input == output`
/// (in place) is allowed: the samples then pass through a stack buffer in
/// chunks; partly overlapping arrays are refused.
///
/// # Safety
/// Each pointer is NULL or points to `len` valid, aligned `f64`; `output` is
/// writable and not accessed by anything else meanwhile.
#[inline(always)]
pub(crate) unsafe fn with_blocks(
    input: *const f64,
    output: *mut f64,
    len: usize,
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> Result<(), Failure> {
    if len == 0 {
        return Ok(());
    }
    if input.is_null() {
        return Err(Failure::null("input"));
    }
    if output.is_null() {
        return Err(Failure::null("output"));
    }
    if std::ptr::eq(input, output.cast_const()) {
        const CHUNK: usize = 256;
        let mut tmp = [0.0f64; CHUNK];
        let mut done = 0;
        while done < len {
            let m = CHUNK.min(len - done);
            // SAFETY: the caller passes `len` valid samples; the shared and
            // mutable views of the same chunk never live at the same time.
            let src = std::slice::from_raw_parts(input.add(done), m);
            tmp[..m].copy_from_slice(src);
            let dst = std::slice::from_raw_parts_mut(output.add(done), m);
            f(&tmp[..m], dst);
            done += m;
        }
        return Ok(());
    }
    let (a, b) = (input as usize, output as usize);
    let bytes = len.saturating_mul(std::mem::size_of::<f64>());
    if a < b.saturating_add(bytes) && b < a.saturating_add(bytes) {
        return Err(Failure::new(
            crate::result::hystcomp_result::InvalidParameter,
            "output",
            crate::result::Message::Static(
                "input and output overlap partly; pass the same pointer for in-place or disjoint arrays",
            ),
        ));
    }
    f(
        std::slice::from_raw_parts(input, len),
        std::slice::from_raw_parts_mut(output, len),
    );
    Ok(())
}
