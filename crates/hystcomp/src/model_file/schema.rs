//! The model-file schema's shared parts: what a kind's params implement
//! ([`KindParams`]: decode, fields, build; for a plain serde struct
//! [`PlainParams`], from which reading and the fields follow), the fields a
//! binding converts ([`Field`]), the strict typed reader, and the
//! Controller's params. Each kind's params (its keys, types and defaults) are
//! declared in the kind's own module; the `Params` and `Model` enums over
//! them are generated from the registry lines in `lib.rs`.
use alloc::format;
use alloc::string::ToString;
use alloc::vec::Vec;

use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

use super::meta::Meta;

use super::envelope::{envelope, is_object, json_type};
use super::error::FileError;
use crate::controller::Controller;
use crate::error::{Error, SampleTime};
use crate::prandtl_ishlinskii::MAX_PLAYS;
use crate::registered::{Model, Params};
use crate::Kind;

/// The params of one model kind in a model file: how they are read (keys and
/// types, strictly; counts and shapes that bound the work), reported to a
/// binding (the fields present, in schema order) and built (every value
/// checked by the core's constructor). A kind implements it in its own module
/// and names the type on its registry line.
pub trait KindParams: Sized {
    /// Read the params of a model of kind `kind` from its raw JSON object.
    fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError>;
    /// Call `f` with each field present in the file, in schema order.
    fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>));
    /// Check every value by building the core object (`kind` names it in
    /// messages).
    fn build(&self, kind: &str) -> Result<Model, FileError>;
    /// The params of the kind's design `name` from its numeric arguments
    /// (a biquad's `"notch"`), for a binding to build from; `None` when the
    /// kind has no design of that name taking that many arguments.
    fn design(name: &str, args: &[f64]) -> Option<crate::error::Result<Self>> {
        let _ = (name, args);
        None
    }
}

/// `"Controller"`: the PID, the optional RC and compensator (each a whole
/// nested model: `{"schema", "kind", "params"}`), the sample time, the
/// plant's delay (the preview), the command limits, the feedback filters,
/// the damping loop, one period of feedforward and a preview filter.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// The PID ([`Params::Pid`]).
    pub pid: alloc::boxed::Box<Params>,
    /// The repetitive controller ([`Params::RepetitiveControl`]), if any.
    pub rc: Option<alloc::boxed::Box<Params>>,
    /// The feedforward compensator (any operator kind), if any.
    pub compensator: Option<alloc::boxed::Box<Params>>,
    /// Sample time in seconds.
    pub dt: f64,
    /// The plant's delay in samples (default 0).
    pub delay: Option<u64>,
    /// Lowest command (default: none).
    pub u_min: Option<f64>,
    /// Highest command (default: none).
    pub u_max: Option<f64>,
    /// The feedback filters (linear kinds), first to last (default: none).
    pub filters: Vec<Params>,
    /// The damping loop's blocks (linear kinds), first to last (default:
    /// none).
    pub damping: Vec<Params>,
    /// One period of feedforward, played back by sample count (default:
    /// none; at most [`crate::controller::MAX_FEEDFORWARD`] samples).
    pub feedforward: Option<Vec<f64>>,
    /// The preview filter's taps, oldest reference first (default: none; at
    /// most [`crate::controller::MAX_PREVIEW_TAPS`]).
    pub preview_taps: Option<Vec<f64>>,
    /// How many of them weigh past references (default 0).
    pub preview_past: Option<u64>,
    /// The `meta` blocks of the nested models: the PID's, the RC's, the
    /// compensator's, then one per filter and one per damping block (boxed:
    /// rarely present, and large).
    pub metas: alloc::boxed::Box<NestedMetas>,
}

/// The `meta` blocks of a controller's nested models (each kept through a
/// file, as a whole model's is).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NestedMetas {
    /// The PID's.
    pub pid: Option<Meta>,
    /// The repetitive controller's.
    pub rc: Option<Meta>,
    /// The compensator's.
    pub compensator: Option<Meta>,
    /// The feedback filters', one per filter.
    pub filters: Vec<Option<Meta>>,
    /// The damping loop's, one per block.
    pub damping: Vec<Option<Meta>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerRaw<'a> {
    #[serde(borrow)]
    pid: &'a RawValue,
    #[serde(default, borrow)]
    rc: Option<&'a RawValue>,
    #[serde(default, borrow)]
    compensator: Option<&'a RawValue>,
    dt: f64,
    #[serde(default)]
    delay: Option<u64>,
    #[serde(default)]
    u_min: Option<f64>,
    #[serde(default)]
    u_max: Option<f64>,
    #[serde(default, borrow)]
    filters: Option<Vec<&'a RawValue>>,
    #[serde(default, borrow)]
    damping: Option<Vec<&'a RawValue>>,
    #[serde(default)]
    feedforward: Option<Vec<f64>>,
    #[serde(default)]
    preview_taps: Option<Vec<f64>>,
    #[serde(default)]
    preview_past: Option<u64>,
}

