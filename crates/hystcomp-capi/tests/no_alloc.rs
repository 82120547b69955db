//! No step or block function allocates: a counting global allocator watches
//! every call of the C ABI's real-time path (on this thread only, so that the
//! test harness's own threads do not count).
mod common;

use common::{operator_files, pi_init, pi_params, pi_state, Op};
use hystcomp_capi::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr;

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        System.dealloc(p, layout)
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.realloc(p, layout, size)
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    WATCH.with(|w| w.set(true));
    f();
    WATCH.with(|w| w.set(false));
    COUNT.with(Cell::get)
}

#[test]
fn the_counter_sees_allocations() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 10]))) >= 1);
}

#[test]
fn step_and_block_never_allocate() {
    let u: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.01).sin() * 2.0).collect();
    let mut out = vec![0.0; u.len()];
    let mut inplace = u.clone();
    for n in [8usize, 5, 32] {
        let thr: Vec<f64> = (1..=n).map(|j| 0.06 * j as f64).collect();
        let w: Vec<f64> = (0..n).map(|j| 0.3 / (1.0 + j as f64)).collect();
        let (r, p) = pi_init(Some(&thr), &w, n, [1.0, 0.8, 0.0, 0.0]);
        assert_eq!(r, hystcomp_result::Ok);
        let (mut inv, mut s) = (pi_params(), pi_state());
        let count = allocations(|| unsafe {
            // Setup without a heap too: inverse and state init.
            assert_eq!(hystcomp_pi_inverse(&p, &mut inv), hystcomp_result::Ok);
            hystcomp_pi_state_init(&p, &mut s);
            for &x in &u {
                std::hint::black_box(hystcomp_pi_step(&p, &mut s, x));
            }
            hystcomp_pi_block(&p, &mut s, u.as_ptr(), out.as_mut_ptr(), u.len());
            hystcomp_pi_block(&p, &mut s, inplace.as_ptr(), inplace.as_mut_ptr(), u.len());
            hystcomp_pi_state_init(&inv, &mut s);
            for &x in &u {
                std::hint::black_box(hystcomp_pi_step(&inv, &mut s, x));
            }
            hystcomp_pi_block(&inv, &mut s, u.as_ptr(), out.as_mut_ptr(), u.len());
            // A failing step (NULL) records its error without allocating.
            assert!(hystcomp_pi_step(ptr::null(), &mut s, 1.0).is_nan());
        });
        assert_eq!(count, 0, "n = {n}");
    }
    let mut pp = hystcomp_play_params {
        r: 0.0,
        initial: 0.0,
    };
    let mut ps = hystcomp_play_state { y: 0.0 };
    unsafe { hystcomp_play_init(&mut pp, 0.3, 0.0) };
    let count = allocations(|| unsafe {
        hystcomp_play_state_init(&pp, &mut ps);
        for &x in &u {
            std::hint::black_box(hystcomp_play_step(&pp, &mut ps, x));
        }
        hystcomp_play_block(&pp, &mut ps, u.as_ptr(), out.as_mut_ptr(), u.len());
    });
    assert_eq!(count, 0, "play");
}

#[test]
fn controllers_and_preisach_never_allocate_after_creation() {
    let e: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.013).sin() * 0.9).collect();
    let mut out = vec![0.0; e.len()];
    unsafe {
        // SAFETY: plain C structs of numbers, for which all zeros is valid.
        let (mut pid, mut ps) = std::mem::zeroed::<(hystcomp_pid_params, hystcomp_pid_state)>();
        assert_eq!(
            hystcomp_pid_init(&mut pid, 0.3, 0.05, 0.1, -1.0, 1.0, 1e-4),
            hystcomp_result::Ok
        );
        let mut tf = ptr::null_mut();
        let (num, den) = ([0.0, 0.02, 0.01], [1.0, -1.6, 0.64]);
        assert_eq!(
            hystcomp_tf_new(num.as_ptr(), 3, den.as_ptr(), 3, 1e-4, &mut tf),
            hystcomp_result::Ok
        );
        let mut rc = ptr::null_mut();
        assert_eq!(
            hystcomp_rc_new(200, 0.5, 0.2, -0.8, 6, 3, &mut rc),
            hystcomp_result::Ok
        );
        let levels = 16;
        let w: Vec<f64> = (0..levels * levels)
            .map(|k| {
                if k / levels >= k % levels {
                    1.0 / (1.0 + k as f64)
                } else {
                    0.0
                }
            })
            .collect();
        let mut pre = ptr::null_mut();
        assert_eq!(
            hystcomp_preisach_new(
                w.as_ptr(),
                levels,
                -1.0,
                1.0,
                hystcomp_preisach_density::Cell as i32,
                hystcomp_preisach_initial::Demagnetized as i32,
                &mut pre
            ),
            hystcomp_result::Ok
        );
        let mut inv = ptr::null_mut();
        assert_eq!(
            hystcomp_preisach_inverse_new(pre, &mut inv),
            hystcomp_result::Ok
        );
        let count = allocations(|| {
            hystcomp_pid_state_init(&mut ps);
            hystcomp_tf_reset(tf);
            hystcomp_rc_reset(rc);
            hystcomp_preisach_reset(pre);
            hystcomp_preisach_inverse_reset(inv);
            for &x in &e {
                std::hint::black_box(hystcomp_pid_step(&pid, &mut ps, x));
                std::hint::black_box(hystcomp_tf_step(tf, x));
                std::hint::black_box(hystcomp_rc_step(rc, x));
                std::hint::black_box(hystcomp_preisach_step(pre, x));
                std::hint::black_box(hystcomp_preisach_inverse_step(inv, 0.1 * x));
            }
            hystcomp_pid_block(&pid, &mut ps, e.as_ptr(), out.as_mut_ptr(), e.len());
            hystcomp_tf_block(tf, e.as_ptr(), out.as_mut_ptr(), e.len());
            hystcomp_rc_block(rc, e.as_ptr(), out.as_mut_ptr(), e.len());
            hystcomp_preisach_block(pre, e.as_ptr(), out.as_mut_ptr(), e.len());
            hystcomp_preisach_inverse_block(inv, e.as_ptr(), out.as_mut_ptr(), e.len());
        });
        assert_eq!(count, 0);
        hystcomp_preisach_inverse_free(inv);
        hystcomp_preisach_free(pre);
        hystcomp_rc_free(rc);
        hystcomp_tf_free(tf);
    }
}

