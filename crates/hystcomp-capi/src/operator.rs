//! One opaque handle over every operator of the core (`hystcomp::AnyOperator`,
//! every operator kind of the model-file registry, `hystcomp_model_kind`), so
//! that a new operator kind of the core reaches C without a new C type or
//! function. The handle is allocated once, when it is loaded or inverted;
//! after that its step, block, reset and state functions never allocate.
use crate::handle::{self, handle, Channel};
use crate::model::{load_handle, Source};
use crate::ptr::{by_mut, by_ref, slice, slice_mut};
use crate::result::{guard, hystcomp_result, Failure, Message};
use hystcomp::model_file::Kind;
use hystcomp::{AnyOperator, Operator};
use std::ffi::c_char;

/// Any operator of the core and one state vector. Opaque: create with
/// hystcomp_operator_load_path()/_buffer() or hystcomp_operator_inverse();
/// the caller owns it and releases it with hystcomp_operator_free(). Not
/// thread-safe: one thread at a time per handle.
pub struct hystcomp_operator {
    pub(crate) channel: Channel<AnyOperator>,
}

handle!(hystcomp_operator: AnyOperator, "operator");

/// The model-file kind of an operator (the core's registry).
fn kind_of(op: &AnyOperator) -> Kind {
    Kind::from_name(op.kind_name())
}

/// The inverse the core offers for an operator (`AnyOperator::inverse`).
fn inverse_of(op: &AnyOperator) -> Result<AnyOperator, Failure> {
    Ok(op.inverse()?)
}

/// `BAD_STATE` naming "len" unless `len` is the operator's state length.
fn check_len(op: &AnyOperator, len: usize) -> Result<(), Failure> {
    if len == op.state_len() {
        return Ok(());
    }
    Err(Failure::new(
        hystcomp_result::BadState,
        "len",
        Message::Static("len: expected hystcomp_operator_state_len() values"),
    ))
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
    load_handle(Source::Buffer(buf, len), out, |m| Ok(m.operator()?.into()))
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
    load_handle(Source::Path(path), out, |m| Ok(m.operator()?.into()))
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
/// output. Never allocates; NaN for NULL.
///
/// # Safety
/// `op` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_operator_step(op: *mut hystcomp_operator, x: f64) -> f64 {
    handle::step(op, x)
}

/// Advance over `len` samples: `output[i]` is the output for `input[i]`.
/// `input == output` (in place) is allowed; partly overlapping arrays are
/// refused (HYSTCOMP_RESULT_INVALID_PARAMETER naming "output"). The arrays
/// stay the caller's. Never allocates.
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
    handle::block(op, input, output, len)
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
