//! JSON Schema (draft 2020-12) of a sample type, generated from the type's own `Serialize`
//! implementation: serialising a default value through [`Describe`] records every field's
//! name, kind and array length. A field added to a wire type therefore shows up in its schema
//! without a second, hand-kept description that could drift.
//!
//! Mapping: unsigned integers → `integer` in `[0, MAX]`; signed → `integer` in `[MIN, MAX]`;
//! `f32`/`f64` → `number` or `null` (`null` stands for a non-finite value: JSON has no NaN or
//! ∞); fixed arrays → `array` of exactly N items; structs → `object` with every field
//! required and no others allowed.

use serde::Serialize;
use serde::ser::{self, Impossible};
use serde_json::{Map, Value, json};

/// The schema record's text of `T`: its [`schema_of`] as compact JSON.
pub(crate) fn schema_text<T: crate::Recordable>() -> Result<Vec<u8>, crate::WriteError> {
    serde_json::to_vec(&schema_of::<T>(T::SCHEMA_NAME)?).map_err(crate::WriteError::Encode)
}

/// The JSON Schema of `T`, as a JSON value.
pub fn schema_of<T: Serialize + Default>(title: &str) -> Result<Value, SchemaError> {
    let mut schema = T::default().serialize(Describe)?;
    if let Value::Object(m) = &mut schema {
        m.insert(
            "$schema".into(),
            json!("https://json-schema.org/draft/2020-12/schema"),
        );
        m.insert("title".into(), json!(title));
    }
    Ok(schema)
}

/// A type whose serialisation the schema generator cannot describe.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot describe this type as a JSON Schema: {0} (only structs, fixed arrays, integers, floats and booleans are supported)"
)]
pub struct SchemaError(String);

impl ser::Error for SchemaError {
    fn custom<T: core::fmt::Display>(msg: T) -> Self {
        SchemaError(msg.to_string())
    }
}

fn unsupported<T>(what: &str) -> Result<T, SchemaError> {
    Err(SchemaError(what.into()))
}

fn number() -> Value {
    json!({
        "type": ["number", "null"],
        "description": "null: not finite (NaN or ±∞)"
    })
}

fn integer(min: i128, max: i128) -> Value {
    json!({ "type": "integer", "minimum": min, "maximum": max })
}

fn unsigned(max: u64) -> Value {
    json!({ "type": "integer", "minimum": 0, "maximum": max })
}

/// The serializer that describes instead of encoding.
struct Describe;

/// Collects the element schemas of a fixed-length array.
struct Items(Vec<Value>);

/// Collects the field schemas of a struct.
struct Fields(&'static str, Map<String, Value>, Vec<Value>);

impl Items {
    fn finish(self) -> Value {
        let n = self.0.len();
        let first = self.0.first().cloned().unwrap_or_else(|| json!({}));
        if self.0.iter().all(|s| *s == first) {
            json!({ "type": "array", "items": first, "minItems": n, "maxItems": n })
        } else {
            json!({ "type": "array", "prefixItems": self.0, "items": false, "minItems": n })
        }
    }
}

impl ser::SerializeTuple for Items {
    type Ok = Value;
    type Error = SchemaError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), SchemaError> {
        self.0.push(value.serialize(Describe)?);
        Ok(())
    }
    fn end(self) -> Result<Value, SchemaError> {
        Ok(self.finish())
    }
}

impl ser::SerializeSeq for Items {
    type Ok = Value;
    type Error = SchemaError;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), SchemaError> {
        self.0.push(value.serialize(Describe)?);
        Ok(())
    }
    fn end(self) -> Result<Value, SchemaError> {
        Ok(self.finish())
    }
}

impl ser::SerializeTupleStruct for Items {
    type Ok = Value;
    type Error = SchemaError;
    fn serialize_field<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), SchemaError> {
        self.0.push(value.serialize(Describe)?);
        Ok(())
    }
    fn end(self) -> Result<Value, SchemaError> {
        Ok(self.finish())
    }
}

