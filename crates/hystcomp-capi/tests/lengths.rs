//! Array lengths no array can have: a negative length converted to `size_t`
//! (`n - 1` with `n` 0) arrives as a number near `SIZE_MAX`. Such a length is
//! refused with TOO_LARGE naming it, before any byte is read or written,
//! instead of running off the end of the caller's arrays.
mod common;

use common::{input, last_param, operator_files, pi_init, pi_ready, pi_state, Op};
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ptr::{self, NonNull};

/// Lengths of more than `isize::MAX` bytes of doubles.
const HUGE: [usize; 4] = [
    usize::MAX,
    usize::MAX - 7,
    isize::MAX as usize,
    isize::MAX as usize / 8 + 1,
];

/// Runs `block(input, output, len)` with every huge length, disjoint and in
/// place, and checks the refusal and that the arrays were not touched.
fn refuses_huge_blocks(what: &str, mut block: impl FnMut(*const f64, *mut f64, usize) -> R) {
    let u = input(64);
    for len in HUGE {
        let mut out = vec![-7.0; u.len()];
        let r = block(u.as_ptr(), out.as_mut_ptr(), len);
        assert_eq!(
            (r, last_param().as_str()),
            (R::TooLarge, "len"),
            "{what} {len}"
        );
        assert!(
            out.iter().all(|&y| y == -7.0),
            "{what} {len}: output written"
        );
        let mut inplace = u.clone();
        let r = block(inplace.as_ptr(), inplace.as_mut_ptr(), len);
        assert_eq!(
            (r, last_param().as_str()),
            (R::TooLarge, "len"),
            "{what} in place {len}"
        );
        assert_eq!(inplace, u, "{what} in place {len}: array written");
    }
    // An ordinary length still runs.
    let mut out = vec![-7.0; u.len()];
    assert_eq!(
        block(u.as_ptr(), out.as_mut_ptr(), u.len()),
        R::Ok,
        "{what}"
    );
}

#[test]
fn block_functions_refuse_impossible_lengths() {
    let (p, mut s) = pi_ready();
    let before = s;
    refuses_huge_blocks("pi", |i, o, n| unsafe {
        hystcomp_pi_block(&p, &mut s, i, o, n)
    });
    assert_eq!(unsafe { hystcomp_pi_state_init(&p, &mut s) }, R::Ok);
    assert_eq!(s, before);

    let mut play = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { hystcomp_play_init(&mut play, 0.1, 0.0) }, R::Ok);
    let mut ps = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { hystcomp_play_state_init(&play, &mut ps) }, R::Ok);
    refuses_huge_blocks("play", |i, o, n| unsafe {
        hystcomp_play_block(&play, &mut ps, i, o, n)
    });

    let mut pid = unsafe { std::mem::zeroed() };
    let r = unsafe { hystcomp_pid_init(&mut pid, 1.0, 0.1, 0.0, -10.0, 10.0, 1e-3) };
    assert_eq!(r, R::Ok);
    let mut ds = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { hystcomp_pid_state_init(&mut ds) }, R::Ok);
    refuses_huge_blocks("pid", |i, o, n| unsafe {
        hystcomp_pid_block(&pid, &mut ds, i, o, n)
    });
}

#[test]
fn handle_block_functions_refuse_impossible_lengths() {
    let (_, bytes, _) = operator_files()
        .into_iter()
        .next()
        .expect("an operator file");
    let op = Op::load(&bytes).unwrap();
    refuses_huge_blocks("operator", |i, o, n| unsafe {
        hystcomp_operator_block(op.0, i, o, n)
    });

    let w: Vec<f64> = (0..16)
        .map(|k| if k / 4 >= k % 4 { 1.0 } else { 0.0 })
        .collect();
    let mut pre = ptr::null_mut();
    let r = unsafe { hystcomp_preisach_new(w.as_ptr(), 4, -1.0, 1.0, 0, 2, &mut pre) };
    assert_eq!(r, R::Ok);
    let mut inv = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_preisach_inverse_new(pre, &mut inv) },
        R::Ok
    );
    refuses_huge_blocks("preisach", |i, o, n| unsafe {
        hystcomp_preisach_block(pre, i, o, n)
    });
    refuses_huge_blocks("preisach inverse", |i, o, n| unsafe {
        hystcomp_preisach_inverse_block(inv, i, o, n)
    });
    unsafe { hystcomp_preisach_inverse_free(inv) };
    unsafe { hystcomp_preisach_free(pre) };

    let (num, den) = ([0.0, 0.1], [1.0, -0.9]);
    let mut tf = ptr::null_mut();
    let r = unsafe { hystcomp_tf_new(num.as_ptr(), 2, den.as_ptr(), 2, 1e-3, &mut tf) };
    assert_eq!(r, R::Ok);
    refuses_huge_blocks("tf", |i, o, n| unsafe { hystcomp_tf_block(tf, i, o, n) });
    unsafe { hystcomp_tf_free(tf) };

    let mut rc = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_rc_new(10, 0.1, 0.5, 0.0, 0, 0, &mut rc) },
        R::Ok
    );
    refuses_huge_blocks("rc", |i, o, n| unsafe { hystcomp_rc_block(rc, i, o, n) });
    unsafe { hystcomp_rc_free(rc) };
}

#[test]
fn setup_functions_refuse_impossible_lengths() {
    let (num, den) = ([0.0, 0.1], [1.0, -0.9]);
    for len in HUGE {
        let mut tf = NonNull::<hystcomp_tf>::dangling().as_ptr();
        let r = unsafe { hystcomp_tf_new(num.as_ptr(), len, den.as_ptr(), 2, 1e-3, &mut tf) };
        assert_eq!(
            (r, last_param().as_str()),
            (R::TooLarge, "num"),
            "num_len {len}"
        );
        let r = unsafe { hystcomp_tf_new(num.as_ptr(), 2, den.as_ptr(), len, 1e-3, &mut tf) };
        assert_eq!(
            (r, last_param().as_str()),
            (R::TooLarge, "den"),
            "den_len {len}"
        );
        assert_eq!(tf, NonNull::dangling().as_ptr(), "*out untouched");

        // A state restored from an impossible length: refused by its length.
        let (r, p) = pi_init(Some(&[0.0, 0.2]), &[1.0, 0.5], 2, [1.0, 1.0, 0.0, 0.0]);
        assert_eq!(r, R::Ok);
        let mut s = pi_state();
        let values = [0.1, 0.2];
        let r = unsafe { hystcomp_pi_state_set(&p, &mut s, values.as_ptr(), len) };
        assert_eq!((r, last_param().as_str()), (R::TooLarge, "values"), "{len}");
        assert_eq!(s, pi_state(), "state untouched");
    }
}
