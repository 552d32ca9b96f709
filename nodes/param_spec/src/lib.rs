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
    /// `double array`.
    DoubleArray,
    /// `integer array`.
    IntegerArray,
    /// `boolean array`.
    BoolArray,
}

impl Kind {
    /// ROS 2's name of the type, as `ros2 param describe` prints it.
    pub const fn ros_name(self) -> &'static str {
        match self {
            Kind::Double => "double",
            Kind::Integer => "integer",
            Kind::Bool => "bool",
            Kind::Text => "string",
            Kind::DoubleArray => "double array",
            Kind::IntegerArray => "integer array",
            Kind::BoolArray => "boolean array",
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
    /// Doubles.
    DoubleArray(&'static [f64]),
    /// Integers.
    IntegerArray(&'static [i64]),
    /// Booleans.
    BoolArray(&'static [bool]),
    /// One default per arm: the left arm's, then the right arm's.
    PerArm(&'static [Value; 2]),
    /// One default per instance of a section declared `each [...]` (the instances' names,
    /// then their defaults, in the same order).
    Each(&'static [&'static str], &'static [Value]),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // As YAML writes it: a double always with a point or an exponent.
            Value::Double(v) => write!(f, "{v:?}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Text(v) => write!(f, "{v:?}"),
            Value::DoubleArray(v) => {
                let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                write!(f, "[{}]", items.join(", "))
            }
            Value::IntegerArray(v) => write!(f, "{v:?}"),
            Value::BoolArray(v) => write!(f, "{v:?}"),
            Value::PerArm([left, right]) => write!(f, "left: {left}; right: {right}"),
            Value::Each(names, values) => {
                let items: Vec<String> = values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| match names.get(i) {
                        Some(name) => format!("{name}: {v}"),
                        None => format!("{i}: {v}"),
                    })
                    .collect();
                write!(f, "{}", items.join("; "))
            }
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

    /// Any finite double.
    pub const fn finite() -> Range {
        Range::Float {
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
            min_open: true,
            max_open: true,
        }
    }

    /// `(min, max)`; an infinite end for a half line (`Range::open(f64::NEG_INFINITY, 0.0)`:
    /// negative).
    pub const fn open(min: f64, max: f64) -> Range {
        Range::Float {
            min,
            max,
            min_open: true,
            max_open: true,
        }
    }

    /// `[min, max)`.
    pub const fn closed_open(min: f64, max: f64) -> Range {
        Range::Float {
            min,
            max,
            min_open: false,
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
            Range::Float { min, max, .. } if min == f64::NEG_INFINITY && max == f64::INFINITY => {
                write!(f, "finite")
            }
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

/// The dotted name of `name` under `prefix` (`name` itself under the empty prefix).
pub fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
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
    /// A list with too few or too many values.
    WrongCount {
        /// The dotted name.
        name: String,
        /// How many it has.
        count: usize,
        /// The fewest allowed.
        min: usize,
        /// The most allowed.
        max: usize,
    },
    /// Values that break a rule across parameters, the rule in words.
    Inconsistent {
        /// The dotted name of the parameter refused.
        name: String,
        /// The values the rule was checked on.
        values: Vec<f64>,
        /// The rule.
        rule: &'static str,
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
            | CheckError::NotBelow { name, .. }
            | CheckError::WrongCount { name, .. }
            | CheckError::Inconsistent { name, .. } => name,
        }
    }

    /// The parameter's name: [`CheckError::name`] without an element's index (`lift.hold_s`
    /// for `lift.hold_s[1]`).
    pub fn parameter(&self) -> &str {
        let name = self.name();
        match name.split_once('[') {
            Some((p, _)) if name.ends_with(']') => p,
            _ => name,
        }
    }

    /// [`CheckError::reason`], naming the element of a list refused (`element 1: -3: must be
    /// in [0, 600] s`): with [`CheckError::parameter`], for messages keyed by parameter.
    pub fn element_reason(&self) -> String {
        match self.name().strip_prefix(self.parameter()) {
            Some(index) if !index.is_empty() => {
                format!(
                    "element {}: {}",
                    index.trim_matches(['[', ']']),
                    self.reason()
                )
            }
            _ => self.reason(),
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
            CheckError::WrongCount {
                count, min, max, ..
            } if min == max => format!("{count} values: must have {min}"),
            CheckError::WrongCount {
                count, min, max, ..
            } => format!("{count} values: must have {min} to {max}"),
            CheckError::Inconsistent { values, rule, .. } => format!("{values:?}: {rule}"),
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

/// A list: each element against the range, named `name[i]`.
impl<T: Checked> Checked for Vec<T> {
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
        self.as_slice().check(name, param)
    }
}

impl<T: Checked, const N: usize> Checked for [T; N] {
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
        self.as_slice().check(name, param)
    }
}

impl<T: Checked> Checked for [T] {
    fn check(&self, name: &str, param: &Param) -> Result<(), CheckError> {
        for (i, v) in self.iter().enumerate() {
            v.check(&format!("{name}[{i}]"), param)?;
        }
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
        let array = matches!(
            p.kind,
            Kind::DoubleArray | Kind::IntegerArray | Kind::BoolArray
        );
        let range = match p.range {
            Range::Any => String::new(),
            r if array => format!("each {r}"),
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

/// A field whose values are named by text (an enum such as the arm's name): its parameter is a
/// string, declared with the type in parentheses, `arm: (Side) = "left", ...`.
pub trait TextValue: Sized {
    /// The value named `text`, if it names one.
    fn from_text(text: &str) -> Option<Self>;
    /// The value's name.
    fn text(&self) -> &'static str;
}

/// Declares a struct of parameters and, in the same place, each field's [`Param`]:
///
/// ```text
/// declare! {
///     /// doc of the struct
///     #[derive(...)] #[serde(...)]      // any attributes
///     pub struct Name {                 // or `pub struct Name in "prefix" {`: a section
///         /// description of the field (its doc comment)
///         field: f64 = DEFAULT, "UNIT", RANGE, read_only;   // or `online`
///         list: [f64] = [1.0, 2.0], "UNIT", RANGE, online;  // a Vec<f64>; RANGE for each
///         axis: [f64; 3] = [1.0, 0.0, 0.0], "", RANGE, online;
///         /// a default of each arm's (the left arm's, the right arm's)
///         gain: f64 = per_arm(1.0, 2.0), "", RANGE, online;
///         /// a text-valued enum implementing [`TextValue`]
///         arm: (Side) = per_arm("left", "right"), "", Range::OneOf(&[..]), read_only;
///         /// a nested section, itself declared `in "sub"` (sections nest to any depth)
///         sub: Sub, section;
///         /// a section of several instances (declared `each [...]`, below): the second
///         second: Item, section 1;
///     }
/// }
///
/// declare! {
///     /// One shape under several names, each with defaults of its own: `*` in the prefix
///     /// stands for the instance's name (its field in the struct that holds it).
///     pub struct Item in "items.*" each ["items.a", "items.b"] {
///         size_m: f64 = each(0.1, 0.2), "m", RANGE, read_only;
///         count: u32 = 3, "", RANGE, read_only;     // the same for every instance
///     }
/// }
/// ```
///
/// Field types: `f64`, `i64`, `i32`, `u32`, `u64`, `usize`, `bool`, `String` (its default a
/// `&'static str`), lists of `f64`, `i64` and `bool` (`[T]`, a `Vec<T>`, or `[T; N]`), and
/// `(T)` for a [`TextValue`] (its default its text). Every field is `pub`. A section's
/// parameters are named `prefix.field`. Writes `Name::PARAMS` (the declarations in field
/// order), `Name::TABLES` (`PARAMS` and each direct section's), `Name::tables()` (`PARAMS` and
/// every section's at any depth, each once), `Name::INSTANCES` (the names of `each [...]`),
/// `Name::declared_defaults()` (the left arm's where the defaults are per arm, the first
/// instance's where they are per instance), `Name::declared_defaults_of(right_arm)`,
/// `Name::declared_instance(i)`, `Name::check_ranges()` (each field against its range,
/// sections included, in field order; the first refusal) and `Name::check_ranges_in(prefix)`
/// (the same, the refusal named under `prefix`: a section checks itself under the name its
/// field has in the struct that holds it).
#[macro_export]
macro_rules! declare {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident $(in $prefix:literal)? $(each [$($instance:literal),+ $(,)?])? {
            $($body:tt)*
        }
    ) => {
        impl $name {
            /// The names of the instances whose defaults are declared `each(...)`, in order.
            #[allow(dead_code)]
            pub const INSTANCES: &'static [&'static str] = &[$($($instance),+)?];
        }

        $crate::__declare! {
            [$(#[$meta])*] [$vis] [$name] [$($prefix)?]
            fields [] params [] inits [] checks [] sections []
            rest [$($body)*]
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __declare {
    // A section: a struct declared on its own, `in "field"` (or `in "parent.*"`); `section N`
    // takes instance N's defaults.
    (
        $meta:tt $vis:tt $name:tt $prefix:tt
        fields [$($f:tt)*] params [$($p:tt)*] inits [$($i:tt)*]
        checks [$($c:tt)*] sections [$($s:tt)*]
        rest [
            $(#[doc = $doc:literal])*
            $field:ident : $ty:ident, section $($instance:literal)?;
            $($rest:tt)*
        ]
    ) => {
        $crate::__declare! {
            $meta $vis $name $prefix
            fields [$($f)* $(#[doc = $doc])* pub $field: $ty,]
            params [$($p)*]
            inits [$($i)* $field: (|_: usize| {
                $ty::declared_instance($crate::__instance!($($instance)?))
            }),]
            checks [$($c)* [section $field ()]]
            sections [$($s)* $ty]
            rest [$($rest)*]
        }
    };
    // A parameter, its defaults read (below).
    (
        $meta:tt $vis:tt $name:tt [$($prefix:literal)?]
        fields [$($f:tt)*] params [$($p:tt)*] inits [$($i:tt)*]
        checks [$($c:tt)*] sections [$($s:tt)*]
        rest [
            @leaf [$($doc:tt)*] $field:ident $ty:tt [$value:expr] [$init:expr]
            $unit:tt [$range:expr] $access:ident;
            $($rest:tt)*
        ]
    ) => {
        $crate::__declare! {
            $meta $vis $name [$($prefix)?]
            fields [$($f)* $(#[doc = $doc])* pub $field: $crate::__type!($ty),]
            params [$($p)*
                $crate::Param {
                    name: concat!($($prefix, ".",)? stringify!($field)),
                    kind: $crate::__kind!($ty),
                    unit: $unit,
                    default: $value,
                    range: $range,
                    read_only: $crate::__access!($access),
                    doc: concat!($($doc, " "),*),
                },
            ]
            inits [$($i)* $field: $init,]
            checks [$($c)* [leaf $field $ty (concat!($($prefix, ".",)? stringify!($field)))]]
            sections [$($s)*]
            rest [$($rest)*]
        }
    };
    // A parameter with a default per arm.
    (
        $meta:tt $vis:tt $name:tt $prefix:tt
        fields $f:tt params $p:tt inits $i:tt checks $c:tt sections $s:tt
        rest [
            $(#[doc = $doc:literal])*
            $field:ident : $ty:tt = per_arm($left:expr, $right:expr), $unit:literal,
            $range:expr, $access:ident;
            $($rest:tt)*
        ]
    ) => {
        $crate::__declare! {
            $meta $vis $name $prefix
            fields $f params $p inits $i checks $c sections $s
            rest [
                @leaf [$($doc)*] $field $ty
                [$crate::Value::PerArm(&[
                    $crate::__value!($ty, $left),
                    $crate::__value!($ty, $right),
                ])]
                [(|i: usize| if i == 0 {
                    $crate::__owned!($ty, $left)
                } else {
                    $crate::__owned!($ty, $right)
                })]
                $unit [$range] $access;
                $($rest)*
            ]
        }
    };
    // A parameter with a default per instance.
    (
        $meta:tt $vis:tt $name:tt $prefix:tt
        fields $f:tt params $p:tt inits $i:tt checks $c:tt sections $s:tt
        rest [
            $(#[doc = $doc:literal])*
            $field:ident : $ty:tt = each($($each:expr),+ $(,)?), $unit:literal,
            $range:expr, $access:ident;
            $($rest:tt)*
        ]
    ) => {
        $crate::__declare! {
            $meta $vis $name $prefix
            fields $f params $p inits $i checks $c sections $s
            rest [
                @leaf [$($doc)*] $field $ty
                [$crate::Value::Each(Self::INSTANCES, &[$($crate::__value!($ty, $each)),+])]
                [(|i: usize| {
                    [$($crate::__owned!($ty, $each)),+]
                        .into_iter()
                        .nth(i)
                        .expect("a declared instance")
                })]
                $unit [$range] $access;
                $($rest)*
            ]
        }
    };
    // A parameter.
    (
        $meta:tt $vis:tt $name:tt $prefix:tt
        fields $f:tt params $p:tt inits $i:tt checks $c:tt sections $s:tt
        rest [
            $(#[doc = $doc:literal])*
            $field:ident : $ty:tt = $default:expr, $unit:literal, $range:expr, $access:ident;
            $($rest:tt)*
        ]
    ) => {
        $crate::__declare! {
            $meta $vis $name $prefix
            fields $f params $p inits $i checks $c sections $s
            rest [
                @leaf [$($doc)*] $field $ty [$crate::__value!($ty, $default)]
                [(|_: usize| $crate::__owned!($ty, $default))]
                $unit [$range] $access;
                $($rest)*
            ]
        }
    };
    // Everything read: the struct and its declarations.
    (
        [$(#[$meta:meta])*] [$vis:vis] [$name:ident] [$($prefix:literal)?]
        fields [$($f:tt)*] params [$($p:tt)*] inits [$($field:ident: $init:expr,)*]
        checks [$([$($ck:tt)*])*]
        sections [$($s:ident)*]
        rest []
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $($f)*
        }

        impl $name {
            /// The declaration of each parameter, in field order (sections not included).
            pub const PARAMS: &'static [$crate::Param] = &[$($p)*];

            /// [`Self::PARAMS`], then each direct section's declarations.
            #[allow(dead_code)]
            pub const TABLES: &'static [&'static [$crate::Param]] =
                &[Self::PARAMS, $($s::PARAMS),*];

            /// [`Self::PARAMS`], then every section's declarations at any depth, each table
            /// once (a shape of several instances is declared once), empty ones left out.
            #[allow(dead_code)]
            pub fn tables() -> Vec<&'static [$crate::Param]> {
                let mut all: Vec<&'static [$crate::Param]> = Vec::new();
                let mut add = |t: &'static [$crate::Param]| {
                    if !t.is_empty() && !all.contains(&t) {
                        all.push(t);
                    }
                };
                add(Self::PARAMS);
                $( for t in $s::tables() { add(t); } )*
                all
            }

            /// The declared defaults (the left arm's, where they are per arm; the first
            /// instance's, where they are per instance).
            #[allow(dead_code)]
            pub fn declared_defaults() -> Self {
                Self::declared_instance(0)
            }

            /// The declared defaults of the left arm (`false`) or the right arm (`true`); the
            /// same for both where a parameter has one default.
            #[allow(dead_code)]
            pub fn declared_defaults_of(right_arm: bool) -> Self {
                Self::declared_instance(usize::from(right_arm))
            }

            /// The declared defaults of instance `instance` (an index into
            /// [`Self::INSTANCES`]; 0 the left arm and 1 the right where defaults are per
            /// arm); the same for every instance where a parameter has one default.
            #[allow(dead_code, clippy::redundant_closure_call, unused_variables)]
            pub fn declared_instance(instance: usize) -> Self {
                $name {
                    $($field: ($init)(instance),)*
                }
            }

            /// Each field against its declared range, sections included, in field order.
            #[allow(dead_code)]
            pub fn check_ranges(&self) -> Result<(), $crate::CheckError> {
                self.check_ranges_in(concat!($($prefix)?))
            }

            /// [`Self::check_ranges`], a refused value named under `prefix` (this struct's
            /// name in the one that holds it: `actuators.s2` for `actuators.*`).
            #[allow(unused_variables)]
            pub fn check_ranges_in(&self, prefix: &str) -> Result<(), $crate::CheckError> {
                $( $crate::__check!(self, prefix, Self::PARAMS, $($ck)*)?; )*
                Ok(())
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __instance {
    () => {
        0
    };
    ($i:literal) => {
        $i
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __check {
    ($this:tt, $prefix:ident, $params:expr, section $field:ident ()) => {
        $this
            .$field
            .check_ranges_in(&$crate::join($prefix, stringify!($field)))
    };
    ($this:tt, $prefix:ident, $params:expr, leaf $field:ident ($t:ident) ($name:expr)) => {
        $crate::find($params, $name)
            .expect("declared by the same macro")
            .check_text(
                &$crate::join($prefix, stringify!($field)),
                $crate::TextValue::text(&$this.$field),
            )
    };
    ($this:tt, $prefix:ident, $params:expr, leaf $field:ident $ty:tt ($name:expr)) => {
        $crate::Checked::check(
            &$this.$field,
            &$crate::join($prefix, stringify!($field)),
            $crate::find($params, $name).expect("declared by the same macro"),
        )
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __type {
    (($t:ident)) => {
        $t
    };
    ([$t:ident]) => {
        Vec<$t>
    };
    ([$t:ident; $n:expr]) => {
        [$t; $n]
    };
    ($t:ident) => {
        $t
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __kind {
    (($t:ident)) => {
        $crate::Kind::Text
    };
    (f64) => {
        $crate::Kind::Double
    };
    (bool) => {
        $crate::Kind::Bool
    };
    (String) => {
        $crate::Kind::Text
    };
    ([f64 $($n:tt)*]) => {
        $crate::Kind::DoubleArray
    };
    ([bool $($n:tt)*]) => {
        $crate::Kind::BoolArray
    };
    ([$int:ident $($n:tt)*]) => {
        $crate::Kind::IntegerArray
    };
    ($int:ident) => {
        $crate::Kind::Integer
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __value {
    (($t:ident), $d:expr) => {
        $crate::Value::Text($d)
    };
    (f64, $d:expr) => {
        $crate::Value::Double($d)
    };
    (bool, $d:expr) => {
        $crate::Value::Bool($d)
    };
    (String, $d:expr) => {
        $crate::Value::Text($d)
    };
    ([f64 $($n:tt)*], $d:expr) => {
        $crate::Value::DoubleArray(&$d)
    };
    ([bool $($n:tt)*], $d:expr) => {
        $crate::Value::BoolArray(&$d)
    };
    ([i64 $($n:tt)*], $d:expr) => {
        $crate::Value::IntegerArray(&$d)
    };
    ($int:ident, $d:expr) => {
        $crate::Value::Integer($d as i64)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __owned {
    (($t:ident), $d:expr) => {
        <$t as $crate::TextValue>::from_text($d)
            .expect("a declared default names a value of its type")
    };
    (String, $d:expr) => {
        String::from($d)
    };
    ([$t:ident], $d:expr) => {
        Vec::from($d)
    };
    ($other:tt, $d:expr) => {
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

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Inner in "inner" {
            /// Heights.
            heights_m: [f64] = [0.1, 0.2], "m", Range::open_closed(0.0, 0.4), online;
            /// A switch.
            to_start: bool = true, "", Range::Any, read_only;
        }
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Outer {
            /// An axis.
            axis: [f64; 3] = [1.0, 0.0, 0.0], "", Range::closed(-1.0, 1.0), online;
            /// The inner section.
            inner: Inner, section;
            /// After the section.
            gain: f64 = 2.0, "", Range::positive(), online;
        }
    }

    #[test]
    fn sections_and_lists() {
        assert_eq!(Outer::PARAMS.len(), 2);
        assert_eq!(Outer::TABLES.len(), 2);
        assert_eq!(Outer::TABLES[1][0].name, "inner.heights_m");
        assert_eq!(Outer::TABLES[1][0].kind, Kind::DoubleArray);
        assert_eq!(Outer::TABLES[1][0].default, Value::DoubleArray(&[0.1, 0.2]));
        assert_eq!(Outer::PARAMS[0].default.to_string(), "[1.0, 0.0, 0.0]");
        let mut o = Outer::declared_defaults();
        assert_eq!(o.inner.heights_m, vec![0.1, 0.2]);
        assert_eq!(o.check_ranges(), Ok(()));
        o.inner.heights_m.push(0.5);
        let e = o.check_ranges().unwrap_err();
        assert_eq!(e.name(), "inner.heights_m[2]");
        assert_eq!(e.reason(), "0.5: must be in (0, 0.4] m");
        assert_eq!(e.parameter(), "inner.heights_m");
        assert_eq!(e.element_reason(), "element 2: 0.5: must be in (0, 0.4] m");
        o.inner.heights_m.pop();
        o.axis[1] = f64::NAN;
        assert_eq!(o.check_ranges().unwrap_err().name(), "axis[1]");
        let t = markdown_table(Outer::TABLES[1]);
        assert!(
            t.contains("| `inner.heights_m` | double array | m | [0.1, 0.2] | each (0, 0.4] |"),
            "{t}"
        );
    }

    /// A text-valued enum, as a controller's arm.
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Hand {
        Left,
        Right,
    }

    impl TextValue for Hand {
        fn from_text(text: &str) -> Option<Self> {
            match text {
                "left" => Some(Hand::Left),
                "right" => Some(Hand::Right),
                _ => None,
            }
        }
        fn text(&self) -> &'static str {
            match self {
                Hand::Left => "left",
                Hand::Right => "right",
            }
        }
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Arm {
            /// Which arm.
            arm: (Hand) = per_arm("left", "right"), "", Range::OneOf(&["left", "right"]), read_only;
            /// A gain of each arm's.
            gain: [f64; 2] = per_arm([1.0, 2.0], [3.0, 4.0]), "", Range::positive(), online;
            /// The same for both.
            period: f64 = 0.01, "s", Range::open_closed(0.0, 1.0), read_only;
        }
    }

    #[test]
    fn defaults_per_arm_and_text_values() {
        assert_eq!(Arm::PARAMS[0].kind, Kind::Text);
        assert_eq!(
            Arm::PARAMS[0].default,
            Value::PerArm(&[Value::Text("left"), Value::Text("right")])
        );
        assert_eq!(
            Arm::PARAMS[1].default.to_string(),
            "left: [1.0, 2.0]; right: [3.0, 4.0]"
        );
        let left = Arm::declared_defaults();
        assert_eq!(left, Arm::declared_defaults_of(false));
        assert_eq!(
            (left.arm, left.gain, left.period),
            (Hand::Left, [1.0, 2.0], 0.01)
        );
        let right = Arm::declared_defaults_of(true);
        assert_eq!(
            (right.arm, right.gain, right.period),
            (Hand::Right, [3.0, 4.0], 0.01)
        );
        assert_eq!(right.check_ranges(), Ok(()));
        let mut bad = right;
        bad.gain[1] = 0.0;
        assert_eq!(bad.check_ranges().unwrap_err().name(), "gain[1]");
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Cylinder in "arm.cylinders.*" each ["arm.cylinders.a", "arm.cylinders.b"] {
            /// The bore.
            bore_m: f64 = each(0.05, 0.032), "m", Range::open(0.0, 0.2), read_only;
            /// Seals, the same for both.
            seal_pa: f64 = 3.0e4, "Pa", Range::at_least(0.0), read_only;
            /// A list per instance.
            gains: [f64] = each([1.0], [2.0, 3.0]), "", Range::finite(), read_only;
        }
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Cylinders in "arm.cylinders" {
            /// The first.
            a: Cylinder, section;
            /// The second.
            b: Cylinder, section 1;
        }
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct ArmSection in "arm" {
            /// How many.
            count: u32 = 2, "", Range::integers(1, 4), read_only;
            /// The cylinders.
            cylinders: Cylinders, section;
        }
    }

    declare! {
        #[derive(Debug, Clone, PartialEq)]
        struct Robot {
            /// The arm.
            arm: ArmSection, section;
        }
    }

    #[test]
    fn instances_and_deep_sections() {
        let r = Robot::declared_defaults();
        assert_eq!(r.arm.cylinders.a.bore_m, 0.05);
        assert_eq!(r.arm.cylinders.b.bore_m, 0.032);
        assert_eq!(r.arm.cylinders.b.gains, vec![2.0, 3.0]);
        assert_eq!(r.arm.cylinders.a.seal_pa, r.arm.cylinders.b.seal_pa);
        assert_eq!(r.check_ranges(), Ok(()));
        // Every level's declarations, the instances' shape once.
        let names: Vec<&str> = Robot::tables()
            .iter()
            .flat_map(|t| t.iter().map(|p| p.name))
            .collect();
        assert_eq!(
            names,
            [
                "arm.count",
                "arm.cylinders.*.bore_m",
                "arm.cylinders.*.seal_pa",
                "arm.cylinders.*.gains"
            ]
        );
        assert_eq!(
            Cylinder::PARAMS[0].default.to_string(),
            "arm.cylinders.a: 0.05; arm.cylinders.b: 0.032"
        );
        assert_eq!(
            Cylinder::PARAMS[2].default.to_string(),
            "arm.cylinders.a: [1.0]; arm.cylinders.b: [2.0, 3.0]"
        );
        assert!(Cylinder::PARAMS[0].matches("arm.cylinders.b.bore_m"));
        // A refusal names the instance.
        let mut bad = r.clone();
        bad.arm.cylinders.b.bore_m = 0.3;
        let e = bad.check_ranges().unwrap_err();
        assert_eq!(e.name(), "arm.cylinders.b.bore_m");
        assert_eq!(e.reason(), "0.3: must be in (0, 0.2) m");
        let mut bad = r;
        bad.arm.cylinders.a.gains[0] = f64::INFINITY;
        assert_eq!(
            bad.check_ranges().unwrap_err().name(),
            "arm.cylinders.a.gains[0]"
        );
        assert_eq!(join("", "x"), "x");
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
