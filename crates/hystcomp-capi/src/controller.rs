//! The deployable controller (`hystcomp::Controller`: PID, repetitive control,
//! a feedforward compensator with preview, command limits with anti-windup)
//! as one opaque handle, loaded from the model file that the Python package's
//! `hystcomp.save(controller, path)` writes; the same handle holds a
//! multi-axis controller (`hystcomp::mimo::MimoController`: a decoupling
//! matrix around one such controller per axis), stepped on vectors. The handle
//! is allocated once, when it is loaded; after that its step, block, reset and
//! state functions never allocate.
use crate::handle::release;
use crate::model::{load_handle, ModelFile, Source};
use crate::ptr::{by_mut, by_ref, fits, overlap, slice, slice_mut};
use crate::result::{guard, hystcomp_result, Failure, Message};
use hystcomp::any_controller::{AnyController, AnyControllerState};
use hystcomp::controller::{Controller, ControllerState};
use std::ffi::c_char;

/// A controller (single- or multi-axis) and its state. Opaque: create with
/// hystcomp_controller_load_path() or hystcomp_controller_load_buffer(); the
/// caller owns it and releases it with hystcomp_controller_free(). Not
/// thread-safe: one thread at a time per handle.
pub struct hystcomp_controller {
    controller: AnyController,
    state: AnyControllerState,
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

impl hystcomp_controller {
    /// The single-axis controller and its state, or the refusal naming
    /// "controller" (a multi-axis one steps on vectors).
    fn single(&mut self) -> Result<(&Controller, &mut ControllerState), Failure> {
        match (&self.controller, &mut self.state) {
            (AnyController::Single(c), AnyControllerState::Single(s)) => Ok((c, s)),
            _ => Err(Failure::new(
                hystcomp_result::InvalidParameter,
                NAME,
                Message::Static(
                    "controller: a multi-axis controller takes vectors: step it with \
                     hystcomp_controller_step_vec() (hystcomp_controller_inputs() and \
                     _outputs() give the lengths)",
                ),
            )),
        }
    }
}

/// The single-axis controller of a handle, if it holds one (NULL: none).
///
/// # Safety
/// `h` is NULL or a live handle.
unsafe fn single_of<'a>(h: *const hystcomp_controller) -> Option<&'a Controller> {
    h.as_ref().and_then(|c| c.controller.single())
}

/// `BAD_STATE` naming "len" unless `len` is the controller's state length.
fn check_len(c: &AnyController, len: usize) -> Result<(), Failure> {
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

/// Load a "Controller" or a "MimoController" model from a buffer of `len`
/// bytes into a new handle at rest. The file is read as strictly as by the
/// other loaders, and its nested models (the "pid", the optional "rc" and
/// "compensator"; a multi-axis controller's "axes") are checked as their own
/// loaders check them, errors naming the field (HYSTCOMP_RESULT_WRONG_KIND
/// naming "compensator" for a compensator that is not an operator). A
/// multi-axis controller steps with hystcomp_controller_step_vec() only. The buffer is only read during the call. On success the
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
/// non-finite value: "error" (r - y overflows), "filters", "damping", "rc",
/// "compensator" (a reference outside its input range) or "pid". So the
/// state hystcomp_controller_get_state() returns is always one that
/// hystcomp_controller_set_state() takes. A multi-axis controller is refused
/// with HYSTCOMP_RESULT_INVALID_PARAMETER naming "controller" (it steps with
/// hystcomp_controller_step_vec()). Never allocates.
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
        let (c, s) = by_mut(h, NAME)?.single()?;
        let out = by_mut(u, "u")?;
        *out = c.step(s, r, y, r_ahead)?;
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
/// before the block, `u` unspecified. The arrays stay the caller's. A
/// multi-axis controller is refused naming "controller". Never allocates.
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
        let (c, s) = by_mut(h, NAME)?.single()?;
        fits::<f64>(len, "len")?;
        let rs = slice(r, len, "r")?;
        let ys = slice(y, len, "y")?;
        if len > 0 {
            disjoint(u, r, len)?;
            disjoint(u, y, len)?;
        }
        let us = slice_mut(u, len, "u")?;
        c.run(s, rs, ys, us)?;
        Ok(())
    })
}

