//! Reading a JSON value into a document type with typed errors.
//!
//! serde's JSON errors are text. To go on past a problem, [`super::parse`] must know what kind
//! of problem it was — an unknown field (drop it), a missing one (stand a value in), a value of
//! the wrong type (stand one of the right type in), an array too long (shorten it) — and, for a
//! wrong type, what was expected. [`ValueDeserializer`] reads a parsed [`Value`] with
//! [`ReadError`] as its error: serde calls the error's constructors (`unknown_field`,
//! `missing_field`, `invalid_type`, `invalid_length`, `custom`) and each keeps its parts.
//!
//! One case goes through serde's generic interface, which offers only `custom(Display)`: an entry
//! that reads its own variant (a slosh entry's `"type"`) reads the rest with a fresh deserializer,
//! whose typed error must reach the outer one with its inner path. [`nested`] carries it as a
//! framed JSON payload, which the error's `custom` decodes back into the same typed error.

use serde::Deserialize;
use serde::de::{self, DeserializeOwned, Expected, IntoDeserializer, Unexpected, Visitor};
use serde_json::{Map, Value};
use std::fmt;

/// What went wrong reading a value, at the path serde_path_to_error keeps.
#[derive(Clone, Debug, PartialEq, serde::Serialize, Deserialize)]
pub enum ReadError {
    /// A member the type does not have (`deny_unknown_fields`).
    UnknownField {
        /// The member's name.
        field: String,
        /// The members the type has.
        expected: Vec<String>,
    },
    /// A required member absent.
    MissingField(String),
    /// A variant name the enum does not have.
    UnknownVariant {
        /// The name given.
        variant: String,
        /// The names the enum has.
        expected: Vec<String>,
    },
    /// A value of the wrong type.
    InvalidType {
        /// What was found, in serde's words (`string "x"`).
        found: String,
        /// What the type expects, in its own words (`f64`, `a sequence`).
        expected: String,
    },
    /// A value of the right type the type refuses (a negative count).
    InvalidValue {
        /// What was found.
        found: String,
        /// What the type expects.
        expected: String,
    },
    /// An array of the wrong length: `len` elements where `expected` were wanted.
    InvalidLength {
        /// How many elements there were.
        len: usize,
        /// How many the type takes, in its own words.
        expected: String,
    },
    /// An array longer than its fixed length: `len` elements where `max` were read.
    TooLong {
        /// How many elements there were.
        len: usize,
        /// How many the type read.
        max: usize,
    },
    /// Any other problem, in the words of the type that found it.
    Custom(String),
    /// An error inside an entry that read its own variant (see [`nested`]), at `pointer` below
    /// the entry.
    Nested {
        /// The JSON pointer inside the entry.
        pointer: String,
        /// The error there.
        error: Box<ReadError>,
    },
}

/// Frames a [`ReadError`] carried through serde's `custom` (see the module documentation).
const FRAME: &str = "\u{1}sloshgen-read-error\u{1}";

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::UnknownField { field, expected } => {
                write!(f, "unknown field `{field}`, expected one of ")?;
                let names: Vec<String> = expected.iter().map(|e| format!("`{e}`")).collect();
                f.write_str(&names.join(", "))
            }
            ReadError::MissingField(_) => f.write_str("is required"),
            ReadError::UnknownVariant { variant, expected } => {
                write!(f, "unknown variant `{variant}`, expected one of ")?;
                let names: Vec<String> = expected.iter().map(|e| format!("`{e}`")).collect();
                f.write_str(&names.join(", "))
            }
            ReadError::InvalidType { found, expected } => {
                write!(f, "invalid type: {found}, expected {expected}")
            }
            ReadError::InvalidValue { found, expected } => {
                write!(f, "invalid value: {found}, expected {expected}")
            }
            ReadError::InvalidLength { len, expected } => {
                write!(f, "invalid length {len}, expected {expected}")
            }
            ReadError::TooLong { len, max } => {
                write!(f, "has {len} elements, more than its fixed length {max}")
            }
            ReadError::Custom(message) => f.write_str(message),
            ReadError::Nested { error, .. } => error.fmt(f),
        }
    }
}

impl std::error::Error for ReadError {}

impl de::Error for ReadError {
    fn custom<T: fmt::Display>(message: T) -> Self {
        let text = message.to_string();
        text.strip_prefix(FRAME)
            .and_then(|payload| serde_json::from_str(payload).ok())
            .unwrap_or(ReadError::Custom(text))
    }

    fn invalid_type(found: Unexpected<'_>, expected: &dyn Expected) -> Self {
        ReadError::InvalidType {
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }

    fn invalid_value(found: Unexpected<'_>, expected: &dyn Expected) -> Self {
        ReadError::InvalidValue {
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }

    fn invalid_length(len: usize, expected: &dyn Expected) -> Self {
        ReadError::InvalidLength {
            len,
            expected: expected.to_string(),
        }
    }

    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        ReadError::UnknownField {
            field: field.to_string(),
            expected: expected.iter().map(|e| e.to_string()).collect(),
        }
    }

    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        ReadError::UnknownVariant {
            variant: variant.to_string(),
            expected: expected.iter().map(|e| e.to_string()).collect(),
        }
    }

