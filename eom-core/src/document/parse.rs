//! Reading a document: JSON text to a typed document, every problem named by a JSON pointer.
//!
//! serde stops at the first problem. An analyst who sent a document with a misspelt field, a
//! mass written as a string and a negative length wants to hear of all three at once, so
//! [`parse_document`] goes on past each problem, which it reads as a typed
//! [`ReadError`]: an unknown field is dropped, a missing one
//! stood in for, an array too long shortened, a value of the wrong type replaced by a placeholder
//! of the type the reading expected, and the document is read again (until [`MAX_PROBLEMS`] are
//! found). Once it reads, the document's own
//! checks ([`Checked`]) run on it and their problems are added — except those at a placeholder,
//! which are the placeholder's, not the user's. A syntax error (not JSON at all) is reported alone,
//! with its line and column.
//!
//! serde's internally tagged enums (a slosh entry's `"type"`) lose the path inside the entry;
//! such an entry reads its variant itself and reports the inner path through [`nested`](crate::document::read::nested). A text
//! that is not JSON is reported alone, before any field is read.

use crate::document::damping::DAMPING_EXPECTED;
use crate::document::problems::{FieldError, InvalidDocument};
use crate::document::profile::PROFILE_EXPECTED;
use crate::document::read::{ReadError, ValueDeserializer, pointer_of};
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

/// Reads a whole number ≥ 0 written as an integer or as a number without a fraction: JSON Schema
/// calls `484` and `484.0` both integers, and a client's encoder may write either (Python's
/// `json.dumps(n / 2)`). Anything else is refused with serde's own kind of message.
pub fn whole<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: TryFrom<u64>,
{
    d.deserialize_any(Whole(std::marker::PhantomData))
}

/// [`whole`] for an optional field (`null` is absent).
pub(crate) fn whole_opt<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: TryFrom<u64>,
{
    struct Opt<T>(std::marker::PhantomData<T>);
    impl<'de, T: TryFrom<u64>> serde::de::Visitor<'de> for Opt<T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(WHOLE)
        }
        fn visit_none<E: serde::de::Error>(self) -> Result<Option<T>, E> {
            Ok(None)
        }
        fn visit_unit<E: serde::de::Error>(self) -> Result<Option<T>, E> {
            Ok(None)
        }
        fn visit_some<D2: serde::Deserializer<'de>>(self, d: D2) -> Result<Option<T>, D2::Error> {
            whole(d).map(Some)
        }
    }
    d.deserialize_option(Opt(std::marker::PhantomData))
}

/// What [`whole`] expects (its first letter makes [`placeholder`] stand a `1` in for a wrong one).
const WHOLE: &str = "unsigned integer (a whole number ≥ 0)";

struct Whole<T>(std::marker::PhantomData<T>);

