//! A parser for ROS 2 `.msg` files.
//!
//! It understands the `.msg` grammar of rosidl: comments (`#`, also after an element),
//! fields (`TYPE name`, optionally followed by a default value), constants
//! (`TYPE NAME=VALUE`), primitive types, `string` and bounded `string<=N`, nested types
//! (`pkg/Type`, `pkg/msg/Type` or `Type` of the same package), and the array forms `T[]`,
//! `T[N]` and `T[<=N]`. Anything else is an error naming the file and the line.
//!
//! This file is self-contained (only `std`), so the tests can include it with `#[path]`.

use std::fmt;

/// A parse error: where and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// The file (as given to the parser).
    pub file: String,
    /// The 1-based line, or 0 when the error concerns the whole file.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}:{}: {}", self.file, self.line, self.message)
        }
    }
}

impl std::error::Error for ParseError {}

/// A primitive ROS type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// `bool`
    Bool,
    /// `byte` (an octet)
    Byte,
    /// `char` (in ROS 2 an 8-bit unsigned integer)
    Char,
    /// `int8`
    Int8,
    /// `uint8`
    UInt8,
    /// `int16`
    Int16,
    /// `uint16`
    UInt16,
    /// `int32`
    Int32,
    /// `uint32`
    UInt32,
    /// `int64`
    Int64,
    /// `uint64`
    UInt64,
    /// `float32`
    Float32,
    /// `float64`
    Float64,
}

impl Primitive {
    const ALL: [Primitive; 13] = [
        Primitive::Bool,
        Primitive::Byte,
        Primitive::Char,
        Primitive::Int8,
        Primitive::UInt8,
        Primitive::Int16,
        Primitive::UInt16,
        Primitive::Int32,
        Primitive::UInt32,
        Primitive::Int64,
        Primitive::UInt64,
        Primitive::Float32,
        Primitive::Float64,
    ];

    /// The primitive named `name` in a `.msg` file.
    pub fn from_ros_name(name: &str) -> Option<Primitive> {
        Self::ALL.into_iter().find(|p| p.ros_name() == name)
    }

    /// The name as written in a `.msg` file.
    pub fn ros_name(self) -> &'static str {
        match self {
            Primitive::Bool => "bool",
            Primitive::Byte => "byte",
            Primitive::Char => "char",
            Primitive::Int8 => "int8",
            Primitive::UInt8 => "uint8",
            Primitive::Int16 => "int16",
            Primitive::UInt16 => "uint16",
            Primitive::Int32 => "int32",
            Primitive::UInt32 => "uint32",
            Primitive::Int64 => "int64",
            Primitive::UInt64 => "uint64",
            Primitive::Float32 => "float32",
            Primitive::Float64 => "float64",
        }
    }

    /// The Rust type.
    pub fn rust_name(self) -> &'static str {
        match self {
            Primitive::Bool => "bool",
            Primitive::Byte | Primitive::Char | Primitive::UInt8 => "u8",
            Primitive::Int8 => "i8",
            Primitive::Int16 => "i16",
            Primitive::UInt16 => "u16",
            Primitive::Int32 => "i32",
            Primitive::UInt32 => "u32",
            Primitive::Int64 => "i64",
            Primitive::UInt64 => "u64",
            Primitive::Float32 => "f32",
            Primitive::Float64 => "f64",
        }
    }

    /// The inclusive range of an integer primitive, `None` for `bool` and floats.
    pub fn int_range(self) -> Option<(i128, i128)> {
        Some(match self {
            Primitive::Byte | Primitive::Char | Primitive::UInt8 => (0, u8::MAX as i128),
            Primitive::Int8 => (i8::MIN as i128, i8::MAX as i128),
            Primitive::Int16 => (i16::MIN as i128, i16::MAX as i128),
            Primitive::UInt16 => (0, u16::MAX as i128),
            Primitive::Int32 => (i32::MIN as i128, i32::MAX as i128),
            Primitive::UInt32 => (0, u32::MAX as i128),
            Primitive::Int64 => (i64::MIN as i128, i64::MAX as i128),
            Primitive::UInt64 => (0, u64::MAX as i128),
            Primitive::Bool | Primitive::Float32 | Primitive::Float64 => return None,
        })
    }
}

/// The element type of a field, without the array part.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    /// A primitive.
    Primitive(Primitive),
    /// `string` (`bound: None`) or `string<=N`.
    String {
        /// The maximum length in bytes, for a bounded string.
        bound: Option<usize>,
    },
    /// A nested message type, with its package resolved.
    Message {
        /// The package, e.g. `geometry_msgs`.
        package: String,
        /// The type, e.g. `Pose`.
        name: String,
    },
}

