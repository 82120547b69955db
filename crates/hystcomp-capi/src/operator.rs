//! One opaque handle over every operator of the core (`hystcomp::AnyOperator`,
//! every operator kind of the model-file registry, `hystcomp_model_kind`), so
//! that a new operator kind of the core reaches C without a new C type or
//! function; the same handle holds the multi-input multi-output models
//! (`hystcomp::AnyMimo`: state space, Hammerstein, LFR), stepped a vector at
//! a time. The handle is allocated once, when it is loaded or inverted;
//! after that its step, block, reset and state functions never allocate.
use crate::handle::{self, handle, Channel};
use crate::model::{load_handle, Source};
use crate::ptr::{by_mut, by_ref, overlap, slice, slice_mut};
use crate::result::{guard, guard_f64, hystcomp_result, Failure, Message};
use crate::ModelFile;
use hystcomp::mimo::MimoOperator;
use hystcomp::model_file::Kind;
use hystcomp::{AnyMimo, AnyOperator, Operator};
use std::ffi::c_char;

/// What a generic operator handle holds: a SISO operator of the core, or a
/// multi-input multi-output model (whose scalar step refuses).
pub(crate) enum Held {
    /// A SISO operator: one input, one output.
    Siso(AnyOperator),
    /// A model of `m` inputs and `p` outputs (boxed: much larger than most
    /// operators).
    Mimo(Box<AnyMimo>),
}

impl From<AnyOperator> for Held {
    fn from(op: AnyOperator) -> Self {
        Held::Siso(op)
    }
}

impl Held {
    pub(crate) fn state_len(&self) -> usize {
        match self {
            Held::Siso(op) => op.state_len(),
            Held::Mimo(m) => m.state_len(),
        }
    }

    pub(crate) fn init_state(&self, state: &mut [f64]) {
        match self {
            Held::Siso(op) => op.init_state(state),
            Held::Mimo(m) => m.init_state(state),
        }
    }

    fn check_state(&self, state: &[f64]) -> hystcomp::error::Result<()> {
        match self {
            Held::Siso(op) => op.check_state(state),
            Held::Mimo(m) => m.check_state(state),
        }
    }

    fn kind_name(&self) -> &'static str {
        match self {
            Held::Siso(op) => op.kind_name(),
            Held::Mimo(m) => m.kind_name(),
        }
    }

    /// The scalar step (the handle's `Model`): a SISO operator's, and NaN
    /// for a multi-input model (its scalar functions refuse it first, see
    /// [`not_scalar`]).
    #[inline(always)]
    pub(crate) fn step(&self, state: &mut [f64], x: f64) -> f64 {
        match self {
            Held::Siso(op) => op.step(state, x),
            Held::Mimo(_) => f64::NAN,
        }
    }

    /// The scalar block, as [`Held::step`].
    pub(crate) fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        match self {
            Held::Siso(op) => op.step_block(state, input, output),
            Held::Mimo(_) => output.fill(f64::NAN),
        }
    }

    /// `(m, p)`: the inputs and outputs a sample.
    fn channels(&self) -> (usize, usize) {
        match self {
            Held::Siso(_) => (1, 1),
            Held::Mimo(m) => (m.inputs(), m.outputs()),
        }
    }
}

/// Any operator of the core (or a multi-input model) and one state vector.
/// Opaque: create with hystcomp_operator_load_path()/_buffer() or
/// hystcomp_operator_inverse(); the caller owns it and releases it with
/// hystcomp_operator_free(). Not thread-safe: one thread at a time per
/// handle.
pub struct hystcomp_operator {
    pub(crate) channel: Channel<Held>,
}

handle!(hystcomp_operator: Held, "operator");

impl From<AnyOperator> for hystcomp_operator {
    fn from(op: AnyOperator) -> Self {
        Held::Siso(op).into()
    }
}

impl hystcomp_operator {
    /// The handle of a loaded file of any operator kind (single- or
    /// multi-input), at its initial state.
    fn loaded(m: ModelFile) -> Result<Self, Failure> {
        Ok(m.operator_or_mimo()?.into())
    }
}

/// The model-file kind of what a handle holds (the core's registry).
fn kind_of(held: &Held) -> Kind {
    Kind::from_name(held.kind_name())
}

