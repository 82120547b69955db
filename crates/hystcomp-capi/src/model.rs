//! Loading the JSON model files that `hystcomp.save` writes:
//! `{"schema": 1, "kind": "...", "params": {...}}`.
//!
//! The reader is the core's (`hystcomp::model_file`), the one the Python
//! package uses too, so both accept and refuse exactly the same files: at most
//! [`HYSTCOMP_MAX_MODEL_BYTES`] bytes of UTF-8 JSON and
//! [`HYSTCOMP_MAX_MODEL_STRUCTURES`] arrays, objects and keys, nesting at most
//! 32 deep; unknown keys, missing required keys, duplicated keys (at any
//! level), wrong types and a schema other than 1 are refused with
//! `HYSTCOMP_RESULT_PARSE_ERROR`. JSON has no NaN or infinity, and numbers
//! beyond the range of a double are refused, so every loaded value is finite.
//! This file only turns the core's models into the ABI's structs.
use crate::discrete_tf::hystcomp_tf;
use crate::handle::into_raw;
use crate::pid::hystcomp_pid_params;
use crate::play::hystcomp_play_params;
use crate::prandtl_ishlinskii::hystcomp_pi_params;
use crate::preisach::hystcomp_preisach;
use crate::ptr::fill;
use crate::repetitive::hystcomp_rc;
use crate::result::{hystcomp_result, Failure, Message};
use hystcomp::model_file::{FileError, FileErrorCode, Kind, Model, Params};
use std::ffi::{c_char, CStr};
use std::io::Read;

// C needs these as literals; the assertions below tie each to the core's
// value, so they cannot drift.

/// Largest model file or buffer accepted, in bytes (64 MiB); larger ones give
/// HYSTCOMP_RESULT_TOO_LARGE without being read.
pub const HYSTCOMP_MAX_MODEL_BYTES: usize = 67108864;

/// The schema version of model files this library reads.
pub const HYSTCOMP_MODEL_SCHEMA: u32 = 1;

/// Most arrays, objects and keys (`[`, `{` and `:` outside strings, together)
/// a model file may hold; more give HYSTCOMP_RESULT_TOO_LARGE before anything
/// is parsed.
pub const HYSTCOMP_MAX_MODEL_STRUCTURES: usize = 100000;

const _: () = assert!(HYSTCOMP_MAX_MODEL_BYTES == hystcomp::model_file::MAX_BYTES);
const _: () = assert!(HYSTCOMP_MODEL_SCHEMA as u64 == hystcomp::model_file::SCHEMA);
const _: () = assert!(HYSTCOMP_MAX_MODEL_STRUCTURES == hystcomp::model_file::MAX_STRUCTURES);

/// The kind of model a file holds: the core's registry of kinds
/// (`hystcomp::model_file::Kind`, which the header names `hystcomp_model_kind`).
///
/// cbindgen:ignore
pub type hystcomp_model_kind = Kind;

/// A read model file: its kind and (for a kind the core runs) its typed
/// params, read by the core's one model-file reader
/// (`hystcomp::model_file`, the same one the Python package uses).
pub(crate) struct ModelFile {
    name: String,
    params: Option<Params>,
    meta: Option<hystcomp::model_file::Meta>,
}

impl From<FileError> for Failure {
    fn from(e: FileError) -> Self {
        let code = match e.code {
            FileErrorCode::Parse => hystcomp_result::ParseError,
            FileErrorCode::TooLarge => hystcomp_result::TooLarge,
            FileErrorCode::WrongKind => hystcomp_result::WrongKind,
            FileErrorCode::Invalid => hystcomp_result::InvalidParameter,
            FileErrorCode::NoInverse => hystcomp_result::NoInverse,
            FileErrorCode::BadState => hystcomp_result::BadState,
        };
        Failure::new(code, e.parameter, Message::Owned(e.message))
    }
}

impl ModelFile {
    pub(crate) fn parse(bytes: &[u8]) -> Result<Self, Failure> {
        let doc = hystcomp::model_file::read(bytes)?;
        Ok(ModelFile {
            name: doc.envelope.kind,
            params: doc.params,
            meta: doc.envelope.meta,
        })
    }

