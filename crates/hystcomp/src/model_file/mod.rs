//! Model files: the one schema every binding reads and writes.
//!
//! A model file is UTF-8 JSON, `{"schema": 1, "kind": "...", "params": {...}}`
//! with an optional `"meta"` block ([`Meta`]). This module is the only reader:
//! the Python package and the C ABI both load through it, so there is one set
//! of keys, types, defaults and limits to keep.
//!
//! Files are untrusted input and are read strictly and in linear time:
//! - at most [`MAX_BYTES`] bytes, at most [`MAX_STRUCTURES`] arrays, objects
//!   and keys together, nesting at most [`MAX_DEPTH`] levels deep (one pass over
//!   the bytes before anything is parsed, see [`scan`]);
//! - unknown keys, missing required keys, duplicated keys (at any level) and
//!   wrong types are refused; JSON has no NaN or infinity, and numbers beyond
//!   the range of a double are refused, so every value read is finite;
//! - a schema other than [`SCHEMA`] is refused.
//!
//! The kinds the core runs are listed once, in [`Kind`]. Kinds the core does
//! not run (composites that a binding builds from core parts, such as the
//! Python package's stages) are read here as far as their envelope, and their
//! params are handed to the binding, which builds them from the core kinds
//! nested inside ([`Document`]).
mod envelope;
mod error;
mod meta;
mod scan;
mod schema;

pub use crate::bouc_wen::BoucWenParams;
pub use crate::creep::CreepParams;
pub use crate::dead_zone::DeadZoneParams;
pub use crate::discrete_tf::DiscreteTfParams;
pub use crate::duhem::DuhemParams;
pub use crate::error::SampleTime;
pub use crate::inverse_play::InversePlayParams;
pub use crate::mimo::{HammersteinParams, LfrParams, MimoControllerParams, StateSpaceParams};
pub use crate::pid::PidParams;
pub use crate::play::PlayParams;
pub use crate::prandtl_ishlinskii::PiParams;
pub use crate::preisach::{PreisachInitial, PreisachInverseParams, PreisachParams};
pub use crate::registered::{Model, Params};
pub use crate::repetitive::RcParams;
pub use crate::series::SeriesParams;
pub use crate::Kind;
pub use envelope::{envelope, is_object, json_error, members, Envelope, Members};
pub use error::{FileError, FileErrorCode};
pub use meta::{Meta, Provenance, MAX_DELAY};
pub use scan::{scan, Scan};
pub use schema::{ControllerParams, Field, KindParams, PlainParams};

/// What a kind's module uses to declare and read its params (one glob import).
pub(crate) mod kit {
    pub(crate) use super::envelope::envelope;
    pub(crate) use super::error::{FileError, FileErrorCode};
    pub(crate) use super::meta::Meta;
    pub(crate) use super::schema::{
        core, inverse_mode, nested_models, nonempty, play_sum_params, plays, present, typed, Field,
        KindParams, PlainParams,
    };
    pub(crate) use crate::error::{Error, SampleTime};
    pub(crate) use crate::registered::{Model, Params};
    pub(crate) use crate::Kind;
    pub(crate) use alloc::boxed::Box;
    pub(crate) use alloc::format;
    pub(crate) use alloc::string::String;
    pub(crate) use alloc::vec::Vec;
    pub(crate) use serde::{Deserialize, Serialize};
    pub(crate) use serde_json::value::RawValue;
}

/// The schema version of model files this library writes and reads.
pub const SCHEMA: u64 = 1;

/// Largest model file accepted, in bytes (64 MiB); larger ones are refused
/// before they are read.
pub const MAX_BYTES: usize = 64 * 1024 * 1024;

/// Most arrays, objects and keys (`[`, `{` and `:` outside strings, together)
/// a model file may hold. The largest model (a 4096-level Preisach grid)
/// needs about 4 100; the limit stops files of millions of tiny containers,
/// each of which a parser would allocate.
pub const MAX_STRUCTURES: usize = 100_000;

/// Deepest nesting of arrays and objects accepted (a model nested in a
/// composite nested in another is seven levels deep).
pub const MAX_DEPTH: usize = 32;