/// The inverse the core offers for an operator (`AnyOperator::inverse`); a
/// multi-input model has none.
fn inverse_of(held: &Held) -> Result<AnyOperator, Failure> {
    match held {
        Held::Siso(op) => Ok(op.inverse()?),
        Held::Mimo(_) => Err(Failure::new(
            hystcomp_result::NoInverse,
            "operator",
            Message::Static(
                "operator: the core offers no inverse of a multi-input multi-output model",
            ),
        )),
    }
}

/// `BAD_STATE` naming "len" unless `len` is the operator's state length.
fn check_len(held: &Held, len: usize) -> Result<(), Failure> {
    let message = "len: expected hystcomp_operator_state_len() values";
    Failure::check_state_len(len, held.state_len(), message)
}

/// The refusal of a scalar step or block on a multi-input model.
fn not_scalar() -> Failure {
    Failure::new(
        hystcomp_result::InvalidParameter,
        "operator",
        Message::Static(
            "operator: a multi-input multi-output model takes vectors: step it with \
             hystcomp_operator_step_vec() or hystcomp_operator_block_vec() \
             (hystcomp_operator_inputs() and _outputs() give the lengths)",
        ),
    )
}

/// `Err(not_scalar())` when `op` holds a multi-input model (NULL passes: the
/// scalar functions name it themselves).
///
/// # Safety
/// `op` is NULL or a live handle.
#[inline(always)]
unsafe fn scalar_only(op: *const hystcomp_operator) -> Result<(), Failure> {
    match op.as_ref().map(|h| &h.channel.model) {
        Some(Held::Mimo(_)) => Err(not_scalar()),
        _ => Ok(()),
    }
}

/// `INVALID_PARAMETER` naming `name` unless `len` is `want` (`what` says
/// which function gives it).
fn check_count(
    name: &'static str,
    len: usize,
    want: usize,
    what: &'static str,
) -> Result<(), Failure> {
    if len == want {
        return Ok(());
    }
    Err(Failure::new(
        hystcomp_result::InvalidParameter,
        name,
        Message::Static(what),
    ))
}

/// The refusal of a vector (or block) whose inputs or outputs are not finite.
fn refused_vector(param: &'static str) -> Failure {
    Failure::new(
        hystcomp_result::InvalidParameter,
        param,
        Message::Static(
            "expected finite inputs whose outputs are finite (inside each block's input \
             range, and not overflowing); the state is unchanged",
        ),
    )
}

/// Load an operator of any operator kind of the registry (hystcomp_model_kind;
/// hystcomp_operator_kind() tells which) from a model-file buffer of `len`
/// bytes into a new handle at the operator's initial state. The file is read as
/// strictly as by the other loaders; a file of a kind that is not an
/// operator gives HYSTCOMP_RESULT_WRONG_KIND. There is no limit on the number
/// of plays. The buffer is only read during the call. On success the caller
/// owns `*out` and releases it with hystcomp_operator_free(); on failure
/// `*out` is unchanged.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_load_buffer(
    buf: *const u8,
    len: usize,
    out: *mut *mut hystcomp_operator,
) -> hystcomp_result {
    load_handle(Source::Buffer(buf, len), out, hystcomp_operator::loaded)
}

/// As hystcomp_operator_load_buffer(), reading the file at `path` (a
/// NUL-terminated path in the platform's encoding).
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_load_path(
    path: *const c_char,
    out: *mut *mut hystcomp_operator,
) -> hystcomp_result {
    load_handle(Source::Path(path), out, hystcomp_operator::loaded)
}

/// Create a new handle holding the inverse of `op`'s operator, at the
/// inverse's initial state (`op`'s state is not used; `op` stays usable and
/// is freed independently): the inverse the core's `AnyOperator::inverse`
/// gives for its kind: exact for a P-I operator or an inverse-play, Bouc-Wen,
/// Duhem, the dead zone, a creep block (when its inverse is stable) and a
/// series of invertible blocks; numerical for a Preisach model (the forward
/// model for a "PreisachInverse"). When there is none, HYSTCOMP_RESULT_NO_INVERSE names
/// the condition that fails (for example "slopes" for a P-I operator whose
/// initial loading curve is not strictly increasing, "initial" when its plays
/// do not start at 0, "kind" for a play). On success the caller owns
/// `*out` and releases it with hystcomp_operator_free(); on failure `*out` is
/// unchanged.
///
/// # Safety
/// `op` is NULL or a live handle; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_inverse(
    op: *const hystcomp_operator,
    out: *mut *mut hystcomp_operator,
) -> hystcomp_result {
    handle::derive(op, "operator", out, |model| Ok(inverse_of(model)?.into()))
}

