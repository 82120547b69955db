//! Multi-input models through the generic operator handle: a Hammerstein
//! file loaded from C steps (vector by vector and by blocks) as the core's
//! own model does, bit for bit, and as its equations say; the scalar
//! functions refuse it by name; the vector functions check NULL, lengths,
//! overlap and non-finite samples with the state unchanged.
mod common;

use common::{last_message, last_param};
use hystcomp::mimo::MimoOperator;
use hystcomp::model_file::Kind;
use hystcomp::Operator;
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ptr;

const FILE: &str = r#"{"schema": 1, "kind": "Hammerstein", "params": {
    "actuators": [
        {"schema": 1, "kind": "PrandtlIshlinskii", "params":
            {"thresholds": [0.0, 0.2, 0.4], "weights": [0.5, 0.3, 0.2]}},
        {"schema": 1, "kind": "Play", "params": {"r": 0.3}}],
    "linear": {"schema": 1, "kind": "StateSpace", "params": {
        "a": [[0.5, 0.2], [0.0, 0.8]], "b": [[1.0, 0.3], [0.1, 1.0]],
        "c": [[1.0, 0.0], [0.2, 1.0], [0.0, 0.5]], "d": [[0.0, 0.0], [0.0, 0.1], [0.3, 0.0]],
        "dt": 0.001, "delays": [1, 0]}}}}"#;

fn load(text: &str) -> *mut hystcomp_operator {
    let mut h = ptr::null_mut();
    let r = unsafe { hystcomp_operator_load_buffer(text.as_ptr(), text.len(), &mut h) };
    assert_eq!(r, R::Ok, "{}", last_message());
    h
}

/// Two input columns that make every play switch.
fn inputs(n: usize) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 * 0.05;
            [1.5 * t.sin(), (0.7 * t).cos()]
        })
        .collect()
}

