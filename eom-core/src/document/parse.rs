//! Reading a document: JSON text to a typed document, every problem named by a JSON pointer.
//!
//! serde stops at the first problem. An analyst who sent a document with a misspelt field, a
//! mass written as a string and a negative length wants to hear of all three at once, so
//! [`parse_document`] goes on past each problem: an unknown field is dropped, a value of the wrong
//! type is replaced by a placeholder of the right one (read from serde's "expected …"), and the
//! document is read again (at most [`MAX_PROBLEMS`] times). Once it reads, the document's own
//! checks ([`Checked`]) run on it and their problems are added — except those at a placeholder,
//! which are the placeholder's, not the user's. A syntax error (not JSON at all) is reported alone,
//! with its line and column.
//!
//! serde's internally tagged enums (a slosh entry's `"type"`) lose the path inside the entry;
//! such an entry reads its variant itself and reports the inner path through [`nested`].

use crate::document::problems::{FieldError, InvalidDocument};
use serde::de::DeserializeOwned;
use serde_json::Value;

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
pub fn whole_opt<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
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

/// Marks an error raised inside a nested value whose path serde loses: the inner pointer is
/// carried in the message, between two of these, and [`parse_document`] puts it back.
const NESTED: char = '\u{1}';

/// An error for a value read inside an entry (e.g. a slosh entry's variant) at the inner
/// `pointer`, which [`parse_document`] appends to the entry's own.
pub fn nested<E: serde::de::Error>(pointer: &str, message: impl std::fmt::Display) -> E {
    E::custom(format!("{NESTED}{pointer}{NESTED}{message}"))
}

/// Reads `value` as a `T` with the path of any error kept (for an entry that reads its own
/// variant: see [`nested`]).
pub fn read_nested<T: DeserializeOwned, E: serde::de::Error>(value: Value) -> Result<T, E> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let pointer = pointer_of(e.path());
        nested(&pointer, e.into_inner())
    })
}

/// Converts serde_path_to_error's path (`slosh[1].length`) to a JSON pointer (`/slosh/1/length`).
fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        out.push('/');
        match segment {
            Segment::Seq { index } => out.push_str(&index.to_string()),
            Segment::Map { key } => out.push_str(&key.replace('~', "~0").replace('/', "~1")),
            Segment::Enum { variant } => out.push_str(variant),
            Segment::Unknown => out.push('?'),
        }
    }
    out
}

/// One deserialisation error as a pointer and a message a person can read.
fn describe(e: serde_path_to_error::Error<serde_json::Error>) -> FieldError {
    let mut pointer = pointer_of(e.path());
    let mut message = e.into_inner().to_string();
    // Strip serde_json's " at line L column C": the pointer says where.
    if let Some(i) = message.find(" at line ") {
        message.truncate(i);
    }
    if let Some(rest) = message.strip_prefix(NESTED)
        && let Some((inner, text)) = rest.split_once(NESTED)
    {
        pointer.push_str(inner);
        message = text.to_string();
    }
    // serde's "unknown field `x`" points at the parent; name the field itself.
    if let Some(rest) = message.strip_prefix("unknown field `")
        && let Some(end) = rest.find('`')
    {
        let field = &rest[..end];
        if !pointer.ends_with(&format!("/{field}")) {
            pointer = format!("{pointer}/{field}");
        }
    }
    if let Some(rest) = message.strip_prefix("missing field `")
        && let Some(end) = rest.find('`')
    {
        pointer = format!("{pointer}/{}", &rest[..end]);
        message = "is required".into();
    }
    if let Some(n) = message
        .strip_prefix("invalid length ")
        .and_then(|r| r.strip_suffix(", expected fewer elements in array"))
    {
        message = format!("has {n} elements, more than its fixed length");
    }
    if message.contains("did not match any variant of untagged enum Profile") {
        message =
            "expected a number (or 3-vector) held constant, or {\"t\": [...], \"value\": [...]}"
                .into();
    }
    FieldError { pointer, message }
}