    pub(crate) fn kind(&self) -> hystcomp_model_kind {
        self.params.as_ref().map_or(Kind::Other, Params::kind)
    }

    /// `WRONG_KIND`: the file holds none of `kinds` (named in the message).
    fn wrong_kind(&self, kinds: &[Kind]) -> Failure {
        let mut expected = String::new();
        for (i, k) in kinds.iter().enumerate() {
            let sep = if i == 0 { "" } else { " or " };
            expected.push_str(&format!("{sep}{:?}", k.name()));
        }
        Failure::new(
            hystcomp_result::WrongKind,
            "kind",
            Message::Owned(format!("kind: expected {expected}, got {:?}", self.name)),
        )
    }

    /// The model, built and checked by the core, if it is one of `kinds`.
    fn model(self, kinds: &[Kind]) -> Result<Model, Failure> {
        match &self.params {
            Some(p) if kinds.contains(&p.kind()) => Ok(p.build()?),
            _ => Err(self.wrong_kind(kinds)),
        }
    }

    pub(crate) fn play(self) -> Result<hystcomp_play_params, Failure> {
        match self.model(&[Kind::Play])? {
            Model::Play(p) => Ok(hystcomp_play_params {
                r: p.r(),
                initial: p.initial(),
            }),
            _ => unreachable!("checked kind"),
        }
    }

    pub(crate) fn pi(self) -> Result<hystcomp_pi_params, Failure> {
        match self.model(&[Kind::PrandtlIshlinskii, Kind::InversePlay])? {
            Model::PrandtlIshlinskii(p) => hystcomp_pi_params::build(
                p.thresholds(),
                p.weights(),
                Some(p.initial()),
                [p.k(), p.g0(), p.g1(), p.offset()],
            ),
            Model::InversePlay(p) => {
                hystcomp_pi_params::inverse_play(p.thresholds(), p.weights(), p.k(), p.g0(), p.g1())
            }
            _ => unreachable!("checked kind"),
        }
    }

    pub(crate) fn preisach(self) -> Result<hystcomp_preisach, Failure> {
        match self.model(&[Kind::Preisach, Kind::PreisachInverse])? {
            Model::Preisach(p) | Model::PreisachInverse(p) => Ok(p.into()),
            _ => unreachable!("checked kind"),
        }
    }

    pub(crate) fn pid(self) -> Result<hystcomp_pid_params, Failure> {
        match self.model(&[Kind::Pid])? {
            Model::Pid(p, dt) => {
                let (lo, hi) = p.limits();
                let params = hystcomp_pid_params {
                    kp: p.kp(),
                    ki: p.ki(),
                    kd: p.kd(),
                    lo,
                    hi,
                    dt,
                };
                params.validated()
            }
            _ => unreachable!("checked kind"),
        }
    }

    pub(crate) fn tf(self) -> Result<hystcomp_tf, Failure> {
        match self.model(&[Kind::DiscreteTf, Kind::Creep])? {
            Model::DiscreteTf(tf, dt) => Ok(hystcomp_tf::new(tf, dt)),
            // A creep block (or its inverse) as the one transfer function it is.
            Model::Creep(c) => Ok(hystcomp_tf::new(c.to_tf()?, c.dt())),
            _ => unreachable!("checked kind"),
        }
    }

    pub(crate) fn rc(self) -> Result<hystcomp_rc, Failure> {
        match self.model(&[Kind::RepetitiveControl])? {
            Model::RepetitiveControl(rc, _) => Ok(rc.into()),
            _ => unreachable!("checked kind"),
        }
    }

    /// The scan of the file's `meta.scan` (checked when it was read).
    pub(crate) fn scan(&self) -> Option<(f64, f64, f64)> {
        let scan = self.meta.as_ref()?.scan.as_ref()?;
        scan.values().ok()
    }

