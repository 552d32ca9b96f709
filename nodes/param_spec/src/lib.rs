//! Parameters declared once: each parameter of a core (or of a node's own settings) is one
//! [`Param`] — name, type, unit, default, range, read-only, description — and from that one
//! declaration follow
//!
//! - the range checks of the struct that holds the values ([`Checked`], the `check_ranges`
//!   method [`declare!`] writes), with errors that hold the offending values ([`CheckError`]);
//! - the node's `describe_parameters` answer (`pneumarm_node` reads [`Param::read_only`],
//!   [`Param::float_range`], [`Param::integer_range`] and [`Param::description`]);
//! - the tables of docs/PARAMETERS.md ([`markdown_table`]; a test regenerates them and fails
//!   when the file is stale).
//!
//! No dependencies: the cores, which build without DDS, declare their parameters with it.
//!
//! ```
//! use pneumarm_param::{declare, Range};
//!
//! declare! {
//!     /// A toy core's parameters.
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct Toy {
//!         /// The gain.
//!         gain: f64 = 2.0, "1/s", Range::closed(0.0, 10.0), online;
//!         /// How many.
//!         count: u32 = 3, "", Range::integers(1, 8), read_only;
//!     }
//! }
//!
//! let mut t = Toy::declared_defaults();
//! assert_eq!(t.check_ranges(), Ok(()));
//! t.gain = 11.0;
//! let e = t.check_ranges().unwrap_err();
//! assert_eq!(e.name(), "gain");
//! assert_eq!(e.reason(), "11: must be in [0, 10] 1/s");
//! ```
#![warn(missing_docs)]

use std::fmt;

/// A parameter's type, as ROS 2 names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `double`.
    Double,
    /// `integer`.
    Integer,
    /// `bool`.
    Bool,
    /// `string`.
    Text,
}

impl Kind {
    /// ROS 2's name of the type, as `ros2 param describe` prints it.
    pub const fn ros_name(self) -> &'static str {
        match self {
            Kind::Double => "double",
            Kind::Integer => "integer",
            Kind::Bool => "bool",
            Kind::Text => "string",
        }
    }
}

/// A declared default value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A double.
    Double(f64),
    /// An integer.
    Integer(i64),
    /// A boolean.
    Bool(bool),
    /// Text.
    Text(&'static str),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // As YAML writes it: a double always with a point or an exponent.
            Value::Double(v) => write!(f, "{v:?}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Text(v) => write!(f, "{v:?}"),
        }
    }
}

/// The values a parameter may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Any value of its type.
    Any,
    /// Finite doubles between `min` and `max`; either end may be open (excluded). An
    /// infinite end is always open: the value must be finite.
    Float {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
        /// Whether `min` itself is excluded.
        min_open: bool,
        /// Whether `max` itself is excluded.
        max_open: bool,
    },
    /// Integers in `[min, max]`.
    Integer {
        /// Lowest.
        min: i64,
        /// Highest.
        max: i64,
    },
    /// One of these texts.
    OneOf(&'static [&'static str]),
}

impl Range {
    /// Finite and greater than 0: (0, ∞).
    pub const fn positive() -> Range {
        Range::Float {
            min: 0.0,
            max: f64::INFINITY,
            min_open: true,
            max_open: true,
        }
    }

    /// Finite and at least `min`: [min, ∞).
    pub const fn at_least(min: f64) -> Range {
        Range::Float {
            min,
            max: f64::INFINITY,
            min_open: false,
            max_open: true,
        }
    }

    /// `[min, max]`.
    pub const fn closed(min: f64, max: f64) -> Range {
        Range::Float {
            min,
            max,
            min_open: false,
            max_open: false,
        }
    }

    /// `(min, max]`.
    pub const fn open_closed(min: f64, max: f64) -> Range {
        Range::Float {
            min,
            max,
            min_open: true,
            max_open: false,
        }
    }

    /// Integers in `[min, max]`.
    pub const fn integers(min: i64, max: i64) -> Range {
        Range::Integer { min, max }
    }