/// A value of the type serde expected, to read on past a wrong one; `None` when the message
/// names no type a placeholder can stand for (then collecting stops there).
fn placeholder(message: &str, tried: usize) -> Option<Value> {
    if message.starts_with("expected a number (or 3-vector)") {
        // A profile: a scalar one, then (tried again) a vector one.
        return Some(if tried == 0 {
            Value::from(1.0)
        } else {
            Value::from(vec![1.0; 3])
        });
    }
    let expected = message.rsplit_once("expected ")?.1;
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
        _ => None,
    }
}

/// Removes the member at `pointer` of an object (`false` if there is none).
fn remove_at(value: &mut Value, pointer: &str) -> bool {
    let Some((parent, key)) = pointer.rsplit_once('/') else {
        return false;
    };
    let key = key.replace("~1", "/").replace("~0", "~");
    value
        .pointer_mut(parent)
        .and_then(Value::as_object_mut)
        .is_some_and(|o| o.remove(&key).is_some())
}

/// Parses a JSON document strictly into `T`, naming every problem by its field: unknown fields
/// and wrong types all at once, and, when those are all, the document's own checks too (see the
/// module documentation). A text that is not JSON is one problem, with its line and column.
pub fn parse_document<T: DeserializeOwned + Checked>(json: &str) -> Result<T, InvalidDocument> {
    // The common case in one streaming pass, the path kept.
    let mut de = serde_json::Deserializer::from_str(json);
    let first = match serde_path_to_error::deserialize::<_, T>(&mut de) {
        Ok(document) => {
            return match de.end() {
                Ok(()) => Ok(document),
                Err(e) => Err(InvalidDocument::single("", format!("not JSON: {e}"))),
            };
        }
        Err(e) => e,
    };
    use serde_json::error::Category;
    match first.inner().classify() {
        // A number no f64 holds is a syntax error to serde_json, but it has a field.
        Category::Syntax if first.inner().to_string().starts_with("number out of range") => {
            return Err(InvalidDocument {
                errors: vec![describe(first)],
            });
        }
        Category::Syntax | Category::Eof | Category::Io => {
            return Err(InvalidDocument::single(
                "",
                format!("not JSON: {}", first.into_inner()),
            ));
        }
        Category::Data => {}
    }
    let Ok(mut value) = serde_json::from_str::<Value>(json) else {
        return Err(InvalidDocument {
            errors: vec![describe(first)],
        });
    };
    let mut problems: Vec<FieldError> = Vec::new();
    // Pointers given placeholders, and how often each was tried.
    let mut patched: Vec<(String, usize)> = Vec::new();
    while problems.len() < MAX_PROBLEMS {
        let error = match serde_path_to_error::deserialize::<_, T>(&value) {
            Ok(document) if problems.is_empty() => return Ok(document),
            Ok(document) => {
                let own = document.problems().into_iter().filter(|p| {
                    !patched
                        .iter()
                        .any(|(at, _)| p.pointer == *at || p.pointer.starts_with(&format!("{at}/")))
                });
                problems.extend(own);
                break;
            }
            Err(e) => describe(e),
        };
        let tried = patched
            .iter()
            .find(|(at, _)| *at == error.pointer)
            .map_or(0, |(_, n)| *n);
        let repaired = if error.message.starts_with("unknown field") {
            remove_at(&mut value, &error.pointer)
        } else if error.message.contains("expected fewer elements") {
            // An array too long for its fixed size: shorten it until it reads.
            value
                .pointer_mut(&error.pointer)
                .and_then(Value::as_array_mut)
                .and_then(Vec::pop)
                .is_some()
        } else if tried < 2 {
            match (
                placeholder(&error.message, tried),
                value.pointer_mut(&error.pointer),
            ) {
                (Some(p), Some(slot)) => {
                    *slot = p;
                    true
                }
                _ => false,
            }
        } else {
            false
        };
        // A second error at a placeholder is the placeholder's; report the user's only.
        if tried == 0 {
            problems.push(error.clone());
        }
        if !repaired {
            break;
        }
        match patched.iter_mut().find(|(at, _)| *at == error.pointer) {
            Some(entry) => entry.1 += 1,
            None => patched.push((error.pointer, 1)),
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
