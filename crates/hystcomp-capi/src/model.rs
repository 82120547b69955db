//! Loading the JSON model files that `hystcomp.save` writes:
//! `{"schema": 1, "kind": "...", "params": {...}}`.
//!
//! Files are untrusted input and are read strictly, as the Python loader
//! reads them: at most [`HYSTCOMP_MAX_MODEL_BYTES`] bytes of UTF-8 JSON;
//! unknown keys, missing required keys, duplicated keys (at any level), wrong
//! types and a schema other than 1 are refused with
//! `HYSTCOMP_RESULT_PARSE_ERROR`. JSON has no NaN or infinity, and numbers
//! beyond the range of a double are refused, so every loaded value is finite.
//! Nesting deeper than serde_json's limit (128) is refused; a valid model is
//! three levels deep.
use crate::discrete_tf::hystcomp_tf;
use crate::handle;
use crate::pid::hystcomp_pid_params;
use crate::play::hystcomp_play_params;
use crate::prandtl_ishlinskii::hystcomp_pi_params;
use crate::preisach::{config, hystcomp_preisach};
use crate::ptr::by_mut;
use crate::repetitive::hystcomp_rc;
use crate::result::{guard, hystcomp_result, Failure, Message};
use hystcomp::preisach::{Density, Initial, Preisach, PreisachConfig};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};
use std::ffi::{c_char, CStr};
use std::fmt;
use std::io::Read;

/// Largest model file or buffer accepted, in bytes (64 MiB, as the Python
/// loader); larger ones give HYSTCOMP_RESULT_TOO_LARGE without being read.
pub const HYSTCOMP_MAX_MODEL_BYTES: usize = 67108864;

/// The schema version of model files this library reads.
pub const HYSTCOMP_MODEL_SCHEMA: u32 = 1;

/// Most arrays, objects and keys (`[`, `{` and `:` outside strings, together)
/// a model file may hold, as the Python loader counts them; more give
/// HYSTCOMP_RESULT_TOO_LARGE before anything is parsed. The largest model (a
/// 4096-level Preisach grid) needs about 4 100; the limit stops files of
/// millions of tiny containers, each of which the parser would allocate.
pub const HYSTCOMP_MAX_MODEL_STRUCTURES: usize = 100000;

/// The kind of model a file holds (its "kind" field). The numbers are part of
/// the ABI; new kinds are only appended.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum hystcomp_model_kind {
    /// A valid hystcomp model file of a kind this C library cannot run.
    Other = 0,
    /// "Play": load with hystcomp_play_load_path()/_buffer().
    Play = 1,
    /// "PrandtlIshlinskii": load with hystcomp_pi_load_path()/_buffer().
    PrandtlIshlinskii = 2,
    /// "InversePlay": load with hystcomp_pi_load_path()/_buffer() (as its
    /// equivalent P-I operator).
    InversePlay = 3,
    /// "Preisach": load with hystcomp_preisach_load_path()/_buffer().
    Preisach = 4,
    /// "PreisachInverse": hystcomp_preisach_load_path()/_buffer() load its
    /// forward model; invert it with hystcomp_preisach_inverse_new().
    PreisachInverse = 5,
    /// "DiscreteTF": load with hystcomp_tf_load_path()/_buffer().
    DiscreteTf = 6,
    /// "PID": load with hystcomp_pid_load_path()/_buffer().
    Pid = 7,
    /// "RepetitiveControl": load with hystcomp_rc_load_path()/_buffer().
    RepetitiveControl = 8,
}

/// A JSON value parsed with duplicate keys refused (serde_json alone keeps
/// the last duplicate).
struct Strict(Value);

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(StrictVisitor)
    }
}

struct StrictVisitor;