impl<'de, T: TryFrom<u64>> serde::de::Visitor<'de> for Whole<T> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(WHOLE)
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<T, E> {
        T::try_from(v).map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<T, E> {
        match u64::try_from(v) {
            Ok(v) => self.visit_u64(v),
            Err(_) => Err(E::invalid_value(serde::de::Unexpected::Signed(v), &self)),
        }
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<T, E> {
        // Below 2^64 and without a fraction: exactly a u64.
        if (0.0..18_446_744_073_709_551_616.0).contains(&v) && v.fract() == 0.0 {
            self.visit_u64(v as u64)
        } else {
            Err(E::invalid_value(serde::de::Unexpected::Float(v), &self))
        }
    }
}

/// Most problems collected from one document before giving up on going further.
pub const MAX_PROBLEMS: usize = 64;

/// A document's own checks (the values, once the types are right): every problem, named.
pub trait Checked {
    /// Every problem of the document's values; empty when it is valid.
    fn problems(&self) -> Vec<FieldError>;
}

/// At most this many readings of one document while going on past its problems (each drops a
/// field, stands a value in, or shortens an array).
const MAX_READINGS: usize = 4 * MAX_PROBLEMS;

/// One reading error as the pointer of the field at fault and a message a person can read.
fn describe(e: serde_path_to_error::Error<ReadError>) -> (FieldError, ReadError) {
    let mut pointer = pointer_of(e.path());
    let mut error = e.into_inner();
    while let ReadError::Nested {
        pointer: inner,
        error: nested,
    } = error
    {
        pointer.push_str(&inner);
        error = *nested;
    }
    // A member's problem names the member, not the object it is missing from or unknown in
    // (the path of an unknown one already ends at it: serde_path_to_error saw its key).
    if let ReadError::UnknownField { field, .. } | ReadError::MissingField(field) = &error {
        let member = format!("/{}", field.replace('~', "~0").replace('/', "~1"));
        if !pointer.ends_with(&member) {
            pointer.push_str(&member);
        }
    }
    let problem = FieldError {
        pointer,
        message: error.to_string(),
    };
    (problem, error)
}

/// A value of the type a reading expected, to read on past a wrong one (`tried` times stood in
/// before at the same field); `None` when `expected` names no type a placeholder can stand for
/// (then collecting stops there).
fn placeholder(expected: &str, tried: usize) -> Option<Value> {
    if expected == DAMPING_EXPECTED {
        return Some(Value::from(0.0));
    }
    if expected == PROFILE_EXPECTED {
        // A profile: a scalar one, then (tried again) a vector one.
        return Some(if tried == 0 {
            Value::from(1.0)
        } else {
            Value::from(vec![1.0; 3])
        });
    }
    if let Some(n) = expected
        .strip_prefix("an array of length ")
        .or_else(|| expected.strip_prefix("a tuple of size "))
        .and_then(|n| n.trim().parse::<usize>().ok())
    {
        return Some(Value::from(vec![1.0; n]));
    }
    match expected {
        e if e.starts_with("f64") || e.starts_with("f32") => Some(Value::from(1.0)),
        e if e.starts_with('u') || e.starts_with('i') => Some(Value::from(1)),
        e if e.starts_with("a boolean") => Some(Value::from(true)),
        e if e.starts_with("a string") => Some(Value::from("")),
        e if e.starts_with("a sequence") => Some(Value::Array(Vec::new())),
        e if e.starts_with("struct ") || e.starts_with("a map") => Some(Value::Object(Map::new())),
        _ => None,
    }
}

/// The repair that lets a document read on past `error` at `pointer`: drop an unknown member,
/// stand `null` in for a missing one (whose type the next reading names), shorten an array too
/// long, or stand a value of the expected type in for a wrong one. False when there is none.
fn repair(value: &mut Value, pointer: &str, error: &ReadError, tried: usize) -> bool {
    match error {
        ReadError::UnknownField { .. } => remove_at(value, pointer),
        ReadError::MissingField(_) => insert_at(value, pointer, Value::Null),
        ReadError::TooLong { max, .. } => {
            match value.pointer_mut(pointer).and_then(Value::as_array_mut) {
                Some(items) => {
                    items.truncate(*max);
                    true
                }
                None => false,
            }
        }
        ReadError::UnknownVariant { expected, .. } if tried < 2 => match expected.first() {
            Some(first) => replace_at(value, pointer, Value::from(first.as_str())),
            None => false,
        },
        ReadError::InvalidType { expected, .. }
        | ReadError::InvalidValue { expected, .. }
        | ReadError::InvalidLength { expected, .. }
            if tried < 2 =>
        {
            match placeholder(expected, tried) {
                Some(p) => replace_at(value, pointer, p),
                None => false,
            }
        }
        _ => false,
    }
}

/// Replaces the value at `pointer` (`false` if there is none).
fn replace_at(value: &mut Value, pointer: &str, with: Value) -> bool {
    match value.pointer_mut(pointer) {
        Some(slot) => {
            *slot = with;
            true
        }
        None => false,
    }
}

/// The parent object of the member at `pointer`, and the member's key.
fn parent_of<'v>(
    value: &'v mut Value,
    pointer: &str,
) -> Option<(&'v mut Map<String, Value>, String)> {
    let (parent, key) = pointer.rsplit_once('/')?;
    let key = key.replace("~1", "/").replace("~0", "~");
    Some((value.pointer_mut(parent)?.as_object_mut()?, key))
}

/// Removes the member at `pointer` of an object (`false` if there is none).
fn remove_at(value: &mut Value, pointer: &str) -> bool {
    parent_of(value, pointer).is_some_and(|(object, key)| object.remove(&key).is_some())
}

/// Adds the member at `pointer` to its object (`false` if there is no such object).
fn insert_at(value: &mut Value, pointer: &str, member: Value) -> bool {
    parent_of(value, pointer).is_some_and(|(object, key)| object.insert(key, member).is_none())
}

/// Reads the text as JSON: a text that is not JSON is one problem, at the field where it
/// stopped being JSON, with serde_json's line and column.
fn read_json(json: &str) -> Result<Value, InvalidDocument> {
    let mut de = serde_json::Deserializer::from_str(json);
    let value = serde_path_to_error::deserialize::<_, Value>(&mut de).map_err(|e| {
        InvalidDocument::single(pointer_of(e.path()), format!("not JSON: {}", e.inner()))
    })?;
    de.end()
        .map_err(|e| InvalidDocument::single("", format!("not JSON: {e}")))?;
    Ok(value)
}

/// Whether `pointer` is `at` or lies below it.
fn within(pointer: &str, at: &str) -> bool {
    pointer == at
        || pointer
            .strip_prefix(at)
            .is_some_and(|rest| rest.starts_with('/'))
}

