//! The Prandtl-Ishlinskii operator (Shan & Leang eq. (10)), its exact inverse and
//! the inverse-play model (eq. (11)-(12)), in caller-allocated fixed-size
//! structs: no heap anywhere, so they can live in static memory of a real-time
//! task.
use crate::fixed::{self, Fixed};
use crate::ptr::{by_mut, by_ref, fill, slice, Blocks};
use crate::result::{guard, hystcomp_result, Failure, Outcome};
use hystcomp::prandtl_ishlinskii::PrandtlIshlinskiiRef;
use hystcomp::time_parallel::BlockRun;

/// Most plays a hystcomp_pi_params holds. Fixed so that parameters and state
/// are plain structs the caller allocates (32 plays: 3 x 256 bytes of
/// parameters, 256 bytes of state); fitted models use 8-16. Models with more
/// plays are refused with HYSTCOMP_RESULT_TOO_LARGE.
pub const HYSTCOMP_PI_MAX_PLAYS: usize = 32;

/// `TOO_LARGE` naming `name` when `n` plays do not fit a caller-allocated struct.
fn check_plays(name: &'static str, n: usize) -> Result<(), Failure> {
    if n > HYSTCOMP_PI_MAX_PLAYS {
        return Err(Failure::too_large(
            name,
            "more plays than HYSTCOMP_PI_MAX_PLAYS (32)",
        ));
    }
    Ok(())
}

/// The body of the `_init` functions of the P-I family: check `params`, then
/// the threshold and weight arrays of `n` plays passed from C, and fill
/// `*params` with what `build` makes of them.
///
/// # Safety
/// `params` is NULL or writable; each array is NULL or holds `n` doubles.
unsafe fn init_from_arrays(
    params: *mut hystcomp_pi_params,
    thresholds: *const f64,
    weights: *const f64,
    n: usize,
    build: impl FnOnce(&[f64], &[f64]) -> Result<hystcomp_pi_params, Failure>,
) -> hystcomp_result {
    fill(params, "params", || {
        check_plays("n", n)?;
        build(
            slice(thresholds, n, "thresholds")?,
            slice(weights, n, "weights")?,
        )
    })
}

/// Parameters of a Prandtl-Ishlinskii operator
/// `v = offset + k f + sum_j weights[j] P_{thresholds[j]}[f]`, `f = g0 u + g1`.
/// The exact inverse of a P-I operator and the inverse-play model are stored
/// in the same struct (both are P-I operators).
///
/// Caller-allocated; fill with hystcomp_pi_init(), hystcomp_inverse_play_init(),
/// hystcomp_pi_inverse() or hystcomp_pi_load_path()/_buffer(), which validate.
/// The fields are public for inspection; a caller that edits them must
/// re-validate with hystcomp_pi_validate() (the step functions do not check,
/// and are memory-safe whatever the contents: `n` is capped at
/// HYSTCOMP_PI_MAX_PLAYS).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_pi_params {
    /// Number of plays in use (0..=HYSTCOMP_PI_MAX_PLAYS).
    pub n: usize,
    /// Linear gain k.
    pub k: f64,
    /// Input gain g0 (non-zero).
    pub g0: f64,
    /// Input offset g1.
    pub g1: f64,
    /// Output offset.
    pub offset: f64,
    /// Thresholds r_j (>= 0, strictly increasing); elements past `n` are 0.
    pub thresholds: [f64; HYSTCOMP_PI_MAX_PLAYS],
    /// Weights w_j; elements past `n` are 0.
    pub weights: [f64; HYSTCOMP_PI_MAX_PLAYS],
    /// Initial play outputs; elements past `n` are 0.
    pub initial: [f64; HYSTCOMP_PI_MAX_PLAYS],
}

/// State of a P-I operator: the play outputs (only the first params->n are
/// used). Caller-allocated; set with hystcomp_pi_state_init() or
/// hystcomp_pi_state_set().
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct hystcomp_pi_state {
    /// Play outputs p_j.
    pub p: [f64; HYSTCOMP_PI_MAX_PLAYS],
}

impl hystcomp_pi_params {
    pub(crate) const ZERO: hystcomp_pi_params = hystcomp_pi_params {
        n: 0,
        k: 0.0,
        g0: 0.0,
        g1: 0.0,
        offset: 0.0,
        thresholds: [0.0; HYSTCOMP_PI_MAX_PLAYS],
        weights: [0.0; HYSTCOMP_PI_MAX_PLAYS],
        initial: [0.0; HYSTCOMP_PI_MAX_PLAYS],
    };