/// Return to rest (the PID's integral and previous error at zero, the RC's
/// delay line empty, the compensator at its initial state; every axis of a
/// multi-axis controller), without allocating.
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
/// first), the compensator's state, the feedback filters' states, the damping
/// loop's and, with a
/// feedforward, its position (the sample of its period the next step plays).
/// A multi-axis controller's state is each axis's, axis 0 first. Never
/// allocates.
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
/// unchanged. Never allocates for a single-axis controller (a multi-axis one
/// checks every axis's part on a copy first: restore it before the real-time
/// loop).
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
/// naming "compensator", a multi-axis controller naming "controller"; on
/// failure the controller is unchanged. Allocates (the new compensator): call
/// it before the real-time loop, not in it.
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
        let (one, _) = c.single()?;
        c.controller = AnyController::Single(one.rezeroed(y_rest, 0.0)?);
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
/// pass the reference this many samples ahead as `r_ahead`. For a multi-axis
/// controller, the largest of its axes' delays (hystcomp_controller_step_vec()
/// takes one `r_ahead` for every axis).
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_delay(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| match &c.controller {
        AnyController::Single(one) => one.delay(),
        AnyController::Multi(m) => m.axes().iter().map(Controller::delay).max().unwrap_or(0),
    })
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
/// caller's. A multi-axis controller is refused naming "controller". Never
/// allocates. hystcomp_controller_step() is unchanged (it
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
        let (c, s) = by_mut(h, NAME)?.single()?;
        fits::<f64>(len, "len")?;
        let w = slice(window, len, "window")?;
        let out = by_mut(u, "u")?;
        *out = c.step_window(s, w, y)?;
        Ok(())
    })
}

/// The references hystcomp_controller_step_window() takes: the current one
/// and those its preview filter looks ahead to (0 for NULL, a controller
/// without a preview filter or a multi-axis controller).
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_window_len(h: *const hystcomp_controller) -> usize {
    single_of(h).map_or(0, Controller::window_len)
}

/// The length in samples of the controller's period of feedforward (0 for
/// NULL, a controller without one or a multi-axis controller). With one, hystcomp_controller_step()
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
    single_of(h).map_or(0, |c| c.feedforward().len())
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

/// The length of a reference and of a measurement vector in
/// hystcomp_controller_step_vec(): the stage's `p` outputs for a multi-axis
/// controller, 1 for a single-axis one, 0 for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_inputs(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| c.controller.inputs())
}

/// The length of a command vector in hystcomp_controller_step_vec(): the
/// `m` axes of a multi-axis controller, 1 for a single-axis one, 0 for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_outputs(h: *const hystcomp_controller) -> usize {
    h.as_ref().map_or(0, |c| c.controller.outputs())
}

/// One sample on vectors: write the commands for the references `r` and the
/// measurements `y` (hystcomp_controller_inputs() doubles each) to `u`
/// (hystcomp_controller_outputs() doubles). `r_ahead` is NULL or as many
/// references some samples ahead (the controller's delay,
/// hystcomp_controller_delay()), for the compensators. A multi-axis
/// controller decouples the vectors (`M r`, `M y`, `M r_ahead`) and steps
/// each axis on its row, as hystcomp_controller_step() steps one; a
/// single-axis controller takes vectors of one value. A NULL `r`, `y` or
/// `u` gives HYSTCOMP_RESULT_NULL_POINTER naming it; a value that is not
/// finite HYSTCOMP_RESULT_INVALID_PARAMETER naming "reference",
/// "measurement" or "reference_ahead"; `M r` or `M y` overflowing names
/// "decoupler"; a sample an axis refuses is named as
/// hystcomp_controller_step() names it. On any failure every axis's state
/// and `u` are unchanged. `u` must not overlap `r`, `y` or `r_ahead`
/// (naming "u"). The arrays stay the caller's. Never allocates.
///
/// # Safety
/// `h` is NULL or a live handle; `r` and `y` are NULL or point to
/// hystcomp_controller_inputs() doubles, `r_ahead` NULL or as many, `u` NULL
/// or hystcomp_controller_outputs() writable doubles.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_controller_step_vec(
    h: *mut hystcomp_controller,
    r: *const f64,
    y: *const f64,
    r_ahead: *const f64,
    u: *mut f64,
) -> hystcomp_result {
    guard(|| {
        let c = by_mut(h, NAME)?;
        let (p, m) = (c.controller.inputs(), c.controller.outputs());
        if r.is_null() {
            return Err(Failure::null("r"));
        }
        if y.is_null() {
            return Err(Failure::null("y"));
        }
        if u.is_null() {
            return Err(Failure::null("u"));
        }
        let rs = slice(r, p, "r")?;
        let ys = slice(y, p, "y")?;
        let ahead = if r_ahead.is_null() {
            None
        } else {
            Some(slice(r_ahead, p, "r_ahead")?)
        };
        for other in [r, y, r_ahead] {
            if !other.is_null() && overlap(u.cast_const(), m, other, p) {
                return Err(Failure::new(
                    hystcomp_result::InvalidParameter,
                    "u",
                    Message::Static("u: the command array must not overlap r, y or r_ahead"),
                ));
            }
        }
        let us = slice_mut(u, m, "u")?;
        c.controller.step_vec(&mut c.state, rs, ys, ahead, us)?;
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
