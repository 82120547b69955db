//! Model files from Python: the core's one reader (`hystcomp::model_file`)
//! turned into Python values. Nothing here knows a kind's keys: typed params
//! come out of the core as a list of fields, and the params of a kind the core
//! does not run (the Python package's composites) become plain Python values,
//! with every nested model of a core kind read by the core in turn.
use hystcomp::model_file::{self, Field, FileError, Kind, Params};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyAttributeError;

use crate::errors::ParameterError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;

pyo3::import_exception!(hystcomp._errors, ModelFileError);

/// The Python exception for a model file that could not be read, with the
/// parameter at fault as `.parameter`.
pub fn file_error(py: Python<'_>, e: FileError) -> PyErr {
    let err = ModelFileError::new_err(e.message);
    let _ = err.value(py).setattr("parameter", e.parameter);
    err
}

/// The core model a model file's text holds, read and checked by the core:
/// value errors as the core's `ParameterError`, file errors as
/// `ModelFileError`.
pub fn load_model(py: Python<'_>, data: &[u8]) -> PyResult<model_file::Model> {
    model_file::load(data).map_err(|e| match e.core {
        Some(core) => crate::errors::to_py(core),
        None => file_error(py, e),
    })
}

/// The class of envelopes the core has read (`hystcomp.io._model.Checked`).
fn checked_class(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    py.import("hystcomp.io._model")?
        .getattr("Checked")
        .map_err(|_| PyAttributeError::new_err("hystcomp.io._model.Checked is missing"))
}

fn field<'py>(py: Python<'py>, f: Field<'_>) -> PyResult<Bound<'py, PyAny>> {
    Ok(match f {
        Field::Number(x) => x.into_bound_py_any(py)?,
        Field::Count(n) => n.into_bound_py_any(py)?,
        Field::Bool(b) => b.into_bound_py_any(py)?,
        Field::Str(s) => s.into_bound_py_any(py)?,
        Field::Array(xs) => PyArray1::from_slice(py, xs).into_any(),
        Field::Grid(rows) => {
            // the core's reader refuses a grid whose rows differ in length
            let (n, cols) = (rows.len(), rows.first().map_or(0, Vec::len));
            if rows.iter().any(|r| r.len() != cols) {
                return Err(ParameterError::new_err(
                    "grid: expected rows of one length (a matrix)",
                ));
            }
            let a = PyArray2::<f64>::zeros(py, [n, cols], false);
            {
                // Freshly made, so nobody else holds it.
                let mut w = a.readwrite();
                let flat = w.as_slice_mut().expect("a new array is contiguous");
                for (dst, row) in flat.chunks_exact_mut(cols.max(1)).zip(rows) {
                    dst.copy_from_slice(row);
                }
            }
            a.into_any()
        }
        Field::Pair(p) => PyList::new(py, p)?.into_any(),
        Field::OptionalPair(p) => PyList::new(py, p)?.into_any(),
        Field::Model(kind, params, meta) => {
            checked(py, kind.name(), params_dict(py, params)?, meta)?
        }
        Field::Models(list, metas) => {
            let out = PyList::empty(py);
            for (p, meta) in list.iter().zip(metas) {
                out.append(checked(
                    py,
                    p.kind().name(),
                    params_dict(py, p)?,
                    meta.as_ref(),
                )?)?;
            }
            out.into_any()
        }
    })
}

fn params_dict<'py>(py: Python<'py>, p: &Params) -> PyResult<Bound<'py, PyAny>> {
    let d = PyDict::new(py);
    let mut err = None;
    p.fields(&mut |name, f| {
        if err.is_none() {
            if let Err(e) = field(py, f).and_then(|v| d.set_item(name, v)) {
                err = Some(e);
            }
        }
    });
    match err {
        Some(e) => Err(e),
        None => Ok(d.into_any()),
    }
}

fn checked<'py>(
    py: Python<'py>,
    kind: &str,
    params: Bound<'py, PyAny>,
    meta: Option<&model_file::Meta>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = PyDict::new(py);
    d.set_item("schema", model_file::SCHEMA)?;
    d.set_item("kind", kind)?;
    d.set_item("params", params)?;
    if let Some(m) = meta {
        let json = py.import("json")?;
        d.set_item("meta", json.call_method1("loads", (m.to_json(),))?)?;
    }
    checked_class(py)?.call1((d,))
}

