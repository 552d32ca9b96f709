//! The registry of all generated types, for tools and tests that work by type name.

use serde_json::Value;

use crate::{from_cdr, to_cdr, CdrError, Field, RosMessage, Sample, SampleSource};

/// What the registry knows about one generated message type.
#[derive(Debug, Clone, Copy)]
pub struct TypeInfo {
    /// The ROS 2 type name, e.g. `"geometry_msgs/msg/Pose"`.
    pub type_name: &'static str,
    /// The package, e.g. `"geometry_msgs"`.
    pub package: &'static str,
    /// The message name, e.g. `"Pose"`.
    pub name: &'static str,
    /// The DDS type name, e.g. `"geometry_msgs::msg::dds_::Pose_"`.
    pub dds_type_name: &'static str,
    /// [`RosMessage::DEFINITION`].
    pub definition: &'static str,
    /// [`RosMessage::SCHEMA`].
    pub schema: &'static str,
    /// [`RosMessage::TYPE_DESCRIPTION`].
    pub type_description: &'static str,
    /// [`RosMessage::TYPE_HASH`], e.g. `"RIHS01_d501954e..."`.
    pub type_hash: &'static str,
    /// [`RosMessage::FIELDS`].
    pub fields: &'static [Field],
    /// The deterministic sample for a seed ([`Sample`] from [`SampleSource::new`]), as JSON.
    pub sample_json: fn(u64) -> Value,
    /// The same sample as CDR bytes (what [`to_cdr`] gives).
    pub sample_cdr: fn(u64) -> Vec<u8>,
    /// Decodes CDR bytes ([`from_cdr`]) and returns the message as JSON.
    pub cdr_to_json: fn(&[u8]) -> Result<Value, CdrError>,
    /// Reads a message from JSON (field names as in the `.msg`) and encodes it as CDR.
    pub json_to_cdr: fn(&Value) -> Result<Vec<u8>, CdrError>,
}

/// Every generated message type, sorted by package and name.
pub fn all_types() -> &'static [TypeInfo] {
    crate::ALL_TYPES
}

/// The type named `name`, as `pkg/msg/Type` or `pkg/Type`.
pub fn type_info(name: &str) -> Option<&'static TypeInfo> {
    let (package, rest) = name.split_once('/')?;
    let ty = rest.strip_prefix("msg/").unwrap_or(rest);
    all_types()
        .iter()
        .find(|t| t.package == package && t.name == ty)
}

/// Code that is generic over the message type, called by [`visit_type`] with the type a name
/// stands for: how a tool that learns a type name at run time (from discovery, a bag or its
/// command line) gets to typed code, such as a typed subscription, without a `match` of its
/// own that would have to follow every new `.msg`.
///
/// ```
/// use pneumarm_interfaces::{visit_type, RosMessage, TypeVisitor};
///
/// struct DefaultYamlLen;
/// impl TypeVisitor for DefaultYamlLen {
///     type Output = usize;
///     fn visit<T: RosMessage>(self) -> usize {
///         T::FIELDS.len()
///     }
/// }
/// assert_eq!(visit_type("geometry_msgs/msg/Vector3", DefaultYamlLen), Some(3));
/// assert_eq!(visit_type("geometry_msgs/Vector3", DefaultYamlLen), Some(3));
/// assert_eq!(visit_type("nope_msgs/msg/Nope", DefaultYamlLen), None);
/// ```
pub trait TypeVisitor {
    /// What the visit gives.
    type Output;
    /// Called with the named type as `T`.
    fn visit<T: RosMessage>(self) -> Self::Output;
}

/// Calls `visitor` with the type named `name` (`pkg/msg/Type` or `pkg/Type`); `None` if no
/// generated type has that name.
pub fn visit_type<V: TypeVisitor>(name: &str, visitor: V) -> Option<V::Output> {
    let info = type_info(name)?;
    crate::visit_type_name(info.type_name, visitor)
}

/// [`TypeInfo::sample_json`] of `T`.
pub fn sample_json<T: RosMessage + Sample>(seed: u64) -> Value {
    let msg = T::sample(&mut SampleSource::new(seed));
    serde_json::to_value(&msg).expect("a message converts to JSON")
}

/// [`TypeInfo::sample_cdr`] of `T`.
pub fn sample_cdr<T: RosMessage + Sample>(seed: u64) -> Vec<u8> {
    let msg = T::sample(&mut SampleSource::new(seed));
    to_cdr(&msg).expect("samples respect the bounds of their type")
}

/// [`TypeInfo::cdr_to_json`] of `T`.
pub fn cdr_to_json<T: RosMessage>(bytes: &[u8]) -> Result<Value, CdrError> {
    let msg: T = from_cdr(bytes)?;
    Ok(serde_json::to_value(&msg)?)
}

/// [`TypeInfo::json_to_cdr`] of `T`.
pub fn json_to_cdr<T: RosMessage>(value: &Value) -> Result<Vec<u8>, CdrError> {
    let msg: T = T::deserialize(value)?;
    to_cdr(&msg)
}
