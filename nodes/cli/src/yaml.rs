//! Messages as YAML text, both ways, as `ros2 topic echo` prints them and `ros2 topic pub`
//! reads them.
//!
//! **Printing.** `ros2 topic echo` turns the message into an ordered mapping and dumps it
//! with PyYAML in block style; [`to_yaml`] writes the same text from the message's serde
//! form ([`serde_norway::Value`], whose mappings keep the `.msg` field order): nested messages
//! indented by two spaces, sequences as `- item` lines at their key's indentation (`[]` when
//! empty), floats as Python's `repr` (`0.0`, `1.0e-05`, `.nan`), strings plain unless YAML
//! would read them as something else. Sequences and strings longer than the truncation
//! length are cut as `ros2 topic echo` cuts them (`'...'` after the first items). One
//! difference: a string with a line break is written double-quoted with `\n` escapes, where
//! PyYAML would fold it over several lines.
//!
//! **Reading.** `ros2 topic pub` starts from a default message and sets the fields the YAML
//! gives; [`fill_defaults`] does the same on the serde form: every field missing from the
//! YAML, at any depth, also inside sequences of messages, takes its `.msg` default, and a
//! field the type does not have is an error that names it and lists the fields it has.

use std::fmt::Write as _;

use pneumarm_interfaces::{type_info, visit_type, RosMessage, TypeVisitor};
use serde_norway::{Mapping, Value};

/// How long strings and sequences may be before [`to_yaml`] cuts them: `ros2 topic echo`'s
/// default `--truncate-length`.
pub const DEFAULT_TRUNCATE_LENGTH: usize = 128;

/// The message as `ros2 topic echo` prints it (without the `---` line that follows).
/// `truncate`: cut strings and sequences longer than this (`None`: `--full-length`).
pub fn message_to_yaml<T: RosMessage>(msg: &T, truncate: Option<usize>) -> Result<String, String> {
    let value = serde_norway::to_value(msg)
        .map_err(|e| format!("{}: cannot convert to YAML: {e}", T::type_name()))?;
    Ok(to_yaml(&value, truncate))
}

/// Block-style YAML of `value` as PyYAML dumps it for `ros2 topic echo`.
pub fn to_yaml(value: &Value, truncate: Option<usize>) -> String {
    let mut out = String::new();
    match value {
        Value::Mapping(m) if m.is_empty() => out.push_str("{}\n"),
        Value::Mapping(m) => write_mapping(&mut out, m, 0, truncate),
        Value::Sequence(s) if s.is_empty() => out.push_str("[]\n"),
        Value::Sequence(s) => write_sequence(&mut out, s, 0, truncate),
        other => {
            out.push_str(&scalar(other, truncate));
            out.push('\n');
        }
    }
    out
}

fn pad(out: &mut String, indent: usize) {
    out.extend(std::iter::repeat_n(' ', indent));
}

/// The entries of `m`, each line at `indent`.
fn write_mapping(out: &mut String, m: &Mapping, indent: usize, truncate: Option<usize>) {
    for (i, (k, v)) in m.iter().enumerate() {
        // The first entry of a mapping that is a sequence item follows the `- `.
        if i > 0 || !out.ends_with("- ") {
            pad(out, indent);
        }
        out.push_str(&scalar(k, None));
        out.push(':');
        match v {
            Value::Mapping(inner) if inner.is_empty() => out.push_str(" {}\n"),
            Value::Mapping(inner) => {
                out.push('\n');
                write_mapping(out, inner, indent + 2, truncate);
            }
            Value::Sequence(s) if s.is_empty() => out.push_str(" []\n"),
            Value::Sequence(s) => {
                out.push('\n');
                // PyYAML writes a mapping's sequence at the key's indentation.
                write_sequence(out, s, indent, truncate);
            }
            Value::Tagged(t) => {
                let _ = writeln!(out, " {}", scalar(&t.value, truncate));
            }
            other => {
                out.push(' ');
                out.push_str(&scalar(other, truncate));
                out.push('\n');
            }
        }
    }
}

