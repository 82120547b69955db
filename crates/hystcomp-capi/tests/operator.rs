//! The generic operator handle (`hystcomp_operator_*`) against the core: every
//! valid operator file of the shared corpus, loaded through C, runs bit for
//! bit as the core's own operator built by the core's reader; its state and
//! inverse are the core's; every other file is refused with the core's code.
mod common;

use common::{core_run, corpus, corpus_dir, input_for, last_param, operator_files, Op};
use hystcomp::model_file::{FileErrorCode, Kind};
use hystcomp::{AnyOperator, Operator};
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use std::ffi::{CStr, CString};
use std::ptr;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn kind_of(bytes: &[u8]) -> Kind {
    hystcomp::model_file::load(bytes).unwrap().kind()
}

#[test]
fn every_operator_file_runs_as_the_core_runs_it() {
    for (name, bytes, core) in operator_files() {
        let op = Op::load(&bytes).unwrap_or_else(|r| panic!("{name}: {r:?}"));
        let h = op.0;
        assert_eq!(
            unsafe { hystcomp_operator_kind(h) },
            kind_of(&bytes),
            "{name}"
        );
        assert_eq!(unsafe { hystcomp_operator_state_len(h) }, core.state_len());
        let u = input_for(&core, 3000);
        let (want, end) = core_run(&core, &u);
        assert!(want.iter().all(|y| y.is_finite()), "{name}");
        // Block, and the state it ends in, bit for bit.
        assert_eq!(bits(&op.block(&u)), bits(&want), "{name}: block");
        assert_eq!(bits(&op.state()), bits(&end), "{name}: state after block");
        // Step by step from a reset.
        assert_eq!(unsafe { hystcomp_operator_reset(h) }, R::Ok);
        let stepped: Vec<f64> = u
            .iter()
            .map(|&x| unsafe { hystcomp_operator_step(h, x) })
            .collect();
        assert_eq!(bits(&stepped), bits(&want), "{name}: step");
        // In place, through the chunked path (3000 > one chunk).
        let mut inplace = u.clone();
        unsafe {
            hystcomp_operator_reset(h);
            let p = inplace.as_mut_ptr();
            assert_eq!(hystcomp_operator_block(h, p, p, u.len()), R::Ok);
        }
        assert_eq!(bits(&inplace), bits(&want), "{name}: in place");
        // The path loader reads the same file to the same operator.
        let path = CString::new(corpus_dir().join(&name).to_str().unwrap()).unwrap();
        let mut from_path = ptr::null_mut();
        let r = unsafe { hystcomp_operator_load_path(path.as_ptr(), &mut from_path) };
        assert_eq!(r, R::Ok, "{name}");
        let from_path = Op(from_path);
        assert_eq!(bits(&from_path.block(&u)), bits(&want), "{name}: path");
    }
}

#[test]
fn state_round_trips_through_get_and_set() {
    for (name, bytes, core) in operator_files() {
        let u = input_for(&core, 2000);
        let (first, second) = u.split_at(1000);
        let op = Op::load(&bytes).unwrap();
        op.block(first);
        let mid = op.state();
        // The recorded state is the core's after the same samples.
        assert_eq!(bits(&mid), bits(&core_run(&core, first).1), "{name}");
        let rest = op.block(second);
        // Restored into the same handle and into a fresh one: the same run.
        for target in [&op, &Op::load(&bytes).unwrap()] {
            let r = unsafe { hystcomp_operator_set_state(target.0, mid.as_ptr(), mid.len()) };
            assert_eq!(r, R::Ok, "{name}");
            assert_eq!(bits(&target.block(second)), bits(&rest), "{name}");
        }
    }
}

#[test]
fn bad_states_are_refused_as_the_core_refuses_them() {
    for (name, bytes, core) in operator_files() {
        let op = Op::load(&bytes).unwrap();
        op.block(&input_for(&core, 500));
        let good = op.state();
        let n = good.len();
        let set =
            |v: &[f64], len: usize| unsafe { hystcomp_operator_set_state(op.0, v.as_ptr(), len) };
        // Wrong lengths, for get and set alike; nothing changes.
        let long = vec![0.0; n + 1];
        assert_eq!(
            (set(&long, n + 1), last_param()),
            (R::BadState, "len".into())
        );
        if n > 0 {
            // (a memoryless operator's state is empty: nothing shorter)
            assert_eq!(
                (set(&good, n - 1), last_param()),
                (R::BadState, "len".into())
            );
        }
        let mut out = vec![7.0; n + 1];
        let r = unsafe { hystcomp_operator_get_state(op.0, out.as_mut_ptr(), n + 1) };
        assert_eq!((r, last_param()), (R::BadState, "len".into()));
        assert!(out.iter().all(|&x| x == 7.0), "{name}: values untouched");
        // Each value changed in turn: accepted exactly when the core accepts.
        for i in 0..n {
            for bad in [f64::NAN, 12345.5, -3.0] {
                let mut v = good.clone();
                v[i] = bad;
                let core_ok = core.check_state(&v).is_ok();
                let r = set(&v, n);
                if core_ok {
                    assert_eq!(r, R::Ok, "{name}: state[{i}] = {bad}");
                    assert_eq!(set(&good, n), R::Ok);
                } else {
                    assert_eq!((r, last_param()), (R::BadState, "values".into()));
                }
                assert_eq!(bits(&op.state()), bits(&good), "{name}: unchanged");
            }
        }
    }
}

