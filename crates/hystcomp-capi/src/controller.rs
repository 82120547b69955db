//! The deployable controller (`hystcomp::Controller`: PID, repetitive control,
//! a feedforward compensator with preview, command limits with anti-windup)
//! as one opaque handle, loaded from the model file that the Python package's
//! `hystcomp.save(controller, path)` writes. The handle is allocated once,
//! when it is loaded; after that its step, block, reset and state functions
//! never allocate.
use crate::handle::release;
use crate::model::{load_handle, ModelFile, Source};
use crate::ptr::{by_mut, by_ref, fits, overlap, slice, slice_mut};
use crate::result::{guard, hystcomp_result, Failure, Message};
use hystcomp::controller::{Controller, ControllerState};
use std::ffi::c_char;

/// A controller and its state. Opaque: create with
/// hystcomp_controller_load_path() or hystcomp_controller_load_buffer(); the
/// caller owns it and releases it with hystcomp_controller_free(). Not
/// thread-safe: one thread at a time per handle.
pub struct hystcomp_controller {
    controller: Controller,
    state: ControllerState,
    /// The file's `meta.scan`: frequency (Hz), lowest and highest position.
    scan: Option<(f64, f64, f64)>,
}

impl hystcomp_controller {
    /// The handle of a loaded controller file, at rest.
    fn loaded(m: ModelFile) -> Result<Self, Failure> {
        let scan = m.scan();
        let controller = m.controller()?;
        Ok(hystcomp_controller {
            state: controller.state(),
            controller,
            scan,
        })
    }
}

const NAME: &str = "controller";

/// `BAD_STATE` naming "len" unless `len` is the controller's state length.
fn check_len(c: &Controller, len: usize) -> Result<(), Failure> {
    let message = "len: expected hystcomp_controller_state_len() values";
    Failure::check_state_len(len, c.state_len(), message)
}

/// `INVALID_PARAMETER` naming "u" when the command array overlaps `other`.
fn disjoint(u: *mut f64, other: *const f64, len: usize) -> Result<(), Failure> {
    if overlap(u.cast_const(), len, other, len) {
        return Err(Failure::new(
            hystcomp_result::InvalidParameter,
            "u",
            Message::Static("u: the command array must not overlap reference or measurement"),
        ));
    }
    Ok(())
}

/// Load a "Controller" model from a buffer of `len` bytes into a new handle
/// at rest. The file is read as strictly as by the other loaders, and its
/// nested models (the "pid", the optional "rc" and "compensator") are checked
/// as their own loaders check them, errors naming the field
/// (HYSTCOMP_RESULT_WRONG_KIND naming "compensator" for a compensator that is
/// not an operator). The buffer is only read during the call. On success the
/// caller owns `*out` and releases it with hystcomp_controller_free(); on
/// failure `*out` is unchanged.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_load_buffer(
    buf: *const u8,
    len: usize,
    out: *mut *mut hystcomp_controller,
) -> hystcomp_result {
    load_handle(Source::Buffer(buf, len), out, hystcomp_controller::loaded)
}

/// As hystcomp_controller_load_buffer(), reading the file at `path` (a
/// NUL-terminated path in the platform's encoding).
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_load_path(
    path: *const c_char,
    out: *mut *mut hystcomp_controller,
) -> hystcomp_result {
    load_handle(Source::Path(path), out, hystcomp_controller::loaded)
}

/// One sample: write the command for the reference `r` (where the stage
/// should be now) and the measurement `y` to `*u`. `r_ahead` is the
/// reference the controller's delay (hystcomp_controller_delay()) samples
/// later, for the compensator, or NaN when it is not known (the compensator
/// then acts on `r`); a controller with a feedforward
/// (hystcomp_controller_feedforward_len()) plays its next sample instead. A NaN or infinite `r` or `y`, or an infinite `r_ahead`,
/// gives HYSTCOMP_RESULT_INVALID_PARAMETER naming "reference",
/// "measurement" or "reference_ahead", with the state and `*u` unchanged. A
/// sample whose command or new state would not be finite is refused the same
/// way (state and `*u` unchanged), naming the first block that gave a
/// non-finite value: "error" (r - y overflows), "filters", "rc",
/// "compensator" (a reference outside its input range) or "pid". So the
/// state hystcomp_controller_get_state() returns is always one that
/// hystcomp_controller_set_state() takes. Never allocates.
///
/// # Safety
/// `h` is NULL or a live handle; `u` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_step(
    h: *mut hystcomp_controller,
    r: f64,
    y: f64,
    r_ahead: f64,
    u: *mut f64,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        let out = by_mut(u, "u")?;
        *out = c.controller.step(&mut c.state, r, y, r_ahead)?;
        Ok(())
    })
}