    fn missing_field(field: &'static str) -> Self {
        ReadError::MissingField(field.to_string())
    }
}

/// An error at `pointer` inside an entry that reads its own variant, for the entry's
/// deserializer to return (its error type is generic: see the module documentation).
pub fn nested<E: de::Error>(pointer: &str, error: ReadError) -> E {
    let error = ReadError::Nested {
        pointer: pointer.to_string(),
        error: Box::new(error),
    };
    // Serialising a plain enum of strings and numbers cannot fail.
    let payload = serde_json::to_string(&error).unwrap_or_default();
    E::custom(format_args!("{FRAME}{payload}"))
}

/// Reads `value` as a `T` with the path of any error kept, for an entry that reads its own
/// variant (see [`nested`]).
pub(crate) fn read_nested<T: DeserializeOwned, E: de::Error>(value: &Value) -> Result<T, E> {
    serde_path_to_error::deserialize(ValueDeserializer(value)).map_err(|e| {
        let pointer = pointer_of(e.path());
        nested(&pointer, e.into_inner())
    })
}

/// Reads a value that is either an object, as an `O` with its inner path kept, or anything else,
/// as a `C` (`Err`), refused in the words of `expected`: what a profile (a table or a constant)
/// and a mode's damping (a law or a constant) are. By hand rather than serde's `untagged`, which
/// forgets why each form failed and says only that none matched.
pub fn object_or<'de, D, O, C>(d: D, expected: &'static str) -> Result<Result<O, C>, D::Error>
where
    D: de::Deserializer<'de>,
    O: DeserializeOwned,
    C: DeserializeOwned,
{
    let value = Value::deserialize(d)?;
    if value.is_object() {
        return read_nested(&value).map(Ok);
    }
    C::deserialize(ValueDeserializer(&value))
        .map(Err)
        .map_err(|_| de::Error::invalid_type(unexpected(&value), &expected))
}

/// Converts serde_path_to_error's path (`slosh[1].length`) to a JSON pointer (`/slosh/1/length`).
pub(crate) fn pointer_of(path: &serde_path_to_error::Path) -> String {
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

/// A parsed JSON value as a serde deserializer whose errors are [`ReadError`]s.
#[derive(Clone, Copy)]
pub struct ValueDeserializer<'a>(pub &'a Value);

impl<'de> de::Deserializer<'de> for ValueDeserializer<'de> {
    type Error = ReadError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, ReadError> {
        match self.0 {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
                (Some(u), _, _) => visitor.visit_u64(u),
                (None, Some(i), _) => visitor.visit_i64(i),
                (None, None, Some(f)) => visitor.visit_f64(f),
                _ => Err(ReadError::Custom(format!("the number {n} has no value"))),
            },
            Value::String(s) => visitor.visit_borrowed_str(s),
            Value::Array(items) => visit_array(items, visitor),
            Value::Object(members) => visitor.visit_map(Members::new(members)),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, ReadError> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, ReadError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, ReadError> {
        match self.0 {
            Value::String(s) => visitor.visit_enum(s.as_str().into_deserializer()),
            Value::Object(members) if members.len() == 1 => {
                let (variant, content) = members.iter().next().expect("one member");
                visitor.visit_enum(Variant { variant, content })
            }
            other => Err(de::Error::invalid_type(
                unexpected(other),
                &"a variant name",
            )),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map struct identifier ignored_any
    }
}

/// What a value is, in serde's words.
pub(crate) fn unexpected(value: &Value) -> Unexpected<'_> {
    match value {
        Value::Null => Unexpected::Unit,
        Value::Bool(b) => Unexpected::Bool(*b),
        Value::Number(n) => match n.as_f64() {
            Some(f) => Unexpected::Float(f),
            None => Unexpected::Other("number"),
        },
        Value::String(s) => Unexpected::Str(s),
        Value::Array(_) => Unexpected::Seq,
        Value::Object(_) => Unexpected::Map,
    }
}

/// An array's elements to a visitor; elements it leaves unread make the array too long.
fn visit_array<'de, V: Visitor<'de>>(
    items: &'de [Value],
    visitor: V,
) -> Result<V::Value, ReadError> {
    let mut seq = Elements {
        items: items.iter(),
        read: 0,
    };
    let value = visitor.visit_seq(&mut seq)?;
    if seq.items.len() > 0 {
        return Err(ReadError::TooLong {
            len: items.len(),
            max: seq.read,
        });
    }
    Ok(value)
}

struct Elements<'a> {
    items: std::slice::Iter<'a, Value>,
    read: usize,
}