    /// Whether the double `v` is in range (never for NaN or an infinity).
    pub fn contains_f64(&self, v: f64) -> bool {
        match *self {
            Range::Any => !v.is_nan(),
            Range::Float {
                min,
                max,
                min_open,
                max_open,
            } => {
                v.is_finite()
                    && if min_open { v > min } else { v >= min }
                    && if max_open { v < max } else { v <= max }
            }
            Range::Integer { min, max } => v >= min as f64 && v <= max as f64,
            Range::OneOf(_) => false,
        }
    }

    /// Whether the integer `v` is in range.
    pub fn contains_i64(&self, v: i64) -> bool {
        match *self {
            Range::Integer { min, max } => (min..=max).contains(&v),
            other => other.contains_f64(v as f64),
        }
    }

    /// Whether the text `v` is allowed.
    pub fn contains_text(&self, v: &str) -> bool {
        match self {
            Range::OneOf(allowed) => allowed.contains(&v),
            _ => true,
        }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Any => write!(f, "any"),
            Range::Float {
                min,
                max,
                min_open,
                max_open,
            } => {
                let end = |v: f64| {
                    if v == f64::INFINITY {
                        "inf".to_string()
                    } else if v == f64::NEG_INFINITY {
                        "-inf".to_string()
                    } else {
                        format!("{v}")
                    }
                };
                write!(
                    f,
                    "{}{}, {}{}",
                    if min_open || min.is_infinite() {
                        '('
                    } else {
                        '['
                    },
                    end(min),
                    end(max),
                    if max_open || max.is_infinite() {
                        ')'
                    } else {
                        ']'
                    },
                )
            }
            Range::Integer { min, max } => write!(f, "{min}..={max}"),
            Range::OneOf(allowed) => write!(f, "one of {}", allowed.join(", ")),
        }
    }
}

/// One parameter, declared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The dotted name, as ROS 2 shows it; `*` stands for one name token (`left.*.sigma_per_s`).
    pub name: &'static str,
    /// The type.
    pub kind: Kind,
    /// The unit ("" for none).
    pub unit: &'static str,
    /// The default: the value of the shipped parameter file, where the core has one (a test
    /// of each core checks that the two agree).
    pub default: Value,
    /// The values it may take.
    pub range: Range,
    /// Whether it cannot change while the node runs.
    pub read_only: bool,
    /// What it is, as written in the declaration (see [`Param::description`]).
    pub doc: &'static str,
}

impl Param {
    /// The description on one line (the declaration's doc comment, its lines joined).
    pub fn description(&self) -> String {
        self.doc.split_whitespace().collect::<Vec<_>>().join(" ")
    }

    /// The range as ROS 2's `floating_point_range` gives it (inclusive ends; an infinite end
    /// as ±`f64::MAX`), for a double with a range.
    pub fn float_range(&self) -> Option<(f64, f64)> {
        match (self.kind, self.range) {
            (Kind::Double, Range::Float { min, max, .. }) => {
                Some((min.max(-f64::MAX), max.min(f64::MAX)))
            }
            _ => None,
        }
    }

    /// The range as ROS 2's `integer_range` gives it, for an integer with a range.
    pub fn integer_range(&self) -> Option<(i64, i64)> {
        match (self.kind, self.range) {
            (Kind::Integer, Range::Integer { min, max }) => Some((min, max)),
            _ => None,
        }
    }

    /// Whether the dotted `name` is this parameter (`*` in the declared name matches one
    /// token).
    pub fn matches(&self, name: &str) -> bool {
        let mut want = self.name.split('.');
        let mut got = name.split('.');
        loop {
            match (want.next(), got.next()) {
                (None, None) => return true,
                (Some(w), Some(g)) if w == "*" || w == g => {}
                _ => return false,
            }
        }
    }

    /// The check of the double `value` of the parameter named `name` (this one, or an instance
    /// of a `*` pattern).
    pub fn check_f64(&self, name: &str, value: f64) -> Result<(), CheckError> {
        if self.range.contains_f64(value) {
            Ok(())
        } else {
            Err(CheckError::OutOfRange {
                name: name.to_string(),
                value,
                range: self.range,
                unit: self.unit,
            })
        }
    }