/// A model nested in a controller's params under `field`: its envelope
/// read, its params typed, its kind one of `kinds` (any core kind when empty).
fn nested(
    field: &'static str,
    raw: &RawValue,
    kinds: &[Kind],
) -> Result<(alloc::boxed::Box<Params>, Option<Meta>), FileError> {
    let env = envelope(raw.get(), field).map_err(|e| e.context("Controller"))?;
    let found = Kind::from_name(&env.kind);
    let ok = found != Kind::Other && (kinds.is_empty() || kinds.contains(&found));
    let params = if ok {
        Params::decode(&env).map_err(|e| e.context(&format!("Controller: {field}")))?
    } else {
        None
    };
    match params {
        Some(p) => Ok((alloc::boxed::Box::new(p), env.meta)),
        None => {
            let expected = if kinds.is_empty() {
                "an operator".to_string()
            } else {
                format!("a {:?} model", kinds[0].name())
            };
            Err(FileError::new(
                super::error::FileErrorCode::WrongKind,
                field,
                format!(
                    "Controller: {field}: expected {expected}, got kind {:?}",
                    env.kind
                ),
            ))
        }
    }
}

/// A controller's list of nested blocks under `field` (at most
/// [`crate::controller::MAX_FILTERS`]), their metas pushed on `metas`.
fn blocks(
    field: &'static str,
    list: Option<Vec<&RawValue>>,
    metas: &mut Vec<Option<Meta>>,
) -> Result<Vec<Params>, FileError> {
    match list {
        Some(list) if list.len() > crate::controller::MAX_FILTERS => {
            let e = Error::AtMost(field, crate::controller::MAX_FILTERS, "blocks");
            Err(FileError::from_core("Controller", e))
        }
        Some(list) => list
            .into_iter()
            .map(|raw| {
                nested(field, raw, &[]).map(|(b, meta)| {
                    metas.push(meta);
                    *b
                })
            })
            .collect(),
        None => Ok(Vec::new()),
    }
}

impl KindParams for ControllerParams {
    fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
        let r: ControllerRaw<'_> = typed(kind, raw)?;
        let mut metas = alloc::boxed::Box::<NestedMetas>::default();
        let (pid, meta) = nested("pid", r.pid, &[Kind::Pid])?;
        metas.pid = meta;
        let optional = |field, raw: Option<&RawValue>, kinds, slot: &mut Option<Meta>| {
            raw.map(|raw| {
                nested(field, raw, kinds).map(|(p, meta)| {
                    *slot = meta;
                    p
                })
            })
            .transpose()
        };
        let rc = optional("rc", r.rc, &[Kind::RepetitiveControl], &mut metas.rc)?;
        let compensator = optional("compensator", r.compensator, &[], &mut metas.compensator)?;
        Ok(ControllerParams {
            pid,
            rc,
            compensator,
            dt: r.dt,
            delay: r.delay,
            u_min: r.u_min,
            u_max: r.u_max,
            filters: blocks("filters", r.filters, &mut metas.filters)?,
            damping: blocks("damping", r.damping, &mut metas.damping)?,
            feedforward: at_most(
                r.feedforward,
                "feedforward",
                crate::controller::MAX_FEEDFORWARD,
                "samples",
            )?,
            preview_taps: at_most(
                r.preview_taps,
                "preview_taps",
                crate::controller::MAX_PREVIEW_TAPS,
                "taps",
            )?,
            preview_past: r.preview_past,
            metas,
        })
    }

    fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
        let p = self;
        let m = &p.metas;
        f("pid", Field::Model(p.pid.kind(), &p.pid, m.pid.as_ref()));
        if let Some(rc) = &p.rc {
            f("rc", Field::Model(rc.kind(), rc, m.rc.as_ref()));
        }
        if let Some(c) = &p.compensator {
            f(
                "compensator",
                Field::Model(c.kind(), c, m.compensator.as_ref()),
            );
        }
        f("dt", Field::Number(p.dt));
        if let Some(d) = p.delay {
            f("delay", Field::Count(d));
        }
        opt(f, "u_min", p.u_min);
        opt(f, "u_max", p.u_max);
        if !p.filters.is_empty() {
            f("filters", Field::Models(&p.filters, &m.filters));
        }
        if !p.damping.is_empty() {
            f("damping", Field::Models(&p.damping, &m.damping));
        }
        if let Some(v) = &p.feedforward {
            f("feedforward", Field::Array(v));
        }
        if let Some(v) = &p.preview_taps {
            f("preview_taps", Field::Array(v));
        }
        if let Some(n) = p.preview_past {
            f("preview_past", Field::Count(n));
        }
    }

    fn build(&self, _kind: &str) -> Result<Model, FileError> {
        Ok(Model::Controller(build_controller(self)?))
    }
}