#[test]
fn the_generic_handle_never_allocates_after_loading() {
    let u: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.011).sin() * 1.5).collect();
    let mut out = vec![0.0; u.len()];
    let mut inplace = u.clone();
    for (name, bytes, _) in operator_files() {
        let fwd = Op::load(&bytes).unwrap();
        // Every operator and, where there is one, its inverse.
        let inv = fwd.inverse().ok();
        for op in std::iter::once(&fwd).chain(inv.as_ref()) {
            let h = op.0;
            let mut state = vec![0.0; unsafe { hystcomp_operator_state_len(h) }];
            let nan = vec![f64::NAN; state.len()];
            let count = allocations(|| unsafe {
                assert_eq!(hystcomp_operator_reset(h), hystcomp_result::Ok);
                for &x in &u {
                    std::hint::black_box(hystcomp_operator_step(h, x));
                }
                let (i, o, n) = (u.as_ptr(), out.as_mut_ptr(), u.len());
                assert_eq!(hystcomp_operator_block(h, i, o, n), hystcomp_result::Ok);
                let (i, o) = (inplace.as_ptr(), inplace.as_mut_ptr());
                assert_eq!(hystcomp_operator_block(h, i, o, n), hystcomp_result::Ok);
                let (s, len) = (state.as_mut_ptr(), state.len());
                assert_eq!(hystcomp_operator_get_state(h, s, len), hystcomp_result::Ok);
                assert_eq!(hystcomp_operator_set_state(h, s, len), hystcomp_result::Ok);
                std::hint::black_box(hystcomp_operator_kind(h));
                // Failures record their error without allocating (a memoryless
                // operator, state length 0, has no bad state).
                if len > 0 {
                    let bad = hystcomp_operator_set_state(h, nan.as_ptr(), len);
                    assert_eq!(bad, hystcomp_result::BadState);
                }
                assert!(hystcomp_operator_step(std::ptr::null_mut(), 1.0).is_nan());
            });
            assert_eq!(count, 0, "{name} ({:?})", unsafe {
                hystcomp_operator_kind(h)
            });
        }
    }
}

#[test]
fn multi_input_models_never_allocate_after_loading() {
    let mut seen = 0;
    for (name, bytes) in common::corpus() {
        let mimo = name.starts_with("valid_")
            && hystcomp::model_file::load(&bytes).is_ok_and(|m| m.is_mimo());
        if !mimo {
            continue;
        }
        seen += 1;
        let op = Op::load(&bytes).unwrap();
        let h = op.0;
        let (m, p) = unsafe { (hystcomp_operator_inputs(h), hystcomp_operator_outputs(h)) };
        let n = 2000;
        let u: Vec<f64> = (0..n * m).map(|i| (i as f64 * 0.013).sin()).collect();
        let mut y = vec![0.0; n * p];
        let bad = vec![f64::NAN; m];
        let count = allocations(|| unsafe {
            for (x, o) in u.chunks_exact(m).zip(y.chunks_exact_mut(p)) {
                let r = hystcomp_operator_step_vec(h, x.as_ptr(), m, o.as_mut_ptr(), p);
                assert_eq!(r, hystcomp_result::Ok);
            }
            let r = hystcomp_operator_block_vec(h, u.as_ptr(), y.as_mut_ptr(), n);
            assert_eq!(r, hystcomp_result::Ok);
            let r = hystcomp_operator_step_vec(h, bad.as_ptr(), m, y.as_mut_ptr(), p);
            assert_eq!(r, hystcomp_result::InvalidParameter);
            assert!(hystcomp_operator_step(h, 1.0).is_nan());
        });
        assert_eq!(count, 0, "{name}");
    }
    assert!(seen >= 3, "the corpus has multi-input files ({seen})");
}