/// The kind of the operator in `op` (HYSTCOMP_MODEL_KIND_OTHER for NULL).
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_kind(op: *const hystcomp_operator) -> Kind {
    op.as_ref()
        .map_or(Kind::Other, |h| kind_of(&h.channel.model))
}

/// Advance one sample: consume `x`, update the handle's state, return the
/// output. Never allocates; NaN for NULL, and NaN with
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming "operator" in the last error for
/// a multi-input model (hystcomp_operator_step_vec() steps it).
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_step(op: *mut hystcomp_operator, x: f64) -> f64 {
    if let Err(e) = scalar_only(op) {
        return guard_f64(|| Err(e));
    }
    handle::step(op, x)
}

/// Advance over `len` samples: `output[i]` is the output for `input[i]`.
/// `input == output` (in place) is allowed; partly overlapping arrays are
/// refused (HYSTCOMP_RESULT_INVALID_PARAMETER naming "output"), and so is a
/// multi-input model (naming "operator": hystcomp_operator_block_vec() runs
/// it). The arrays stay the caller's. Never allocates.
///
/// # Safety
/// `op` is NULL or a live handle; `input` and `output` are NULL (only when
/// `len` is 0) or point to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_block(
    op: *mut hystcomp_operator,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    if let Err(e) = scalar_only(op) {
        return guard(|| Err(e));
    }
    handle::block(op, input, output, len)
}

/// The number of inputs a sample (the length of `u` in
/// hystcomp_operator_step_vec()): 1 for a SISO operator, `m` for a
/// multi-input model, 0 for NULL.
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_inputs(op: *const hystcomp_operator) -> usize {
    op.as_ref().map_or(0, |h| h.channel.model.channels().0)
}

/// The number of outputs a sample (the length of `y` in
/// hystcomp_operator_step_vec()): 1 for a SISO operator, `p` for a
/// multi-input model, 0 for NULL.
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_outputs(op: *const hystcomp_operator) -> usize {
    op.as_ref().map_or(0, |h| h.channel.model.channels().1)
}

/// Advance one sample of vectors: consume `u` (`u_len` doubles, which must
/// equal hystcomp_operator_inputs(), else HYSTCOMP_RESULT_INVALID_PARAMETER
/// naming "u_len"), update the handle's state, write the outputs to `y`
/// (`y_len` doubles, hystcomp_operator_outputs(), else naming "y_len"). A
/// SISO operator steps with `u_len = y_len = 1`. An input that is not finite,
/// or whose output (or, for a multi-input model, new state) is not, gives
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming
/// "u" with the state unchanged (`y` is then unspecified). The arrays stay
/// the caller's and must not overlap. Never allocates.
///
/// # Safety
/// `op` is NULL or a live handle; `u` points to `u_len` doubles and `y` to
/// `y_len` writable doubles (either may be NULL only when its length is 0).
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_step_vec(
    op: *mut hystcomp_operator,
    u: *const f64,
    u_len: usize,
    y: *mut f64,
    y_len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = &mut by_mut(op, "operator")?.channel;
        let (m, p) = c.model.channels();
        check_count(
            "u_len",
            u_len,
            m,
            "u_len: expected hystcomp_operator_inputs() values",
        )?;
        check_count(
            "y_len",
            y_len,
            p,
            "y_len: expected hystcomp_operator_outputs() values",
        )?;
        let x = slice(u, u_len, "u")?;
        disjoint(u, u_len, y.cast_const(), y_len)?;
        let out = slice_mut(y, y_len, "y")?;
        let ok = match &c.model {
            Held::Siso(o) => match o.step_finite(&mut c.state, &mut c.spare, x[0]) {
                Some(v) => {
                    out[0] = v;
                    true
                }
                None => false,
            },
            Held::Mimo(model) => model.step_vec_finite(&mut c.state, &mut c.spare, x, out),
        };
        if ok {
            Ok(())
        } else {
            Err(refused_vector("u"))
        }
    })
}