    /// A single- or multi-axis controller (what the controller handle holds).
    pub(crate) fn controller(self) -> Result<hystcomp::AnyController, Failure> {
        use hystcomp::AnyController;
        match self.model(&[Kind::Controller, Kind::MimoController])? {
            Model::Controller(c) => Ok(AnyController::Single(c)),
            Model::MimoController(c) => Ok(AnyController::Multi(c)),
            _ => unreachable!("checked kind"),
        }
    }

    /// Any operator of the core or any multi-input model (what the generic
    /// operator handle holds); a file of another kind gives `WRONG_KIND`
    /// (after the core has checked its values: which kinds are operators is
    /// the core's to say, in `Model::into_operator` and `Model::into_mimo`).
    pub(crate) fn operator_or_mimo(self) -> Result<crate::operator::Held, Failure> {
        use crate::operator::Held;
        let built = match &self.params {
            Some(p) => {
                let model = p.build()?;
                if model.is_mimo() {
                    model.into_mimo().map(|m| Held::Mimo(Box::new(m)))
                } else {
                    model.into_operator().map(Held::Siso)
                }
            }
            None => None,
        };
        built.ok_or_else(|| {
            Failure::new(
                hystcomp_result::WrongKind,
                "kind",
                Message::Owned(format!(
                    "kind: expected an operator or a multi-input model (a kind that \
                     hystcomp_operator_kind() can return), got {:?}",
                    self.name
                )),
            )
        })
    }
}

/// Where a model file comes from.
pub(crate) enum Source {
    /// A caller's buffer: `len` bytes at the pointer.
    Buffer(*const u8, usize),
    /// A NUL-terminated path.
    Path(*const c_char),
}

impl Source {
    /// Read and parse the file (the core's reader; values are checked when
    /// the model is built).
    ///
    /// # Safety
    /// A buffer pointer is NULL or points to its `len` readable bytes; a path
    /// is NULL or NUL-terminated.
    unsafe fn read(self) -> Result<ModelFile, Failure> {
        match self {
            Source::Buffer(buf, len) => ModelFile::parse(buffer(buf, len)?),
            Source::Path(path) => ModelFile::parse(&read_file(path)?),
        }
    }
}

/// The body of every `_load_*` and `_kind_*` function: check `out` (named
/// `name`), read the model file, convert it with `convert` and write the
/// result to `*out`; on failure `*out` is left unchanged.
///
/// # Safety
/// `src` as for [`Source::read`]; `out` is NULL or writable.
pub(crate) unsafe fn load_into<T>(
    src: Source,
    out: *mut T,
    name: &'static str,
    convert: impl FnOnce(ModelFile) -> Result<T, Failure>,
) -> hystcomp_result {
    fill(out, name, || convert(src.read()?))
}

/// As [`load_into`] for a new handle, which the caller owns from then on.
///
/// # Safety
/// As [`load_into`].
pub(crate) unsafe fn load_handle<H>(
    src: Source,
    out: *mut *mut H,
    convert: impl FnOnce(ModelFile) -> Result<H, Failure>,
) -> hystcomp_result {
    load_into(src, out, "out", |m| convert(m).map(into_raw))
}

/// The bytes of a model buffer passed from C.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes.
pub(crate) unsafe fn buffer<'a>(buf: *const u8, len: usize) -> Result<&'a [u8], Failure> {
    if len > HYSTCOMP_MAX_MODEL_BYTES {
        return Err(Failure::too_large(
            "len",
            "model buffer larger than HYSTCOMP_MAX_MODEL_BYTES (64 MiB)",
        ));
    }
    if buf.is_null() {
        return Err(Failure::null("buffer"));
    }
    Ok(std::slice::from_raw_parts(buf, len))
}