/// The controller of checked params: each nested model built (its errors
/// prefixed with the field), then the controller's own values checked.
fn build_controller(p: &ControllerParams) -> Result<Controller, FileError> {
    let core = |e: Error| FileError::from_core("Controller", e);
    let inner = |field: &str, e: FileError| e.context(&format!("Controller: {field}"));
    let dt = SampleTime::check("dt", p.dt).map_err(core)?;
    let pid = match p.pid.build().map_err(|e| inner("pid", e))? {
        Model::Pid(pid, pid_dt) => {
            same_sample_time("pid", pid_dt, dt)?;
            pid
        }
        _ => return Err(core(Error::Invalid("pid"))),
    };
    let rc = match &p.rc {
        Some(rc) => match rc.build().map_err(|e| inner("rc", e))? {
            Model::RepetitiveControl(rc, rc_dt) => {
                if let Some(d) = rc_dt {
                    same_sample_time("rc", d, dt)?;
                }
                Some(rc)
            }
            _ => return Err(core(Error::Invalid("rc"))),
        },
        None => None,
    };
    let operator = |field: &'static str, c: &Params| {
        let model = c.build().map_err(|e| inner(field, e))?;
        let kind = model.kind();
        model.into_operator().ok_or_else(|| {
            FileError::new(
                super::error::FileErrorCode::WrongKind,
                field,
                format!(
                    "Controller: {field}: expected an operator, got kind {:?}",
                    kind.name()
                ),
            )
        })
    };
    // a nested block that runs at a sample time runs at the controller's
    let timed = |field: &'static str, op: crate::AnyOperator| match op.sample_time() {
        Some(d) => same_sample_time(field, d, dt).map(|()| op),
        None => Ok(op),
    };
    let compensator = match &p.compensator {
        Some(c) => Some(timed("compensator", operator("compensator", c)?)?),
        None => None,
    };
    let list = |field: &'static str, blocks: &[Params]| {
        blocks
            .iter()
            .map(|f| timed(field, operator(field, f)?))
            .collect::<Result<Vec<_>, _>>()
    };
    let filters = list("filters", &p.filters)?;
    let damping = list("damping", &p.damping)?;
    let delay =
        usize::try_from(p.delay.unwrap_or(0)).map_err(|_| core(Error::TooLarge("delay")))?;
    Controller::new(
        pid,
        rc,
        compensator,
        dt,
        delay,
        p.u_min.unwrap_or(f64::NEG_INFINITY),
        p.u_max.unwrap_or(f64::INFINITY),
    )
    .and_then(|c| c.with_filters(filters))
    .and_then(|c| c.with_damping(damping))
    .and_then(|c| match &p.feedforward {
        Some(v) => c.with_feedforward(v.clone()),
        None => Ok(c),
    })
    .and_then(|c| match (&p.preview_taps, p.preview_past) {
        (Some(taps), past) => {
            let past =
                usize::try_from(past.unwrap_or(0)).map_err(|_| Error::TooLarge("preview_past"))?;
            c.with_preview_filter(taps.clone(), past)
        }
        (None, Some(_)) => Err(Error::Expected(
            "preview_past",
            "preview_taps beside it (the past taps are a preview filter's)",
        )),
        (None, None) => Ok(c),
    })
    .map_err(core)
}