/// Advance over `len` samples of vectors: `input` holds `len` input vectors
/// one after another (`len * hystcomp_operator_inputs()` doubles, row-major
/// `(len, m)`), `output` receives `len` output vectors (`len *
/// hystcomp_operator_outputs()` doubles). For a multi-input model the arrays
/// must not overlap (HYSTCOMP_RESULT_INVALID_PARAMETER naming "output"); a
/// SISO operator runs as hystcomp_operator_block() (in place allowed). An
/// input that is not finite, or whose output (or final state) is not, gives
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming "input", with the state as it
/// was before the call. Never allocates.
///
/// # Safety
/// `op` is NULL or a live handle; `input` and `output` are NULL (only when
/// `len` is 0) or point to the doubles above.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_block_vec(
    op: *mut hystcomp_operator,
    input: *const f64,
    output: *mut f64,
    len: usize,
) -> hystcomp_result {
    if let Some(Held::Siso(_)) = op.as_ref().map(|h| &h.channel.model) {
        return handle::block(op, input, output, len);
    }
    guard(|| {
        let c = &mut by_mut(op, "operator")?.channel;
        let Held::Mimo(model) = &c.model else {
            return Err(not_scalar());
        };
        let too_long =
            || Failure::too_large("len", "len samples of vectors are more than memory holds");
        let n_in = len.checked_mul(model.inputs()).ok_or_else(too_long)?;
        let n_out = len.checked_mul(model.outputs()).ok_or_else(too_long)?;
        let x = slice(input, n_in, "input")?;
        disjoint(input, n_in, output.cast_const(), n_out)?;
        let out = slice_mut(output, n_out, "output")?;
        c.spare.copy_from_slice(&c.state);
        if model.step_block_vec_finite(&mut c.state, x, out) {
            return Ok(());
        }
        c.state.copy_from_slice(&c.spare);
        Err(refused_vector("input"))
    })
}

/// `INVALID_PARAMETER` naming "output" when the `a_len` doubles at `a` and
/// the `b_len` at `b` overlap (nothing to check when either is empty).
fn disjoint(a: *const f64, a_len: usize, b: *const f64, b_len: usize) -> Result<(), Failure> {
    if overlap(a, a_len, b, b_len) {
        return Err(Failure::new(
            hystcomp_result::InvalidParameter,
            "output",
            Message::Static("the input and output arrays overlap; pass disjoint arrays"),
        ));
    }
    Ok(())
}

/// Return to the operator's initial state, without allocating.
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_reset(op: *mut hystcomp_operator) -> hystcomp_result {
    handle::reset(op)
}

/// The number of doubles in the operator's state (0 for NULL): the length
/// that hystcomp_operator_get_state() and hystcomp_operator_set_state() take.
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_state_len(op: *const hystcomp_operator) -> usize {
    op.as_ref().map_or(0, |h| h.channel.model.state_len())
}

/// Copy the handle's state into the caller's array `values` of `len`
/// doubles, which must equal hystcomp_operator_state_len() (else
/// HYSTCOMP_RESULT_BAD_STATE naming "len", and `values` is unchanged). The
/// layout is the core's (the same as the Python package's `state`). Never
/// allocates.
///
/// # Safety
/// `op` is NULL or a live handle; `values` is NULL (only when `len` is 0) or
/// points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_get_state(
    op: *const hystcomp_operator,
    values: *mut f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = &by_ref(op, "operator")?.channel;
        check_len(&c.model, len)?;
        slice_mut(values, len, "values")?.copy_from_slice(&c.state);
        Ok(())
    })
}

/// Restore a state recorded by hystcomp_operator_get_state() (of this
/// operator or one with the same parameters) from `len` doubles, copied from
/// the caller's array. The length must equal hystcomp_operator_state_len()
/// (else HYSTCOMP_RESULT_BAD_STATE naming "len") and the values must be a
/// state of this operator, as the core checks it (else
/// HYSTCOMP_RESULT_BAD_STATE naming "values"); on failure the handle's state
/// is unchanged. Never allocates.
///
/// # Safety
/// `op` is NULL or a live handle; `values` is NULL (only when `len` is 0) or
/// points to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_set_state(
    op: *mut hystcomp_operator,
    values: *const f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = &mut by_mut(op, "operator")?.channel;
        check_len(&c.model, len)?;
        let v = slice(values, len, "values")?;
        if c.model.check_state(v).is_err() {
            return Err(hystcomp::Error::BadState("values").into());
        }
        c.state.copy_from_slice(v);
        Ok(())
    })
}

/// Release a handle; NULL is ignored.
///
/// # Safety
/// `op` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_free(op: *mut hystcomp_operator) {
    handle::release(op)
}