    #[inline(always)]
    fn used(&self) -> usize {
        self.n.min(HYSTCOMP_PI_MAX_PLAYS)
    }

    #[inline(always)]
    pub(crate) fn view(&self) -> PrandtlIshlinskiiRef<'_> {
        let n = self.used();
        PrandtlIshlinskiiRef {
            thresholds: &self.thresholds[..n],
            weights: &self.weights[..n],
            k: self.k,
            g0: self.g0,
            g1: self.g1,
            offset: self.offset,
        }
    }

    /// Build validated parameters from arrays (the core's checks).
    pub(crate) fn build(
        thresholds: &[f64],
        weights: &[f64],
        initial: Option<&[f64]>,
        scalars: [f64; 4],
    ) -> Result<Self, Failure> {
        let n = thresholds.len();
        check_plays("thresholds", n)?;
        let [k, g0, g1, offset] = scalars;
        let zeros = [0.0; HYSTCOMP_PI_MAX_PLAYS];
        let initial = initial.unwrap_or(&zeros[..n]);
        let view = PrandtlIshlinskiiRef {
            thresholds,
            weights,
            k,
            g0,
            g1,
            offset,
        };
        view.validate(initial)?;
        let mut p = hystcomp_pi_params {
            n,
            k,
            g0,
            g1,
            offset,
            ..Self::ZERO
        };
        p.thresholds[..n].copy_from_slice(thresholds);
        p.weights[..n].copy_from_slice(weights);
        p.initial[..n].copy_from_slice(initial);
        Ok(p)
    }

    pub(crate) fn validate(&self) -> Result<(), Failure> {
        check_plays("n", self.n)?;
        self.view().validate(&self.initial[..self.n])?;
        Ok(())
    }

    /// The inverse-play model as its equivalent P-I operator (weights negated).
    pub(crate) fn inverse_play(
        thresholds: &[f64],
        weights: &[f64],
        k: f64,
        g0: f64,
        g1: f64,
    ) -> Result<Self, Failure> {
        check_plays("weights", weights.len())?;
        let mut neg = [0.0; HYSTCOMP_PI_MAX_PLAYS];
        for (d, w) in neg.iter_mut().zip(weights) {
            *d = -w;
        }
        Self::build(thresholds, &neg[..weights.len()], None, [k, g0, g1, 0.0])
    }

    pub(crate) fn inverse(&self) -> Result<Self, Failure> {
        self.validate()?;
        let mut inv = Self::ZERO;
        let parts = self.view().inverse_into(
            &self.initial[..self.n],
            &mut inv.thresholds,
            &mut inv.weights,
        )?;
        inv.n = parts.n;
        inv.k = parts.k;
        inv.g0 = parts.g0;
        inv.g1 = parts.g1;
        inv.offset = parts.offset;
        inv.validate()?;
        Ok(inv)
    }
}

impl Fixed for hystcomp_pi_params {
    type State = hystcomp_pi_state;

    #[inline(always)]
    fn step(&self, s: &mut hystcomp_pi_state, u: f64) -> Result<f64, Failure> {
        Ok(self.view().step(&mut s.p[..self.used()], u))
    }

    fn block(&self, s: &mut hystcomp_pi_state, blocks: Blocks) -> Outcome {
        let view = self.view();
        let st = &mut s.p[..self.used()];
        blocks.run(|i, o| {
            view.run_block(st, i, o, &mut [], BlockRun::Stack);
        })
    }
}

/// Validate and fill `*params` from arrays of `n` thresholds (>= 0, strictly
/// increasing), weights and initial play outputs (`initial` may be NULL: all
/// plays start at 0), and the scalars. Arrays may be NULL when `n` is 0. The
/// arrays are copied; the caller keeps ownership. On failure `*params` is left
/// unchanged and the last error names the parameter.
///
/// # Safety
/// `params` is NULL or writable; each array is NULL or holds `n` doubles.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn hystcomp_pi_init(
    params: *mut hystcomp_pi_params,
    thresholds: *const f64,
    weights: *const f64,
    initial: *const f64,
    n: usize,
    k: f64,
    g0: f64,
    g1: f64,
    offset: f64,
) -> hystcomp_result {
    init_from_arrays(params, thresholds, weights, n, |t, w| {
        let i = if initial.is_null() {
            None
        } else {
            Some(slice(initial, n, "initial")?)
        };
        hystcomp_pi_params::build(t, w, i, [k, g0, g1, offset])
    })
}