/// Advance over `len` samples: `u[i]` is the command for `r[i]` and `y[i]`,
/// the compensator acting on `r[min(i + delay, len - 1)]` (the preview taken
/// from the block; its last sample is held at its end). `u` must not overlap
/// `r` or `y` (HYSTCOMP_RESULT_INVALID_PARAMETER naming "u"). Every value of
/// `r` and `y` is checked finite before any sample runs (else
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming "reference" or "measurement",
/// state and `u` unchanged). A sample refused as by hystcomp_controller_step()
/// refuses the whole block with its code and name: the state is then as
/// before the block, `u` unspecified. The arrays stay the caller's. Never
/// allocates.
///
/// # Safety
/// `h` is NULL or a live handle; `r`, `y` and `u` are NULL (only when `len`
/// is 0) or point to `len` doubles, `u` writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_block(
    h: *mut hystcomp_controller,
    r: *const f64,
    y: *const f64,
    u: *mut f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        fits::<f64>(len, "len")?;
        let rs = slice(r, len, "r")?;
        let ys = slice(y, len, "y")?;
        if len > 0 {
            disjoint(u, r, len)?;
            disjoint(u, y, len)?;
        }
        let us = slice_mut(u, len, "u")?;
        c.controller.run(&mut c.state, rs, ys, us)?;
        Ok(())
    })
}

/// Return to rest (the PID's integral and previous error at zero, the RC's
/// delay line empty, the compensator at its initial state), without
/// allocating.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_reset(h: *mut hystcomp_controller) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        c.controller.reset(&mut c.state);
        Ok(())
    })
}

/// The number of doubles in the controller's state (0 for NULL): the length
/// hystcomp_controller_get_state() and hystcomp_controller_set_state() take.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_state_len(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| c.controller.state_len())
}

/// Copy the state into the caller's array `values` of `len` doubles, which
/// must equal hystcomp_controller_state_len() (else
/// HYSTCOMP_RESULT_BAD_STATE naming "len", `values` unchanged). The layout is
/// the core's and the Python package's `Controller.state`: the PID's integral
/// and previous error, the RC's two `Q` sections and delay line (oldest value
/// first), the compensator's state, the feedback filters' states and, with a
/// feedforward, its position (the sample of its period the next step plays).
/// Never allocates.
///
/// # Safety
/// `h` is NULL or a live handle; `values` is NULL (only when `len` is 0) or
/// points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_get_state(
    h: *const hystcomp_controller,
    values: *mut f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = by_ref(h, NAME)?;
        check_len(&c.controller, len)?;
        let out = slice_mut(values, len, "values")?;
        c.controller.get_state(&c.state, out)?;
        Ok(())
    })
}

/// Restore a state recorded by hystcomp_controller_get_state() (of this
/// controller or one with the same parameters) from `len` doubles. The length
/// must equal hystcomp_controller_state_len() (else
/// HYSTCOMP_RESULT_BAD_STATE naming "len"); non-finite values give
/// HYSTCOMP_RESULT_INVALID_PARAMETER naming "state", a compensator part that
/// the compensator refuses HYSTCOMP_RESULT_BAD_STATE; on failure the state is
/// unchanged. Never allocates.
///
/// # Safety
/// `h` is NULL or a live handle; `values` is NULL (only when `len` is 0) or
/// points to `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_set_state(
    h: *mut hystcomp_controller,
    values: *const f64,
    len: usize,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        check_len(&c.controller, len)?;
        let v = slice(values, len, "values")?;
        c.controller.set_state(&mut c.state, v)?;
        Ok(())
    })
}

/// Re-zero the controller at start-up: `y_rest` is the position the sensor
/// reads with the stage at rest under a zero command. The compensator's input
/// is shifted by the distance between `y_rest` and the rest position its
/// model (the compensator's inverse) predicts, so that it maps references
/// measured from the sensor's new zero (a drifted zero, another session) to
/// the commands that reach them; the feedback takes the measurement as it
/// is. The state is kept (the shift is memoryless). A non-finite `y_rest`
/// gives HYSTCOMP_RESULT_INVALID_PARAMETER naming "y_rest"; a controller
/// without a compensator, or one whose compensator has no inverse, is refused
/// naming "compensator"; on failure the controller is unchanged. Allocates
/// (the new compensator): call it before the real-time loop, not in it.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_rezero(
    h: *mut hystcomp_controller,
    y_rest: f64,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        c.controller = c.controller.rezeroed(y_rest, 0.0)?;
        Ok(())
    })
}