impl BaseType {
    /// The canonical `.msg` spelling, nested types always with their package.
    pub fn canonical(&self) -> String {
        match self {
            BaseType::Primitive(p) => p.ros_name().to_string(),
            BaseType::String { bound: None } => "string".to_string(),
            BaseType::String { bound: Some(n) } => format!("string<={n}"),
            BaseType::Message { package, name } => format!("{package}/{name}"),
        }
    }
}

/// The array part of a field type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// Not an array.
    Single,
    /// `T[N]`
    Fixed(usize),
    /// `T[]`
    Unbounded,
    /// `T[<=N]`
    Bounded(usize),
}

/// A complete field type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    /// The element type.
    pub base: BaseType,
    /// The array part.
    pub array: ArrayKind,
}

impl FieldType {
    /// The canonical `.msg` spelling, e.g. `float64[6]`, `geometry_msgs/Pose[]`, `string<=8[<=3]`.
    pub fn canonical(&self) -> String {
        let base = self.base.canonical();
        match self.array {
            ArrayKind::Single => base,
            ArrayKind::Fixed(n) => format!("{base}[{n}]"),
            ArrayKind::Unbounded => format!("{base}[]"),
            ArrayKind::Bounded(n) => format!("{base}[<={n}]"),
        }
    }
}

/// A constant or default value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A `bool`.
    Bool(bool),
    /// Any integer type (range-checked against the type).
    Int(i128),
    /// `float32` or `float64`.
    Float(f64),
    /// A string.
    String(String),
    /// The default value of an array field.
    Array(Vec<Value>),
}

/// A field of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldDef {
    /// The name, e.g. `frame_id`.
    pub name: String,
    /// The type.
    pub ty: FieldType,
    /// The default value, if the `.msg` gives one.
    pub default: Option<Value>,
    /// The comment lines that document it.
    pub doc: Vec<String>,
    /// The 1-based line it is declared on (0 for the placeholder of an empty message).
    pub line: usize,
}

/// A constant of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantDef {
    /// The name, e.g. `IDLE`.
    pub name: String,
    /// The type: a primitive or an (optionally bounded) string, never an array.
    pub ty: FieldType,
    /// The value.
    pub value: Value,
    /// The text of the value as written.
    pub value_text: String,
    /// The comment lines that document it.
    pub doc: Vec<String>,
    /// The 1-based line.
    pub line: usize,
}

/// A parsed `.msg` file.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageDef {
    /// The package, e.g. `geometry_msgs`.
    pub package: String,
    /// The type, e.g. `Pose`.
    pub name: String,
    /// The file, as given to the parser (for error messages).
    pub file: String,
    /// The definition text: the file with `\r\n` made `\n` and trailing whitespace removed.
    pub definition: String,
    /// The comment lines that document the message as a whole.
    pub doc: Vec<String>,
    /// The fields in order. A message without fields gets the single `uint8`
    /// placeholder field `structure_needs_at_least_one_member`, as rosidl gives it.
    pub fields: Vec<FieldDef>,
    /// The constants in order.
    pub constants: Vec<ConstantDef>,
}

/// The name rosidl gives the placeholder member of a message without fields.
pub const EMPTY_PLACEHOLDER: &str = "structure_needs_at_least_one_member";

/// Whether `s` is a valid package name (`[a-z][a-z0-9_]*`, no `__`, no trailing `_`).
pub fn is_valid_package_name(s: &str) -> bool {
    is_lower_snake(s)
}

/// Whether `s` is a valid message type name (`[A-Z][A-Za-z0-9]*`).
pub fn is_valid_message_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_uppercase())
        && chars.all(|c| c.is_ascii_alphanumeric())
}

/// Whether `s` is a valid field name (`[a-z][a-z0-9_]*`, no `__`, no trailing `_`).
pub fn is_valid_field_name(s: &str) -> bool {
    is_lower_snake(s)
}

/// Whether `s` is a valid constant name (`[A-Z][A-Z0-9_]*`, no `__`, no trailing `_`).
pub fn is_valid_constant_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_uppercase())
        && chars.all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

