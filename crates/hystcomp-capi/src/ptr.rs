//! Checked conversions from C pointers: NULL becomes a named failure, a
//! zero-length array may be NULL.
use crate::result::{guard, hystcomp_result, Failure, Message};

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

/// Whether the `a_len` doubles at `a` and the `b_len` at `b` share memory
/// (never when either is empty). Compares addresses only: nothing is read.
pub(crate) fn overlap(a: *const f64, a_len: usize, b: *const f64, b_len: usize) -> bool {
    let size = std::mem::size_of::<f64>();
    let (a0, b0) = (a as usize, b as usize);
    let a1 = a0.saturating_add(a_len.saturating_mul(size));
    let b1 = b0.saturating_add(b_len.saturating_mul(size));
    a_len > 0 && b_len > 0 && a0 < b1 && b0 < a1
}

/// A named INVALID_PARAMETER failure for an array pointer that is not aligned
/// for its element type (a `double *` into the middle of a byte buffer): a
/// slice made from it would be undefined behaviour. Checked once per call of
/// a block or setup function, never per sample.
#[inline(always)]
fn aligned<T>(p: *const T, name: &'static str) -> Result<(), Failure> {
    // Alignments are powers of two.
    if (p as usize) & (std::mem::align_of::<T>() - 1) != 0 {
        return Err(misaligned(name));
    }
    Ok(())
}

#[cold]
#[inline(never)]
fn misaligned(name: &'static str) -> Failure {
    Failure::new(
        hystcomp_result::InvalidParameter,
        name,
        Message::Static("array pointer not aligned for its element type"),
    )
}

/// Whether a C array of `len` elements at `p` is there to be used: false for
/// `len` 0 (then `p` may be anything, NULL included), a named NULL failure for
/// a NULL `p` with `len` > 0.
#[inline(always)]
fn present<T>(p: *const T, len: usize, name: &'static str) -> Result<bool, Failure> {
    fits::<T>(len, name)?;
    match (len, p.is_null()) {
        (0, _) => Ok(false),
        (_, true) => Err(Failure::null(name)),
        _ => aligned(p, name).map(|()| true),
    }
}

/// A named TOO_LARGE failure for a length no array of `T` can have (more than
/// `isize::MAX` bytes): a negative length converted to `size_t`, typically.
/// Such a length would otherwise make a slice that is undefined behaviour.
#[inline(always)]
pub(crate) fn fits<T>(len: usize, name: &'static str) -> Result<(), Failure> {
    if len > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Failure::too_large(
            name,
            "array length is more than the address space holds (a negative length converted to size_t?)",
        ));
    }
    Ok(())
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
    Ok(match present(p, len, name)? {
        true => std::slice::from_raw_parts(p, len),
        false => &[],
    })
}

/// A writable slice from a C array; NULL is accepted when `len` is 0.
///
/// # Safety
/// `p` is NULL or points to `len` writable, aligned `f64` that outlive `'a`
/// and that nothing else accesses meanwhile.
#[inline(always)]
pub(crate) unsafe fn slice_mut<'a>(
    p: *mut f64,
    len: usize,
    name: &'static str,
) -> Result<&'a mut [f64], Failure> {
    Ok(match present(p, len, name)? {
        true => std::slice::from_raw_parts_mut(p, len),
        false => &mut [],
    })
}

/// The body of every function that fills a caller's `*out` (parameters,
/// a handle pointer, a kind): behind the panic boundary, check `out`, then
/// write what `make` returns. On failure `*out` is left unchanged.
///
/// # Safety
/// `out` is NULL or points to a writable `T` that nothing else accesses
/// meanwhile.
pub(crate) unsafe fn fill<T>(
    out: *mut T,
    name: &'static str,
    make: impl FnOnce() -> Result<T, Failure>,
) -> hystcomp_result {
    guard(|| {
        let out = by_mut(out, name)?;
        *out = make()?;
        Ok(())
    })
}

/// The arrays of a block call as C passed them: `len` input samples and room
/// for `len` outputs.
pub(crate) struct Blocks {
    input: *const f64,
    output: *mut f64,
    len: usize,
}

impl Blocks {
    /// # Safety
    /// Each pointer is NULL or points to `len` valid, aligned `f64`; `output`
    /// is writable and not accessed by anything else until [`Blocks::run`]
    /// returns.
    #[inline(always)]
    pub(crate) unsafe fn new(input: *const f64, output: *mut f64, len: usize) -> Self {
        Blocks { input, output, len }
    }

    /// Run `f(input, output)` over the arrays. `input == output` (in place) is
    /// allowed: the samples then pass through a stack buffer in chunks; partly
    /// overlapping arrays are refused; NULL is refused unless `len` is 0.
    #[inline(always)]
    pub(crate) fn run(self, mut f: impl FnMut(&[f64], &mut [f64])) -> Result<(), Failure> {
        let Blocks { input, output, len } = self;
        if len == 0 {
            return Ok(());
        }
        fits::<f64>(len, "len")?;
        if input.is_null() {
            return Err(Failure::null("input"));
        }
        if output.is_null() {
            return Err(Failure::null("output"));
        }
        aligned(input, "input")?;
        aligned(output.cast_const(), "output")?;
        if std::ptr::eq(input, output.cast_const()) {
            const CHUNK: usize = 256;
            let mut tmp = [0.0f64; CHUNK];
            let mut done = 0;
            while done < len {
                let m = CHUNK.min(len - done);
                // SAFETY: `new`'s caller passed `len` valid samples; the shared
                // and mutable views of the same chunk never live at the same
                // time.
                let dst = unsafe {
                    let src = std::slice::from_raw_parts(input.add(done), m);
                    tmp[..m].copy_from_slice(src);
                    std::slice::from_raw_parts_mut(output.add(done), m)
                };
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
        // SAFETY: `new`'s caller passed `len` valid samples in each array, and
        // the arrays are disjoint.
        let (i, o) = unsafe {
            (
                std::slice::from_raw_parts(input, len),
                std::slice::from_raw_parts_mut(output, len),
            )
        };
        f(i, o);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::overlap;

    #[test]
    fn overlap_is_sharing_an_element() {
        let v = [0.0f64; 8];
        let at = |i: usize| v[i..].as_ptr();
        // [i, i + m) and [j, j + n) of one array share an element exactly when
        // both are non-empty and each starts before the other ends
        for (i, m, j, n) in [
            (0, 4, 4, 4),
            (0, 5, 4, 4),
            (2, 1, 2, 1),
            (3, 0, 0, 8),
            (0, 8, 7, 1),
        ] {
            let shared = (i..i + m).any(|k| (j..j + n).contains(&k));
            assert_eq!(overlap(at(i), m, at(j), n), shared, "{i} {m} {j} {n}");
            assert_eq!(overlap(at(j), n, at(i), m), shared, "{j} {n} {i} {m}");
        }
    }
}