/// An optional array of a controller's params, refused when longer than
/// `max` (`AtMost(name, max, unit)`): the bound on a file's work.
fn at_most(
    v: Option<Vec<f64>>,
    name: &'static str,
    max: usize,
    unit: &'static str,
) -> Result<Option<Vec<f64>>, FileError> {
    match v {
        Some(v) if v.len() > max => Err(FileError::from_core(
            "Controller",
            Error::AtMost(name, max, unit),
        )),
        other => Ok(other),
    }
}

/// A nested model's sample time `d` against its controller's `dt` (relative
/// 1e-9, as the Python classes compare them): a file whose fields disagree is
/// refused, the same way in C and Python.
fn same_sample_time(field: &'static str, d: f64, dt: f64) -> Result<(), FileError> {
    if (d - dt).abs() <= 1e-9 * dt {
        return Ok(());
    }
    Err(FileError::new(
        super::error::FileErrorCode::Invalid,
        field,
        format!(
            "Controller: {field}: its sample time dt = {d:?} s differs from the controller's \
             dt = {dt:?} s; expected the same sample time"
        ),
    ))
}

/// One present field of a model's params, for a binding to convert.
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    /// A number.
    Number(f64),
    /// A count.
    Count(u64),
    /// True or false.
    Bool(bool),
    /// A string.
    Str(&'a str),
    /// A 1-D array of numbers.
    Array(&'a [f64]),
    /// A grid of numbers, one row per entry, every row as long (a square
    /// Preisach grid, a state space's matrices).
    Grid(&'a [Vec<f64>]),
    /// A fixed pair of numbers.
    Pair([f64; 2]),
    /// A pair of optional numbers (`null` for an open side).
    OptionalPair([Option<f64>; 2]),
    /// A nested model of a core kind, and its `meta` block if it has one.
    Model(Kind, &'a Params, Option<&'a Meta>),
    /// A list of nested models of core kinds, and their `meta` blocks (one
    /// per model).
    Models(&'a [Params], &'a [Option<Meta>]),
}

/// A list of nested models of core kinds under `field` (at least one, at
/// most `max`, counted as `what` in the error), each read with its `meta`
/// block: a series' blocks, a multi-input model's actuators.
pub(crate) fn nested_models(
    kind: &str,
    field: &'static str,
    raws: &[&RawValue],
    max: usize,
    what: &'static str,
) -> Result<(Vec<Params>, Vec<Option<Meta>>), FileError> {
    crate::error::check_count(field, raws.len(), max, what).map_err(core(kind))?;
    let mut out = Vec::with_capacity(raws.len());
    let mut metas = Vec::with_capacity(raws.len());
    for raw in raws {
        let inner = envelope(raw.get(), field).map_err(|e| e.context(kind))?;
        match Params::decode(&inner).map_err(|e| e.context(kind))? {
            Some(p) => {
                out.push(p);
                metas.push(inner.meta);
            }
            None => {
                return Err(FileError::parse(
                    field,
                    format!(
                        "{field}: expected models of core kinds, got kind {:?}",
                        inner.kind
                    ),
                ))
            }
        }
    }
    Ok((out, metas))
}

/// Read params of type `T` from raw JSON text, naming the field at fault.
pub(crate) fn typed<'de, T: Deserialize<'de>>(
    kind: &str,
    raw: &'de RawValue,
) -> Result<T, FileError> {
    let text = raw.get();
    if !is_object(text) {
        return Err(FileError::parse(
            "params",
            format!(
                "params: expected a dict (JSON object) for {kind}, got {}",
                json_type(text)
            ),
        ));
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        if let Some(rest) = inner.strip_prefix("duplicate field `") {
            // A duplicated key is a defect of the JSON text, as at any level.
            let (key, at) = rest.split_once('`').unwrap_or((rest, ""));
            return FileError::parse(
                "json",
                format!("params: duplicated key {key:?}{at} for {kind}"),
            );
        }
        if inner.starts_with("number out of range") {
            return FileError::parse(
                "json",
                format!(
                    "params: {path}: a number is beyond float range (not allowed in a \
                     model file): {inner} for {kind}"
                ),
            );
        }
        let inner = inner.replace("unknown field", "unknown key").replace(
            "number out of range",
            "number beyond float range (not allowed in a model file)",
        );
        let msg = if path.is_empty() || path == "." {
            format!("params: {inner} for {kind}")
        } else {
            format!("params: {path}: {inner} for {kind}")
        };
        // A missing key names itself; other errors name the key they are at.
        let key = match inner.strip_prefix("missing field `") {
            Some(rest) => rest.split('`').next().unwrap_or(""),
            None => path.split(['.', '[']).next().unwrap_or(""),
        };
        let at = field_names::<T>()
            .iter()
            .find(|n| **n == key)
            .copied()
            .unwrap_or("params");
        FileError::parse(at, msg)
    })
}

/// The keys of the struct `T` deserializes as, `'static` (as serde's derive
/// declares them), so that an error can name its key without allocating: `T`
/// is asked to deserialize from a probe that records the keys it expects and
/// reads nothing.
fn field_names<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'p>(&'p mut &'static [&'static str]);
    impl<'de> serde::Deserializer<'de> for Probe<'_> {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: serde::de::Visitor<'de>>(
            self,
            _: V,
        ) -> Result<V::Value, Self::Error> {
            Err(serde::de::Error::custom("probe"))
        }
        fn deserialize_struct<V: serde::de::Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(serde::de::Error::custom("probe"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map enum identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(Probe(&mut fields));
    fields
}

pub(crate) fn nonempty(name: &'static str, kind: &str, xs: &[f64]) -> Result<(), FileError> {
    if xs.is_empty() {
        return Err(FileError::from_core(kind, Error::Empty(name)));
    }
    Ok(())
}

pub(crate) fn plays(kind: &str, thresholds: &[f64]) -> Result<(), FileError> {
    nonempty("thresholds", kind, thresholds)?;
    if thresholds.len() > MAX_PLAYS {
        let e = Error::AtMost("thresholds", MAX_PLAYS, "plays");
        return Err(FileError::from_core(kind, e));
    }
    Ok(())
}

/// Report an optional number when it is present.
fn opt(f: &mut dyn FnMut(&'static str, Field<'_>), name: &'static str, v: Option<f64>) {
    if let Some(v) = v {
        f(name, Field::Number(v));
    }
}

/// An optional field that may be left out but not written as `null`.
pub(crate) fn present<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// Declares the params of a sum of plays: the thresholds, the weights and
/// the affine maps `k`, `g0`, `g1` (optional in the file), then the kind's own
/// fields. `play_args()` gives the first five with their defaults, as the core
/// constructors take them.
macro_rules! play_sum_params {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: $t:ty,)* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            /// Play thresholds (>= 0, strictly increasing), at least one.
            pub thresholds: Vec<f64>,
            /// One weight per threshold.
            pub weights: Vec<f64>,
            /// Weight of the linear term (default 1).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub k: Option<f64>,
            /// Input gain (default 1, non-zero).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub g0: Option<f64>,
            /// Input offset (default 0).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub g1: Option<f64>,
            $($(#[$fm])* pub $f: $t,)*
        }

        impl $name {
            /// Thresholds, weights, `k`, `g0` and `g1`, defaults filled in.
            fn play_args(&self) -> (Vec<f64>, Vec<f64>, f64, f64, f64) {
                (
                    self.thresholds.clone(),
                    self.weights.clone(),
                    self.k.unwrap_or(1.0),
                    self.g0.unwrap_or(1.0),
                    self.g1.unwrap_or(0.0),
                )
            }
        }
    };
}