impl<'de> Visitor<'de> for StrictVisitor {
    type Value = Strict;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Strict, E> {
        Ok(Strict(Value::Bool(v)))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Strict, E> {
        Ok(Strict(Value::from(v)))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Strict, E> {
        Ok(Strict(Value::from(v)))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Strict, E> {
        serde_json::Number::from_f64(v)
            .map(|n| Strict(Value::Number(n)))
            .ok_or_else(|| E::custom("non-finite number"))
    }
    fn visit_str<E>(self, v: &str) -> Result<Strict, E> {
        Ok(Strict(Value::String(v.to_owned())))
    }
    fn visit_string<E>(self, v: String) -> Result<Strict, E> {
        Ok(Strict(Value::String(v)))
    }
    fn visit_unit<E>(self) -> Result<Strict, E> {
        Ok(Strict(Value::Null))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Strict, A::Error> {
        let mut v = Vec::new();
        while let Some(Strict(x)) = seq.next_element()? {
            v.push(x);
        }
        Ok(Strict(Value::Array(v)))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Strict, A::Error> {
        let mut m = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if m.contains_key(&key) {
                return Err(de::Error::custom(format_args!("duplicated key {key:?}")));
            }
            let Strict(v) = map.next_value()?;
            m.insert(key, v);
        }
        Ok(Strict(Value::Object(m)))
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Envelope {
    schema: u64,
    kind: String,
    params: Value,
}

fn one() -> f64 {
    1.0
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlayJson {
    r: f64,
    #[serde(default)]
    initial: f64,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PiJson {
    thresholds: Vec<f64>,
    weights: Vec<f64>,
    #[serde(default = "one")]
    k: f64,
    #[serde(default = "one")]
    g0: f64,
    #[serde(default)]
    g1: f64,
    #[serde(default)]
    offset: f64,
    #[serde(default)]
    initial: Option<Vec<f64>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct InversePlayJson {
    thresholds: Vec<f64>,
    weights: Vec<f64>,
    #[serde(default = "one")]
    k: f64,
    #[serde(default = "one")]
    g0: f64,
    #[serde(default)]
    g1: f64,
}

#[derive(serde::Deserialize)]
#[serde(untagged)]
enum PreisachInitialJson {
    Named(String),
    State(Vec<f64>),
}

/// An optional field that may be left out but not written as `null` (Python's
/// constructor refuses `None` for these, so the C loader does too).
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PreisachJson {
    weights: Vec<Vec<f64>>,
    u_min: f64,
    u_max: f64,
    #[serde(default, deserialize_with = "present")]
    density: Option<String>,
    #[serde(default, deserialize_with = "present")]
    initial: Option<PreisachInitialJson>,
    #[serde(default)]
    capacity: Option<usize>,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default, deserialize_with = "present")]
    strict: Option<bool>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PreisachInverseJson {
    forward: Value,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PidJson {
    kp: f64,
    ki: f64,
    kd: f64,
    dt: f64,
    #[serde(default)]
    limits: Option<[Option<f64>; 2]>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TfJson {
    num: Vec<f64>,
    den: Vec<f64>,
    dt: f64,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RcJson {
    period: usize,
    k_rc: f64,
    q: [f64; 2],
    #[serde(default)]
    m1: usize,
    #[serde(default)]
    m2: usize,
    /// Not used by the C RC (it has no sample time), but checked as Python
    /// checks it, so that both loaders accept the same files.
    #[serde(default)]
    dt: Option<f64>,
}

/// The number of `[`, `{` and `:` outside JSON strings (one pass, no
/// allocation). For invalid JSON the count may be off; the parser refuses it.
fn structures(bytes: &[u8]) -> usize {
    let (mut n, mut in_str, mut esc) = (0usize, false, false);
    for &b in bytes {
        if in_str {
            if esc {
                esc = false;
            } else if b == b'\\' {
                esc = true;
            } else if b == b'"' {
                in_str = false;
            }
        } else if b == b'"' {
            in_str = true;
        } else if b == b'[' || b == b'{' || b == b':' {
            n += 1;
        }
    }
    n
}

/// The `{"schema", "kind", "params"}` envelope of a (possibly nested) model:
/// an object only (a derived struct would also take `[1, "Play", {...}]`).
fn envelope(v: Value, what: &'static str) -> Result<Envelope, Failure> {
    if !v.is_object() {
        return Err(parse_error(
            what,
            format_args!("{what}: expected an object with schema, kind and params"),
        ));
    }
    serde_json::from_value(v).map_err(|e| parse_error(what, format_args!("{what}: {e}")))
}

fn parse_error(param: &'static str, e: impl fmt::Display) -> Failure {
    Failure::new(
        hystcomp_result::ParseError,
        param,
        Message::Owned(e.to_string()),
    )
}

/// A parsed model file: its kind and its (not yet typed) params.
pub(crate) struct ModelFile {
    pub kind: String,
    pub params: Value,
}

impl ModelFile {
    pub(crate) fn parse(bytes: &[u8]) -> Result<Self, Failure> {
        if bytes.len() > HYSTCOMP_MAX_MODEL_BYTES {
            return Err(Failure::too_large(
                "buffer",
                "model file larger than HYSTCOMP_MAX_MODEL_BYTES (64 MiB)",
            ));
        }
        if structures(bytes) > HYSTCOMP_MAX_MODEL_STRUCTURES {
            return Err(Failure::too_large(
                "buffer",
                "more than HYSTCOMP_MAX_MODEL_STRUCTURES (100000) arrays, objects and keys",
            ));
        }
        let Strict(v) = serde_json::from_slice(bytes).map_err(|e| parse_error("json", e))?;
        let env = envelope(v, "model")?;
        if env.schema != u64::from(HYSTCOMP_MODEL_SCHEMA) {
            return Err(parse_error(
                "schema",
                format_args!("schema: expected 1, got {}", env.schema),
            ));
        }
        Ok(ModelFile {
            kind: env.kind,
            params: env.params,
        })
    }

    pub(crate) fn kind(&self) -> hystcomp_model_kind {
        match self.kind.as_str() {
            "Play" => hystcomp_model_kind::Play,
            "PrandtlIshlinskii" => hystcomp_model_kind::PrandtlIshlinskii,
            "InversePlay" => hystcomp_model_kind::InversePlay,
            "Preisach" => hystcomp_model_kind::Preisach,
            "PreisachInverse" => hystcomp_model_kind::PreisachInverse,
            "DiscreteTF" => hystcomp_model_kind::DiscreteTf,
            "PID" => hystcomp_model_kind::Pid,
            "RepetitiveControl" => hystcomp_model_kind::RepetitiveControl,
            _ => hystcomp_model_kind::Other,
        }
    }

    pub(crate) fn typed<T: serde::de::DeserializeOwned>(self) -> Result<T, Failure> {
        let kind = self.kind;
        // serde's derived structs also accept a JSON array of the fields in
        // order; a model file's params are an object, as Python reads them.
        if !self.params.is_object() {
            return Err(parse_error(
                "params",
                format_args!("{kind} params: expected an object"),
            ));
        }
        serde_json::from_value(self.params)
            .map_err(|e| parse_error("params", format_args!("{kind} params: {e}")))
    }

    fn wrong_kind(&self, expected: &'static str) -> Failure {
        Failure::new(
            hystcomp_result::WrongKind,
            "kind",
            Message::Owned(format!("kind: expected {expected}, got {:?}", self.kind)),
        )
    }

    pub(crate) fn play(self) -> Result<hystcomp_play_params, Failure> {
        if self.kind() != hystcomp_model_kind::Play {
            return Err(self.wrong_kind("\"Play\""));
        }
        let j: PlayJson = self.typed()?;
        let p = hystcomp_play_params {
            r: j.r,
            initial: j.initial,
        };
        p.core()?;
        Ok(p)
    }

    pub(crate) fn pi(self) -> Result<hystcomp_pi_params, Failure> {
        match self.kind() {
            hystcomp_model_kind::PrandtlIshlinskii => {
                let j: PiJson = self.typed()?;
                nonempty(&j.thresholds)?;
                hystcomp_pi_params::build(
                    &j.thresholds,
                    &j.weights,
                    j.initial.as_deref(),
                    [j.k, j.g0, j.g1, j.offset],
                )
            }
            hystcomp_model_kind::InversePlay => {
                let j: InversePlayJson = self.typed()?;
                nonempty(&j.thresholds)?;
                hystcomp_pi_params::inverse_play(&j.thresholds, &j.weights, j.k, j.g0, j.g1)
            }
            _ => Err(self.wrong_kind("\"PrandtlIshlinskii\" or \"InversePlay\"")),
        }
    }
}

impl ModelFile {
    pub(crate) fn preisach(self) -> Result<hystcomp_preisach, Failure> {
        match self.kind() {
            hystcomp_model_kind::Preisach => {}
            hystcomp_model_kind::PreisachInverse => {
                let j: PreisachInverseJson = self.typed()?;
                let env = envelope(j.forward, "forward")?;
                let inner = ModelFile {
                    kind: env.kind,
                    params: env.params,
                };
                if env.schema != u64::from(HYSTCOMP_MODEL_SCHEMA)
                    || inner.kind() != hystcomp_model_kind::Preisach
                {
                    return Err(parse_error(
                        "forward",
                        "forward: expected a schema-1 Preisach model",
                    ));
                }
                return inner.preisach();
            }
            _ => return Err(self.wrong_kind("\"Preisach\" or \"PreisachInverse\"")),
        }
        let j: PreisachJson = self.typed()?;
        let levels = j.weights.len();
        if levels > hystcomp::preisach::MAX_LEVELS {
            return Err(hystcomp::Error::TooLarge("weights").into());
        }
        if j.weights.iter().any(|row| row.len() != levels) {
            return Err(hystcomp::Error::LengthMismatch("weights").into());
        }
        let flat: Vec<f64> = j.weights.into_iter().flatten().collect();
        let density = match j.density.as_deref() {
            None | Some("cell") => Density::Cell,
            Some("relay") => Density::Relay,
            Some(_) => return Err(hystcomp::Error::Invalid("density").into()),
        };
        let (initial, state) = match j.initial {
            None => (Initial::Negative, None),
            Some(PreisachInitialJson::Named(n)) => match n.as_str() {
                "negative" => (Initial::Negative, None),
                "positive" => (Initial::Positive, None),
                "demagnetized" => (Initial::Demagnetized, None),
                _ => return Err(hystcomp::Error::Invalid("initial").into()),
            },
            Some(PreisachInitialJson::State(s)) => (Initial::Negative, Some(s)),
        };
        let cfg = PreisachConfig {
            capacity: j.capacity,
            tolerance: j.tolerance,
            strict: j.strict.unwrap_or(false),
            ..config(density, initial)
        };
        let mut model = Preisach::new(&flat, levels, j.u_min, j.u_max, cfg)?;
        if let Some(s) = state {
            model = model.with_initial_state(&s)?;
        }
        Ok(hystcomp_preisach::from_model(model))
    }

    pub(crate) fn pid(self) -> Result<hystcomp_pid_params, Failure> {
        if self.kind() != hystcomp_model_kind::Pid {
            return Err(self.wrong_kind("\"PID\""));
        }
        let j: PidJson = self.typed()?;
        sample_time(j.dt)?;
        let [lo, hi] = j.limits.unwrap_or([None, None]);
        hystcomp_pid_params::build(
            j.kp,
            j.ki,
            j.kd,
            lo.unwrap_or(f64::NEG_INFINITY),
            hi.unwrap_or(f64::INFINITY),
            j.dt,
        )
    }

    pub(crate) fn tf(self) -> Result<hystcomp_tf, Failure> {
        if self.kind() != hystcomp_model_kind::DiscreteTf {
            return Err(self.wrong_kind("\"DiscreteTF\""));
        }
        let j: TfJson = self.typed()?;
        sample_time(j.dt)?;
        hystcomp_tf::build(&j.num, &j.den, j.dt)
    }

    pub(crate) fn rc(self) -> Result<hystcomp_rc, Failure> {
        if self.kind() != hystcomp_model_kind::RepetitiveControl {
            return Err(self.wrong_kind("\"RepetitiveControl\""));
        }
        let j: RcJson = self.typed()?;
        if let Some(dt) = j.dt {
            sample_time(dt)?;
        }
        hystcomp_rc::build(j.period, j.k_rc, j.q[0], j.q[1], j.m1, j.m2)
    }
}

/// Sample times in model files: 1e-15 s to 1e9 s, as the Python loader
/// accepts them (outside, frequency grids overflow; not a sample time).
fn sample_time(dt: f64) -> Result<(), Failure> {
    if dt.is_nan() || dt <= 0.0 {
        return Err(hystcomp::Error::NotPositive("dt").into());
    }
    if !(1e-15..=1e9).contains(&dt) {
        return Err(hystcomp::Error::OutOfRange("dt").into());
    }
    Ok(())
}

/// Model files always have at least one play (the Python classes require it).
fn nonempty(thresholds: &[f64]) -> Result<(), Failure> {
    if thresholds.is_empty() {
        return Err(hystcomp::Error::Empty("thresholds").into());
    }
    Ok(())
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
    let p = std::path::Path::new(
        std::str::from_utf8(bytes).map_err(|_| parse_error("path", "path is not UTF-8"))?,
    );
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
    kind: *mut hystcomp_model_kind,
) -> hystcomp_result {
    guard(|| {
        let out = by_mut(kind, "kind")?;
        *out = ModelFile::parse(buffer(buf, len)?)?.kind();
        Ok(())
    })
}

/// As hystcomp_model_kind_buffer(), reading the file at `path` (a
/// NUL-terminated path in the platform's encoding).
///
/// # Safety
/// `path` is NULL or NUL-terminated; `kind` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn hystcomp_model_kind_path(
    path: *const c_char,
    kind: *mut hystcomp_model_kind,
) -> hystcomp_result {
    guard(|| {
        let out = by_mut(kind, "kind")?;
        *out = ModelFile::parse(&read_file(path)?)?.kind();
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(buffer(buf, len)?)?.pi()?;
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(&read_file(path)?)?.pi()?;
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(buffer(buf, len)?)?.play()?;
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(&read_file(path)?)?.play()?;
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(buffer(buf, len)?)?.preisach()?)
    })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(&read_file(path)?)?.preisach()?)
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(buffer(buf, len)?)?.pid()?;
        Ok(())
    })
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
    guard(|| {
        let out = by_mut(params, "params")?;
        *out = ModelFile::parse(&read_file(path)?)?.pid()?;
        Ok(())
    })
}

/// Load a "DiscreteTF" model from a buffer into a new handle at rest. The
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(buffer(buf, len)?)?.tf()?)
    })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(&read_file(path)?)?.tf()?)
    })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(buffer(buf, len)?)?.rc()?)
    })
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
    guard(|| {
        let out = by_mut(out, "out")?;
        handle::publish(out, ModelFile::parse(&read_file(path)?)?.rc()?)
    })
}