/// The inverse the core offers for `op` (what hystcomp_operator_inverse()
/// promises), from the core itself.
fn core_inverse(op: &AnyOperator) -> Result<AnyOperator, hystcomp::Error> {
    op.inverse()
}

#[test]
fn inverses_are_the_cores() {
    let mut inverted = 0;
    for (name, bytes, core) in operator_files() {
        let op = Op::load(&bytes).unwrap();
        op.block(&[0.3, -0.2]); // the handle's state does not matter
        match (core_inverse(&core), op.inverse()) {
            (Ok(want), Ok(inv)) => {
                inverted += 1;
                let v = input_for(&want, 2500);
                let (y, _) = core_run(&want, &v);
                assert_eq!(bits(&inv.block(&v)), bits(&y), "{name}");
                let kind = unsafe { hystcomp_operator_kind(inv.0) };
                let inverse_kind = Kind::from_name(want.kind_name());
                assert_eq!(kind, inverse_kind, "{name}");
            }
            (Err(e), Err(r)) => {
                assert_eq!(r, R::NoInverse, "{name}");
                assert_eq!(last_param(), e.parameter(), "{name}");
            }
            (want, got) => panic!("{name}: core {want:?}, C {:?}", got.err()),
        }
    }
    assert!(inverted >= 4, "{inverted} inverses");
    // The exact inverse undoes the forward model.
    let pi = corpus()
        .into_iter()
        .find(|(n, _)| n == "valid_pi_shan_leang.json")
        .unwrap();
    let fwd = Op::load(&pi.1).unwrap();
    let inv = fwd.inverse().unwrap();
    let u = common::input(2000);
    for (a, b) in u.iter().zip(inv.block(&fwd.block(&u))) {
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
}

/// The C result code of a core file error.
fn code(e: FileErrorCode) -> R {
    match e {
        FileErrorCode::Parse => R::ParseError,
        FileErrorCode::TooLarge => R::TooLarge,
        FileErrorCode::WrongKind => R::WrongKind,
        FileErrorCode::Invalid => R::InvalidParameter,
        FileErrorCode::NoInverse => R::NoInverse,
        FileErrorCode::BadState => R::BadState,
    }
}

#[test]
fn every_other_file_is_refused_with_the_cores_code() {
    let mut wrong_kinds = 0;
    for (name, bytes) in corpus() {
        let got = Op::load(&bytes).err();
        let (want, param) = match hystcomp::model_file::load(&bytes) {
            // the handle holds the multi-input models too (tests/mimo.rs)
            Ok(m) if m.is_mimo() => continue,
            Ok(m) => match m.into_operator() {
                Some(_) => continue,
                None => (R::WrongKind, "kind"),
            },
            Err(e) => (code(e.code), e.parameter),
        };
        wrong_kinds += usize::from(want == R::WrongKind);
        assert_eq!(got, Some(want), "{name}");
        assert_eq!(last_param(), param, "{name}");
    }
    // PID, transfer function, repetitive control and the Python composites.
    assert!(wrong_kinds >= 8, "{wrong_kinds}");
}

/// `r` is `want` and the last error names `param`.
fn check(r: R, want: R, param: &str) {
    assert_eq!((r, last_param().as_str()), (want, param));
}

#[test]
fn null_and_bad_arguments_are_named() {
    // the first operator with a state (its state functions are checked too)
    let (name, bytes, _) = operator_files()
        .into_iter()
        .find(|(_, b, _)| !Op::load(b).unwrap().state().is_empty())
        .expect("an operator file with a state");
    let op = Op::load(&bytes).unwrap();
    let h = op.0;
    let path = CString::new(corpus_dir().join(&name).to_str().unwrap()).unwrap();
    let missing = CString::new(corpus_dir().join("missing.json").to_str().unwrap()).unwrap();
    let (b, n) = (bytes.as_ptr(), bytes.len());
    let mut v = [0.0; 4];
    let (vp, null) = (v.as_mut_ptr(), ptr::null_mut::<f64>());
    let mut out = ptr::null_mut();
    let len = unsafe { hystcomp_operator_state_len(h) };
    unsafe {
        let r = hystcomp_operator_load_buffer(ptr::null(), 3, &mut out);
        check(r, R::NullPointer, "buffer");
        let r = hystcomp_operator_load_buffer(b, n, ptr::null_mut());
        check(r, R::NullPointer, "out");
        let r = hystcomp_operator_load_buffer(b, usize::MAX, &mut out);
        check(r, R::TooLarge, "len");
        let r = hystcomp_operator_load_path(ptr::null(), &mut out);
        check(r, R::NullPointer, "path");
        let r = hystcomp_operator_load_path(path.as_ptr(), ptr::null_mut());
        check(r, R::NullPointer, "out");
        let r = hystcomp_operator_load_path(missing.as_ptr(), &mut out);
        check(r, R::IoError, "path");
        let r = hystcomp_operator_inverse(ptr::null(), &mut out);
        check(r, R::NullPointer, "operator");
        let r = hystcomp_operator_inverse(h, ptr::null_mut());
        check(r, R::NullPointer, "out");
        assert!(out.is_null(), "no handle from a failed call");
        let r = hystcomp_operator_block(ptr::null_mut(), vp, vp, 4);
        check(r, R::NullPointer, "operator");
        let r = hystcomp_operator_block(h, null, vp, 4);
        check(r, R::NullPointer, "input");
        let r = hystcomp_operator_block(h, vp, null, 4);
        check(r, R::NullPointer, "output");
        let r = hystcomp_operator_block(h, vp, vp.add(1), 3);
        check(r, R::InvalidParameter, "output");
        let r = hystcomp_operator_reset(ptr::null_mut());
        check(r, R::NullPointer, "operator");
        let r = hystcomp_operator_get_state(ptr::null(), vp, 1);
        check(r, R::NullPointer, "operator");
        let r = hystcomp_operator_get_state(h, null, len);
        check(r, R::NullPointer, "values");
        let r = hystcomp_operator_set_state(ptr::null_mut(), vp, 1);
        check(r, R::NullPointer, "operator");
        let r = hystcomp_operator_set_state(h, null, len);
        check(r, R::NullPointer, "values");
        // Empty blocks need no arrays; NULL handles give NaN, 0, OTHER.
        assert_eq!(hystcomp_operator_block(h, null, null, 0), R::Ok);
        assert!(hystcomp_operator_step(ptr::null_mut(), 0.5).is_nan());
        assert_eq!(last_param(), "operator");
        assert_eq!(hystcomp_operator_state_len(ptr::null()), 0);
        assert_eq!(hystcomp_operator_kind(ptr::null()), Kind::Other);
        hystcomp_operator_free(ptr::null_mut());
    }
}

#[test]
fn kind_names_are_the_cores() {
    for k in Kind::ALL {
        let name = unsafe { CStr::from_ptr(hystcomp_model_kind_name(k.number())) };
        assert_eq!(name.to_str().unwrap(), k.name());
    }
    for n in [0, Kind::ALL.len() as u32 + 1, 1000, u32::MAX] {
        let name = unsafe { CStr::from_ptr(hystcomp_model_kind_name(n)) };
        assert_eq!(name.to_bytes(), b"", "{n}");
    }
}

/// A refused sample leaves every operator's state as it was: a non-finite
/// sample, by step or in a block, and a sample whose output overflows or is
/// outside the model's input range. The next finite samples then give the
/// outputs of a run that never saw the refused one (before, one NaN poisoned
/// the Bouc-Wen, creep and Series-with-linear states until a reset).
#[test]
fn a_refused_sample_leaves_the_state_as_it_was() {
    for (name, bytes, core) in operator_files() {
        let op = Op::load(&bytes).unwrap();
        let u = input_for(&core, 40);
        let (head, tail) = u.split_at(20);
        op.block(head);
        let before = op.state();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308] {
            let y = unsafe { hystcomp_operator_step(op.0, bad) };
            if y.is_finite() {
                // a finite output for a huge input (a saturating model): accepted;
                // run again from the state before it
                let r = unsafe { hystcomp_operator_set_state(op.0, before.as_ptr(), before.len()) };
                assert_eq!(r, R::Ok);
                continue;
            }
            assert_eq!(last_param(), "x", "{name}: step({bad})");
            assert_eq!(
                bits(&op.state()),
                bits(&before),
                "{name}: step({bad}) kept the state"
            );
            let mut block = [0.5 * tail[0], bad, tail[1]];
            let r = unsafe {
                hystcomp_operator_block(op.0, block.as_ptr(), block.as_mut_ptr(), block.len())
            };
            assert_eq!(
                (r, last_param().as_str()),
                (R::InvalidParameter, "input"),
                "{name}: block with {bad}: {}",
                common::last_message()
            );
            assert_eq!(
                bits(&op.state()),
                bits(&before),
                "{name}: block kept the state"
            );
        }
        // the rest as if the refused samples had never come
        let (want, _) = core_run(&core, &u);
        assert_eq!(
            bits(&op.block(tail)),
            bits(&want[20..]),
            "{name}: continues"
        );
    }
}