pub(crate) use play_sum_params;

/// The model-file error of a core check that failed while building `kind`.
pub(crate) fn core(kind: &str) -> impl Fn(Error) -> FileError + '_ {
    move |e| FileError::from_core(kind, e)
}

/// Whether a linear block's optional `"mode"` asks for its inverse
/// (`"forward"`, the default, or `"inverse"`).
pub(crate) fn inverse_mode(mode: Option<&str>) -> crate::error::Result<bool> {
    match mode {
        None | Some("forward") => Ok(false),
        Some("inverse") => Ok(true),
        Some(_) => Err(Error::NotOneOf("mode", "\"forward\" or \"inverse\"")),
    }
}

/// A kind's params that are one plain serde struct (every core kind but the
/// composites): reading them is [`typed`] plus [`PlainParams::check`], and
/// their fields are their serde fields, present ones only, in declaration
/// order (so the declaration is the schema: nothing to list twice).
pub trait PlainParams: Serialize + serde::de::DeserializeOwned {
    /// Checks beyond keys and types that bound the work of building (counts,
    /// shapes); none by default.
    fn check(&self, kind: &str) -> Result<(), FileError> {
        let _ = kind;
        Ok(())
    }
    /// As [`KindParams::build`].
    fn build(&self, kind: &str) -> Result<Model, FileError>;
    /// As [`KindParams::design`].
    fn design(name: &str, args: &[f64]) -> Option<crate::error::Result<Self>> {
        let _ = (name, args);
        None
    }
}

