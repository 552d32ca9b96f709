//! The `.msg` parser and the code generator of `build.rs`, tested directly: what they accept,
//! and that everything else is an error naming the file and the line.

#[allow(dead_code)]
#[path = "../codegen/mod.rs"]
mod codegen;

use codegen::generate::generate;
use codegen::parse::{parse_message, ArrayKind, BaseType, MessageDef, Primitive, Value};

fn parse(text: &str) -> MessageDef {
    parse_message("test_msgs", "Probe", "Probe.msg", text).unwrap_or_else(|e| panic!("{e}"))
}

fn parse_err(text: &str) -> String {
    match parse_message("test_msgs", "Probe", "Probe.msg", text) {
        Ok(m) => panic!("accepted: {m:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn fields_types_and_arrays() {
    let m = parse(
        "int8 a\nuint64[] b\nfloat32[4] c\nstring<=10 d\nstring[<=3] e\nstring<=2[5] f\n\
         Other g\nstd_msgs/Header h\ngeometry_msgs/msg/Pose[<=2] i\nbyte j\nchar k\n",
    );
    let got: Vec<String> = m
        .fields
        .iter()
        .map(|f| format!("{} {}", f.ty.canonical(), f.name))
        .collect();
    assert_eq!(
        got,
        [
            "int8 a",
            "uint64[] b",
            "float32[4] c",
            "string<=10 d",
            "string[<=3] e",
            "string<=2[5] f",
            "test_msgs/Other g",
            "std_msgs/Header h",
            "geometry_msgs/Pose[<=2] i",
            "byte j",
            "char k",
        ]
    );
    assert_eq!(m.fields[2].ty.array, ArrayKind::Fixed(4));
    assert_eq!(m.fields[4].ty.array, ArrayKind::Bounded(3));
    assert_eq!(m.fields[3].ty.base, BaseType::String { bound: Some(10) });
    assert_eq!(m.fields[0].line, 1);
    assert_eq!(m.fields[10].line, 11);
}

#[test]
fn constants_defaults_and_comments() {
    let m = parse(
        "# The probe.\n# Second line.\n\n# Mode constants.\nuint8 A=1 # first\nint16 B = -3\n\
         string S=\"x # y\"  # the comment\nstring RAW=it's raw\nbool T=True\nfloat64 F=1e-3\n\n\
         # The value.\nfloat64 v 0.5 # in m\nint32[] l [1, -2]\nstring[2] s ['a', \"b,c\"]\nbool f false\n\
         # A trailing remark.\n",
    );
    assert_eq!(m.doc, ["The probe.", "Second line.", "A trailing remark."]);
    let consts: Vec<(&str, &Value)> = m
        .constants
        .iter()
        .map(|c| (c.name.as_str(), &c.value))
        .collect();
    assert_eq!(
        consts,
        [
            ("A", &Value::Int(1)),
            ("B", &Value::Int(-3)),
            ("S", &Value::String("x # y".into())),
            ("RAW", &Value::String("it's raw".into())),
            ("T", &Value::Bool(true)),
            ("F", &Value::Float(1e-3)),
        ]
    );
    assert_eq!(m.constants[0].doc, ["Mode constants.", "first"]);
    assert_eq!(m.constants[2].doc, ["the comment"]);
    assert_eq!(m.fields[0].doc, ["The value.", "in m"]);
    assert_eq!(m.fields[0].default, Some(Value::Float(0.5)));
    assert_eq!(
        m.fields[1].default,
        Some(Value::Array(vec![Value::Int(1), Value::Int(-2)]))
    );
    assert_eq!(
        m.fields[2].default,
        Some(Value::Array(vec![
            Value::String("a".into()),
            Value::String("b,c".into())
        ]))
    );
    assert_eq!(m.fields[3].default, Some(Value::Bool(false)));
    assert!(m.fields[3].doc.is_empty());
    assert_eq!(m.definition.lines().count(), 17);
}

#[test]
fn header_comment_directly_before_a_field_documents_the_message() {
    let m = parse("# A point.\nfloat64 x\n# The y.\nfloat64 y\n");
    assert_eq!(m.doc, ["A point."]);
    assert!(m.fields[0].doc.is_empty());
    assert_eq!(m.fields[1].doc, ["The y."]);
}

#[test]
fn empty_message_gets_the_placeholder() {
    let m = parse("# Nothing.\nuint8 ONLY=1\n");
    assert_eq!(m.fields.len(), 1);
    assert_eq!(m.fields[0].name, "structure_needs_at_least_one_member");
    assert_eq!(m.fields[0].ty.base, BaseType::Primitive(Primitive::UInt8));
}

#[test]
fn crlf_and_trailing_whitespace() {
    let m = parse("int32 a\r\nint32 b\r\n\r\n\r\n");
    assert_eq!(m.definition, "int32 a\nint32 b");
    assert_eq!(m.fields.len(), 2);
}

#[test]
fn errors_name_file_and_line() {
    let cases: &[(&str, &str)] = &[
        ("int32 a\n\nfloat128 x\n", "Probe.msg:3: unknown type `float128`"),
        ("wstring w\n", "Probe.msg:1: type `wstring`: wide characters/strings are not supported"),
        ("int32 a\ntime t\n", "Probe.msg:2: type `time`: `time` is a ROS 1 type"),
        ("duration d\n", "Probe.msg:1: type `duration`"),
        ("int32[abc] a\n", "Probe.msg:1: type `int32[abc]`: `abc` is not a size"),
        ("int32[0] a\n", "Probe.msg:1: type `int32[0]`: a size must be positive"),
        ("int32[<=] a\n", "Probe.msg:1: type `int32[<=]`"),
        ("int32[3 a\n", "Probe.msg:1: type `int32[3`: malformed array suffix"),
        ("string<=x s\n", "Probe.msg:1: type `string<=x`"),
        ("int32\n", "Probe.msg:1: `int32`: expected `TYPE name`"),
        ("int32 Foo\n", "Probe.msg:1: invalid field name `Foo`"),
        ("int32 a__b\n", "Probe.msg:1: invalid field name `a__b`"),
        ("int32 a_\n", "Probe.msg:1: invalid field name `a_`"),
        ("int32 a: 3\n", "Probe.msg:1: `int32 a: 3`: unexpected `: 3` after the name `a`"),
        ("uint8 lower=1\n", "Probe.msg:1: invalid constant name `lower`"),
        ("uint8[2] A=1\n", "Probe.msg:1: constant `A`: constants must be of a primitive or string type"),
        ("std_msgs/Header H=1\n", "Probe.msg:1: constant `H`: constants must be"),
        ("uint8 A=256\n", "Probe.msg:1: constant `A`: `256` is out of the range of uint8"),
        ("int8 A=-129\n", "Probe.msg:1: constant `A`: `-129` is out of the range of int8"),
        ("uint8 A=0x10\n", "Probe.msg:1: constant `A`: `0x10` is not a decimal integer"),
        ("uint8 A=\n", "Probe.msg:1: constant `A` has no value"),
        ("uint8 A=1\nuint8 A=2\n", "Probe.msg:2: constant `A` is declared twice"),
        ("bool b 2\n", "Probe.msg:1: field `b`: default value: `2` is not a bool"),
        ("float64 f abc\n", "Probe.msg:1: field `f`: default value: `abc` is not a float64 value"),
        ("float32 f 1e39\n", "Probe.msg:1: field `f`: default value: `1e39` is out of the range of float32"),
        ("int32[3] a [1, 2]\n", "Probe.msg:1: field `a`: default value: `[1, 2]` has 2 elements, the array has 3"),
        ("int32[<=1] a [1, 2]\n", "Probe.msg:1: field `a`: default value: `[1, 2]` has 2 elements, more than the bound 1"),
        ("int32[] a 1\n", "Probe.msg:1: field `a`: default value: `1`: an array default must be written"),
        ("int32[] a [1,,2]\n", "Probe.msg:1: field `a`: default value: `[1,,2]`: empty element"),
        ("string s \"abc\n", "Probe.msg:1: field `s`: default value: `\"abc`: unterminated string"),
        ("string s \"a\" b\n", "Probe.msg:1: field `s`: default value: `\"a\" b`: unexpected ` b` after the closing quote"),
        ("string<=2 s \"abc\"\n", "Probe.msg:1: field `s`: default value: string of 3 bytes exceeds the bound 2"),
        ("Other o 1\n", "Probe.msg:1: field `o`: a field of the nested type `test_msgs/Other` cannot have a default value"),
        ("int32 a\nint32 a\n", "Probe.msg:2: field `a` is declared twice"),
        ("a/b/c/D x\n", "Probe.msg:1: type `a/b/c/D`: expected `pkg/Type` or `pkg/msg/Type`"),
        ("Bad_Pkg/Type x\n", "Probe.msg:1: type `Bad_Pkg/Type`: invalid package name `Bad_Pkg`"),
        ("pkg/lower x\n", "Probe.msg:1: type `pkg/lower`: invalid message name `lower`"),
    ];
    for (text, expected) in cases {
        let e = parse_err(text);
        assert!(
            e.starts_with(expected),
            "{text:?}\n  gave     {e}\n  expected {expected}..."
        );
    }
    let e = parse_message("Bad", "Probe", "x.msg", "int32 a").unwrap_err();
    assert_eq!(e.to_string(), "x.msg: invalid package name `Bad`");
    let e = parse_message("pkg", "probe", "x.msg", "int32 a").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("x.msg: invalid message name `probe`"),
        "{e}"
    );
}

fn msg(package: &str, name: &str, text: &str) -> MessageDef {
    parse_message(package, name, &format!("{package}/msg/{name}.msg"), text).unwrap()
}

#[test]
fn generator_checks_the_set_of_messages() {
    let e = generate(&[msg("a_msgs", "A", "int32 x\nB b\n")], "crate").unwrap_err();
    assert_eq!(
        e.to_string(),
        "a_msgs/msg/A.msg:2: field `b`: unknown type `a_msgs/B` (no such .msg among the inputs)"
    );
    let e = generate(
        &[
            msg("a_msgs", "A", "B b\n"),
            msg("a_msgs", "B", "int8 y\nA[] back\n"),
        ],
        "crate",
    )
    .unwrap_err();
    assert!(e.to_string().contains("contains itself"), "{e}");
    assert!(e.to_string().starts_with("a_msgs/msg/"), "{e}");
    let e = generate(
        &[
            msg("a_msgs", "A", "int8 x\n"),
            msg("a_msgs", "A", "int8 y\n"),
        ],
        "crate",
    )
    .unwrap_err();
    assert!(e.to_string().contains("defined twice"), "{e}");
    let e = generate(&[msg("a_msgs", "A", "int8 self\n")], "crate").unwrap_err();
    assert_eq!(
        e.to_string(),
        "a_msgs/msg/A.msg:1: field name `self` is a Rust keyword that cannot be an identifier"
    );
}

#[test]
fn generated_code_shape() {
    let code = generate(
        &[
            msg("a_msgs", "A", "# Doc with <html> and [brackets] and *stars*.\n# See https://example.org/a_b.\n\nB b\nint32 type\nfloat64[40] big\n"),
            msg("a_msgs", "B", "string<=3 s\nfloat64 w 1\n"),
        ],
        "::rt",
    )
    .unwrap();
    assert!(code.contains("pub mod a_msgs {"));
    assert!(code.contains("pub r#type: i32,"));
    assert!(code.contains("#[serde(with = \"::rt::__private::big_array\")]"));
    assert!(code.contains("pub big: [f64; 40],"));
    assert!(code.contains("impl ::rt::RosMessage for A {"));
    assert!(code.contains("::rt::RosMessage::check_bounds(&self.b)"));
    assert!(code.contains("::rt::__private::check_str(\"s\", &self.s, 3)?;"));
    assert!(code.contains("w: 1.0_f64,"));
    assert!(code.contains("Doc with \\\\<html\\\\> and \\\\[brackets\\\\] and \\\\*stars\\\\*."));
    assert!(code.contains("#[doc = \" See <https://example.org/a_b>.\"]"));
    assert!(code.contains("pub(crate) static ALL_TYPES: &[::rt::TypeInfo] = &["));
    assert!(code.contains("type_name: \"a_msgs/msg/A\""));
    assert!(code.contains("dds_type_name: \"a_msgs::msg::dds_::A_\""));
    // A derives Default only if nothing needs a manual one; the big array does.
    assert!(!code.contains("#[derive(Debug, Clone, PartialEq, Default, ::serde::Serialize, ::serde::Deserialize)]\n    #[serde(deny_unknown_fields)]\n    pub struct A"));
}
