//! C enum arguments are plain integers at the boundary: C may pass any `int`
//! (a value appended by a newer header, an uninitialised variable, a cast), so
//! every value must give a defined answer: a name, or a refusal that names the
//! parameter and leaves the outputs alone.
mod common;

use common::{last_message, last_param};
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ffi::CStr;
use std::ptr::{self, NonNull};

/// Every code the library knows, by number, and its name.
const NAMES: [&str; 10] = [
    "HYSTCOMP_RESULT_OK",
    "HYSTCOMP_RESULT_NULL_POINTER",
    "HYSTCOMP_RESULT_INVALID_PARAMETER",
    "HYSTCOMP_RESULT_NO_INVERSE",
    "HYSTCOMP_RESULT_BAD_STATE",
    "HYSTCOMP_RESULT_PARSE_ERROR",
    "HYSTCOMP_RESULT_TOO_LARGE",
    "HYSTCOMP_RESULT_WRONG_KIND",
    "HYSTCOMP_RESULT_IO_ERROR",
    "HYSTCOMP_RESULT_PANIC",
];

/// Values no C enum of the library takes, next to the edges and far away.
const OUT_OF_RANGE: [i32; 10] = [7, 10, 42, 99, 256, -1, -5, i32::MIN, i32::MIN + 1, i32::MAX];

fn result_name(code: i32) -> &'static str {
    let p = hystcomp_result_name(code);
    assert!(!p.is_null(), "NULL name for {code}");
    // SAFETY: the library promises a static NUL-terminated string.
    let name: &'static CStr = unsafe { CStr::from_ptr(p) };
    name.to_str()
        .unwrap_or_else(|e| panic!("name of {code} is not UTF-8: {e}"))
}

#[test]
fn result_name_takes_any_integer() {
    // Every code the library returns, by its number.
    let codes = [
        R::Ok,
        R::NullPointer,
        R::InvalidParameter,
        R::NoInverse,
        R::BadState,
        R::ParseError,
        R::TooLarge,
        R::WrongKind,
        R::IoError,
        R::Panic,
    ];
    for (i, code) in codes.into_iter().enumerate() {
        assert_eq!(code as i32, i as i32, "the numbers are the ABI");
        assert_eq!(result_name(code as i32), NAMES[i]);
    }
    // Any other number, near the codes and at the extremes.
    let extremes = [
        i32::MIN,
        i32::MIN + 1,
        i32::MAX - 1,
        i32::MAX,
        255,
        256,
        65536,
    ];
    for code in (-100..100).chain(extremes) {
        let name = result_name(code);
        let want = usize::try_from(code)
            .ok()
            .and_then(|i| NAMES.get(i))
            .copied()
            .unwrap_or("unknown result");
        assert_eq!(name, want, "name of {code}");
        // Static: the same string on every call and from every thread.
        let again = std::thread::spawn(move || hystcomp_result_name(code) as usize)
            .join()
            .unwrap();
        assert_eq!(again, hystcomp_result_name(code) as usize, "{code}");
    }
}

/// A 4 x 4 lower-triangular grid of ones.
fn grid() -> Vec<f64> {
    (0..16)
        .map(|k| if k / 4 >= k % 4 { 1.0 } else { 0.0 })
        .collect()
}

/// hystcomp_preisach_new on the grid of [`grid`] over [-1, 1], with `*out`
/// holding a sentinel before the call; the code and what `*out` holds after.
fn preisach_new(density: i32, initial: i32) -> (R, *mut hystcomp_preisach) {
    let w = grid();
    let mut out = NonNull::<hystcomp_preisach>::dangling().as_ptr();
    let r = unsafe { hystcomp_preisach_new(w.as_ptr(), 4, -1.0, 1.0, density, initial, &mut out) };
    (r, out)
}

fn sentinel() -> *mut hystcomp_preisach {
    NonNull::dangling().as_ptr()
}

#[test]
fn preisach_new_takes_exactly_the_known_densities() {
    use hystcomp_preisach_density as D;
    use hystcomp_preisach_initial as I;
    let mut first = Vec::new();
    for d in [D::Cell, D::Relay] {
        for i in [I::Negative, I::Positive, I::Demagnetized] {
            let (r, p) = preisach_new(d as i32, i as i32);
            assert_eq!(r, R::Ok, "{d:?} {i:?}");
            assert_ne!(p, sentinel());
            first.push(unsafe { hystcomp_preisach_step(p, 0.3) });
            unsafe { hystcomp_preisach_free(p) };
        }
    }
    // The values mean what they say: from all -1 and from all +1 differ.
    assert_ne!(first[0], first[1], "{first:?}");

    let initial = hystcomp_preisach_initial::Negative as i32;
    refused("density", 2, "HYSTCOMP_PREISACH_DENSITY_RELAY", |bad| {
        preisach_new(bad, initial)
    });
}

/// Every value from `first_unused` on and every value of `OUT_OF_RANGE` is
/// refused by `make` with INVALID_PARAMETER naming `param`, the message quoting
/// the value and the last valid name, and `*out` untouched.
fn refused(
    param: &str,
    first_unused: i32,
    last_valid: &str,
    make: impl Fn(i32) -> (R, *mut hystcomp_preisach),
) {
    for bad in [first_unused].into_iter().chain(OUT_OF_RANGE) {
        let (r, out) = make(bad);
        assert_eq!(r, R::InvalidParameter, "{param} {bad}");
        assert_eq!(last_param(), param, "{param} {bad}");
        let msg = last_message();
        assert!(msg.contains(&bad.to_string()), "{msg}");
        assert!(msg.contains(last_valid), "{msg}");
        assert_eq!(out, sentinel(), "*out untouched for {param} {bad}");
    }
}

#[test]
fn preisach_new_refuses_unknown_initial_states() {
    let density = hystcomp_preisach_density::Relay as i32;
    refused(
        "initial",
        3,
        "HYSTCOMP_PREISACH_INITIAL_DEMAGNETIZED",
        |bad| preisach_new(density, bad),
    );
    // Both unknown: the first is named; a NULL `out` is named before either.
    let (r, out) = preisach_new(7, 99);
    assert_eq!(
        (r, last_param().as_str(), out),
        (R::InvalidParameter, "density", sentinel())
    );
    let w = grid();
    let r = unsafe { hystcomp_preisach_new(w.as_ptr(), 4, -1.0, 1.0, 7, 99, ptr::null_mut()) };
    assert_eq!((r, last_param().as_str()), (R::NullPointer, "out"));
}
