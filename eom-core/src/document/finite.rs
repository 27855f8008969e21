//! Every number an answer carries is finite.
//!
//! JSON has no NaN or infinity: serde_json writes them as `null`, so an answer with one would
//! reach the analyst as a silent hole (a tank's stiffness of `null` under a 200). The range
//! errors of the documents (`problems::bounds`) keep the inputs where the models compute; this
//! is the check on the way out. [`first_non_finite`] walks an answer through its `Serialize`
//! impl, exactly as it would be written, and names the JSON pointer of the first number that
//! is not finite; the analyses refuse such an answer with [`NonFinite`].
//!
//! Written here rather than taken from a crate: the check needs the pointer of the number in
//! the document as written, which a serializer that tracks its path gives in one pass and no
//! serde crate reports.

use serde::Serialize;
use serde::ser::{self, Impossible};
use std::fmt;

/// An answer with a number that is not finite, at this JSON pointer.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the answer's `{pointer}` is not a finite number: the document asks for more than the model can compute"
)]
pub struct NonFinite {
    /// Where, in the answer as written.
    pub pointer: String,
}

/// `answer` if every number in it is finite.
pub fn checked<T: Serialize>(answer: T) -> Result<T, NonFinite> {
    match first_non_finite(&answer) {
        Some(pointer) => Err(NonFinite { pointer }),
        None => Ok(answer),
    }
}

/// The JSON pointer of the first number of `value` (as serialized) that is not finite.
pub fn first_non_finite<T: Serialize + ?Sized>(value: &T) -> Option<String> {
    let mut scan = Scan::default();
    match value.serialize(&mut scan) {
        Err(Stop::Found) => Some(scan.pointer()),
        _ => None,
    }
}

/// The walk's path, as JSON pointer segments.
#[derive(Default)]
struct Scan {
    path: Vec<String>,
}

impl Scan {
    fn pointer(&self) -> String {
        self.path
            .iter()
            .map(|s| format!("/{}", s.replace('~', "~0").replace('/', "~1")))
            .collect()
    }

    fn number(&mut self, finite: bool) -> Result<(), Stop> {
        if finite { Ok(()) } else { Err(Stop::Found) }
    }

    fn at<T: Serialize + ?Sized>(&mut self, segment: String, value: &T) -> Result<(), Stop> {
        self.path.push(segment);
        value.serialize(&mut *self)?;
        self.path.pop();
        Ok(())
    }
}

/// Why the walk stopped.
#[derive(Debug)]
enum Stop {
    /// At a number that is not finite (the path ends there).
    Found,
    /// The value's own serializer failed.
    Failed,
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{self:?}")
    }
}

impl std::error::Error for Stop {}

impl ser::Error for Stop {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Stop::Failed
    }
}

/// A sequence, map or struct being walked: the next element's index, or the key just seen.
struct Compound<'a> {
    scan: &'a mut Scan,
    index: usize,
    key: String,
    /// Whether the compound is a variant's: its name to pop at the end.
    variant: bool,
}

impl<'a> Compound<'a> {
    fn new(scan: &'a mut Scan, variant: Option<&str>) -> Self {
        if let Some(v) = variant {
            scan.path.push(v.to_owned());
        }
        Compound {
            scan,
            index: 0,
            key: String::new(),
            variant: variant.is_some(),
        }
    }

    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Stop> {
        let i = self.index;
        self.index += 1;
        self.scan.at(i.to_string(), value)
    }

    fn end(self) -> Result<(), Stop> {
        if self.variant {
            self.scan.path.pop();
        }
        Ok(())
    }
}

macro_rules! scalars {
    ($($f:ident: $t:ty),*) => {$(
        fn $f(self, _: $t) -> Result<(), Stop> {
            Ok(())
        }
    )*};
}

impl<'a> ser::Serializer for &'a mut Scan {
    type Ok = ();
    type Error = Stop;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    scalars!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
        serialize_u64: u64, serialize_char: char, serialize_str: &str, serialize_bytes: &[u8]);

    fn serialize_f32(self, v: f32) -> Result<(), Stop> {
        self.number(v.is_finite())
    }
    fn serialize_f64(self, v: f64) -> Result<(), Stop> {
        self.number(v.is_finite())
    }
    fn serialize_none(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Stop> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), Stop> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), Stop> {
        self.at(variant.to_owned(), value)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, None))
    }
    fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, None))
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, None))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, Some(variant)))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, None))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, None))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Compound<'a>, Stop> {
        Ok(Compound::new(self, Some(variant)))
    }
}

/// The sequences' element, by position.
macro_rules! elements {
    ($($trait:ident :: $f:ident),*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Stop;
            fn $f<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Stop> {
                self.element(value)
            }
            fn end(self) -> Result<(), Stop> {
                Compound::end(self)
            }
        }
    )*};
}

elements!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Stop> {
        self.key = key.serialize(KeyText)?;
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Stop> {
        let key = std::mem::take(&mut self.key);
        self.scan.at(key, value)
    }
    fn end(self) -> Result<(), Stop> {
        Compound::end(self)
    }
}