/// Parses a JSON document strictly into `T`, naming every problem by its field: unknown fields,
/// missing ones and wrong types all at once, and, when those are all, the document's own checks
/// too (see the module documentation). A text that is not JSON is one problem, with its line and
/// column, whatever else is wrong with it.
pub fn parse_document<T: DeserializeOwned + Checked>(json: &str) -> Result<T, InvalidDocument> {
    // The common case in one streaming pass.
    let mut de = serde_json::Deserializer::from_str(json);
    if let Ok(document) = T::deserialize(&mut de)
        && de.end().is_ok()
    {
        return Ok(document);
    }
    let mut value = read_json(json)?;
    let mut problems: Vec<FieldError> = Vec::new();
    // Pointers given a value to read on with, and how many placeholders each was given.
    let mut patched: Vec<(String, usize)> = Vec::new();
    for _ in 0..MAX_READINGS {
        if problems.len() >= MAX_PROBLEMS {
            break;
        }
        let (problem, error) =
            match serde_path_to_error::deserialize::<_, T>(ValueDeserializer(&value)) {
                Ok(document) if problems.is_empty() => return Ok(document),
                Ok(document) => {
                    let own = document
                        .problems()
                        .into_iter()
                        .filter(|p| !patched.iter().any(|(at, _)| within(&p.pointer, at)));
                    problems.extend(own);
                    break;
                }
                Err(e) => describe(e),
            };
        let at = patched.iter().position(|(at, _)| *at == problem.pointer);
        let tried = at.map_or(0, |i| patched[i].1);
        // A problem at or below a value stood in is the stand-in's; report the user's only.
        if !patched.iter().any(|(at, _)| within(&problem.pointer, at)) {
            problems.push(problem.clone());
        }
        if !repair(&mut value, &problem.pointer, &error, tried) {
            break;
        }
        let placed = usize::from(!matches!(error, ReadError::MissingField(_)));
        match (at, &error) {
            (Some(i), _) => patched[i].1 += placed,
            (None, ReadError::UnknownField { .. } | ReadError::TooLong { .. }) => {}
            // The variant stood in asks for members of its own: its entry is the stand-in's.
            (None, ReadError::UnknownVariant { .. }) => {
                let entry = problem
                    .pointer
                    .rsplit_once('/')
                    .map_or("", |(entry, _)| entry);
                patched.push((entry.to_string(), placed));
            }
            (None, _) => patched.push((problem.pointer, placed)),
        }
    }
    Err(InvalidDocument { errors: problems })
}

#[cfg(test)]
mod tests {
    use crate::document::problems::Number;
    use crate::document::problems::Problems;

    /// A number in a message is short at every magnitude, and exact (it reads back the same).
    #[test]
    fn numbers_in_messages_are_short_and_exact() {
        for (v, shown) in [
            (0.5, "0.5"),
            (1500.0, "1500"),
            (-0.5, "-0.5"),
            (0.0, "0"),
            (5e-324, "5e-324"),
            (-1e300, "-1e300"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Number(v).to_string(), shown);
            assert_eq!(shown.parse::<f64>().unwrap(), v);
        }
        let mut p = Problems::default();
        p.positive("/slosh/0/length", -1e300);
        assert_eq!(p.0[0].message, "must be a finite number > 0, found -1e300");
    }

    /// A count written `2.0` is the count 2 (JSON Schema calls it an integer); `2.5`, `-1` and
    /// a count as a string are refused at the field, and the rest of the document still read.
    #[test]
    fn counts_are_whole_numbers_however_written() {
        use crate::document::tank::TankDocument;
        let tank = |modes: &str| {
            crate::bundled::TANK_SPHERE.replacen("\"modes\": 3", &format!("\"modes\": {modes}"), 1)
        };
        assert!(
            tank("3").contains("\"modes\": 3"),
            "the bundled tank has 3 modes"
        );
        assert_eq!(TankDocument::from_json(&tank("2.0")).unwrap().modes, 2);
        for bad in ["2.5", "-1", "\"2\"", "1e30"] {
            let e = TankDocument::from_json(&tank(bad)).unwrap_err();
            assert_eq!(e.errors[0].pointer, "/modes", "{bad}: {e}");
        }
        let campaign: serde_json::Value =
            serde_json::from_str(crate::bundled::CAMPAIGN_CLOSED_LOOP).unwrap();
        let mut c = campaign.clone();
        c["runs"] = serde_json::json!(20.0);
        c["seed"] = serde_json::json!(7.0);
        let doc = crate::analysis::campaign::CampaignDocument::from_json(&c.to_string()).unwrap();
        assert_eq!((doc.runs, doc.seed), (20, 7));
    }
}