/// The items of `s`, each `- ` at `indent`, cut after `truncate` items.
fn write_sequence(out: &mut String, s: &[Value], indent: usize, truncate: Option<usize>) {
    let cut = truncate.is_some_and(|n| s.len() > n);
    let shown = if cut {
        truncate.unwrap_or(s.len())
    } else {
        s.len()
    };
    for item in &s[..shown] {
        if !out.ends_with("- ") {
            pad(out, indent);
        }
        out.push_str("- ");
        match item {
            Value::Mapping(m) if m.is_empty() => out.push_str("{}\n"),
            Value::Mapping(m) => write_mapping(out, m, indent + 2, truncate),
            Value::Sequence(inner) if inner.is_empty() => out.push_str("[]\n"),
            Value::Sequence(inner) => write_sequence(out, inner, indent + 2, truncate),
            other => {
                out.push_str(&scalar(other, truncate));
                out.push('\n');
            }
        }
    }
    if cut {
        pad(out, indent);
        out.push_str("- '...'\n");
    }
}

/// A scalar as PyYAML writes it.
fn scalar(v: &Value, truncate: Option<usize>) -> String {
    match v {
        Value::Null => "null".to_string(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                python_float(n.as_f64().unwrap_or(f64::NAN))
            }
        }
        Value::String(s) => {
            let cut;
            let text = match truncate {
                Some(n) if s.chars().count() > n => {
                    cut = format!("{}...", s.chars().take(n).collect::<String>());
                    &cut
                }
                _ => s,
            };
            quote_string(text)
        }
        Value::Tagged(t) => scalar(&t.value, truncate),
        // Not scalars; written in flow style should they ever get here.
        other => serde_norway::to_string(other)
            .map(|s| s.trim_end().to_string())
            .unwrap_or_default(),
    }
}

/// A float as PyYAML writes it: Python's `repr` (shortest digits that read back the same;
/// exponent form below 1e-4 and from 1e16 on, with at least two exponent digits), a `.0`
/// added before an exponent that has no point, `.nan`, `.inf`, `-.inf`.
pub fn python_float(x: f64) -> String {
    if x.is_nan() {
        return ".nan".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 { ".inf" } else { "-.inf" }.to_string();
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0.0" } else { "0.0" }.to_string();
    }
    // Rust's `{:e}` gives the shortest round-trip digits: "-1.2345e-7".
    let sci = format!("{x:e}");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if !(-4..16).contains(&exp) {
        let rest = &digits[1..];
        let frac = if rest.is_empty() { "0" } else { rest };
        let esign = if exp < 0 { '-' } else { '+' };
        return format!("{sign}{}.{frac}e{esign}{:02}", &digits[..1], exp.abs());
    }
    let n = digits.len() as i32;
    if exp < 0 {
        let zeros = "0".repeat((-exp - 1) as usize);
        format!("{sign}0.{zeros}{digits}")
    } else if exp + 1 >= n {
        let zeros = "0".repeat((exp + 1 - n) as usize);
        format!("{sign}{digits}{zeros}.0")
    } else {
        let (int, frac) = digits.split_at((exp + 1) as usize);
        format!("{sign}{int}.{frac}")
    }
}

/// A string plain where YAML reads it back as the same string, else single-quoted, or
/// double-quoted with escapes when it holds line breaks or other control characters.
fn quote_string(s: &str) -> String {
    if s.chars().any(|c| c.is_control()) {
        let mut out = String::from("\"");
        for c in s.chars() {
            match c {
                '"' => out.push_str("\\\""),
                '\\' => out.push_str("\\\\"),
                '\n' => out.push_str("\\n"),
                '\t' => out.push_str("\\t"),
                '\r' => out.push_str("\\r"),
                c if c.is_control() => {
                    let _ = write!(out, "\\u{:04X}", c as u32);
                }
                c => out.push(c),
            }
        }
        out.push('"');
        return out;
    }
    if plain_is_safe(s) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "''"))
    }
}

/// Whether `s` can be written without quotes: not empty, no leading or trailing space, no
/// leading indicator, no `: ` or ` #`, and not something YAML 1.1 (PyYAML's resolver)
/// would read as null, a bool, a number or a timestamp.
fn plain_is_safe(s: &str) -> bool {
    let Some(first) = s.chars().next() else {
        return false;
    };
    if s.starts_with(' ') || s.ends_with(' ') || s.ends_with(':') {
        return false;
    }
    if "-?:,[]{}#&*!|>'\"%@`".contains(first) {
        return false;
    }
    if s.contains(": ") || s.contains(" #") {
        return false;
    }
    let lower = s.to_ascii_lowercase();
    const WORDS: &[&str] = &[
        "null", "~", "true", "false", "yes", "no", "on", "off", ".nan", ".inf", "-.inf", "+.inf",
        "=", "<<",
    ];
    if WORDS.contains(&lower.as_str()) {
        return false;
    }
    // Numbers in any of YAML 1.1's spellings (ints with `_`, hex, octal, floats, sexagesimal)
    // and dates start with a digit, or a sign or point and a digit.
    let numeric_start = first.is_ascii_digit()
        || (matches!(first, '+' | '.') && s[1..].starts_with(|c: char| c.is_ascii_digit()));
    if numeric_start && looks_numeric(s) {
        return false;
    }
    true
}