fn is_lower_snake(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

/// Parses the `.msg` text of `package/name`; `file` is only used in error messages.
pub fn parse_message(
    package: &str,
    name: &str,
    file: &str,
    text: &str,
) -> Result<MessageDef, ParseError> {
    let err = |line: usize, message: String| ParseError {
        file: file.to_string(),
        line,
        message,
    };
    if !is_valid_package_name(package) {
        return Err(err(0, format!("invalid package name `{package}`")));
    }
    if !is_valid_message_name(name) {
        return Err(err(
            0,
            format!("invalid message name `{name}` (must be CamelCase: [A-Z][A-Za-z0-9]*)"),
        ));
    }
    let normalized = text.replace("\r\n", "\n");
    let mut msg = MessageDef {
        package: package.to_string(),
        name: name.to_string(),
        file: file.to_string(),
        definition: normalized.trim_end().to_string(),
        doc: Vec::new(),
        fields: Vec::new(),
        constants: Vec::new(),
    };

    // Comment lines seen since the last element, and whether a blank line followed them.
    let mut block: Vec<String> = Vec::new();
    let mut block_detached = false;
    // A comment block that starts on line 1 documents the message; `header_open` while it lasts.
    let mut header_open = false;
    let mut seen_element = false;

    for (index, raw) in normalized.lines().enumerate() {
        let line_no = index + 1;
        let (content, comment) = split_comment(raw);
        let content = content.trim();
        if content.is_empty() {
            match comment {
                Some(c) => {
                    if line_no == 1 {
                        header_open = true;
                    }
                    if block_detached && !seen_element {
                        // Detached comments before the first element describe the message.
                        msg.doc.append(&mut block);
                    }
                    block_detached = false;
                    block.push(c);
                }
                None => {
                    if header_open {
                        msg.doc.append(&mut block);
                        header_open = false;
                    } else if !block.is_empty() {
                        block_detached = true;
                    }
                }
            }
            continue;
        }
        if header_open || (block_detached && !seen_element) {
            msg.doc.append(&mut block);
            header_open = false;
        }
        block_detached = false;
        let mut doc = std::mem::take(&mut block);
        if let Some(c) = comment {
            doc.push(c);
        }
        seen_element = true;
        parse_element(&mut msg, content, doc, line_no).map_err(|m| err(line_no, m))?;
    }
    // Trailing comments document the message.
    msg.doc.append(&mut block);
    while msg.doc.last().is_some_and(|l| l.is_empty()) {
        msg.doc.pop();
    }
    while msg.doc.first().is_some_and(|l| l.is_empty()) {
        msg.doc.remove(0);
    }

    if msg.fields.is_empty() {
        msg.fields.push(FieldDef {
            name: EMPTY_PLACEHOLDER.to_string(),
            ty: FieldType {
                base: BaseType::Primitive(Primitive::UInt8),
                array: ArrayKind::Single,
            },
            default: None,
            doc: vec!["Placeholder: rosidl gives a message without fields this one member.".into()],
            line: 0,
        });
    }
    Ok(msg)
}

/// Splits a line into content and comment text (without the `#`s and surrounding blanks).
/// A `#` inside a quoted string (a quote that starts a token) does not start a comment.
fn split_comment(line: &str) -> (&str, Option<String>) {
    let mut quote: Option<char> = None;
    let mut prev: Option<char> = None;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => {
                let token_start = prev.is_none_or(|p| p.is_whitespace() || "=[,".contains(p));
                if (c == '"' || c == '\'') && token_start {
                    quote = Some(c);
                } else if c == '#' {
                    let comment = line[i..].trim_start_matches('#').trim().to_string();
                    return (&line[..i], Some(comment));
                }
            }
        }
        prev = Some(c);
    }
    (line, None)
}

