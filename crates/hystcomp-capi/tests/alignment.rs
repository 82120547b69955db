//! Misaligned array pointers (a `double *` into the middle of a byte buffer)
//! are refused by name, never read: a Rust slice made from one would be
//! undefined behaviour.
mod common;

use common::{input, last_param, operator_files, pi_ready, Op};
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ptr::{self, NonNull};

/// A copy of `v`'s bytes one byte into a buffer, so misaligned for `T`; the
/// buffer (to keep alive) and the misaligned pointer.
fn misaligned<T: Copy>(v: &[T]) -> (Vec<u64>, *mut T) {
    let bytes = std::mem::size_of_val(v);
    let mut buf = vec![0u64; bytes / 8 + 2];
    let p = unsafe { buf.as_mut_ptr().cast::<u8>().add(1) };
    unsafe { ptr::copy_nonoverlapping(v.as_ptr().cast::<u8>(), p, bytes) };
    (buf, p.cast())
}

#[test]
fn misaligned_arrays_are_refused_by_name() {
    let (p, mut s) = pi_ready();
    let u = input(16);
    let (_keep, bad_in) = misaligned(&u);
    let mut out = vec![-7.0; u.len()];
    let r = unsafe { hystcomp_pi_block(&p, &mut s, bad_in, out.as_mut_ptr(), u.len()) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "input"));
    assert!(out.iter().all(|&y| y == -7.0), "output untouched");
    let (keep, bad_out) = misaligned(&out);
    let r = unsafe { hystcomp_pi_block(&p, &mut s, u.as_ptr(), bad_out, u.len()) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "output"));
    let r = unsafe { hystcomp_pi_block(&p, &mut s, bad_out, bad_out, u.len()) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "input"));
    drop(keep);

    // Setup functions name the array.
    let (num, den) = ([0.0, 0.1], [1.0, -0.9]);
    let (_keep, bad_num) = misaligned(&num);
    let mut tf = NonNull::<hystcomp_tf>::dangling().as_ptr();
    let r = unsafe { hystcomp_tf_new(bad_num, 2, den.as_ptr(), 2, 1e-3, &mut tf) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "num"));
    assert_eq!(tf, NonNull::dangling().as_ptr(), "*out untouched");

    let op = operator_files()
        .into_iter()
        .map(|(_, bytes, _)| Op::load(&bytes).unwrap())
        .find(|op| !op.state().is_empty())
        .expect("an operator file with a state");
    let state = op.state();
    let (_keep, bad_state) = misaligned(&state);
    let r = unsafe { hystcomp_operator_set_state(op.0, bad_state, state.len()) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "values"));
    assert_eq!(op.state(), state, "state untouched");
}