/// Whether `s` (starting like a number) could be one of YAML 1.1's numbers or dates as
/// PyYAML resolves them: after a sign, `0x` and hex digits, `0b` and binary digits, or only
/// digits, `_`, `.`, `:`, an exponent and a date's `-`, `T`, `Z` and space. Errs on the side
/// of quoting.
fn looks_numeric(s: &str) -> bool {
    let body = s.strip_prefix(['+', '-']).unwrap_or(s);
    if let Some(hex) = body.strip_prefix("0x") {
        return hex.chars().all(|c| c.is_ascii_hexdigit() || c == '_');
    }
    if let Some(bin) = body.strip_prefix("0b") {
        return bin.chars().all(|c| matches!(c, '0' | '1' | '_'));
    }
    body.chars()
        .all(|c| c.is_ascii_digit() || "+-._:eETtZz ".contains(c))
}

/// [`fill_defaults`] then the typed message: what `ros2 topic pub TOPIC TYPE 'YAML'` sends.
pub fn message_from_yaml<T: RosMessage>(text: &str) -> Result<T, String> {
    let given: Value = if text.trim().is_empty() {
        Value::Mapping(Mapping::new())
    } else {
        serde_norway::from_str(text).map_err(|e| format!("the message is not YAML: {e}"))?
    };
    let full = fill_defaults(&T::type_name(), given)?;
    serde_path_to_error::deserialize::<_, T>(full).map_err(|e| {
        let path = e.path().to_string();
        format!("{} field `{path}`: {}", T::type_name(), e.inner())
    })
}

struct DefaultValue;

impl TypeVisitor for DefaultValue {
    type Output = Result<Value, String>;
    fn visit<T: RosMessage>(self) -> Result<Value, String> {
        serde_norway::to_value(T::default()).map_err(|e| format!("{}: {e}", T::type_name()))
    }
}

