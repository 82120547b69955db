//! The C ABI called as C calls it: through raw pointers, checking result codes,
//! last-error parameters and agreement with the core.
mod common;

use common::{input, last_message, last_param, pi_init, pi_params, pi_state};
use hystcomp::{Operator, PrandtlIshlinskii};
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ffi::CStr;
use std::mem::MaybeUninit;
use std::ptr;

fn seed_pi() -> PrandtlIshlinskii {
    hystcomp::papers::SHAN_LEANG_PI.build().unwrap()
}

fn c_params(op: &PrandtlIshlinskii) -> hystcomp_pi_params {
    let scalars = [op.k(), op.g0(), op.g1(), op.offset()];
    let n = op.thresholds().len();
    let (r, p) = pi_init(Some(op.thresholds()), op.weights(), n, scalars);
    assert_eq!(r, R::Ok);
    p
}

fn core_run(op: &PrandtlIshlinskii, u: &[f64]) -> Vec<f64> {
    common::core_run(op, u).0
}

#[test]
fn pi_step_and_block_match_the_core() {
    for n in [1usize, 3, 8, 13, 32] {
        let op = PrandtlIshlinskii::exponential(n, 0.7 / n as f64, 0.5, 1.1, 0.8, 0.9, 0.02, 0.1)
            .unwrap();
        let p = c_params(&op);
        let u = input(3000);
        let want = core_run(&op, &u);
        let mut s = MaybeUninit::<hystcomp_pi_state>::uninit();
        assert_eq!(unsafe { hystcomp_pi_state_init(&p, s.as_mut_ptr()) }, R::Ok);
        let mut s = unsafe { s.assume_init() };
        let stepped: Vec<f64> = u
            .iter()
            .map(|&x| unsafe { hystcomp_pi_step(&p, &mut s, x) })
            .collect();
        let mut blocked = vec![0.0; u.len()];
        unsafe { hystcomp_pi_state_init(&p, &mut s) };
        let r = unsafe { hystcomp_pi_block(&p, &mut s, u.as_ptr(), blocked.as_mut_ptr(), u.len()) };
        assert_eq!(r, R::Ok);
        // In place, through the chunked path (3000 > one chunk).
        let mut inplace = u.clone();
        unsafe { hystcomp_pi_state_init(&p, &mut s) };
        let r = unsafe {
            hystcomp_pi_block(&p, &mut s, inplace.as_ptr(), inplace.as_mut_ptr(), u.len())
        };
        assert_eq!(r, R::Ok);
        for i in 0..u.len() {
            let tol = 1e-12 * (1.0 + want[i].abs());
            assert!((stepped[i] - want[i]).abs() <= tol, "n={n} step {i}");
            assert!((blocked[i] - want[i]).abs() <= tol, "n={n} block {i}");
            assert_eq!(inplace[i], blocked[i], "n={n} in place {i}");
        }
    }
}