    /// The check of the integer `value`.
    pub fn check_i64(&self, name: &str, value: i64) -> Result<(), CheckError> {
        if self.range.contains_i64(value) {
            Ok(())
        } else {
            Err(CheckError::OutOfRange {
                name: name.to_string(),
                value: value as f64,
                range: self.range,
                unit: self.unit,
            })
        }
    }

    /// The check of the text `value`.
    pub fn check_text(&self, name: &str, value: &str) -> Result<(), CheckError> {
        match self.range {
            Range::OneOf(allowed) if !allowed.contains(&value) => Err(CheckError::NotOneOf {
                name: name.to_string(),
                value: value.to_string(),
                allowed,
            }),
            _ => Ok(()),
        }
    }
}

/// The declaration of the dotted `name` in `params`, if any.
pub fn find<'a>(params: &'a [Param], name: &str) -> Option<&'a Param> {
    params.iter().find(|p| p.matches(name))
}

/// A parameter value the checks refuse, with the values involved.
#[derive(Debug, Clone, PartialEq)]
pub enum CheckError {
    /// Outside its declared range (NaN and infinities included).
    OutOfRange {
        /// The dotted name.
        name: String,
        /// The value given.
        value: f64,
        /// The declared range.
        range: Range,
        /// Its unit.
        unit: &'static str,
    },
    /// Not one of the declared texts.
    NotOneOf {
        /// The dotted name.
        name: String,
        /// The value given.
        value: String,
        /// The texts allowed.
        allowed: &'static [&'static str],
    },
    /// Must exceed another parameter (a consistency check across parameters).
    NotAbove {
        /// The dotted name.
        name: String,
        /// Its value.
        value: f64,
        /// The parameter it must exceed.
        bound_name: String,
        /// That parameter's value.
        bound: f64,
    },
    /// Must be below another parameter.
    NotBelow {
        /// The dotted name.
        name: String,
        /// Its value.
        value: f64,
        /// The parameter it must stay below.
        bound_name: String,
        /// That parameter's value.
        bound: f64,
    },
}

impl CheckError {
    /// The dotted name of the parameter refused.
    pub fn name(&self) -> &str {
        match self {
            CheckError::OutOfRange { name, .. }
            | CheckError::NotOneOf { name, .. }
            | CheckError::NotAbove { name, .. }
            | CheckError::NotBelow { name, .. } => name,
        }
    }

    /// Why, without the name: `-1: must be in [0, 100] 1/s`.
    pub fn reason(&self) -> String {
        match self {
            CheckError::OutOfRange {
                value, range, unit, ..
            } => {
                let unit = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                };
                if *range == Range::positive() {
                    format!("{value}: must be positive")
                } else {
                    format!("{value}: must be in {range}{unit}")
                }
            }
            CheckError::NotOneOf { value, allowed, .. } => {
                format!("{value:?}: must be one of {}", allowed.join(", "))
            }
            CheckError::NotAbove {
                value,
                bound_name,
                bound,
                ..
            } => format!("{value}: must exceed {bound_name} = {bound}"),
            CheckError::NotBelow {
                value,
                bound_name,
                bound,
                ..
            } => format!("{value}: must be below {bound_name} = {bound}"),
        }
    }
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.name(), self.reason())
    }
}

impl std::error::Error for CheckError {}

/// `value` (of `name`) must exceed `bound` (of `bound_name`).
pub fn check_above(name: &str, value: f64, bound_name: &str, bound: f64) -> Result<(), CheckError> {
    if value > bound {
        Ok(())
    } else {
        Err(CheckError::NotAbove {
            name: name.to_string(),
            value,
            bound_name: bound_name.to_string(),
            bound,
        })
    }
}