/// The structs' field, by name.
macro_rules! fields {
    ($($trait:ident),*) => {$(
        impl ser::$trait for Compound<'_> {
            type Ok = ();
            type Error = Stop;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                value: &T,
            ) -> Result<(), Stop> {
                self.scan.at(key.to_owned(), value)
            }
            fn end(self) -> Result<(), Stop> {
                Compound::end(self)
            }
        }
    )*};
}

fields!(SerializeStruct, SerializeStructVariant);

/// A map key as the text JSON writes it (a string, or a number's digits).
struct KeyText;

macro_rules! key_numbers {
    ($($f:ident: $t:ty),*) => {$(
        fn $f(self, v: $t) -> Result<String, Stop> {
            Ok(v.to_string())
        }
    )*};
}

impl ser::Serializer for KeyText {
    type Ok = String;
    type Error = Stop;
    type SerializeSeq = Impossible<String, Stop>;
    type SerializeTuple = Impossible<String, Stop>;
    type SerializeTupleStruct = Impossible<String, Stop>;
    type SerializeTupleVariant = Impossible<String, Stop>;
    type SerializeMap = Impossible<String, Stop>;
    type SerializeStruct = Impossible<String, Stop>;
    type SerializeStructVariant = Impossible<String, Stop>;

    key_numbers!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
        serialize_u64: u64, serialize_f32: f32, serialize_f64: f64, serialize_char: char,
        serialize_str: &str);

    fn serialize_bytes(self, _: &[u8]) -> Result<String, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_none(self) -> Result<String, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<String, Stop> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<String, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<String, Stop> {
        Ok(name.to_owned())
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<String, Stop> {
        Ok(variant.to_owned())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<String, Stop> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeStruct, Stop> {
        Err(Stop::Failed)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Stop> {
        Err(Stop::Failed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Mode {
        mass: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        frequency: Option<f64>,
    }

    #[derive(Serialize)]
    #[serde(rename_all = "snake_case")]
    enum Shape {
        Sphere { radius: f64 },
        Table(Vec<[f64; 2]>),
    }

    #[derive(Serialize)]
    struct Answer {
        fills: Vec<Mode>,
        shape: Shape,
        #[serde(rename = "a/b")]
        escaped: BTreeMap<String, f32>,
        note: &'static str,
    }

    fn answer() -> Answer {
        Answer {
            fills: vec![
                Mode {
                    mass: 1.0,
                    frequency: None,
                },
                Mode {
                    mass: 2.0,
                    frequency: Some(3.0),
                },
            ],
            shape: Shape::Table(vec![[0.0, 1.0], [1.0, 2.0]]),
            escaped: BTreeMap::from([("x~".into(), 1.0)]),
            note: "NaN is a word here",
        }
    }

    /// A finite answer passes whole; each kind of place a NaN or an infinity can hide — a
    /// struct's field behind an `Option`, a tuple variant's array, a struct variant, a map's
    /// value under a key to escape — is named by its JSON pointer as serde_json would write it.
    #[test]
    fn the_first_non_finite_number_is_named_by_its_pointer() {
        assert_eq!(first_non_finite(&answer()), None);
        assert!(checked(answer()).is_ok());
        let mut a = answer();
        a.fills[1].frequency = Some(f64::NAN);
        assert_eq!(first_non_finite(&a).as_deref(), Some("/fills/1/frequency"));
        let mut a = answer();
        a.shape = Shape::Table(vec![[0.0, 1.0], [f64::INFINITY, 2.0]]);
        assert_eq!(first_non_finite(&a).as_deref(), Some("/shape/table/1/0"));
        let mut a = answer();
        a.shape = Shape::Sphere {
            radius: f64::NEG_INFINITY,
        };
        assert_eq!(
            first_non_finite(&a).as_deref(),
            Some("/shape/sphere/radius")
        );
        let mut a = answer();
        a.escaped.insert("x~".into(), f32::NAN);
        assert_eq!(first_non_finite(&a).as_deref(), Some("/a~1b/x~0"));
        let error = checked(a).map(|_| ()).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("`/a~1b/x~0` is not a finite number")
        );
    }

    /// On an answer of the project's own (a tank's analog, with its serde renames): the
    /// pointer is the one its JSON has.
    #[test]
    fn a_tank_answers_hole_is_named_where_its_json_has_it() {
        let doc = r#"{"shape": {"kind": "cylinder", "radius": 1.0, "height": 4.0},
            "density": 1000, "acceleration": 1.0, "fills": {"height": [1.0, 2.0]}, "modes": 2}"#;
        let mut answer = crate::analysis::tank::tank_json(doc, None).unwrap();
        assert_eq!(first_non_finite(&answer), None);
        answer.fills[1].modes[1].frequency = f64::NAN;
        let json = serde_json::to_value(&answer).unwrap();
        let pointer = first_non_finite(&answer).unwrap();
        assert_eq!(pointer, "/fills/1/modes/1/frequency");
        assert!(
            json.pointer(&pointer).unwrap().is_null(),
            "what serde_json writes there"
        );
    }
}