#[test]
fn pi_inverse_matches_the_core_and_inverts() {
    let op = seed_pi();
    let p = c_params(&op);
    let mut inv = MaybeUninit::<hystcomp_pi_params>::uninit();
    assert_eq!(unsafe { hystcomp_pi_inverse(&p, inv.as_mut_ptr()) }, R::Ok);
    let inv = unsafe { inv.assume_init() };
    let core_inv = op.inverse().unwrap();
    assert_eq!(inv.n, core_inv.thresholds().len());
    assert_eq!(&inv.thresholds[..inv.n], core_inv.thresholds());
    assert_eq!(&inv.weights[..inv.n], core_inv.weights());
    assert_eq!(
        (inv.k, inv.g0, inv.g1, inv.offset),
        (
            core_inv.k(),
            core_inv.g0(),
            core_inv.g1(),
            core_inv.offset()
        )
    );
    // In place: forward and inverse the same struct.
    let mut same = p;
    assert_eq!(unsafe { hystcomp_pi_inverse(&same, &mut same) }, R::Ok);
    assert_eq!(same, inv);
    // inverse(forward(u)) = u.
    let u = input(2000);
    let mut v = vec![0.0; u.len()];
    let mut back = vec![0.0; u.len()];
    let mut s = pi_state();
    unsafe {
        hystcomp_pi_state_init(&p, &mut s);
        hystcomp_pi_block(&p, &mut s, u.as_ptr(), v.as_mut_ptr(), u.len());
        hystcomp_pi_state_init(&inv, &mut s);
        hystcomp_pi_block(&inv, &mut s, v.as_ptr(), back.as_mut_ptr(), u.len());
    }
    for (a, b) in u.iter().zip(&back) {
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
}

#[test]
fn errors_name_the_parameter() {
    let ok = [1.0, 1.0, 0.0, 0.0];
    let (w, up) = ([1.0, 1.0], Some(&[0.1, 0.2][..]));
    // thresholds (None: NULL), n, [k, g0, g1, offset], the code and parameter.
    type Case<'a> = (Option<&'a [f64]>, usize, [f64; 4], R, &'a str);
    let cases: &[Case] = &[
        (Some(&[0.1, 0.1]), 2, ok, R::InvalidParameter, "thresholds"),
        (Some(&[0.1, 0.1]), 33, ok, R::TooLarge, "n"),
        (None, 2, ok, R::NullPointer, "thresholds"),
        (up, 2, [1.0, 0.0, 0.0, 0.0], R::InvalidParameter, "g0"),
        (up, 2, [f64::NAN, 1.0, 0.0, 0.0], R::InvalidParameter, "k"),
    ];
    for &(thr, n, scalars, code, param) in cases {
        let (r, p) = pi_init(thr, &w, n, scalars);
        assert_eq!((r, last_param().as_str()), (code, param), "{thr:?} {n}");
        assert_eq!(p, pi_params(), "untouched on failure");
    }
    pi_init(Some(&[0.1, 0.1]), &w, 2, ok);
    assert!(
        last_message().contains("strictly increasing"),
        "{}",
        last_message()
    );

    // No inverse: a falling loading curve.
    let (r, p) = pi_init(up, &[-2.0, 0.5], 2, ok);
    assert_eq!(r, R::Ok);
    let mut inv = p;
    assert_eq!(unsafe { hystcomp_pi_inverse(&p, &mut inv) }, R::NoInverse);
    assert_eq!(last_param(), "slopes");
    assert_eq!(inv, p, "output untouched on failure");

    // Null pointers into step: NaN, no crash.
    assert!(unsafe { hystcomp_pi_step(ptr::null(), ptr::null_mut(), 1.0) }.is_nan());
    assert_eq!(last_param(), "params");

    // Bad state.
    let mut s = pi_state();
    let vals = [0.0, f64::INFINITY];
    assert_eq!(
        unsafe { hystcomp_pi_state_set(&p, &mut s, vals.as_ptr(), 2) },
        R::BadState
    );
    assert_eq!(
        unsafe { hystcomp_pi_state_set(&p, &mut s, vals.as_ptr(), 1) },
        R::BadState
    );
    let name = unsafe { CStr::from_ptr(hystcomp_result_name(R::BadState as i32)) };
    assert_eq!(name.to_str().unwrap(), "HYSTCOMP_RESULT_BAD_STATE");
}

#[test]
fn edited_params_cannot_overflow() {
    let mut p = c_params(&seed_pi());
    p.n = 1000; // a caller scribbling over the struct
    let mut s = pi_state();
    let y = unsafe { hystcomp_pi_step(&p, &mut s, 0.5) };
    assert!(y.is_finite());
    assert_eq!(unsafe { hystcomp_pi_validate(&p) }, R::TooLarge);
}

#[test]
fn partly_overlapping_block_is_refused() {
    let p = c_params(&seed_pi());
    let mut s = pi_state();
    let mut buf = vec![0.0; 100];
    let r = unsafe { hystcomp_pi_block(&p, &mut s, buf.as_ptr(), buf.as_mut_ptr().add(1), 50) };
    assert_eq!(r, R::InvalidParameter);
    assert_eq!(last_param(), "output");
}

#[test]
fn play_matches_the_core() {
    let mut p = MaybeUninit::uninit();
    assert_eq!(
        unsafe { hystcomp_play_init(p.as_mut_ptr(), 0.5, 0.25) },
        R::Ok
    );
    let p = unsafe { p.assume_init() };
    let op = hystcomp::Play::new(0.5, 0.25).unwrap();
    let u = input(500);
    let mut cs = hystcomp_play_state { y: 0.0 };
    unsafe { hystcomp_play_state_init(&p, &mut cs) };
    let mut s = [0.0];
    op.init_state(&mut s);
    for &x in &u {
        assert_eq!(
            unsafe { hystcomp_play_step(&p, &mut cs, x) },
            op.step(&mut s, x)
        );
    }
    let mut out = vec![0.0; u.len()];
    unsafe { hystcomp_play_state_init(&p, &mut cs) };
    unsafe { hystcomp_play_block(&p, &mut cs, u.as_ptr(), out.as_mut_ptr(), u.len()) };
    op.init_state(&mut s);
    let mut want = vec![0.0; u.len()];
    op.step_block(&mut s, &u, &mut want);
    assert_eq!(out, want);
    assert_eq!(
        unsafe { hystcomp_play_init(&mut cs as *mut _ as *mut hystcomp_play_params, -1.0, 0.0) },
        R::InvalidParameter
    );
    assert_eq!(last_param(), "r");
}

#[test]
fn inverse_play_is_the_pi_with_negated_weights() {
    let thr = [0.1, 0.3, 0.6];
    let w = [0.2, 0.1, 0.05];
    let mut p = MaybeUninit::uninit();
    let r = unsafe {
        hystcomp_inverse_play_init(p.as_mut_ptr(), thr.as_ptr(), w.as_ptr(), 3, 1.2, 0.8, 0.1)
    };
    assert_eq!(r, R::Ok);
    let p: hystcomp_pi_params = unsafe { p.assume_init() };
    let core = hystcomp::InversePlay::new(thr.to_vec(), w.to_vec(), 1.2, 0.8, 0.1).unwrap();
    let u = input(400);
    let mut s = pi_state();
    let mut cs = vec![0.0; 3];
    for &x in &u {
        let a = unsafe { hystcomp_pi_step(&p, &mut s, x) };
        let b = core.step(&mut cs, x);
        assert!((a - b).abs() < 1e-14);
    }
}

fn load_pi(text: &str) -> (hystcomp_result, hystcomp_pi_params) {
    let mut p = pi_params();
    let r = unsafe { hystcomp_pi_load_buffer(text.as_ptr(), text.len(), &mut p) };
    (r, p)
}

#[test]
fn loader_reads_python_model_files() {
    let text = r#"{
 "schema": 1,
 "kind": "PrandtlIshlinskii",
 "params": {"thresholds": [0.1, 0.2, 0.4], "weights": [0.5, 0.25, 0.125],
            "k": 1.5, "g0": 0.8, "g1": 0.03, "offset": 0.1}
}"#;
    let (r, p) = load_pi(text);
    assert_eq!(r, R::Ok, "{}", last_message());
    assert_eq!(p.n, 3);
    assert_eq!(&p.thresholds[..3], &[0.1, 0.2, 0.4]);
    assert_eq!(&p.weights[..3], &[0.5, 0.25, 0.125]);
    assert_eq!((p.k, p.g0, p.g1, p.offset), (1.5, 0.8, 0.03, 0.1));
    // Defaults and integers for floats.
    let (r, p) = load_pi(
        r#"{"schema":1,"kind":"PrandtlIshlinskii","params":{"thresholds":[0,1],"weights":[1,2]}}"#,
    );
    assert_eq!(r, R::Ok, "{}", last_message());
    assert_eq!((p.k, p.g0, p.g1, p.offset), (1.0, 1.0, 0.0, 0.0));
    // InversePlay loads as its P-I equivalent.
    let (r, p) = load_pi(
        r#"{"schema":1,"kind":"InversePlay","params":{"thresholds":[0.1],"weights":[0.5],"k":2.0}}"#,
    );
    assert_eq!(r, R::Ok, "{}", last_message());
    assert_eq!((p.weights[0], p.k), (-0.5, 2.0));
    // Exact decimal round trip of 17-digit numbers.
    let x = 0.1f64 + 0.2;
    let (r, p) = load_pi(&format!(
        r#"{{"schema":1,"kind":"PrandtlIshlinskii","params":{{"thresholds":[{x:?}],"weights":[1e-300]}}}}"#
    ));
    assert_eq!(r, R::Ok, "{}", last_message());
    assert_eq!((p.thresholds[0], p.weights[0]), (x, 1e-300));

    let mut k = hystcomp_model_kind::Other;
    assert_eq!(
        unsafe { hystcomp_model_kind_buffer(text.as_ptr(), text.len(), &mut k) },
        R::Ok
    );
    assert_eq!(k, hystcomp_model_kind::PrandtlIshlinskii);
    let other = r#"{"schema":1,"kind":"Cascade","params":{}}"#;
    assert_eq!(
        unsafe { hystcomp_model_kind_buffer(other.as_ptr(), other.len(), &mut k) },
        R::Ok
    );
    assert_eq!(k, hystcomp_model_kind::Other);
}