/// One model's envelope (the whole file, or a model nested in a composite).
fn model<'py>(py: Python<'py>, text: &str, what: &'static str) -> PyResult<Bound<'py, PyAny>> {
    let env = model_file::envelope(text, what).map_err(|e| file_error(py, e))?;
    let params = match Params::decode(&env).map_err(|e| file_error(py, e))? {
        Some(p) => {
            model_file::check_meta(env.meta.as_ref(), &p).map_err(|e| file_error(py, e))?;
            params_dict(py, &p)?
        }
        None => value(py, env.params.get())?,
    };
    checked(py, &env.kind, params, env.meta.as_ref())
}

/// Any JSON value of a composite's params: an object that is a model's
/// envelope is read as a model; other values become Python values.
fn value<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    if model_file::is_object(text) {
        let members = model_file::members(text, "params").map_err(|e| file_error(py, e))?;
        if members.is_envelope() {
            return model(py, text, "model");
        }
        let d = PyDict::new(py);
        for (k, raw) in &members.0 {
            d.set_item(k, value(py, raw.get())?)?;
        }
        return Ok(d.into_any());
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let strings = Strings::default();
    let v = Plain {
        py,
        strings: &strings,
    }
    .deserialize(&mut de)
    .and_then(|v| de.end().map(|()| v))
    .map_err(|e| file_error(py, json_failure(&e)))?;
    Ok(v)
}

fn json_failure(e: &serde_json::Error) -> FileError {
    // A syntax error, or a duplicated key inside an array's objects.
    FileError::parse("json", model_file::json_error(e))
}

/// A JSON value that is not an object, as a Python value (objects inside
/// arrays become plain dicts, duplicated keys refused).
struct Plain<'a, 'py> {
    py: Python<'py>,
    strings: &'a Strings<'py>,
}

/// Short strings already made, so that a hostile list of millions of short
/// strings costs one Python object per distinct string (capped).
type Strings<'py> = std::cell::RefCell<std::collections::HashMap<Box<str>, Bound<'py, PyAny>>>;

/// Strings up to this many bytes are shared; at most this many are kept.
const SHARED_LEN: usize = 8;
const SHARED_MAX: usize = 1 << 20;

impl<'de, 'py> DeserializeSeed<'de> for Plain<'_, 'py> {
    type Value = Bound<'py, PyAny>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

/// An element of a list: a number exactly representable as a float, or any
/// other value.
enum Elem<'py> {
    Number(f64),
    Other(Bound<'py, PyAny>),
}

impl<'py> Elem<'py> {
    fn into_py(self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self {
            Elem::Number(x) => x.into_bound_py_any(py),
            Elem::Other(o) => Ok(o),
        }
    }
}

/// Reads one element of a list as an [`Elem`].
struct Item<'a, 'py> {
    py: Python<'py>,
    strings: &'a Strings<'py>,
}

impl<'de, 'py> DeserializeSeed<'de> for Item<'_, 'py> {
    type Value = Elem<'py>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'a, 'py> Item<'a, 'py> {
    /// The plain reader, for the values an [`Elem`] keeps as objects.
    fn plain(&self) -> Plain<'a, 'py> {
        Plain {
            py: self.py,
            strings: self.strings,
        }
    }
}

/// Integers up to 2^53 are exact as floats.
const EXACT: u64 = 1 << 53;

impl<'de, 'py> Visitor<'de> for Item<'_, 'py> {
    type Value = Elem<'py>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        self.plain().visit_bool(v).map(Elem::Other)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        if v.unsigned_abs() <= EXACT {
            Ok(Elem::Number(v as f64))
        } else {
            self.plain().visit_i64(v).map(Elem::Other)
        }
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        if v <= EXACT {
            Ok(Elem::Number(v as f64))
        } else {
            self.plain().visit_u64(v).map(Elem::Other)
        }
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        if !v.is_finite() {
            return Err(E::custom("non-finite number"));
        }
        Ok(Elem::Number(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        self.plain().visit_str(v).map(Elem::Other)
    }
    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        self.plain().visit_unit().map(Elem::Other)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
        self.plain().visit_seq(seq).map(Elem::Other)
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
        self.plain().visit_map(map).map(Elem::Other)
    }
}

fn py_err<E: de::Error>(e: PyErr) -> E {
    E::custom(e.to_string())
}