/// `value` (of `name`) must be below `bound` (of `bound_name`).
pub fn check_below(name: &str, value: f64, bound_name: &str, bound: f64) -> Result<(), CheckError> {
    if value < bound {
        Ok(())
    } else {
        Err(CheckError::NotBelow {
            name: name.to_string(),
            value,
            bound_name: bound_name.to_string(),
            bound,
        })
    }
}

/// A field type that its declaration can check.
pub trait Checked {
    /// Checks the value of the parameter `name` against `param`.
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError>;
}

impl Checked for f64 {
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
        param.check_f64(name, *self)
    }
}

macro_rules! checked_integer {
    ($($t:ty),*) => {$(
        impl Checked for $t {
            fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
                match i64::try_from(*self) {
                    Ok(v) => param.check_i64(name, v),
                    Err(_) => param.check_f64(name, *self as f64),
                }
            }
        }
    )*};
}
checked_integer!(i64, i32, u32, u64, usize);

impl Checked for bool {
    fn check(&self, _name: &str, _param: &Param) -> Result<(), CheckError> {
        Ok(())
    }
}

impl Checked for String {
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
        param.check_text(name, self)
    }
}

/// The Markdown table of `params` (docs/PARAMETERS.md): name, type, unit, default, range,
/// read-only, description.
pub fn markdown_table(params: &[Param]) -> String {
    let mut out = String::from(
        "| name | type | unit | default | range | read-only | description |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for p in params {
        let range = match p.range {
            Range::Any => String::new(),
            r => r.to_string(),
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} |\n",
            p.name,
            p.kind.ros_name(),
            p.unit,
            p.default,
            range,
            if p.read_only { "yes" } else { "no" },
            p.description().replace('|', "\\|"),
        ));
    }
    out
}