/// A P-I model file, for the loader tables: `$H` stands for the envelope up
/// to the params, `$ONE` for the params of one play.
fn pi_text(template: &str) -> String {
    const H: &str = r#"{"schema":1,"kind":"PrandtlIshlinskii","params":"#;
    const ONE: &str = r#""thresholds":[0.1],"weights":[1]"#;
    template.replace("$H", H).replace("$ONE", ONE)
}

#[test]
fn loader_is_strict() {
    #[rustfmt::skip]
    let cases: &[(R, &str, &str)] = &[
        (R::ParseError, "json", "not json"),
        (R::ParseError, "json", ""),
        (R::ParseError, "json", r#"$H{$ONE,"k":1,"k":2}}"#),
        (R::ParseError, "json", r#"{"schema":1,"schema":1,"kind":"PrandtlIshlinskii","params":{$ONE}}"#),
        (R::ParseError, "params", r#"$H{$ONE,"extra":0}}"#),
        (R::ParseError, "model", r#"$H{$ONE},"x":0}"#),
        (R::ParseError, "schema", r#"{"schema":2,"kind":"PrandtlIshlinskii","params":{$ONE}}"#),
        (R::ParseError, "schema", r#"{"schema":1.0,"kind":"PrandtlIshlinskii","params":{$ONE}}"#),
        (R::ParseError, "schema", r#"{"kind":"PrandtlIshlinskii","params":{$ONE}}"#),
        (R::ParseError, "thresholds", r#"$H{"weights":[1]}}"#), // a missing key names itself
        (R::ParseError, "json", r#"$H{"thresholds":[NaN],"weights":[1]}}"#),
        (R::ParseError, "json", r#"$H{"thresholds":[1e400],"weights":[1]}}"#),
        (R::ParseError, "thresholds", r#"$H{"thresholds":["0.1"],"weights":[1]}}"#),
        (R::ParseError, "k", r#"$H{$ONE,"k":true}}"#),
        (R::InvalidParameter, "thresholds", r#"$H{"thresholds":[],"weights":[]}}"#),
        (R::InvalidParameter, "thresholds", r#"$H{"thresholds":[0.2,0.1],"weights":[1,1]}}"#),
        (R::InvalidParameter, "weights", r#"$H{"thresholds":[0.1],"weights":[1,2]}}"#),
        (R::InvalidParameter, "g0", r#"$H{$ONE,"g0":0}}"#),
        (R::WrongKind, "kind", r#"{"schema":1,"kind":"Play","params":{"r":0.1}}"#),
        (R::WrongKind, "kind", r#"{"schema":1,"kind":"Nope","params":{}}"#),
        (R::ParseError, "model", r#"[1,2]"#),
    ];
    for &(code, param, template) in cases {
        let text = pi_text(template);
        let (r, p) = load_pi(&text);
        assert_eq!(r, code, "{text}: {}", last_message());
        assert_eq!(last_param(), param, "{text}: {}", last_message());
        assert_eq!(p.n, 0, "untouched on failure");
    }
    // Duplicates are reported with their name and position.
    load_pi(&pi_text(r#"$H{$ONE,"k":1,"k":2}}"#));
    assert!(
        last_message().contains("duplicated key \"k\""),
        "{}",
        last_message()
    );
    assert!(last_message().contains("column"), "{}", last_message());
    // More plays than the fixed structs hold.
    let thr: Vec<String> = (1..=33).map(|i| format!("{}", i as f64 * 0.1)).collect();
    let text = format!(
        r#"{{"schema":1,"kind":"PrandtlIshlinskii","params":{{"thresholds":[{0}],"weights":[{0}]}}}}"#,
        thr.join(",")
    );
    assert_eq!(load_pi(&text).0, R::TooLarge);
    // Deep nesting.
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    assert_eq!(load_pi(&deep).0, R::ParseError);
    // Oversized buffers are refused before reading.
    let mut p = load_pi("").1;
    let r = unsafe { hystcomp_pi_load_buffer(ptr::null(), HYSTCOMP_MAX_MODEL_BYTES + 1, &mut p) };
    assert_eq!(r, R::TooLarge);
    let r = unsafe { hystcomp_pi_load_buffer(ptr::null(), 3, &mut p) };
    assert_eq!(r, R::NullPointer);
}

#[test]
fn loader_reads_files() {
    let dir = std::env::temp_dir().join(format!("hystcomp-capi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("play.json");
    std::fs::write(
        &f,
        r#"{"schema": 1, "kind": "Play", "params": {"r": 0.25, "initial": -0.5}}"#,
    )
    .unwrap();
    let c = std::ffi::CString::new(f.to_str().unwrap()).unwrap();
    let mut p = hystcomp_play_params {
        r: 0.0,
        initial: 0.0,
    };
    assert_eq!(
        unsafe { hystcomp_play_load_path(c.as_ptr(), &mut p) },
        R::Ok,
        "{}",
        last_message()
    );
    assert_eq!((p.r, p.initial), (0.25, -0.5));
    let mut k = hystcomp_model_kind::Other;
    assert_eq!(
        unsafe { hystcomp_model_kind_path(c.as_ptr(), &mut k) },
        R::Ok
    );
    assert_eq!(k, hystcomp_model_kind::Play);
    let missing = std::ffi::CString::new(dir.join("missing.json").to_str().unwrap()).unwrap();
    assert_eq!(
        unsafe { hystcomp_play_load_path(missing.as_ptr(), &mut p) },
        R::IoError
    );
    assert!(
        last_message().contains("missing.json"),
        "{}",
        last_message()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn loaders_of_controllers_and_preisach() {
    // PID with one open limit.
    let text = r#"{"schema":1,"kind":"PID","params":{"kp":1.0,"ki":0.5,"kd":0.1,"dt":1e-4,"limits":[null,2.0]}}"#;
    let mut p = hystcomp_pid_params {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
        lo: 0.0,
        hi: 0.0,
        dt: 0.0,
    };
    assert_eq!(
        unsafe { hystcomp_pid_load_buffer(text.as_ptr(), text.len(), &mut p) },
        R::Ok,
        "{}",
        last_message()
    );
    assert_eq!((p.lo, p.hi, p.dt), (f64::NEG_INFINITY, 2.0, 1e-4));
    let bad = r#"{"schema":1,"kind":"PID","params":{"kp":1.0,"ki":0.5,"kd":0.1,"dt":0.0}}"#;
    assert_eq!(
        unsafe { hystcomp_pid_load_buffer(bad.as_ptr(), bad.len(), &mut p) },
        R::InvalidParameter
    );
    assert_eq!(last_param(), "dt");
    // A transfer function and a repetitive controller.
    let tf =
        r#"{"schema":1,"kind":"DiscreteTF","params":{"num":[0.0,0.5],"den":[1.0,-0.5],"dt":0.1}}"#;
    let mut h = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_tf_load_buffer(tf.as_ptr(), tf.len(), &mut h) },
        R::Ok
    );
    assert_eq!(unsafe { hystcomp_tf_order(h) }, 1);
    let ys: Vec<f64> = [1.0, 0.0, 0.0]
        .iter()
        .map(|&x| unsafe { hystcomp_tf_step(h, x) })
        .collect();
    assert_eq!(ys, vec![0.0, 0.5, 0.25]);
    unsafe { hystcomp_tf_free(h) };
    let rc = r#"{"schema":1,"kind":"RepetitiveControl","params":{"period":10,"k_rc":0.5,"q":[0.5,0.0],"m1":1,"m2":1,"dt":0.1}}"#;
    let mut r = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_rc_load_buffer(rc.as_ptr(), rc.len(), &mut r) },
        R::Ok
    );
    unsafe { hystcomp_rc_free(r) };
    let rc_bad = r#"{"schema":1,"kind":"RepetitiveControl","params":{"period":3,"k_rc":0.5,"q":[0.5,0.0],"m1":1,"m2":1}}"#;
    assert_eq!(
        unsafe { hystcomp_rc_load_buffer(rc_bad.as_ptr(), rc_bad.len(), &mut r) },
        R::InvalidParameter
    );
    assert_eq!(last_param(), "period");
    // Preisach: a 2 x 2 grid, named and recorded initial states, strictness.
    let pre = r#"{"schema":1,"kind":"Preisach","params":{"weights":[[1.0,0.0],[0.5,1.0]],"u_min":-1.0,"u_max":1.0,"density":"relay","initial":"positive"}}"#;
    let mut m = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_preisach_load_buffer(pre.as_ptr(), pre.len(), &mut m) },
        R::Ok,
        "{}",
        last_message()
    );
    // All relays up: the output is the total weight.
    let first = unsafe { hystcomp_preisach_step(m, 1.0) };
    assert_eq!(first, 2.5);
    unsafe { hystcomp_preisach_free(m) };
    for (text, param) in [
        (
            r#"{"schema":1,"kind":"Preisach","params":{"weights":[[1.0,0.0]],"u_min":-1.0,"u_max":1.0}}"#,
            "weights",
        ),
        (
            r#"{"schema":1,"kind":"Preisach","params":{"weights":[[1.0]],"u_min":-1.0,"u_max":1.0,"density":"dense"}}"#,
            "density",
        ),
        (
            r#"{"schema":1,"kind":"Preisach","params":{"weights":[[1.0]],"u_min":-1.0,"u_max":1.0,"initial":"sideways"}}"#,
            "initial",
        ),
    ] {
        let r = unsafe { hystcomp_preisach_load_buffer(text.as_ptr(), text.len(), &mut m) };
        assert_eq!(r, R::InvalidParameter, "{text}: {}", last_message());
        assert_eq!(last_param(), param);
    }
    let inv = r#"{"schema":1,"kind":"PreisachInverse","params":{"forward":{"schema":1,"kind":"Play","params":{"r":1.0}}}}"#;
    assert_eq!(
        unsafe { hystcomp_preisach_load_buffer(inv.as_ptr(), inv.len(), &mut m) },
        R::ParseError
    );
    assert_eq!(last_param(), "forward");
}

/// A repetitive controller in C at rest: `Q = 1`, `k_rc = 1`, period 10 (a
/// delay line of 11 values, far shorter than a block of the in-place path).
fn rc_handle() -> *mut hystcomp_rc {
    let mut h = ptr::null_mut();
    assert_eq!(
        unsafe { hystcomp_rc_new(10, 1.0, 1.0, 0.0, 0, 0, &mut h) },
        R::Ok
    );
    h
}

#[test]
fn a_refused_rc_block_leaves_the_state_as_before_it() {
    // Blocks of more than one in-place chunk (256 samples), refused partway
    // by a NaN, or by errors that overflow the delay line: the handle then
    // continues exactly as a twin that never saw the block, step and block.
    let warm = input(37);
    let after = input(300);
    let mut nan = input(700);
    nan[600] = f64::NAN;
    let huge = vec![1.7e308; 700];
    for bad in [nan, huge] {
        let (a, b) = (rc_handle(), rc_handle());
        for &e in &warm {
            let (x, y) = unsafe { (hystcomp_rc_step(a, e), hystcomp_rc_step(b, e)) };
            assert_eq!(x.to_bits(), y.to_bits());
        }
        let mut block = bad.clone();
        let p = block.as_mut_ptr();
        assert_eq!(
            unsafe { hystcomp_rc_block(a, p, p, block.len()) },
            R::InvalidParameter
        );
        assert_eq!(last_param(), "input");
        let mut out = vec![0.0; bad.len()];
        assert_eq!(
            unsafe { hystcomp_rc_block(a, bad.as_ptr(), out.as_mut_ptr(), bad.len()) },
            R::InvalidParameter
        );
        // A refused sample on its own, too (NaN, the state kept).
        assert!(unsafe { hystcomp_rc_step(a, f64::INFINITY) }.is_nan());
        let (ya, yb): (Vec<f64>, Vec<f64>) = after
            .iter()
            .map(|&e| unsafe { (hystcomp_rc_step(a, e), hystcomp_rc_step(b, e)) })
            .unzip();
        assert!(ya.iter().all(|v| v.is_finite()));
        assert_eq!(
            ya.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            yb.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        unsafe {
            hystcomp_rc_free(a);
            hystcomp_rc_free(b);
        }
    }
}