/// Read a model file, refusing files over the size limit before reading them.
///
/// # Safety
/// `path` is NULL or a NUL-terminated string.
pub(crate) unsafe fn read_file(path: *const c_char) -> Result<Vec<u8>, Failure> {
    if path.is_null() {
        return Err(Failure::null("path"));
    }
    let bytes = CStr::from_ptr(path).to_bytes();
    #[cfg(unix)]
    let p = {
        use std::os::unix::ffi::OsStrExt;
        std::path::Path::new(std::ffi::OsStr::from_bytes(bytes))
    };
    #[cfg(not(unix))]
    let p = std::path::Path::new(std::str::from_utf8(bytes).map_err(|_| {
        Failure::new(
            hystcomp_result::IoError,
            "path",
            Message::Static("path is not UTF-8"),
        )
    })?);
    let io = |e: std::io::Error| {
        Failure::new(
            hystcomp_result::IoError,
            "path",
            Message::Owned(format!("{}: {e}", p.display())),
        )
    };
    let file = std::fs::File::open(p).map_err(io)?;
    let limit = HYSTCOMP_MAX_MODEL_BYTES as u64;
    if file.metadata().map_err(io)?.len() > limit {
        return Err(Failure::too_large(
            "path",
            "model file larger than HYSTCOMP_MAX_MODEL_BYTES (64 MiB)",
        ));
    }
    let mut data = Vec::new();
    // A file that grows while being read is cut at limit + 1 and refused.
    file.take(limit + 1).read_to_end(&mut data).map_err(io)?;
    if data.len() as u64 > limit {
        return Err(Failure::too_large(
            "path",
            "model file larger than HYSTCOMP_MAX_MODEL_BYTES (64 MiB)",
        ));
    }
    Ok(data)
}

/// The kind of model held by a model-file buffer of `len` bytes (UTF-8 JSON,
/// not NUL-terminated), after checking that it is a well-formed model file.
/// Kinds that this library cannot run give HYSTCOMP_MODEL_KIND_OTHER.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `kind` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_model_kind_buffer(
    buf: *const u8,
    len: usize,
    kind: *mut Kind,
) -> hystcomp_result {
    load_into(Source::Buffer(buf, len), kind, "kind", |m| Ok(m.kind()))
}

/// As hystcomp_model_kind_buffer(), reading the file at `path` (a
/// NUL-terminated path in the platform's encoding).
///
/// # Safety
/// `path` is NULL or NUL-terminated; `kind` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_model_kind_path(
    path: *const c_char,
    kind: *mut Kind,
) -> hystcomp_result {
    load_into(Source::Path(path), kind, "kind", |m| Ok(m.kind()))
}

/// Load a "PrandtlIshlinskii" or "InversePlay" model (the latter as its
/// equivalent P-I operator, see hystcomp_inverse_play_init()) from a buffer
/// of `len` bytes. Validates as hystcomp_pi_init() does; more than
/// HYSTCOMP_PI_MAX_PLAYS plays give HYSTCOMP_RESULT_TOO_LARGE, another kind
/// HYSTCOMP_RESULT_WRONG_KIND. On failure `*params` is unchanged.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `params` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_load_buffer(
    buf: *const u8,
    len: usize,
    params: *mut hystcomp_pi_params,
) -> hystcomp_result {
    load_into(Source::Buffer(buf, len), params, "params", ModelFile::pi)
}

/// As hystcomp_pi_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `params` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pi_load_path(
    path: *const c_char,
    params: *mut hystcomp_pi_params,
) -> hystcomp_result {
    load_into(Source::Path(path), params, "params", ModelFile::pi)
}

/// Load a "Play" model from a buffer of `len` bytes.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `params` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_load_buffer(
    buf: *const u8,
    len: usize,
    params: *mut hystcomp_play_params,
) -> hystcomp_result {
    load_into(Source::Buffer(buf, len), params, "params", ModelFile::play)
}

/// As hystcomp_play_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `params` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_play_load_path(
    path: *const c_char,
    params: *mut hystcomp_play_params,
) -> hystcomp_result {
    load_into(Source::Path(path), params, "params", ModelFile::play)
}

/// Load a "Preisach" model (or the forward model of a "PreisachInverse") from
/// a buffer of `len` bytes into a new handle at the model's initial state.
/// The caller owns `*out` and releases it with hystcomp_preisach_free().
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_load_buffer(
    buf: *const u8,
    len: usize,
    out: *mut *mut hystcomp_preisach,
) -> hystcomp_result {
    load_handle(Source::Buffer(buf, len), out, ModelFile::preisach)
}