impl ser::SerializeStruct for Fields {
    type Ok = Value;
    type Error = SchemaError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), SchemaError> {
        self.1.insert(key.into(), value.serialize(Describe)?);
        self.2.push(json!(key));
        Ok(())
    }
    fn end(self) -> Result<Value, SchemaError> {
        Ok(json!({
            "type": "object",
            "description": self.0,
            "properties": self.1,
            "required": self.2,
            "additionalProperties": false,
        }))
    }
}

impl ser::Serializer for Describe {
    type Ok = Value;
    type Error = SchemaError;
    type SerializeSeq = Items;
    type SerializeTuple = Items;
    type SerializeTupleStruct = Items;
    type SerializeTupleVariant = Impossible<Value, SchemaError>;
    type SerializeMap = Impossible<Value, SchemaError>;
    type SerializeStruct = Fields;
    type SerializeStructVariant = Impossible<Value, SchemaError>;

    fn serialize_bool(self, _: bool) -> Result<Value, SchemaError> {
        Ok(json!({ "type": "boolean" }))
    }
    fn serialize_i8(self, _: i8) -> Result<Value, SchemaError> {
        Ok(integer(i8::MIN.into(), i8::MAX.into()))
    }
    fn serialize_i16(self, _: i16) -> Result<Value, SchemaError> {
        Ok(integer(i16::MIN.into(), i16::MAX.into()))
    }
    fn serialize_i32(self, _: i32) -> Result<Value, SchemaError> {
        Ok(integer(i32::MIN.into(), i32::MAX.into()))
    }
    fn serialize_i64(self, _: i64) -> Result<Value, SchemaError> {
        Ok(integer(i64::MIN.into(), i64::MAX.into()))
    }
    fn serialize_u8(self, _: u8) -> Result<Value, SchemaError> {
        Ok(unsigned(u8::MAX.into()))
    }
    fn serialize_u16(self, _: u16) -> Result<Value, SchemaError> {
        Ok(unsigned(u16::MAX.into()))
    }
    fn serialize_u32(self, _: u32) -> Result<Value, SchemaError> {
        Ok(unsigned(u32::MAX.into()))
    }
    fn serialize_u64(self, _: u64) -> Result<Value, SchemaError> {
        Ok(unsigned(u64::MAX))
    }
    fn serialize_f32(self, _: f32) -> Result<Value, SchemaError> {
        Ok(number())
    }
    fn serialize_f64(self, _: f64) -> Result<Value, SchemaError> {
        Ok(number())
    }
    fn serialize_char(self, _: char) -> Result<Value, SchemaError> {
        Ok(json!({ "type": "string", "minLength": 1, "maxLength": 1 }))
    }
    fn serialize_str(self, _: &str) -> Result<Value, SchemaError> {
        Ok(json!({ "type": "string" }))
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Value, SchemaError> {
        unsupported("byte string")
    }
    fn serialize_none(self) -> Result<Value, SchemaError> {
        unsupported("Option")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Value, SchemaError> {
        unsupported("Option")
    }
    fn serialize_unit(self) -> Result<Value, SchemaError> {
        unsupported("unit")
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<Value, SchemaError> {
        unsupported(name)
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Value, SchemaError> {
        // Only one variant is visible from a default value: wire enums travel as raw integers.
        unsupported(name)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<Value, SchemaError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Value, SchemaError> {
        unsupported(name)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Items, SchemaError> {
        match len {
            Some(n) => Ok(Items(Vec::with_capacity(n))),
            None => unsupported("sequence of unknown length"),
        }
    }
    fn serialize_tuple(self, len: usize) -> Result<Items, SchemaError> {
        Ok(Items(Vec::with_capacity(len)))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Items, SchemaError> {
        Ok(Items(Vec::with_capacity(len)))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, SchemaError> {
        unsupported(name)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, SchemaError> {
        unsupported("map")
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<Fields, SchemaError> {
        Ok(Fields(name, Map::new(), Vec::new()))
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, SchemaError> {
        unsupported(name)
    }
}