#[test]
fn a_loaded_hammerstein_steps_as_the_core_and_its_equations() {
    let h = load(FILE);
    assert_eq!(unsafe { hystcomp_operator_kind(h) }, Kind::Hammerstein);
    assert_eq!(unsafe { hystcomp_operator_inputs(h) }, 2);
    assert_eq!(unsafe { hystcomp_operator_outputs(h) }, 3);
    let u = inputs(300);
    let mut block = vec![0.0; 300 * 3];
    let r = unsafe { hystcomp_operator_block_vec(h, u.as_ptr(), block.as_mut_ptr(), 300) };
    assert_eq!(r, R::Ok);
    // vector by vector from a reset: the same, bit for bit
    assert_eq!(unsafe { hystcomp_operator_reset(h) }, R::Ok);
    let mut steps = vec![0.0; 300 * 3];
    for (x, y) in u.chunks_exact(2).zip(steps.chunks_exact_mut(3)) {
        let r = unsafe { hystcomp_operator_step_vec(h, x.as_ptr(), 2, y.as_mut_ptr(), 3) };
        assert_eq!(r, R::Ok);
    }
    assert!(block
        .iter()
        .zip(&steps)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // the core's own model of the same file
    let core = hystcomp::model_file::load(FILE.as_bytes())
        .unwrap()
        .into_mimo()
        .unwrap();
    let mut s = vec![0.0; core.state_len()];
    core.init_state(&mut s);
    let mut want = vec![0.0; 300 * 3];
    core.step_block_vec(&mut s, &u, &mut want);
    assert!(want
        .iter()
        .zip(&block)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // and the equations: each actuator on its column, the first delayed by one
    // sample, then x+ = A x + B v, y = C x + D v
    let hystcomp::AnyMimo::Hammerstein(model) = &core else {
        panic!()
    };
    let cols: Vec<Vec<f64>> = (0..2)
        .map(|i| {
            let col: Vec<f64> = u.iter().skip(i).step_by(2).copied().collect();
            let op = &model.actuators()[i];
            let mut st = vec![0.0; op.state_len()];
            op.init_state(&mut st);
            col.iter().map(|&x| op.step(&mut st, x)).collect()
        })
        .collect();
    let (a, b) = ([[0.5, 0.2], [0.0, 0.8]], [[1.0, 0.3], [0.1, 1.0]]);
    let (c, d) = (
        [[1.0, 0.0], [0.2, 1.0], [0.0, 0.5]],
        [[0.0, 0.0], [0.0, 0.1], [0.3, 0.0]],
    );
    let mut x = [0.0f64; 2];
    for k in 0..300 {
        let v = [if k > 0 { cols[0][k - 1] } else { 0.0 }, cols[1][k]];
        for i in 0..3 {
            let y = c[i][0] * x[0] + c[i][1] * x[1] + d[i][0] * v[0] + d[i][1] * v[1];
            assert!((block[3 * k + i] - y).abs() < 1e-12, "{k} {i}");
        }
        x = [
            a[0][0] * x[0] + a[0][1] * x[1] + b[0][0] * v[0] + b[0][1] * v[1],
            a[1][0] * x[0] + a[1][1] * x[1] + b[1][0] * v[0] + b[1][1] * v[1],
        ];
    }
    // its state reads back as the core's layout
    let n = unsafe { hystcomp_operator_state_len(h) };
    assert_eq!(n, core.state_len());
    let mut got = vec![0.0; n];
    assert_eq!(
        unsafe { hystcomp_operator_get_state(h, got.as_mut_ptr(), n) },
        R::Ok
    );
    assert_eq!(got, s);
    unsafe { hystcomp_operator_free(h) };
}

#[test]
fn scalar_calls_on_a_mimo_handle_refuse_by_name() {
    let h = load(FILE);
    let y = unsafe { hystcomp_operator_step(h, 0.5) };
    assert!(y.is_nan());
    assert_eq!(last_param(), "operator");
    assert!(
        last_message().contains("hystcomp_operator_step_vec"),
        "{}",
        last_message()
    );
    let (x, mut o) = ([0.5; 4], [0.0; 4]);
    let r = unsafe { hystcomp_operator_block(h, x.as_ptr(), o.as_mut_ptr(), 4) };
    assert_eq!(
        (r, last_param().as_str()),
        (R::InvalidParameter, "operator")
    );
    let mut inv = ptr::null_mut();
    let r = unsafe { hystcomp_operator_inverse(h, &mut inv) };
    assert_eq!((r, inv.is_null()), (R::NoInverse, true));
    unsafe { hystcomp_operator_free(h) };
}

#[test]
fn vector_calls_check_lengths_nulls_overlap_and_finiteness() {
    let h = load(FILE);
    let (u, mut y) = ([0.5, -0.25], [0.0; 3]);
    let step =
        |u: *const f64, m, y: *mut f64, p| unsafe { hystcomp_operator_step_vec(h, u, m, y, p) };
    assert_eq!(step(u.as_ptr(), 1, y.as_mut_ptr(), 3), R::InvalidParameter);
    assert_eq!(last_param(), "u_len");
    assert_eq!(step(u.as_ptr(), 2, y.as_mut_ptr(), 2), R::InvalidParameter);
    assert_eq!(last_param(), "y_len");
    assert_eq!(step(ptr::null(), 2, y.as_mut_ptr(), 3), R::NullPointer);
    assert_eq!(last_param(), "u");
    let r =
        unsafe { hystcomp_operator_step_vec(ptr::null_mut(), u.as_ptr(), 2, y.as_mut_ptr(), 3) };
    assert_eq!((r, last_param().as_str()), (R::NullPointer, "operator"));
    // a refused sample leaves the state as it was
    assert_eq!(step(u.as_ptr(), 2, y.as_mut_ptr(), 3), R::Ok);
    let n = unsafe { hystcomp_operator_state_len(h) };
    let mut before = vec![0.0; n];
    unsafe { hystcomp_operator_get_state(h, before.as_mut_ptr(), n) };
    let bad = [f64::NAN, 0.0];
    assert_eq!(
        step(bad.as_ptr(), 2, y.as_mut_ptr(), 3),
        R::InvalidParameter
    );
    assert_eq!(last_param(), "u");
    let mut after = vec![0.0; n];
    unsafe { hystcomp_operator_get_state(h, after.as_mut_ptr(), n) };
    assert_eq!(before, after);
    // a block with a non-finite sample: refused, the state as before the call
    let mut u = inputs(10);
    u[13] = f64::INFINITY;
    let mut out = vec![0.0; 30];
    let r = unsafe { hystcomp_operator_block_vec(h, u.as_ptr(), out.as_mut_ptr(), 10) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "input"));
    unsafe { hystcomp_operator_get_state(h, after.as_mut_ptr(), n) };
    assert_eq!(before, after);
    // overlapping arrays, a NULL with samples, an impossible length
    let mut both = vec![0.0; 40];
    let p = both.as_mut_ptr();
    let r = unsafe { hystcomp_operator_block_vec(h, p, p.wrapping_add(2), 10) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "output"));
    let r = unsafe { hystcomp_operator_block_vec(h, ptr::null(), out.as_mut_ptr(), 10) };
    assert_eq!((r, last_param().as_str()), (R::NullPointer, "input"));
    let r = unsafe { hystcomp_operator_block_vec(h, u.as_ptr(), out.as_mut_ptr(), usize::MAX) };
    assert_eq!((r, last_param().as_str()), (R::TooLarge, "len"));
    let r = unsafe { hystcomp_operator_block_vec(h, ptr::null(), ptr::null_mut(), 0) };
    assert_eq!(r, R::Ok);
    unsafe { hystcomp_operator_free(h) };
    assert_eq!(unsafe { hystcomp_operator_inputs(ptr::null()) }, 0);
}

#[test]
fn a_siso_handle_steps_vectors_of_one() {
    let text = r#"{"schema": 1, "kind": "Play", "params": {"r": 0.25}}"#;
    let h = load(text);
    assert_eq!(
        unsafe { (hystcomp_operator_inputs(h), hystcomp_operator_outputs(h)) },
        (1, 1)
    );
    let mut y = [0.0];
    let r = unsafe { hystcomp_operator_step_vec(h, [1.0].as_ptr(), 1, y.as_mut_ptr(), 1) };
    assert_eq!((r, y[0]), (R::Ok, 0.75));
    let (u, mut out) = ([0.0, 2.0], [0.0; 2]);
    let r = unsafe { hystcomp_operator_block_vec(h, u.as_ptr(), out.as_mut_ptr(), 2) };
    assert_eq!((r, out), (R::Ok, [0.25, 1.75]));
    let r = unsafe { hystcomp_operator_step_vec(h, [1.0, 2.0].as_ptr(), 2, y.as_mut_ptr(), 1) };
    assert_eq!((r, last_param().as_str()), (R::InvalidParameter, "u_len"));
    unsafe { hystcomp_operator_free(h) };
}