fn parse_element(
    msg: &mut MessageDef,
    content: &str,
    doc: Vec<String>,
    line: usize,
) -> Result<(), String> {
    let (type_text, rest) = match content.find(char::is_whitespace) {
        Some(i) => (&content[..i], content[i..].trim_start()),
        None => {
            return Err(format!(
                "`{content}`: expected `TYPE name`, `TYPE name DEFAULT` or `TYPE NAME=VALUE`"
            ))
        }
    };
    let ty = parse_type(type_text, &msg.package)?;
    let name_len = rest
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    let name = &rest[..name_len];
    if name.is_empty() {
        return Err(format!(
            "`{content}`: expected a name after the type `{type_text}`"
        ));
    }
    if let Some(c) = rest[name_len..].chars().next() {
        if !c.is_whitespace() && c != '=' {
            return Err(format!(
                "`{content}`: unexpected `{}` after the name `{name}`",
                &rest[name_len..]
            ));
        }
    }
    let after = rest[name_len..].trim_start();

    if let Some(value_text) = after.strip_prefix('=') {
        // A constant.
        if !is_valid_constant_name(name) {
            return Err(format!(
                "invalid constant name `{name}` (must be UPPER_CASE: [A-Z][A-Z0-9_]*)"
            ));
        }
        if ty.array != ArrayKind::Single || matches!(ty.base, BaseType::Message { .. }) {
            return Err(format!(
                "constant `{name}`: constants must be of a primitive or string type, not `{}`",
                ty.canonical()
            ));
        }
        let value_text = value_text.trim();
        if value_text.is_empty() {
            return Err(format!("constant `{name}` has no value"));
        }
        let value =
            parse_scalar(&ty.base, value_text).map_err(|e| format!("constant `{name}`: {e}"))?;
        if msg.constants.iter().any(|c| c.name == name) {
            return Err(format!("constant `{name}` is declared twice"));
        }
        msg.constants.push(ConstantDef {
            name: name.to_string(),
            ty,
            value,
            value_text: value_text.to_string(),
            doc,
            line,
        });
        return Ok(());
    }

    // A field.
    if !is_valid_field_name(name) {
        return Err(format!(
            "invalid field name `{name}` (must be snake_case: [a-z][a-z0-9_]*, no `__`, no trailing `_`)"
        ));
    }
    let default = if after.is_empty() {
        None
    } else {
        if let BaseType::Message { .. } = ty.base {
            return Err(format!(
                "field `{name}`: a field of the nested type `{}` cannot have a default value",
                ty.canonical()
            ));
        }
        Some(parse_default(&ty, after).map_err(|e| format!("field `{name}`: default value: {e}"))?)
    };
    if msg.fields.iter().any(|f| f.name == name) {
        return Err(format!("field `{name}` is declared twice"));
    }
    msg.fields.push(FieldDef {
        name: name.to_string(),
        ty,
        default,
        doc,
        line,
    });
    Ok(())
}

/// Parses a type token such as `float64[6]`, `string<=5[<=3]` or `geometry_msgs/Pose[]`.
/// A type without a package is resolved in `package`.
pub fn parse_type(text: &str, package: &str) -> Result<FieldType, String> {
    let (base_text, array) = match text.find('[') {
        None => (text, ArrayKind::Single),
        Some(open) => {
            let Some(inner) = text[open + 1..].strip_suffix(']') else {
                return Err(format!(
                    "type `{text}`: malformed array suffix (expected `[]`, `[N]` or `[<=N]`)"
                ));
            };
            let array = if inner.is_empty() {
                ArrayKind::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                ArrayKind::Bounded(parse_size(n).map_err(|e| format!("type `{text}`: {e}"))?)
            } else {
                ArrayKind::Fixed(parse_size(inner).map_err(|e| format!("type `{text}`: {e}"))?)
            };
            (&text[..open], array)
        }
    };
    let base = if base_text == "string" {
        BaseType::String { bound: None }
    } else if let Some(n) = base_text.strip_prefix("string<=") {
        BaseType::String {
            bound: Some(parse_size(n).map_err(|e| format!("type `{text}`: {e}"))?),
        }
    } else if base_text == "wstring" || base_text.starts_with("wstring<=") || base_text == "wchar" {
        return Err(format!(
            "type `{text}`: wide characters/strings are not supported"
        ));
    } else if base_text == "time" || base_text == "duration" {
        return Err(format!(
            "type `{text}`: `{base_text}` is a ROS 1 type; use builtin_interfaces/{}",
            if base_text == "time" {
                "Time"
            } else {
                "Duration"
            }
        ));
    } else if let Some(p) = Primitive::from_ros_name(base_text) {
        BaseType::Primitive(p)
    } else if base_text.contains('/') {
        let parts: Vec<&str> = base_text.split('/').collect();
        let (pkg, name) = match parts.as_slice() {
            [pkg, name] => (*pkg, *name),
            [pkg, "msg", name] => (*pkg, *name),
            _ => {
                return Err(format!(
                    "type `{text}`: expected `pkg/Type` or `pkg/msg/Type`"
                ))
            }
        };
        if !is_valid_package_name(pkg) {
            return Err(format!("type `{text}`: invalid package name `{pkg}`"));
        }
        if !is_valid_message_name(name) {
            return Err(format!("type `{text}`: invalid message name `{name}`"));
        }
        BaseType::Message {
            package: pkg.to_string(),
            name: name.to_string(),
        }
    } else if is_valid_message_name(base_text) {
        BaseType::Message {
            package: package.to_string(),
            name: base_text.to_string(),
        }
    } else {
        return Err(format!("unknown type `{text}`"));
    };
    Ok(FieldType { base, array })
}

fn parse_size(text: &str) -> Result<usize, String> {
    if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "`{text}` is not a size (a positive decimal integer)"
        ));
    }
    match text.parse::<usize>() {
        Ok(0) => Err("a size must be positive".to_string()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("size `{text}` is too large")),
    }
}