impl<'de, 'py> Visitor<'de> for Plain<'_, 'py> {
    type Value = Bound<'py, PyAny>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        v.into_bound_py_any(self.py).map_err(py_err)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        v.into_bound_py_any(self.py).map_err(py_err)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        v.into_bound_py_any(self.py).map_err(py_err)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        if !v.is_finite() {
            return Err(E::custom("non-finite number"));
        }
        v.into_bound_py_any(self.py).map_err(py_err)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        if v.len() > SHARED_LEN {
            return v.into_bound_py_any(self.py).map_err(py_err);
        }
        let mut cache = self.strings.borrow_mut();
        if let Some(o) = cache.get(v) {
            return Ok(o.clone());
        }
        let o = v.into_bound_py_any(self.py).map_err(py_err)?;
        if cache.len() < SHARED_MAX {
            cache.insert(v.into(), o.clone());
        }
        Ok(o)
    }
    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(self.py.None().into_bound(self.py))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        // A list of numbers becomes a float64 array (8 bytes a number, where a
        // list of Python floats takes 32): a hostile 64 MiB file of numbers
        // then costs what it weighs. Any other element makes it a list.
        let mut numbers: Vec<f64> = Vec::new();
        let mut list: Option<Bound<'py, PyList>> = None;
        while let Some(v) = seq.next_element_seed(Item {
            py: self.py,
            strings: self.strings,
        })? {
            match (&list, v) {
                (None, Elem::Number(x)) => numbers.push(x),
                (None, other) => {
                    let l = PyList::empty(self.py);
                    for x in numbers.drain(..) {
                        l.append(x).map_err(py_err)?;
                    }
                    l.append(other.into_py(self.py).map_err(py_err)?)
                        .map_err(py_err)?;
                    list = Some(l);
                }
                (Some(l), other) => {
                    l.append(other.into_py(self.py).map_err(py_err)?)
                        .map_err(py_err)?;
                }
            }
        }
        Ok(match list {
            Some(l) => l.into_any(),
            None if numbers.is_empty() => PyList::empty(self.py).into_any(),
            None => PyArray1::from_vec(self.py, numbers).into_any(),
        })
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let d = PyDict::new(self.py);
        while let Some(k) = map.next_key::<String>()? {
            if d.contains(&k).map_err(py_err)? {
                return Err(de::Error::custom(format_args!("duplicated key {k:?}")));
            }
            let v = map.next_value_seed(Plain {
                py: self.py,
                strings: self.strings,
            })?;
            d.set_item(k, v).map_err(py_err)?;
        }
        Ok(d.into_any())
    }
}

/// Read a model file's bytes with the core's reader (limits, strict JSON,
/// envelope, typed params of core kinds) into a `hystcomp.io._model.Checked`
/// envelope: params of core kinds as their fields (arrays as numpy arrays),
/// params of other kinds as Python values with nested models read likewise.
#[pyfunction]
pub fn read_model<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyAny>> {
    model_file::check_limits(data).map_err(|e| file_error(py, e))?;
    let text = model_file::text(data).map_err(|e| file_error(py, e))?;
    model(py, text, "model")
}

/// The params of a core kind's named design (a biquad's `"notch"`) from its
/// numeric arguments, as the dict of fields a model file of it holds: the
/// one binding every design needs (the Python class passes the dict to its
/// constructor). Value errors raise the core's `ParameterError`.
#[pyfunction]
pub fn design<'py>(
    py: Python<'py>,
    kind: &str,
    name: &str,
    args: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    match Params::design(Kind::from_name(kind), name, &args) {
        Some(Ok(p)) => params_dict(py, &p),
        Some(Err(e)) => Err(crate::errors::to_py(e)),
        None => Err(crate::errors::ParameterError::new_err(format!(
            "name: the core has no design {name:?} of kind {kind:?} taking {} arguments",
            args.len()
        ))),
    }
}

/// Register the reader, its limits, the registry of kinds and their designs.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_model, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add("MODEL_SCHEMA", model_file::SCHEMA)?;
    m.add("MODEL_MAX_BYTES", model_file::MAX_BYTES)?;
    m.add("MODEL_MAX_STRUCTURES", model_file::MAX_STRUCTURES)?;
    m.add("MODEL_MAX_DEPTH", model_file::MAX_DEPTH)?;
    let kinds: Vec<(&str, u32)> = Kind::ALL.iter().map(|k| (k.name(), k.number())).collect();
    m.add("MODEL_KINDS", kinds)?;
    Ok(())
}