/// Fill `*params` with the inverse-play model of Shan & Leang eq. (11)-(12),
/// `u = k h + sum_j weights[j] Pinv_{thresholds[j]}[h]`, `h = g0 v + g1`,
/// stored as its equivalent P-I operator (weights negated, plays from 0: the
/// play is odd), so that the hystcomp_pi_* step, block and inverse functions
/// run it. Arrays as in hystcomp_pi_init().
///
/// # Safety
/// As hystcomp_pi_init().
#[no_mangle]
pub unsafe extern "C" fn hystcomp_inverse_play_init(
    params: *mut hystcomp_pi_params,
    thresholds: *const f64,
    weights: *const f64,
    n: usize,
    k: f64,
    g0: f64,
    g1: f64,
) -> hystcomp_result {
    init_from_arrays(params, thresholds, weights, n, |t, w| {
        hystcomp_pi_params::inverse_play(t, w, k, g0, g1)
    })
}

/// Check parameters that the caller filled or edited by hand (the checks of
/// hystcomp_pi_init()).
///
/// # Safety
/// `params` is NULL or points to a hystcomp_pi_params.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_validate(
    params: *const hystcomp_pi_params,
) -> hystcomp_result {
    guard(|| by_ref(params, "params")?.validate())
}

/// Write the exact analytic inverse of `*forward` (itself a P-I operator) to
/// `*inverse`. Fails with HYSTCOMP_RESULT_NO_INVERSE when the initial loading
/// curve is not strictly increasing (parameter "slopes") or the plays do not
/// start at 0 ("initial"). `forward` and `inverse` may point to the same
/// struct. No allocation.
///
/// # Safety
/// `forward` is NULL or points to a hystcomp_pi_params; `inverse` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_inverse(
    forward: *const hystcomp_pi_params,
    inverse: *mut hystcomp_pi_params,
) -> hystcomp_result {
    guard(|| {
        let fwd = *by_ref(forward, "forward")?;
        let inv = fwd.inverse()?;
        *by_mut(inverse, "inverse")? = inv;
        Ok(())
    })
}

/// Set `*state` to the operator's initial state (plays at params->initial).
///
/// # Safety
/// `params` is NULL or points to a hystcomp_pi_params; `state` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_state_init(
    params: *const hystcomp_pi_params,
    state: *mut hystcomp_pi_state,
) -> hystcomp_result {
    guard(|| {
        let p = by_ref(params, "params")?;
        let s = by_mut(state, "state")?;
        let n = p.used();
        s.p = [0.0; HYSTCOMP_PI_MAX_PLAYS];
        s.p[..n].copy_from_slice(&p.initial[..n]);
        Ok(())
    })
}

/// Restore a recorded state: `len` play outputs (must equal params->n, all
/// finite; else HYSTCOMP_RESULT_BAD_STATE).
///
/// # Safety
/// `params` and `state` as in hystcomp_pi_state_init(); `values` is NULL (only
/// when `len` is 0) or holds `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_state_set(
    params: *const hystcomp_pi_params,
    state: *mut hystcomp_pi_state,
    values: *const f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let p = by_ref(params, "params")?;
        let s = by_mut(state, "state")?;
        let v = slice(values, len, "values")?;
        if len != p.used() {
            return Err(hystcomp::Error::BadState("values").into());
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(hystcomp::Error::BadState("values").into());
        }
        s.p = [0.0; HYSTCOMP_PI_MAX_PLAYS];
        s.p[..len].copy_from_slice(v);
        Ok(())
    })
}

/// Advance one sample: consume `u`, update `*state`, return the output. The
/// n = 8 case runs a fixed-size path. Never allocates; NaN if a pointer is
/// NULL.
///
/// # Safety
/// `params` and `state` are NULL or point to valid structs.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_step(
    params: *const hystcomp_pi_params,
    state: *mut hystcomp_pi_state,
    u: f64,
) -> f64 {
    fixed::step(params, state, u)
}

/// Advance over `len` samples: `output[i]` is the output for `input[i]`.
/// `input == output` (in place) is allowed; partly overlapping arrays are not.
/// Never allocates.
///
/// # Safety
/// `params`/`state` as in hystcomp_pi_step(); `input` and `output` are NULL
/// (only when `len` is 0) or point to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_block(
    params: *const hystcomp_pi_params,
    state: *mut hystcomp_pi_state,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    fixed::block(params, state, input, output, len)
}