#[test]
fn the_controller_never_allocates_after_loading() {
    let r: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.011).sin() * 1.5).collect();
    let y: Vec<f64> = r.iter().map(|v| 0.9 * v).collect();
    let mut u = vec![0.0; r.len()];
    let files: Vec<_> = common::corpus()
        .into_iter()
        .filter(|(name, _)| name.starts_with("valid_controller"))
        .collect();
    assert!(files.len() >= 2, "the corpus has controller files");
    for (name, bytes) in files {
        let mut h = ptr::null_mut();
        unsafe {
            let r0 = hystcomp_controller_load_buffer(bytes.as_ptr(), bytes.len(), &mut h);
            assert_eq!(r0, hystcomp_result::Ok, "{name}");
            let mut state = vec![0.0; hystcomp_controller_state_len(h)];
            let count = allocations(|| {
                assert_eq!(hystcomp_controller_reset(h), hystcomp_result::Ok);
                let mut out = 0.0;
                for k in 0..r.len() {
                    let ahead = if k % 2 == 0 { f64::NAN } else { r[k] };
                    let res = hystcomp_controller_step(h, r[k], y[k], ahead, &mut out);
                    assert_eq!(res, hystcomp_result::Ok);
                    std::hint::black_box(out);
                }
                let (pr, py, pu, n) = (r.as_ptr(), y.as_ptr(), u.as_mut_ptr(), r.len());
                assert_eq!(
                    hystcomp_controller_block(h, pr, py, pu, n),
                    hystcomp_result::Ok
                );
                let (s, len) = (state.as_mut_ptr(), state.len());
                assert_eq!(
                    hystcomp_controller_get_state(h, s, len),
                    hystcomp_result::Ok
                );
                assert_eq!(
                    hystcomp_controller_set_state(h, s, len),
                    hystcomp_result::Ok
                );
                // Failing calls record their errors without allocating.
                let bad = hystcomp_controller_step(h, f64::NAN, 0.0, f64::NAN, &mut out);
                assert_eq!(bad, hystcomp_result::InvalidParameter);
                let short = hystcomp_controller_get_state(h, s, len - 1);
                assert_eq!(short, hystcomp_result::BadState);
            });
            assert_eq!(count, 0, "{name}");
            hystcomp_controller_free(h);
        }
    }
}

#[test]
fn the_vector_step_never_allocates() {
    let files: Vec<_> = common::corpus()
        .into_iter()
        .filter(|(name, _)| {
            name.starts_with("valid_mimo_controller") || name == "valid_controller_full.json"
        })
        .collect();
    assert!(
        files.len() >= 3,
        "the corpus has multi-axis controller files"
    );
    for (name, bytes) in files {
        let mut h = ptr::null_mut();
        unsafe {
            let r0 = hystcomp_controller_load_buffer(bytes.as_ptr(), bytes.len(), &mut h);
            assert_eq!(r0, hystcomp_result::Ok, "{name}");
            let (p, m) = (
                hystcomp_controller_inputs(h),
                hystcomp_controller_outputs(h),
            );
            let (mut r, mut y, mut u) = (vec![0.0; p], vec![0.0; p], vec![0.0; m]);
            let ahead = vec![0.5; p];
            let count = allocations(|| {
                assert_eq!(hystcomp_controller_reset(h), hystcomp_result::Ok);
                for k in 0..3000 {
                    for i in 0..p {
                        r[i] = 0.5 + 0.3 * ((k as f64) * 0.01 * (i + 1) as f64).sin();
                        y[i] = 0.9 * r[i];
                    }
                    let a = if k % 2 == 0 {
                        ptr::null()
                    } else {
                        ahead.as_ptr()
                    };
                    let res =
                        hystcomp_controller_step_vec(h, r.as_ptr(), y.as_ptr(), a, u.as_mut_ptr());
                    assert_eq!(res, hystcomp_result::Ok, "{name}");
                    std::hint::black_box(&u);
                }
                // A refused sample records its error without allocating.
                r[0] = f64::NAN;
                let bad = hystcomp_controller_step_vec(
                    h,
                    r.as_ptr(),
                    y.as_ptr(),
                    ptr::null(),
                    u.as_mut_ptr(),
                );
                assert_eq!(bad, hystcomp_result::InvalidParameter);
            });
            assert_eq!(count, 0, "{name}");
            hystcomp_controller_free(h);
        }
    }
}
