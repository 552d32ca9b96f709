//! Type descriptions and RIHS01 type hashes (REP 2011), as rosidl computes them.
//!
//! The hash of a message type is `RIHS01_` followed by the hex SHA-256 of its type
//! description in a canonical JSON form, which this module writes:
//!
//! - the top-level object has two keys, in this order: `type_description` (the type itself)
//!   and `referenced_type_descriptions` (every type it refers to, directly or through other
//!   types, each once, sorted by type name);
//! - each individual type is `{"type_name": "pkg/msg/Type", "fields": [...]}` with the fields in
//!   `.msg` order (a message without fields has the single `uint8` field
//!   `structure_needs_at_least_one_member`, as rosidl gives it);
//! - each field is `{"name": ..., "type": {"type_id": ..., "capacity": ..., "string_capacity":
//!   ..., "nested_type_name": ...}}`; default values are not part of the hashed form, nor are
//!   constants or comments;
//! - separators `", "` and `": "`, no newlines, ASCII only (Python's `json.dumps` with
//!   `separators=(', ', ': ')` and `ensure_ascii=True`).
//!
//! Field type ids are those of `type_description_interfaces/msg/FieldType`: nested type 1,
//! `int8` 2, `uint8` 3, `int16` 4, `uint16` 5, `int32` 6, `uint32` 7, `int64` 8, `uint64` 9,
//! `float32` 10, `float64` 11, `bool` 15, `byte` 16, `string` 17, `string<=N` 21; plus 48 for
//! a fixed array `T[N]`, 96 for a bounded sequence `T[<=N]`, 144 for an unbounded sequence
//! `T[]`. A `.msg` `char` is an IDL `uint8` in rosidl (its `.msg` to `.idl` mapping), so its
//! id is 3. `capacity` is `N` of `T[N]` and `T[<=N]` (else 0), `string_capacity` the `N` of
//! `string<=N` (else 0), `nested_type_name` the `pkg/msg/Type` of a nested type (else "").

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::parse::{ArrayKind, BaseType, FieldType, MessageDef, Primitive};
use super::sha256::sha256_hex;

/// The prefix of a version-1 ROS interface hash.
pub const RIHS01_PREFIX: &str = "RIHS01_";

type Key = (String, String);

/// The `type_description_interfaces/msg/FieldType` id of a field type.
pub fn field_type_id(ty: &FieldType) -> u32 {
    let base = match &ty.base {
        BaseType::Message { .. } => 1,
        BaseType::Primitive(p) => match p {
            Primitive::Int8 => 2,
            // rosidl maps the .msg `char` to the IDL `uint8`.
            Primitive::UInt8 | Primitive::Char => 3,
            Primitive::Int16 => 4,
            Primitive::UInt16 => 5,
            Primitive::Int32 => 6,
            Primitive::UInt32 => 7,
            Primitive::Int64 => 8,
            Primitive::UInt64 => 9,
            Primitive::Float32 => 10,
            Primitive::Float64 => 11,
            Primitive::Bool => 15,
            Primitive::Byte => 16,
        },
        BaseType::String { bound: None } => 17,
        BaseType::String { bound: Some(_) } => 21,
    };
    let offset = match ty.array {
        ArrayKind::Single => 0,
        ArrayKind::Fixed(_) => 48,
        ArrayKind::Bounded(_) => 96,
        ArrayKind::Unbounded => 144,
    };
    base + offset
}

/// The ROS 2 type name `pkg/msg/Type`.
fn type_name(package: &str, name: &str) -> String {
    format!("{package}/msg/{name}")
}

/// The canonical JSON of the type description of `key` (which must be in `index`, with every
/// type it refers to): the text whose SHA-256 is the type hash.
pub fn type_description(index: &BTreeMap<Key, &MessageDef>, key: &Key) -> String {
    let mut referenced: BTreeMap<String, Key> = BTreeMap::new();
    let mut pending = vec![key.clone()];
    while let Some(k) = pending.pop() {
        for f in &index[&k].fields {
            if let BaseType::Message { package, name } = &f.ty.base {
                let dep = (package.clone(), name.clone());
                if referenced
                    .insert(type_name(package, name), dep.clone())
                    .is_none()
                {
                    pending.push(dep);
                }
            }
        }
    }
    // A type that contains itself is rejected before; never list the type among its references.
    referenced.remove(&type_name(&key.0, &key.1));

    let mut out = String::from("{\"type_description\": ");
    individual(&mut out, index[key]);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, dep) in referenced.values().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        individual(&mut out, index[dep]);
    }
    out.push_str("]}");
    out
}

/// `RIHS01_` and the hex SHA-256 of a type description.
pub fn type_hash(description: &str) -> String {
    format!("{RIHS01_PREFIX}{}", sha256_hex(description.as_bytes()))
}

fn individual(out: &mut String, m: &MessageDef) {
    out.push_str("{\"type_name\": ");
    json_string(out, &type_name(&m.package, &m.name));
    out.push_str(", \"fields\": [");
    for (i, f) in m.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let capacity = match f.ty.array {
            ArrayKind::Fixed(n) | ArrayKind::Bounded(n) => n,
            ArrayKind::Single | ArrayKind::Unbounded => 0,
        };
        let string_capacity = match f.ty.base {
            BaseType::String { bound: Some(n) } => n,
            _ => 0,
        };
        let nested = match &f.ty.base {
            BaseType::Message { package, name } => type_name(package, name),
            _ => String::new(),
        };
        out.push_str("{\"name\": ");
        json_string(out, &f.name);
        write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": \
             {string_capacity}, \"nested_type_name\": ",
            field_type_id(&f.ty)
        )
        .unwrap();
        json_string(out, &nested);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// A JSON string as Python's `json.dumps(..., ensure_ascii=True)` writes it.
fn json_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            ' '..='~' => out.push(c),
            _ => {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    write!(out, "\\u{u:04x}").unwrap();
                }
            }
        }
    }
    out.push('"');
}