/// Check the limits of a whole file (size, structures, depth) before parsing.
pub fn check_limits(bytes: &[u8]) -> Result<(), FileError> {
    if bytes.len() > MAX_BYTES {
        return Err(FileError::too_large(
            "file",
            format!("model file larger than {MAX_BYTES} bytes ({})", bytes.len()),
        ));
    }
    let s = scan(bytes);
    if s.structures > MAX_STRUCTURES {
        return Err(FileError::too_large(
            "file",
            format!(
                "more than {MAX_STRUCTURES} arrays, objects and keys ({}); not a hystcomp model file",
                s.structures
            ),
        ));
    }
    if s.depth > MAX_DEPTH {
        return Err(FileError::parse(
            "file",
            format!("nesting deeper than {MAX_DEPTH} levels"),
        ));
    }
    Ok(())
}

/// The text of a model file: UTF-8 without a byte-order mark. JSON texts carry
/// none (RFC 8259), and hystcomp writes none; one that an editor added is
/// refused with what to do rather than reported as a JSON syntax error.
pub fn text(bytes: &[u8]) -> Result<&str, FileError> {
    let text = core::str::from_utf8(bytes)
        .map_err(|e| FileError::parse("file", format!("not UTF-8 text: {e}")))?;
    if text.starts_with('\u{feff}') {
        return Err(FileError::parse(
            "file",
            "the file starts with a byte-order mark (U+FEFF), which JSON does not \
             allow: save it as UTF-8 without BOM"
                .to_string(),
        ));
    }
    Ok(text)
}

/// A model file's `meta` block against its params: its `dt` must be the
/// params' own `dt` and its `delay` their own `delay`, where the params have
/// one (a linear block's, a controller's): a file whose fields contradict each
/// other is refused, the same way in C and Python. (A hysteresis model has no
/// `dt`: its `meta.dt` is the sample time it was identified at.)
pub fn check_meta(meta: Option<&Meta>, params: &Params) -> Result<(), FileError> {
    let Some(m) = meta else { return Ok(()) };
    let (mut dt, mut delay) = (None, None);
    params.fields(&mut |name, f| match (name, f) {
        ("dt", Field::Number(v)) => dt = Some(v),
        ("delay", Field::Count(n)) => delay = Some(n),
        _ => {}
    });
    if let (Some(a), Some(b)) = (m.dt, dt) {
        if (a - b).abs() > 1e-9 * b.abs() {
            return Err(FileError::new(
                FileErrorCode::Invalid,
                "meta",
                format!(
                    "meta: dt = {a:?} s contradicts the params' dt = {b:?} s; expected the \
                     same sample time (or no dt in meta)"
                ),
            ));
        }
    }
    if let (Some(a), Some(b)) = (m.delay, delay) {
        if a != b {
            return Err(FileError::new(
                FileErrorCode::Invalid,
                "meta",
                format!(
                    "meta: delay = {a} samples contradicts the params' delay = {b}; expected \
                     the same delay (or no delay in meta)"
                ),
            ));
        }
    }
    Ok(())
}

/// A whole model file, read: its envelope, and its params typed when the core
/// runs its kind.
#[derive(Debug, Clone)]
pub struct Document<'a> {
    /// The envelope (kind, raw params, meta).
    pub envelope: Envelope<'a>,
    /// The typed params of a core kind; `None` for a kind the core does not
    /// run (its raw params are in the envelope).
    pub params: Option<Params>,
}

/// Read a model file: limits, strict JSON, envelope, and (for a core kind)
/// the typed params. Values are not checked here; [`Params::build`] checks
/// them as the constructors do.
pub fn read(bytes: &[u8]) -> Result<Document<'_>, FileError> {
    check_limits(bytes)?;
    let text = text(bytes)?;
    let envelope = envelope(text, "model")?;
    let params = Params::decode(&envelope)?;
    if let Some(p) = &params {
        check_meta(envelope.meta.as_ref(), p)?;
    }
    Ok(Document { envelope, params })
}

/// Read a model file of a kind the core runs and build it (values checked).
pub fn load(bytes: &[u8]) -> Result<Model, FileError> {
    let doc = read(bytes)?;
    match doc.params {
        Some(p) => p.build(),
        None => Err(FileError::wrong_kind(
            "kind",
            format!(
                "kind: {:?} is not a kind the core runs (expected one of {})",
                doc.envelope.kind,
                Kind::names()
            ),
        )),
    }
}

#[cfg(test)]
mod tests;