/// The controller's sample time in seconds (NaN for NULL): the period the
/// real-time loop must run at.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_dt(h: *const hystcomp_controller) -> f64 {
    h.as_ref().map_or(f64::NAN, |c| c.controller.dt())
}

/// The plant's delay in samples that the controller previews (0 for NULL):
/// pass the reference this many samples ahead as `r_ahead`.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_delay(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| c.controller.delay())
}

/// One sample with a window of references: `window[j]` is the reference `j`
/// samples from now (`window[0]` where the stage should be now), `len` of
/// them, at least hystcomp_controller_window_len(). The controller's preview
/// filter (a stable inversion of the stage's dynamics with preview, which the
/// design computes) maps the window and the past references it keeps to the
/// compensator's input in place of `r_ahead`; the command goes to `*u`. A
/// short window gives HYSTCOMP_RESULT_INVALID_PARAMETER naming "window", a
/// NaN or infinite value in it "window", a controller without a preview
/// filter "preview_taps"; the other refusals are hystcomp_controller_step()'s.
/// On any failure the state and `*u` are unchanged. The window stays the
/// caller's. Never allocates. hystcomp_controller_step() is unchanged (it
/// records the reference for the filter too, so the two mix).
///
/// # Safety
/// `h` is NULL or a live handle; `window` is NULL (only when `len` is 0) or
/// points to `len` doubles; `u` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_step_window(
    h: *mut hystcomp_controller,
    window: *const f64,
    len: usize,
    y: f64,
    u: *mut f64,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        fits::<f64>(len, "len")?;
        let w = slice(window, len, "window")?;
        let out = by_mut(u, "u")?;
        *out = c.controller.step_window(&mut c.state, w, y)?;
        Ok(())
    })
}

/// The references hystcomp_controller_step_window() takes: the current one
/// and those its preview filter looks ahead to (0 for NULL or a controller
/// without a preview filter).
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_window_len(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| c.controller.window_len())
}

/// The length in samples of the controller's period of feedforward (0 for
/// NULL or a controller without one). With one, hystcomp_controller_step()
/// and hystcomp_controller_block() play it back by sample count in place of
/// the previewed reference (`r_ahead` is then checked but not used): its
/// sample 0 belongs to the first sample after loading or
/// hystcomp_controller_reset(), so start the scan's period there. A refused
/// sample does not advance it; its position is the last value of
/// hystcomp_controller_get_state().
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_feedforward_len(
    h: *const hystcomp_controller,
) -> usize {
    h.as_ref().map_or(0, |c| c.controller.feedforward().len())
}

/// The triangle scan the controller was designed for, from its file's
/// `meta.scan` (`hystcomp design` writes it): the frequency in Hz into
/// `*frequency_hz`, the lowest and highest position (output units) into `*lo`
/// and `*hi`. A file without one gives HYSTCOMP_RESULT_INVALID_PARAMETER
/// naming "scan", the outputs unchanged. Never allocates.
///
/// # Safety
/// `h` is NULL or a live handle; each output is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_scan(
    h: *const hystcomp_controller,
    frequency_hz: *mut f64,
    lo: *mut f64,
    hi: *mut f64,
) -> hystcomp_result {
    guard(|| {
        let c = by_ref(h, NAME)?;
        let (f, a, b) = c.scan.ok_or(Failure::new(
            hystcomp_result::InvalidParameter,
            "scan",
            Message::Static(
                "scan: the controller file holds no meta.scan (hystcomp design writes it)",
            ),
        ))?;
        let f_out = by_mut(frequency_hz, "frequency_hz")?;
        let lo_out = by_mut(lo, "lo")?;
        let hi_out = by_mut(hi, "hi")?;
        (*f_out, *lo_out, *hi_out) = (f, a, b);
        Ok(())
    })
}

/// Release a handle; NULL is ignored.
///
/// # Safety
/// `h` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_free(h: *mut hystcomp_controller) {
    release(h)
}