impl<T: PlainParams> KindParams for T {
    fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
        let p: T = typed(kind, raw)?;
        p.check(kind)?;
        Ok(p)
    }

    fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
        let reported = fields::report(self, f);
        debug_assert!(
            reported.is_ok(),
            "a params struct with a field Field cannot carry"
        );
    }

    fn build(&self, kind: &str) -> Result<Model, FileError> {
        PlainParams::build(self, kind)
    }

    fn design(name: &str, args: &[f64]) -> Option<crate::error::Result<Self>> {
        <T as PlainParams>::design(name, args)
    }
}

/// A serde serializer that reports a params struct's present fields as
/// [`Field`]s: numbers, counts, booleans and strings as themselves, sequences
/// of numbers as arrays and of arrays as grids, pairs (fixed-size `[_; 2]`,
/// which serialize as tuples) as pairs or optional pairs.
mod fields {
    use super::Field;
    use alloc::string::{String, ToString};
    use alloc::vec::Vec;
    use core::fmt;
    use serde::ser::{self, Impossible, Serialize};

    /// A value the schema's fields cannot be.
    #[derive(Debug)]
    pub(super) struct Unsupported;

    impl fmt::Display for Unsupported {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a value no model-file field holds")
        }
    }

    impl std::error::Error for Unsupported {}

    impl ser::Error for Unsupported {
        fn custom<T: fmt::Display>(_: T) -> Self {
            Unsupported
        }
    }

    /// One field's value, owned for the moment it is reported.
    pub(super) enum Value {
        Absent,
        Number(f64),
        Count(u64),
        Bool(bool),
        Str(String),
        Array(Vec<f64>),
        Grid(Vec<Vec<f64>>),
        Pair([f64; 2]),
        OptionalPair([Option<f64>; 2]),
        Struct(Vec<(&'static str, Value)>),
    }

    impl Value {
        fn field(&self) -> Option<Field<'_>> {
            Some(match self {
                Value::Absent | Value::Struct(_) => return None,
                Value::Number(x) => Field::Number(*x),
                Value::Count(n) => Field::Count(*n),
                Value::Bool(b) => Field::Bool(*b),
                Value::Str(s) => Field::Str(s),
                Value::Array(xs) => Field::Array(xs),
                Value::Grid(rows) => Field::Grid(rows),
                Value::Pair(p) => Field::Pair(*p),
                Value::OptionalPair(p) => Field::OptionalPair(*p),
            })
        }
    }

    /// Report the present fields of the params struct `p` to `f`.
    pub(super) fn report<T: Serialize>(
        p: &T,
        f: &mut dyn FnMut(&'static str, Field<'_>),
    ) -> Result<(), Unsupported> {
        let Value::Struct(fields) = p.serialize(One)? else {
            return Err(Unsupported);
        };
        for (key, v) in &fields {
            if let Some(field) = v.field() {
                f(key, field);
            }
        }
        Ok(())
    }

    /// The fields of a struct, in declaration order.
    pub(super) struct Members(Vec<(&'static str, Value)>);

    impl ser::SerializeStruct for Members {
        type Ok = Value;
        type Error = Unsupported;

        fn serialize_field<T: Serialize + ?Sized>(
            &mut self,
            key: &'static str,
            value: &T,
        ) -> Result<(), Unsupported> {
            self.0.push((key, value.serialize(One)?));
            Ok(())
        }

        fn end(self) -> Result<Value, Unsupported> {
            Ok(Value::Struct(self.0))
        }
    }

    /// The serializer of one field's value.
    pub(super) struct One;

    /// The elements of a sequence (`tuple`: of a fixed-size pair).
    pub(super) struct Items {
        tuple: bool,
        items: Vec<Value>,
    }

    impl Items {
        fn finish(self) -> Result<Value, Unsupported> {
            let numbers = || {
                self.items.iter().map(|v| match v {
                    Value::Number(x) => Some(*x),
                    _ => None,
                })
            };
            if self.tuple {
                return match (
                    self.items.as_slice(),
                    numbers().collect::<Vec<_>>().as_slice(),
                ) {
                    (_, &[Some(a), Some(b)]) => Ok(Value::Pair([a, b])),
                    ([x, y], &[a, b])
                        if [x, y]
                            .iter()
                            .all(|v| matches!(v, Value::Number(_) | Value::Absent)) =>
                    {
                        Ok(Value::OptionalPair([a, b]))
                    }
                    _ => Err(Unsupported),
                };
            }
            if let Some(xs) = numbers().collect::<Option<Vec<f64>>>() {
                return Ok(Value::Array(xs));
            }
            // a list of counts (input delays) is an array of whole numbers,
            // exact as doubles up to 2^53
            let counts = self.items.iter().map(|v| match v {
                Value::Count(n) if *n <= 1 << 53 => Some(*n as f64),
                _ => None,
            });
            if let Some(xs) = counts.collect::<Option<Vec<f64>>>() {
                return Ok(Value::Array(xs));
            }
            self.items
                .into_iter()
                .map(|v| match v {
                    Value::Array(row) => Ok(row),
                    _ => Err(Unsupported),
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Value::Grid)
        }
    }

    impl ser::SerializeSeq for Items {
        type Ok = Value;
        type Error = Unsupported;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
            self.items.push(v.serialize(One)?);
            Ok(())
        }
        fn end(self) -> Result<Value, Unsupported> {
            self.finish()
        }
    }

    impl ser::SerializeTuple for Items {
        type Ok = Value;
        type Error = Unsupported;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
            ser::SerializeSeq::serialize_element(self, v)
        }
        fn end(self) -> Result<Value, Unsupported> {
            self.finish()
        }
    }

    /// The serializer methods a kind of value has no use for.
    macro_rules! unsupported {
        ($($name:ident($($t:ty),*);)*) => {
            $(fn $name(self, $(_: $t),*) -> Result<Value, Unsupported> {
                Err(Unsupported)
            })*
        };
    }

    impl ser::Serializer for One {
        type Ok = Value;
        type Error = Unsupported;
        type SerializeSeq = Items;
        type SerializeTuple = Items;
        type SerializeTupleStruct = Impossible<Value, Unsupported>;
        type SerializeTupleVariant = Impossible<Value, Unsupported>;
        type SerializeMap = Impossible<Value, Unsupported>;
        type SerializeStruct = Members;
        type SerializeStructVariant = Impossible<Value, Unsupported>;

        fn serialize_bool(self, v: bool) -> Result<Value, Unsupported> {
            Ok(Value::Bool(v))
        }
        fn serialize_u64(self, v: u64) -> Result<Value, Unsupported> {
            Ok(Value::Count(v))
        }
        fn serialize_f64(self, v: f64) -> Result<Value, Unsupported> {
            Ok(Value::Number(v))
        }
        fn serialize_str(self, v: &str) -> Result<Value, Unsupported> {
            Ok(Value::Str(v.to_string()))
        }
        fn serialize_none(self) -> Result<Value, Unsupported> {
            Ok(Value::Absent)
        }
        fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<Value, Unsupported> {
            v.serialize(self)
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            v: &T,
        ) -> Result<Value, Unsupported> {
            v.serialize(self)
        }
        fn serialize_seq(self, len: Option<usize>) -> Result<Items, Unsupported> {
            let items = Vec::with_capacity(len.unwrap_or(0));
            Ok(Items {
                tuple: false,
                items,
            })
        }
        fn serialize_tuple(self, len: usize) -> Result<Items, Unsupported> {
            let items = Vec::with_capacity(len);
            Ok(Items { tuple: true, items })
        }

        unsupported! {
            serialize_i8(i8); serialize_i16(i16); serialize_i32(i32); serialize_i64(i64);
            serialize_u8(u8); serialize_u16(u16); serialize_u32(u32); serialize_f32(f32);
            serialize_char(char); serialize_bytes(&[u8]); serialize_unit();
            serialize_unit_struct(&'static str);
            serialize_unit_variant(&'static str, u32, &'static str);
        }

        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Value, Unsupported> {
            Err(Unsupported)
        }
        fn serialize_tuple_struct(
            self,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleStruct, Unsupported> {
            Err(Unsupported)
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Unsupported> {
            Err(Unsupported)
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
            Err(Unsupported)
        }
        fn serialize_struct(self, _: &'static str, len: usize) -> Result<Members, Unsupported> {
            Ok(Members(Vec::with_capacity(len)))
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Unsupported> {
            Err(Unsupported)
        }
    }
}