/// Declares a struct of parameters and, in the same place, each field's [`Param`]:
///
/// ```text
/// declare! {
///     /// doc of the struct
///     #[derive(...)] #[serde(...)]      // any attributes
///     pub struct Name {
///         /// description of the field (its doc comment)
///         field: f64 = DEFAULT, "UNIT", RANGE, read_only;   // or `online`
///     }
/// }
/// ```
///
/// Field types: `f64`, `i64`, `i32`, `u32`, `u64`, `usize`, `bool`, `String` (its default a
/// `&'static str`). Every field is `pub`. Writes `Name::PARAMS` (the declarations in field
/// order), `Name::declared_defaults()` and `Name::check_ranges()` (each field against its
/// range, in field order; the first refusal).
#[macro_export]
macro_rules! declare {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ident = $default:expr, $unit:literal, $range:expr, $access:ident;
            )*
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                pub $field: $ty,
            )*
        }

        impl $name {
            /// The declaration of each parameter, in field order.
            pub const PARAMS: &'static [$crate::Param] = &[
                $(
                    $crate::Param {
                        name: stringify!($field),
                        kind: $crate::__kind!($ty),
                        unit: $unit,
                        default: $crate::__value!($ty, $default),
                        range: $range,
                        read_only: $crate::__access!($access),
                        doc: concat!($($doc, " "),*),
                    },
                )*
            ];

            /// The declared defaults.
            pub fn declared_defaults() -> Self {
                $name {
                    $( $field: $crate::__owned!($ty, $default), )*
                }
            }

            /// Each field against its declared range, in field order.
            pub fn check_ranges(&self) -> Result<(), $crate::CheckError> {
                $(
                    $crate::Checked::check(
                        &self.$field,
                        stringify!($field),
                        $crate::find(Self::PARAMS, stringify!($field))
                            .expect("declared by the same macro"),
                    )?;
                )*
                Ok(())
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __kind {
    (f64) => {
        $crate::Kind::Double
    };
    (bool) => {
        $crate::Kind::Bool
    };
    (String) => {
        $crate::Kind::Text
    };
    ($int:ident) => {
        $crate::Kind::Integer
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __value {
    (f64, $d:expr) => {
        $crate::Value::Double($d)
    };
    (bool, $d:expr) => {
        $crate::Value::Bool($d)
    };
    (String, $d:expr) => {
        $crate::Value::Text($d)
    };
    ($int:ident, $d:expr) => {
        $crate::Value::Integer($d as i64)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __owned {
    (String, $d:expr) => {
        String::from($d)
    };
    ($other:ident, $d:expr) => {
        $d
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __access {
    (read_only) => {
        true
    };
    (online) => {
        false
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Toy {
            /// A gain,
            /// on two lines.
            gain: f64 = 1.5, "1/s", Range::closed(0.0, 100.0), online;
            /// A period.
            period: f64 = 0.01, "s", Range::open_closed(0.0, 1.0), read_only;
            /// Subsystems.
            count: usize = 3, "", Range::integers(1, 7), read_only;
            /// The backend.
            backend: String = "dds", "", Range::OneOf(&["dds", "can"]), read_only;
            /// A switch.
            on: bool = true, "", Range::Any, online;
        }
    }

    #[test]
    fn declarations_from_the_macro() {
        let p = Toy::PARAMS;
        assert_eq!(p.len(), 5);
        assert_eq!(p[0].name, "gain");
        assert_eq!(p[0].kind, Kind::Double);
        assert_eq!(p[0].description(), "A gain, on two lines.");
        assert!(!p[0].read_only && p[1].read_only);
        assert_eq!(p[2].kind, Kind::Integer);
        assert_eq!(p[2].default, Value::Integer(3));
        assert_eq!(p[3].default, Value::Text("dds"));
        assert_eq!(p[0].float_range(), Some((0.0, 100.0)));
        assert_eq!(p[2].integer_range(), Some((1, 7)));
        assert_eq!(p[4].float_range(), None);
        let d = Toy::declared_defaults();
        assert_eq!(d.backend, "dds");
        assert_eq!(d.check_ranges(), Ok(()));
    }

    #[test]
    fn refusals_hold_the_values() {
        let mut t = Toy::declared_defaults();
        t.period = 0.0;
        assert_eq!(
            t.check_ranges(),
            Err(CheckError::OutOfRange {
                name: "period".into(),
                value: 0.0,
                range: Range::open_closed(0.0, 1.0),
                unit: "s",
            })
        );
        assert_eq!(
            t.check_ranges().unwrap_err().to_string(),
            "period: 0: must be in (0, 1] s"
        );
        t.period = f64::NAN;
        assert!(t.check_ranges().is_err());
        t.period = 0.5;
        t.count = 8;
        assert_eq!(
            t.check_ranges().unwrap_err().reason(),
            "8: must be in 1..=7"
        );
        t.count = 7;
        t.backend = "x".into();
        assert_eq!(
            t.check_ranges().unwrap_err().reason(),
            "\"x\": must be one of dds, can"
        );
        assert!(Range::positive().contains_f64(1e-9));
        assert!(!Range::positive().contains_f64(0.0));
        assert!(!Range::positive().contains_f64(f64::INFINITY));
        assert_eq!(
            check_above("supply_pa", 1.0, "atmosphere_pa", 2.0)
                .unwrap_err()
                .to_string(),
            "supply_pa: 1: must exceed atmosphere_pa = 2"
        );
        assert!(check_below("p0_pa", 1.0, "supply_pa", 2.0).is_ok());
    }

    #[test]
    fn wildcard_names() {
        let p = Param {
            name: "left.*.sigma_per_s",
            ..Toy::PARAMS[0]
        };
        assert!(p.matches("left.s1.sigma_per_s"));
        assert!(!p.matches("left.s1.gamma"));
        assert!(!p.matches("left.s1"));
        assert!(!p.matches("left.s1.sigma_per_s.x"));
    }

    #[test]
    fn table() {
        let t = markdown_table(&Toy::PARAMS[..2]);
        assert_eq!(
            t,
            "| name | type | unit | default | range | read-only | description |\n\
             |---|---|---|---|---|---|---|\n\
             | `gain` | double | 1/s | 1.5 | [0, 100] | no | A gain, on two lines. |\n\
             | `period` | double | s | 0.01 | (0, 1] | yes | A period. |\n"
        );
    }
}
