//! Helpers shared by the C ABI's test programs (each uses a part).
#![allow(dead_code)]
use hystcomp::model_file::Kind;
use hystcomp_capi::*;
use std::ffi::CStr;
use std::fs;
use std::path::PathBuf;
use std::ptr;

/// The parameter named by this thread's last error.
pub fn last_param() -> String {
    text(hystcomp_last_error_parameter())
}

/// The message of this thread's last error.
pub fn last_message() -> String {
    text(hystcomp_last_error_message())
}

fn text(p: *const std::ffi::c_char) -> String {
    unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_owned()
}

/// A decaying sine of `n` samples: every play switches, amplitudes shrink.
pub fn input(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            2.0 * (1.0 - t) * (40.0 * t).sin()
        })
        .collect()
}

/// Empty P-I parameters (what a caller's zeroed struct holds).
pub fn pi_params() -> hystcomp_pi_params {
    // SAFETY: a plain C struct of numbers, for which all zeros is valid.
    unsafe { std::mem::zeroed() }
}

/// A zero P-I state.
pub fn pi_state() -> hystcomp_pi_state {
    // SAFETY: as for pi_params().
    unsafe { std::mem::zeroed() }
}

/// hystcomp_pi_init() from `thresholds` (NULL when `None`) and `weights`
/// with `n` plays, plays from 0, and the scalars `[k, g0, g1, offset]`.
pub fn pi_init(
    thresholds: Option<&[f64]>,
    weights: &[f64],
    n: usize,
    [k, g0, g1, offset]: [f64; 4],
) -> (hystcomp_result, hystcomp_pi_params) {
    let mut p = pi_params();
    let t = thresholds.map_or(ptr::null(), <[f64]>::as_ptr);
    let r = unsafe {
        hystcomp_pi_init(
            &mut p,
            t,
            weights.as_ptr(),
            ptr::null(),
            n,
            k,
            g0,
            g1,
            offset,
        )
    };
    (r, p)
}

/// Every file of the shared corpus `tests/corpus/model_files` (the Python
/// loader replays the same files), by name, sorted.
pub fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = corpus_dir();
    let mut files: Vec<_> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    assert!(files.len() > 90, "corpus incomplete: {} files", files.len());
    files
}

/// The folder of the shared corpus.
pub fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus/model_files")
}

/// The valid corpus files whose model the core runs as an operator, with the
/// operator the core builds from each (its own reader, not the C ABI's).
pub fn operator_files() -> Vec<(String, Vec<u8>, hystcomp::AnyOperator)> {
    let files: Vec<_> = corpus()
        .into_iter()
        .filter(|(name, _)| name.starts_with("valid_"))
        .filter_map(|(name, bytes)| {
            let model = hystcomp::model_file::load(&bytes).ok()?;
            let op = model.into_operator()?;
            Some((name, bytes, op))
        })
        .collect();
    // Every operator kind of the core has at least one file.
    for kind in [
        Kind::Play,
        Kind::PrandtlIshlinskii,
        Kind::InversePlay,
        Kind::Preisach,
        Kind::PreisachInverse,
    ] {
        let n = files
            .iter()
            .filter(|(_, b, _)| hystcomp::model_file::load(b).unwrap().kind() == kind)
            .count();
        assert!(n > 0, "no valid corpus file of kind {kind:?}");
    }
    files
}

/// An operator handle that is freed when dropped.
pub struct Op(pub *mut hystcomp_operator);

impl Op {
    /// Load a model-file buffer through hystcomp_operator_load_buffer().
    pub fn load(bytes: &[u8]) -> Result<Op, hystcomp_result> {
        let mut h = ptr::null_mut();
        match unsafe { hystcomp_operator_load_buffer(bytes.as_ptr(), bytes.len(), &mut h) } {
            hystcomp_result::Ok => Ok(Op(h)),
            r => {
                assert!(h.is_null(), "a failed load leaves no handle");
                Err(r)
            }
        }
    }

    /// hystcomp_operator_inverse() of this handle.
    pub fn inverse(&self) -> Result<Op, hystcomp_result> {
        let mut h = ptr::null_mut();
        match unsafe { hystcomp_operator_inverse(self.0, &mut h) } {
            hystcomp_result::Ok => Ok(Op(h)),
            r => Err(r),
        }
    }

    /// hystcomp_operator_block() over `u`.
    pub fn block(&self, u: &[f64]) -> Vec<f64> {
        let mut out = vec![f64::NAN; u.len()];
        let r = unsafe { hystcomp_operator_block(self.0, u.as_ptr(), out.as_mut_ptr(), u.len()) };
        assert_eq!(r, hystcomp_result::Ok, "{}", last_message());
        out
    }

    /// The handle's state, through hystcomp_operator_get_state().
    pub fn state(&self) -> Vec<f64> {
        let mut s = vec![f64::NAN; unsafe { hystcomp_operator_state_len(self.0) }];
        let r = unsafe { hystcomp_operator_get_state(self.0, s.as_mut_ptr(), s.len()) };
        assert_eq!(r, hystcomp_result::Ok, "{}", last_message());
        s
    }
}

impl Drop for Op {
    fn drop(&mut self) {
        unsafe { hystcomp_operator_free(self.0) }
    }
}

/// The core's output for `u` from the operator's initial state, and the
/// state it ends in (the reference the C ABI is compared with).
pub fn core_run(op: &impl hystcomp::Operator, u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut s = vec![0.0; op.state_len()];
    op.init_state(&mut s);
    let mut y = vec![0.0; u.len()];
    op.step_block(&mut s, u, &mut y);
    (y, s)
}

/// `x` scaled into an operator's input range: Preisach models saturate at
/// their range, so the tests drive each within it.
pub fn input_for(op: &hystcomp::AnyOperator, n: usize) -> Vec<f64> {
    let u = input(n);
    match op {
        hystcomp::AnyOperator::Preisach(p) => scale(&u, p.u_min(), p.u_max()),
        hystcomp::AnyOperator::PreisachInverse(p) => {
            // Desired outputs: the forward model's own outputs.
            let f = p.forward();
            core_run(f, &scale(&u, f.u_min(), f.u_max())).0
        }
        _ => u,
    }
}

fn scale(u: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    // input() stays within [-2, 2]; overshoot the range a little.
    u.iter().map(|x| mid + 0.55 * half * x).collect()
}

/// A two-play P-I operator and its initialised state, for the boundary tests.
#[allow(dead_code)]
pub fn pi_ready() -> (hystcomp_pi_params, hystcomp_pi_state) {
    let (r, p) = pi_init(Some(&[0.0, 0.2]), &[1.0, 0.5], 2, [1.0, 1.0, 0.0, 0.0]);
    assert_eq!(r, hystcomp_result::Ok);
    let mut s = pi_state();
    assert_eq!(
        unsafe { hystcomp_pi_state_init(&p, &mut s) },
        hystcomp_result::Ok
    );
    (p, s)
}