/// As hystcomp_preisach_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_preisach_load_path(
    path: *const c_char,
    out: *mut *mut hystcomp_preisach,
) -> hystcomp_result {
    load_handle(Source::Path(path), out, ModelFile::preisach)
}

/// Load a "PID" model (limits given as null are open) from a buffer.
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `params` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_load_buffer(
    buf: *const u8,
    len: usize,
    params: *mut hystcomp_pid_params,
) -> hystcomp_result {
    load_into(Source::Buffer(buf, len), params, "params", ModelFile::pid)
}

/// As hystcomp_pid_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `params` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_pid_load_path(
    path: *const c_char,
    params: *mut hystcomp_pid_params,
) -> hystcomp_result {
    load_into(Source::Path(path), params, "params", ModelFile::pid)
}

/// Load a "DiscreteTF" model, or a "Creep" block (or its inverse) as its
/// transfer function, from a buffer into a new handle at rest. The
/// caller owns `*out` and releases it with hystcomp_tf_free().
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_load_buffer(
    buf: *const u8,
    len: usize,
    out: *mut *mut hystcomp_tf,
) -> hystcomp_result {
    load_handle(Source::Buffer(buf, len), out, ModelFile::tf)
}

/// As hystcomp_tf_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_tf_load_path(
    path: *const c_char,
    out: *mut *mut hystcomp_tf,
) -> hystcomp_result {
    load_handle(Source::Path(path), out, ModelFile::tf)
}

/// Load a "RepetitiveControl" model from a buffer into a new handle at rest.
/// The caller owns `*out` and releases it with hystcomp_rc_free().
///
/// # Safety
/// `buf` is NULL or points to `len` readable bytes; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_load_buffer(
    buf: *const u8,
    len: usize,
    out: *mut *mut hystcomp_rc,
) -> hystcomp_result {
    load_handle(Source::Buffer(buf, len), out, ModelFile::rc)
}

/// As hystcomp_rc_load_buffer(), reading the file at `path`.
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_rc_load_path(
    path: *const c_char,
    out: *mut *mut hystcomp_rc,
) -> hystcomp_result {
    load_handle(Source::Path(path), out, ModelFile::rc)
}

/// Longest kind name kept for hystcomp_model_kind_name(), NUL included.
const KIND_NAME_LEN: usize = 32;

/// The core's kind names (`Kind::name`), NUL-terminated, in the order of
/// `Kind::ALL`: built at compile time, so that C gets static strings and the
/// names stay written in one place only.
const KIND_NAMES: [[u8; KIND_NAME_LEN]; Kind::ALL.len()] = {
    let mut names = [[0u8; KIND_NAME_LEN]; Kind::ALL.len()];
    let mut i = 0;
    while i < Kind::ALL.len() {
        let name = Kind::ALL[i].name().as_bytes();
        assert!(name.len() < KIND_NAME_LEN, "kind name too long");
        let mut j = 0;
        while j < name.len() {
            names[i][j] = name[j];
            j += 1;
        }
        i += 1;
    }
    names
};

/// The name of the model kind numbered `kind` (a hystcomp_model_kind value)
/// as model files write it ("Play", "PrandtlIshlinskii", "PID", ...), a static
/// NUL-terminated string: never NULL, not to be freed. "" for
/// HYSTCOMP_MODEL_KIND_OTHER and for numbers that are no kind (the argument
/// is a plain number so that any value is safe to pass).
#[no_mangle]
pub extern "C" fn hystcomp_model_kind_name(kind: u32) -> *const c_char {
    static NAMES: [[u8; KIND_NAME_LEN]; Kind::ALL.len()] = KIND_NAMES;
    match Kind::ALL.iter().position(|k| k.number() == kind) {
        Some(i) => NAMES[i].as_ptr().cast(),
        None => c"".as_ptr(),
    }
}
