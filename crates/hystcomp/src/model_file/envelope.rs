//! The `{"schema", "kind", "params", "meta"}` envelope of a model, read from
//! raw JSON text: keys checked (none unknown, none missing, none duplicated),
//! the schema version checked, the params kept as raw text for the kind's
//! typed reader.
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use core::fmt;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde_json::value::RawValue;

use super::error::FileError;
use super::meta::Meta;
use super::SCHEMA;

/// The envelope of one model (the whole file, or a model nested in another).
#[derive(Debug, Clone)]
pub struct Envelope<'a> {
    /// The `"kind"` field.
    pub kind: String,
    /// The `"params"` field, as raw JSON text (an object).
    pub params: &'a RawValue,
    /// The optional `"meta"` block.
    pub meta: Option<Meta>,
}

/// The members of a JSON object as raw text, in file order; a duplicated key,
/// or anything but an object, is refused.
pub struct Members<'a>(pub Vec<(String, &'a RawValue)>);

impl Members<'_> {
    /// True when the keys are those of a model's envelope (schema, kind and
    /// params, and optionally meta), so that a binding reading a composite's
    /// params knows a nested model when it meets one.
    pub fn is_envelope(&self) -> bool {
        let has = |k: &str| self.0.iter().any(|(key, _)| key == k);
        has("schema")
            && has("kind")
            && has("params")
            && self
                .0
                .iter()
                .all(|(k, _)| matches!(k.as_str(), "schema" | "kind" | "params" | "meta"))
    }
}

struct MembersVisitor;

impl<'de> Visitor<'de> for MembersVisitor {
    type Value = Members<'de>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a dict (JSON object)")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Members<'de>, A::Error> {
        let mut v: Vec<(String, &'de RawValue)> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if v.iter().any(|(k, _)| *k == key) {
                return Err(de::Error::custom(format_args!("duplicated key {key:?}")));
            }
            let raw: &'de RawValue = map.next_value()?;
            v.push((key, raw));
        }
        Ok(Members(v))
    }
}

impl<'de> serde::Deserialize<'de> for Members<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(MembersVisitor)
    }
}

/// What a JSON text holds, in the words of both bindings' users.
pub(crate) fn json_type(text: &str) -> &'static str {
    match text.trim_start().as_bytes().first() {
        Some(b'{') => "a dict (JSON object)",
        Some(b'[') => "a list (JSON array)",
        Some(b'"') => "a string",
        Some(b't') | Some(b'f') => "a boolean",
        Some(b'n') => "null",
        Some(_) => "a number",
        None => "nothing",
    }
}

/// True when `text` (raw JSON) is an object.
pub fn is_object(text: &str) -> bool {
    text.trim_start().starts_with('{')
}

/// Parse `text` as a JSON object of raw members. `what` names it in errors.
pub fn members<'a>(text: &'a str, what: &'static str) -> Result<Members<'a>, FileError> {
    // serde_json refuses NaN, Infinity and numbers beyond double range, and
    // anything after the value.
    let trimmed = text.trim_start();
    if trimmed.is_empty() {
        return Err(FileError::parse(
            "json",
            "not valid JSON: the text is empty".to_string(),
        ));
    }
    let parsed: Result<Members<'a>, serde_json::Error> = serde_json::from_str(text);
    match parsed {
        Ok(m) => Ok(m),
        Err(e) if e.is_data() && !is_object(text) && valid_json(text) => Err(FileError::parse(
            what,
            format!(
                "{what}: expected a dict (JSON object) with schema, kind and params, got {}",
                json_type(text)
            ),
        )),
        Err(e) if e.is_data() => Err(FileError::parse("json", format!("{what}: {e}"))),
        Err(e) => Err(FileError::parse("json", json_error(&e))),
    }
}

/// True when `text` is one well-formed JSON value (of any type).
fn valid_json(text: &str) -> bool {
    serde_json::from_str::<de::IgnoredAny>(text).is_ok()
}

/// A serde_json syntax error in the words of a model-file reader.
pub fn json_error(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    if msg.contains("number out of range") {
        format!(
            "a number is beyond float range (not allowed in a model file; \
             NaN and infinity are non-finite and not JSON): {msg}"
        )
    } else if msg.starts_with("expected value") && msg.contains("column") {
        format!(
            "not valid JSON (NaN, Infinity and other non-finite numbers are not allowed): {msg}"
        )
    } else {
        format!("not valid JSON: {msg}")
    }
}

/// Read the envelope of a model from its raw JSON text.
pub fn envelope<'a>(text: &'a str, what: &'static str) -> Result<Envelope<'a>, FileError> {
    let Members(members) = members(text, what)?;
    let mut schema = None;
    let mut kind = None;
    let mut params = None;
    let mut meta = None;
    let mut unknown: Vec<&str> = Vec::new();
    for (key, raw) in &members {
        match key.as_str() {
            "schema" => schema = Some(*raw),
            "kind" => kind = Some(*raw),
            "params" => params = Some(*raw),
            "meta" => meta = Some(*raw),
            other => unknown.push(other),
        }
    }
    if !unknown.is_empty() {
        return Err(FileError::parse(
            what,
            format!("{what}: unknown top-level key(s) {unknown:?}; expected schema, kind, params (and meta)"),
        ));
    }
    for (name, field) in [("schema", schema), ("kind", kind), ("params", params)] {
        if field.is_none() {
            return Err(FileError::parse(
                static_field(name),
                format!("{what}: missing field '{name}'"),
            ));
        }
    }
    let (schema, kind, params) = (schema.unwrap(), kind.unwrap(), params.unwrap());
    match serde_json::from_str::<u64>(schema.get()) {
        Ok(SCHEMA) if !schema.get().contains(['.', 'e', 'E']) => {}
        _ => {
            return Err(FileError::parse(
                "schema",
                format!("schema: expected {SCHEMA}, got {}", short(schema.get())),
            ))
        }
    }
    let kind: String = serde_json::from_str(kind.get()).map_err(|_| {
        FileError::parse(
            "kind",
            format!("kind: expected a string, got {}", json_type(kind.get())),
        )
    })?;
    if !is_object(params.get()) {
        return Err(FileError::parse(
            "params",
            format!(
                "params: expected a dict (JSON object), got {}",
                json_type(params.get())
            ),
        ));
    }
    let meta = match meta {
        None => None,
        Some(raw) => Some(Meta::read(raw.get())?),
    };
    Ok(Envelope { kind, params, meta })
}

/// The first 40 characters of a raw value, for messages.
pub(crate) fn short(text: &str) -> &str {
    let t = text.trim();
    match t.char_indices().nth(40) {
        Some((i, _)) => &t[..i],
        None => t,
    }
}

fn static_field(name: &str) -> &'static str {
    match name {
        "schema" => "schema",
        "kind" => "kind",
        _ => "params",
    }
}