fn parse_default(ty: &FieldType, text: &str) -> Result<Value, String> {
    if ty.array == ArrayKind::Single {
        return parse_scalar(&ty.base, text);
    }
    let Some(inner) = text.strip_prefix('[').and_then(|t| t.strip_suffix(']')) else {
        return Err(format!(
            "`{text}`: an array default must be written `[a, b, ...]`"
        ));
    };
    let items = split_list(inner)?;
    let values = items
        .iter()
        .map(|item| parse_scalar(&ty.base, item))
        .collect::<Result<Vec<_>, _>>()?;
    match ty.array {
        ArrayKind::Fixed(n) if values.len() != n => Err(format!(
            "`{text}` has {} elements, the array has {n}",
            values.len()
        )),
        ArrayKind::Bounded(n) if values.len() > n => Err(format!(
            "`{text}` has {} elements, more than the bound {n}",
            values.len()
        )),
        _ => Ok(Value::Array(values)),
    }
}

/// Splits the inside of `[...]` at commas outside quotes; an empty list gives no items.
fn split_list(inner: &str) -> Result<Vec<String>, String> {
    if inner.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut items = Vec::new();
    let mut current = String::new();
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in inner.chars() {
        match quote {
            Some(q) => {
                current.push(c);
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => match c {
                ',' => items.push(std::mem::take(&mut current)),
                '"' | '\'' => {
                    quote = Some(c);
                    current.push(c);
                }
                _ => current.push(c),
            },
        }
    }
    if quote.is_some() {
        return Err(format!("`[{inner}]`: unterminated string"));
    }
    items.push(current);
    let items: Vec<String> = items.into_iter().map(|s| s.trim().to_string()).collect();
    if items.iter().any(|s| s.is_empty()) {
        return Err(format!("`[{inner}]`: empty element"));
    }
    Ok(items)
}

fn parse_scalar(base: &BaseType, text: &str) -> Result<Value, String> {
    match base {
        BaseType::Primitive(Primitive::Bool) => match text.to_ascii_lowercase().as_str() {
            "true" | "1" => Ok(Value::Bool(true)),
            "false" | "0" => Ok(Value::Bool(false)),
            _ => Err(format!("`{text}` is not a bool (true, false, 1 or 0)")),
        },
        BaseType::Primitive(p @ (Primitive::Float32 | Primitive::Float64)) => {
            let v: f64 = text
                .parse()
                .map_err(|_| format!("`{text}` is not a {} value", p.ros_name()))?;
            if *p == Primitive::Float32 && v.is_finite() && (v as f32).is_infinite() {
                return Err(format!("`{text}` is out of the range of float32"));
            }
            Ok(Value::Float(v))
        }
        BaseType::Primitive(p) => {
            let (lo, hi) = p.int_range().expect("integer primitive");
            let digits = text.strip_prefix(['-', '+']).unwrap_or(text);
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return Err(format!("`{text}` is not a decimal integer"));
            }
            let v: i128 = text
                .parse()
                .map_err(|_| format!("`{text}` is out of the range of {}", p.ros_name()))?;
            if v < lo || v > hi {
                return Err(format!(
                    "`{text}` is out of the range of {} ({lo}..={hi})",
                    p.ros_name()
                ));
            }
            Ok(Value::Int(v))
        }
        BaseType::String { bound } => {
            let s = parse_string_literal(text)?;
            if let Some(n) = bound {
                if s.len() > *n {
                    return Err(format!("string of {} bytes exceeds the bound {n}", s.len()));
                }
            }
            Ok(Value::String(s))
        }
        BaseType::Message { .. } => Err("a nested message cannot have a value".to_string()),
    }
}

/// A string value: quoted with `"` or `'` (backslash escapes the quote and itself), or the
/// raw text when unquoted.
fn parse_string_literal(text: &str) -> Result<String, String> {
    let Some(q) = text.chars().next().filter(|c| *c == '"' || *c == '\'') else {
        return Ok(text.to_string());
    };
    let body = &text[1..];
    let mut out = String::new();
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some(e) if e == q || e == '\\' => out.push(e),
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some(e) => {
                    out.push('\\');
                    out.push(e);
                }
                None => return Err(format!("`{text}`: unterminated string")),
            }
        } else if c == q {
            let rest: String = chars.collect();
            if !rest.trim().is_empty() {
                return Err(format!(
                    "`{text}`: unexpected `{rest}` after the closing quote"
                ));
            }
            return Ok(out);
        } else {
            out.push(c);
        }
    }
    Err(format!("`{text}`: unterminated string"))
}