impl<'de> de::SeqAccess<'de> for Elements<'de> {
    type Error = ReadError;

    fn next_element_seed<T: de::DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, ReadError> {
        match self.items.next() {
            Some(item) => {
                self.read += 1;
                seed.deserialize(ValueDeserializer(item)).map(Some)
            }
            None => Ok(None),
        }
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct Members<'a> {
    members: serde_json::map::Iter<'a>,
    value: Option<&'a Value>,
}

impl<'a> Members<'a> {
    fn new(members: &'a Map<String, Value>) -> Self {
        Members {
            members: members.iter(),
            value: None,
        }
    }
}

impl<'de> de::MapAccess<'de> for Members<'de> {
    type Error = ReadError;

    fn next_key_seed<K: de::DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, ReadError> {
        match self.members.next() {
            Some((key, value)) => {
                self.value = Some(value);
                seed.deserialize(de::value::BorrowedStrDeserializer::new(key))
                    .map(Some)
            }
            None => Ok(None),
        }
    }

    fn next_value_seed<V: de::DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, ReadError> {
        match self.value.take() {
            Some(value) => seed.deserialize(ValueDeserializer(value)),
            None => Err(ReadError::Custom("a value asked for before its key".into())),
        }
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.members.len())
    }
}

/// An externally tagged enum's `{"variant": content}`.
struct Variant<'a> {
    variant: &'a str,
    content: &'a Value,
}

impl<'de> de::EnumAccess<'de> for Variant<'de> {
    type Error = ReadError;
    type Variant = ValueDeserializer<'de>;

    fn variant_seed<V: de::DeserializeSeed<'de>>(
        self,
        seed: V,
    ) -> Result<(V::Value, Self::Variant), ReadError> {
        let name = seed.deserialize(de::value::BorrowedStrDeserializer::<ReadError>::new(
            self.variant,
        ))?;
        Ok((name, ValueDeserializer(self.content)))
    }
}

impl<'de> de::VariantAccess<'de> for ValueDeserializer<'de> {
    type Error = ReadError;

    fn unit_variant(self) -> Result<(), ReadError> {
        Deserialize::deserialize(self)
    }

    fn newtype_variant_seed<T: de::DeserializeSeed<'de>>(
        self,
        seed: T,
    ) -> Result<T::Value, ReadError> {
        seed.deserialize(self)
    }

    fn tuple_variant<V: Visitor<'de>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, ReadError> {
        de::Deserializer::deserialize_seq(self, visitor)
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, ReadError> {
        de::Deserializer::deserialize_map(self, visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        mass: f64,
        gravity: [f64; 3],
        #[serde(default)]
        name: Option<String>,
    }

    fn read(json: &str) -> Result<Doc, (String, ReadError)> {
        let value: Value = serde_json::from_str(json).unwrap();
        serde_path_to_error::deserialize(ValueDeserializer(&value))
            .map_err(|e| (pointer_of(e.path()), e.into_inner()))
    }

    #[test]
    fn a_valid_value_reads_as_serde_json_reads_it() {
        let json = r#"{"mass": 9000, "gravity": [0, 0, -1.625], "name": "lander"}"#;
        let doc = read(json).unwrap();
        assert_eq!(doc, serde_json::from_str::<Doc>(json).unwrap());
    }

    #[test]
    fn every_kind_of_problem_is_its_own_variant() {
        let (at, e) = read(r#"{"mass": 1, "gravity": [0, 0, 1], "oops": 2}"#).unwrap_err();
        assert_eq!(at, "/oops");
        assert!(matches!(e, ReadError::UnknownField { ref field, .. } if field == "oops"));
        let (_, e) = read(r#"{"gravity": [0, 0, 1]}"#).unwrap_err();
        assert_eq!(e, ReadError::MissingField("mass".into()));
        let (at, e) = read(r#"{"mass": "heavy", "gravity": [0, 0, 1]}"#).unwrap_err();
        assert_eq!(at, "/mass");
        assert!(matches!(e, ReadError::InvalidType { ref expected, .. } if expected == "f64"));
        let (at, e) = read(r#"{"mass": 1, "gravity": [0, 0, -1.625, 0]}"#).unwrap_err();
        assert_eq!(
            (at.as_str(), e),
            ("/gravity", ReadError::TooLong { len: 4, max: 3 })
        );
        let (_, e) = read(r#"{"mass": 1, "gravity": [0, 0]}"#).unwrap_err();
        assert!(matches!(e, ReadError::InvalidLength { len: 2, .. }));
    }

    /// An error nested through `custom` comes back as the same typed error, with its path.
    #[test]
    fn a_nested_error_keeps_its_kind_and_path() {
        let inner = ReadError::MissingField("length".into());
        let carried: ReadError = nested("/entry", inner.clone());
        assert_eq!(
            carried,
            ReadError::Nested {
                pointer: "/entry".into(),
                error: Box::new(inner)
            }
        );
        assert_eq!(
            <ReadError as de::Error>::custom("plain words"),
            ReadError::Custom("plain words".into())
        );
    }
}