/// The default message of `type_name` (`pkg/msg/Type` or `pkg/Type`) with the fields of
/// `given` (a mapping, or null for none) put in, recursively.
pub fn fill_defaults(type_name: &str, given: Value) -> Result<Value, String> {
    let info = type_info(type_name).ok_or_else(|| format!("unknown message type {type_name}"))?;
    let default = visit_type(type_name, DefaultValue)
        .ok_or_else(|| format!("unknown message type {type_name}"))??;
    let Value::Mapping(mut out) = default else {
        return Err(format!("{type_name}: the default is not a mapping"));
    };
    let given = match given {
        Value::Null => return Ok(Value::Mapping(out)),
        Value::Mapping(m) => m,
        other => {
            return Err(format!(
                "{}: expected a mapping of fields, got {}",
                info.type_name,
                scalar(&other, Some(40))
            ))
        }
    };
    for (key, value) in given {
        let Some(name) = key.as_str() else {
            return Err(format!(
                "{}: field names are strings, got {}",
                info.type_name,
                scalar(&key, Some(40))
            ));
        };
        let Some(field) = info.fields.iter().find(|f| f.name == name) else {
            let names: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
            return Err(format!(
                "{} has no field `{name}` (its fields: {})",
                info.type_name,
                names.join(", ")
            ));
        };
        let (base, is_array) = match field.ros_type.find('[') {
            Some(i) => (&field.ros_type[..i], true),
            None => (field.ros_type, false),
        };
        let value = if base.contains('/') {
            let nested = |v: Value| {
                fill_defaults(base, v).map_err(|e| format!("{}.{name}: {e}", info.type_name))
            };
            match (is_array, value) {
                (true, Value::Sequence(items)) => Value::Sequence(
                    items
                        .into_iter()
                        .map(nested)
                        .collect::<Result<Vec<_>, _>>()?,
                ),
                (true, other) => {
                    return Err(format!(
                        "{}.{name}: expected a list of {base}, got {}",
                        info.type_name,
                        scalar(&other, Some(40))
                    ))
                }
                (false, v) => nested(v)?,
            }
        } else {
            value
        };
        out.insert(Value::String(name.to_string()), value);
    }
    Ok(Value::Mapping(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pneumarm_interfaces::all_types;
    use pneumarm_interfaces::builtin_interfaces::Time;
    use pneumarm_interfaces::geometry_msgs::{Transform, TransformStamped, Vector3};
    use pneumarm_interfaces::sensor_msgs::JointState;
    use pneumarm_interfaces::std_msgs::{Bool, Header, String as RosString};
    use pneumarm_interfaces::tf2_msgs::TFMessage;

    #[test]
    fn floats_print_as_python_repr() {
        for (x, text) in [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (0.1, "0.1"),
            (100.0, "100.0"),
            (493325.0, "493325.0"),
            (0.0001, "0.0001"),
            (0.00012, "0.00012"),
            (1e-5, "1.0e-05"),
            (1.5e-7, "1.5e-07"),
            (-3.25e-10, "-3.25e-10"),
            (1e15, "1000000000000000.0"),
            (1e16, "1.0e+16"),
            (1.2345e17, "1.2345e+17"),
            (1e300, "1.0e+300"),
            (123.456, "123.456"),
            (std::f64::consts::PI, "3.141592653589793"),
            (f64::NAN, ".nan"),
            (f64::INFINITY, ".inf"),
            (f64::NEG_INFINITY, "-.inf"),
        ] {
            assert_eq!(python_float(x), text, "{x:e}");
        }
        // Every printed float reads back as the same value.
        for x in [
            1e-5,
            1.5e-7,
            0.1,
            1e16,
            123.456,
            2.0f64.powi(-30),
            6.02214076e23,
        ] {
            let back: f64 = serde_norway::from_str(&python_float(x)).unwrap();
            assert_eq!(back, x);
        }
    }

    #[test]
    fn strings_are_quoted_only_where_yaml_would_misread_them() {
        for (s, text) in [
            ("base_link", "base_link"),
            ("left_s1_p1", "left_s1_p1"),
            ("hello world", "hello world"),
            ("", "''"),
            ("true", "'true'"),
            ("No", "'No'"),
            ("null", "'null'"),
            ("~", "'~'"),
            ("123", "'123'"),
            ("1.5", "'1.5'"),
            ("1e3", "'1e3'"),
            ("0x1F", "'0x1F'"),
            ("2001-12-14", "'2001-12-14'"),
            (".inf", "'.inf'"),
            ("-x", "'-x'"),
            ("a: b", "'a: b'"),
            ("it's", "it's"),
            ("'q'", "'''q'''"),
            (" lead", "' lead'"),
            ("x #y", "'x #y'"),
            ("12ab_c", "12ab_c"),
            ("two\nlines", "\"two\\nlines\""),
        ] {
            assert_eq!(quote_string(s), text, "{s:?}");
            // And reads back as the same string.
            let back: String = serde_norway::from_str(&quote_string(s)).unwrap();
            assert_eq!(back, s);
        }
    }

    #[test]
    fn a_message_prints_as_ros2_topic_echo_does() {
        let js = JointState {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 340000000,
                },
                frame_id: String::new(),
            },
            name: vec!["left_shoulder_rot".into(), "true".into()],
            position: vec![0.5, -1e-5],
            velocity: vec![],
            effort: vec![0.0, 2.0],
        };
        let text = message_to_yaml(&js, Some(DEFAULT_TRUNCATE_LENGTH)).unwrap();
        assert_eq!(
            text,
            "header:\n  stamp:\n    sec: 12\n    nanosec: 340000000\n  frame_id: ''\n\
             name:\n- left_shoulder_rot\n- 'true'\nposition:\n- 0.5\n- -1.0e-05\n\
             velocity: []\neffort:\n- 0.0\n- 2.0\n"
        );
        assert_eq!(
            message_to_yaml(&Bool { data: true }, None).unwrap(),
            "data: true\n"
        );
    }

    #[test]
    fn sequences_of_messages_indent_under_their_dash() {
        let tf = TFMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp: Time::default(),
                    frame_id: "base_link".into(),
                },
                child_frame_id: "ball".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: 0.25,
                        y: 0.0,
                        z: 1.0,
                    },
                    ..Transform::default()
                },
            }],
        };
        let text = message_to_yaml(&tf, None).unwrap();
        assert_eq!(
            text,
            "transforms:\n- header:\n    stamp:\n      sec: 0\n      nanosec: 0\n    \
             frame_id: base_link\n  child_frame_id: ball\n  transform:\n    translation:\n      \
             x: 0.25\n      y: 0.0\n      z: 1.0\n    rotation:\n      x: 0.0\n      y: 0.0\n      \
             z: 0.0\n      w: 1.0\n"
        );
    }

    #[test]
    fn long_sequences_and_strings_are_cut_like_ros2() {
        let js = JointState {
            position: (0..5).map(f64::from).collect(),
            ..JointState::default()
        };
        let text = message_to_yaml(&js, Some(3)).unwrap();
        assert!(
            text.contains("position:\n- 0.0\n- 1.0\n- 2.0\n- '...'\nvelocity"),
            "{text}"
        );
        let s = RosString {
            data: "abcdef".into(),
        };
        assert_eq!(message_to_yaml(&s, Some(4)).unwrap(), "data: abcd...\n");
        assert_eq!(message_to_yaml(&s, None).unwrap(), "data: abcdef\n");
    }

    /// Every suite type: the printed sample is YAML that reads back into the same message.
    #[test]
    fn every_type_prints_yaml_that_reads_back() {
        struct RoundTrip(u64);
        impl TypeVisitor for RoundTrip {
            type Output = Result<(), String>;
            fn visit<T: RosMessage>(self) -> Result<(), String> {
                let info = type_info(&T::type_name()).unwrap();
                let json = (info.sample_json)(self.0);
                let msg: T = serde_json::from_value(json).map_err(|e| e.to_string())?;
                let text = message_to_yaml(&msg, None)?;
                let back: T = message_from_yaml(&text)?;
                // NaN samples compare unequal: compare the printed forms then.
                if back != msg && message_to_yaml(&back, None)? != text {
                    return Err(format!("{}: {text}", T::type_name()));
                }
                Ok(())
            }
        }
        for t in all_types() {
            for seed in 0..4 {
                visit_type(t.type_name, RoundTrip(seed))
                    .unwrap()
                    .unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }

    #[test]
    fn missing_fields_take_their_defaults_at_any_depth() {
        let msg: Bool = message_from_yaml("{data: true}").unwrap();
        assert!(msg.data);
        let msg: Bool = message_from_yaml("").unwrap();
        assert!(!msg.data);
        let js: JointState =
            message_from_yaml("{header: {stamp: {sec: 3}}, name: [a, b], position: [1, 2.5]}")
                .unwrap();
        assert_eq!(js.header.stamp.sec, 3);
        assert_eq!(js.header.stamp.nanosec, 0);
        assert_eq!(js.name, ["a", "b"]);
        assert_eq!(js.position, [1.0, 2.5]);
        assert!(js.velocity.is_empty());
        // Inside a sequence of messages, too: the quaternion defaults to the identity.
        let tf: TFMessage =
            message_from_yaml("transforms: [{child_frame_id: ball}, {header: {frame_id: w}}]")
                .unwrap();
        assert_eq!(tf.transforms.len(), 2);
        assert_eq!(tf.transforms[0].child_frame_id, "ball");
        assert_eq!(tf.transforms[0].transform.rotation.w, 1.0);
        assert_eq!(tf.transforms[1].header.frame_id, "w");
    }

    #[test]
    fn bad_yaml_is_an_error_that_says_where() {
        let e = message_from_yaml::<Bool>("{dta: true}").unwrap_err();
        assert!(e.contains("no field `dta`") && e.contains("data"), "{e}");
        let e = message_from_yaml::<JointState>("{header: {stamp: {secs: 1}}}").unwrap_err();
        assert!(
            e.contains("builtin_interfaces/msg/Time has no field `secs`"),
            "{e}"
        );
        let e = message_from_yaml::<JointState>("{position: [a]}").unwrap_err();
        assert!(e.contains("position"), "{e}");
        let e = message_from_yaml::<JointState>("{header: 3}").unwrap_err();
        assert!(e.contains("expected a mapping"), "{e}");
        let e = message_from_yaml::<Bool>("{data: [").unwrap_err();
        assert!(e.contains("not YAML"), "{e}");
    }
}
