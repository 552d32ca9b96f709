//! ROS 2 parameter services for a node: `list_parameters`, `get_parameters`,
//! `get_parameter_types`, `set_parameters`, `set_parameters_atomically` and
//! `describe_parameters` under the node's name (`ros2 param list|get|set|describe` work on it),
//! `/parameter_events` on every accepted change, and [`ParamClient`], the other end.
//!
//! **What is declared.** The node's merged [`Parameters`] (defaults, files, `-p`), flattened
//! as ROS 2 shows nested YAML: `pressure: {tau_s: 0.05}` is the parameter `pressure.tau_s`.
//! Types follow the YAML value: `true` bool, `3` integer, `3.0` double, text string, a list of
//! one kind bool/integer/double/string array (integers and doubles mixed: double array; an
//! empty list: double array). `use_sim_time` is always declared (default false). A value of
//! no ROS type (null, a mixed list) is left undeclared and logged.
//!
//! **Setting.** A proposed value goes through the same check as a start-up value: the node
//! hands in a validator (its own typed load, e.g. `config::load`) that is run on a copy of the
//! parameters with the change applied; a refusal answers `successful = false` with the very
//! message a bad start-up value gives, with the origin `set_parameters service`. Also refused:
//! an undeclared name, a read-only one ([`ParamRules`]: topic names, the arm, the subsystem
//! layout, `use_sim_time` — whatever the node fixed at start), a change of type (an integer
//! for a double, or an integer array for a double array, is converted, as the YAML loader
//! would), and un-setting. `set_parameters` takes each parameter on its own, in order (each
//! checked on top of those accepted before it); `set_parameters_atomically` takes all or
//! none. An accepted change is answered at once and handed to the node's loop through a
//! channel ([`ParamServer::take_change`]) as the validator's typed value, which the loop
//! applies at its next period boundary.
//!
//! **Threading.** The services run on a thread of their own that owns the servers and the
//! parameter table, woken by DDS (mio) when a request arrives: a request never waits for the
//! control loop, and the loop never waits for a request. Dropping the [`ParamServer`] stops
//! and joins the thread, which drops its servers; the server borrows its [`Node`], so the
//! servers go before the node and the node before its DDS context.
//!
//! **Service mapping.** The request/reply mapping on DDS differs by RMW: rmw_fastrtps (ROS 2's
//! default) and rmw_connextdds use the "enhanced" mapping (the request id travels as
//! `related_sample_identity` inline QoS), rmw_cyclonedds_cpp puts a 16-byte request header
//! (8 bytes of client id, the int64 sequence number) at the start of the payload. The two are
//! not distinguishable from a request reliably, and one server cannot answer both on the same
//! topics, so the mapping follows `RMW_IMPLEMENTATION` as a ROS user sets it for the tools:
//! `rmw_cyclonedds_cpp` → Cyclone; unset or anything else → enhanced ([`mapping_from_env`]).
//! (ros2-client's own parameter services always use enhanced and need its async spinner; these
//! replace them.)

use std::collections::BTreeMap;
use std::io;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use pneumarm_param::Param;
use ros2_client::dds::rustdds::mio1;
use ros2_client::parameters::{raw, ParameterType, ParameterValue};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::service::{Client, Server, ServiceMapping};
use ros2_client::{Message, MessageTypeName, Name, QosProfile, ServiceTypeName};
use serde_norway::Value;

use crate::node::{Node, NodeError};
use crate::params::{ParamError, Parameters};
use crate::qos;

/// The origin that errors about online changes name (where a start-up error names the file).
pub const SET_ORIGIN: &str = "set_parameters service";

/// The reason given for a read-only parameter.
pub const READ_ONLY_REASON: &str = "read-only: cannot be changed while running";

/// The six services, in the order the server thread registers them.
pub const SERVICES: [&str; 6] = [
    "list_parameters",
    "get_parameters",
    "get_parameter_types",
    "set_parameters",
    "set_parameters_atomically",
    "describe_parameters",
];

/// The service mapping `RMW_IMPLEMENTATION` asks for: `rmw_cyclonedds_cpp` → Cyclone,
/// anything else (unset: ROS 2's default rmw_fastrtps_cpp) → enhanced.
pub fn mapping_from_env() -> ServiceMapping {
    mapping_from_lookup(|k| std::env::var(k).ok())
}

/// [`mapping_from_env`] from the variables `lookup` gives.
pub fn mapping_from_lookup(lookup: impl Fn(&str) -> Option<String>) -> ServiceMapping {
    match lookup("RMW_IMPLEMENTATION").as_deref().map(str::trim) {
        Some("rmw_cyclonedds_cpp") => ServiceMapping::Cyclone,
        _ => ServiceMapping::Enhanced,
    }
}

/// Which parameters cannot change online.
#[derive(Debug, Clone, Default)]
pub struct ParamRules {
    read_only: Vec<String>,
    all_read_only: bool,
    declared: Vec<Param>,
}

impl ParamRules {
    /// Read-only: `use_sim_time` (the clock is chosen at start) and every parameter equal to
    /// or under one of the dotted `prefixes` (`"compensator"` covers `compensator.s1.k`).
    pub fn read_only(prefixes: &[&str]) -> ParamRules {
        let mut read_only: Vec<String> = prefixes.iter().map(|p| p.to_string()).collect();
        read_only.push("use_sim_time".to_string());
        ParamRules {
            read_only,
            all_read_only: false,
            declared: Vec::new(),
        }
    }

    /// Every parameter read-only: a node that serves list/get/describe but applies nothing
    /// online.
    pub fn all_read_only() -> ParamRules {
        ParamRules {
            read_only: Vec::new(),
            all_read_only: true,
            declared: Vec::new(),
        }
    }

    /// With the parameters' declarations (the core's and the node's own): a declared
    /// parameter is read-only if its declaration says so (as well as by the rules above), and
    /// `describe` gives its description, unit and range.
    pub fn declared(mut self, tables: &[&[Param]]) -> ParamRules {
        self.declared
            .extend(tables.iter().flat_map(|t| t.iter().copied()));
        self
    }

    /// The declaration of the dotted `name`, if it has one.
    pub fn declaration(&self, name: &str) -> Option<&Param> {
        pneumarm_param::find(&self.declared, name)
    }

    /// Whether the dotted `name` is read-only.
    pub fn is_read_only(&self, name: &str) -> bool {
        self.all_read_only
            || self.declaration(name).is_some_and(|p| p.read_only)
            || self.read_only.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .is_some_and(|rest| rest.starts_with('.'))
            })
    }
}

/// ROS's name of a parameter type, as `ros2 param describe` prints it.
pub fn type_name(t: ParameterType) -> &'static str {
    match t {
        ParameterType::NotSet => "not set",
        ParameterType::Bool => "boolean",
        ParameterType::Integer => "integer",
        ParameterType::Double => "double",
        ParameterType::String => "string",
        ParameterType::ByteArray => "byte array",
        ParameterType::BoolArray => "boolean array",
        ParameterType::IntegerArray => "integer array",
        ParameterType::DoubleArray => "double array",
        ParameterType::StringArray => "string array",
    }
}

fn type_from_raw(t: u8) -> ParameterType {
    match t {
        1 => ParameterType::Bool,
        2 => ParameterType::Integer,
        3 => ParameterType::Double,
        4 => ParameterType::String,
        5 => ParameterType::ByteArray,
        6 => ParameterType::BoolArray,
        7 => ParameterType::IntegerArray,
        8 => ParameterType::DoubleArray,
        9 => ParameterType::StringArray,
        _ => ParameterType::NotSet,
    }
}

/// The ROS value of a YAML leaf, if it has a ROS type (see the module docs).
pub fn value_from_yaml(v: &Value) -> Option<ParameterValue> {
    let int = |v: &Value| v.as_i64();
    Some(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => ParameterValue::Double(n.as_f64()?),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.is_empty() {
                ParameterValue::DoubleArray(Vec::new())
            } else if items.iter().all(Value::is_bool) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(|i| int(i).is_some()) {
                ParameterValue::IntegerArray(items.iter().filter_map(int).collect())
            } else if items.iter().all(Value::is_number) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(Value::is_string) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|i| i.as_str().map(str::to_string))
                        .collect(),
                )
            } else {
                return None;
            }
        }
        _ => return None,
    })
}

/// A value as `ros2 param set` reads its argument: YAML text (`0.5`, `[1, 2]`, `true`, `abc`).
pub fn value_from_text(text: &str) -> Result<ParameterValue, String> {
    let v: Value =
        serde_norway::from_str(text).map_err(|e| format!("{text:?} is not a YAML value: {e}"))?;
    value_from_yaml(&v).ok_or_else(|| format!("{text:?} has no ROS parameter type"))
}

/// The YAML value of a ROS value (`None` for not set).
pub fn value_to_yaml(v: &ParameterValue) -> Option<Value> {
    let seq = |items: Vec<Value>| Some(Value::Sequence(items));
    match v {
        ParameterValue::NotSet => None,
        ParameterValue::Boolean(b) => Some(Value::Bool(*b)),
        ParameterValue::Integer(i) => Some(Value::from(*i)),
        ParameterValue::Double(d) => Some(Value::from(*d)),
        ParameterValue::String(s) => Some(Value::from(s.as_str())),
        ParameterValue::ByteArray(a) => seq(a.iter().map(|b| Value::from(*b)).collect()),
        ParameterValue::BooleanArray(a) => seq(a.iter().map(|b| Value::Bool(*b)).collect()),
        ParameterValue::IntegerArray(a) => seq(a.iter().map(|i| Value::from(*i)).collect()),
        ParameterValue::DoubleArray(a) => seq(a.iter().map(|d| Value::from(*d)).collect()),
        ParameterValue::StringArray(a) => seq(a.iter().map(|s| Value::from(s.as_str())).collect()),
    }
}

/// The value as `ros2 param get` prints it after "… value is: ".
pub fn value_to_text(v: &ParameterValue) -> String {
    fn list<T: std::fmt::Display>(items: &[T]) -> String {
        let inner: Vec<String> = items.iter().map(|i| i.to_string()).collect();
        format!("[{}]", inner.join(", "))
    }
    fn double(d: f64) -> String {
        // Python's repr of a float, as ros2cli prints it: 5.0, 0.01, 1e-05.
        if d.is_finite() && d == d.trunc() && d.abs() < 1e16 {
            format!("{d:.1}")
        } else {
            format!("{d:?}")
        }
    }
    match v {
        ParameterValue::NotSet => "not set".to_string(),
        ParameterValue::Boolean(b) => if *b { "True" } else { "False" }.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => double(*d),
        ParameterValue::String(s) => s.clone(),
        ParameterValue::ByteArray(a) => list(a),
        ParameterValue::BooleanArray(a) => {
            let t: Vec<&str> = a
                .iter()
                .map(|b| if *b { "True" } else { "False" })
                .collect();
            format!("[{}]", t.join(", "))
        }
        ParameterValue::IntegerArray(a) => list(a),
        ParameterValue::DoubleArray(a) => {
            let t: Vec<String> = a.iter().map(|d| double(*d)).collect();
            format!("[{}]", t.join(", "))
        }
        ParameterValue::StringArray(a) => {
            let t: Vec<String> = a.iter().map(|s| format!("'{s}'")).collect();
            format!("[{}]", t.join(", "))
        }
    }
}

/// Every leaf of `params` with a ROS type, by dotted name (`use_sim_time` included).
pub fn flatten(params: &Parameters) -> BTreeMap<String, ParameterValue> {
    fn walk(
        prefix: &str,
        m: &serde_norway::Mapping,
        out: &mut BTreeMap<String, ParameterValue>,
        node: &str,
    ) {
        for (k, v) in m {
            let Some(k) = k.as_str() else { continue };
            let name = if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                Value::Mapping(inner) if !inner.is_empty() => walk(&name, inner, out, node),
                _ => match value_from_yaml(v) {
                    Some(pv) => {
                        out.insert(name, pv);
                    }
                    None => log::warn!(
                        "{node}: parameter {name} has no ROS type (null or a mixed list): \
                         not declared"
                    ),
                },
            }
        }
    }
    let mut out = BTreeMap::new();
    walk("", params.values(), &mut out, &params.node().to_string());
    out.entry("use_sim_time".to_string())
        .or_insert(ParameterValue::Boolean(false));
    out
}

/// An accepted change, for the node's loop.
#[derive(Debug, Clone)]
pub struct Change<T> {
    /// The dotted names changed, in request order.
    pub names: Vec<String>,
    /// The validator's value for the parameters after the change.
    pub value: T,
    /// The parameters after the change.
    pub parameters: Parameters,
}

/// The node's check of a complete parameter set: its typed load, as at start-up.
pub type Validator<T> = Box<dyn FnMut(&Parameters) -> Result<T, ParamError> + Send>;

/// The parameter table the services answer from, and its rules: the pure core of the server
/// (no DDS; the server thread calls it).
pub struct ParamTable<T> {
    params: Parameters,
    values: BTreeMap<String, ParameterValue>,
    rules: ParamRules,
    validate: Validator<T>,
}

impl<T> ParamTable<T> {
    /// The table of `params` with `rules`; `validate` checks each proposed set.
    pub fn new(params: Parameters, rules: ParamRules, validate: Validator<T>) -> ParamTable<T> {
        ParamTable {
            values: flatten(&params),
            params,
            rules,
            validate,
        }
    }

    /// The parameters in force.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// The declared names and values.
    pub fn values(&self) -> &BTreeMap<String, ParameterValue> {
        &self.values
    }

    /// `list_parameters` as rclcpp answers it: with no `prefixes`, every name with fewer than
    /// `depth` dots (0: any); else the names equal to a prefix or under `prefix.` within
    /// `depth` more levels; `prefixes` of the answer are the listed names' namespaces.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let dots = |s: &str| s.matches('.').count() as u64;
        let within = |s: &str| depth == 0 || dots(s) < depth;
        let mut out = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for name in self.values.keys() {
            let all = prefixes.is_empty() && within(name);
            let under = prefixes.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .and_then(|r| r.strip_prefix('.'))
                        .is_some_and(|r| depth == 0 || dots(r) + 1 < depth)
            });
            if all || under {
                out.names.push(name.clone());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == ns) {
                        out.prefixes.push(ns.to_string());
                    }
                }
            }
        }
        out
    }

    /// `get_parameters`: the values of `names`; empty if one is not declared (as rclcpp).
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        let found: Option<Vec<_>> = names
            .iter()
            .map(|n| self.values.get(n).cloned().map(raw::ParameterValue::from))
            .collect();
        found.unwrap_or_default()
    }

    /// `get_parameter_types`: the type of each of `names` (not set if not declared).
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                self.values
                    .get(n)
                    .map_or(ParameterType::NotSet as u8, |v| v.to_parameter_type() as u8)
            })
            .collect()
    }

    /// `describe_parameters`: one descriptor per name; empty if one is not declared.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        let sources: BTreeMap<&str, &str> = self.params.sources().collect();
        let found: Option<Vec<_>> = names
            .iter()
            .map(|n| {
                let v = self.values.get(n)?;
                let read_only = self.rules.is_read_only(n);
                let origin = sources.get(n.as_str()).copied().unwrap_or("the default");
                let declared = self.rules.declaration(n);
                let description = match declared {
                    Some(p) if !p.unit.is_empty() => {
                        format!("{} [{}]; value from {origin}", p.description(), p.unit)
                    }
                    Some(p) => format!("{}; value from {origin}", p.description()),
                    None => format!("value from {origin}"),
                };
                Some(raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: v.to_parameter_type() as u8,
                    description,
                    additional_constraints: if read_only {
                        "fixed at start".to_string()
                    } else {
                        "checked by the node as at start-up; applied at its next control \
                         period"
                            .to_string()
                    },
                    read_only,
                    dynamic_typing: false,
                    floating_point_range: declared
                        .and_then(Param::float_range)
                        .map(|(from_value, to_value)| raw::FloatingPointRange {
                            from_value,
                            to_value,
                            step: 0.0,
                        })
                        .into_iter()
                        .collect(),
                    integer_range: declared
                        .and_then(Param::integer_range)
                        .map(|(from_value, to_value)| raw::IntegerRange {
                            from_value,
                            to_value,
                            step: 0,
                        })
                        .into_iter()
                        .collect(),
                })
            })
            .collect();
        found.unwrap_or_default()
    }

    /// The value `value` converted to the declared type of `name`, or why not.
    fn admissible(&self, name: &str, value: ParameterValue) -> Result<ParameterValue, String> {
        let Some(current) = self.values.get(name) else {
            return Err(format!("parameter {name} is not declared"));
        };
        if self.rules.is_read_only(name) {
            return Err(format!("{name}: {READ_ONLY_REASON}"));
        }
        let want = current.to_parameter_type();
        let value = match (want, value) {
            (_, ParameterValue::NotSet) => {
                return Err(format!("{name}: parameters cannot be undeclared"))
            }
            (ParameterType::Double, ParameterValue::Integer(i)) => ParameterValue::Double(i as f64),
            (ParameterType::DoubleArray, ParameterValue::IntegerArray(a)) => {
                ParameterValue::DoubleArray(a.into_iter().map(|i| i as f64).collect())
            }
            // An empty list has no type of its own: take it as the declared array type.
            (ParameterType::IntegerArray, ParameterValue::DoubleArray(a)) if a.is_empty() => {
                ParameterValue::IntegerArray(Vec::new())
            }
            (_, v) => v,
        };
        if value.to_parameter_type() != want {
            return Err(format!(
                "{name}: wrong type: it is {}, got {}",
                type_name(want),
                type_name(value.to_parameter_type())
            ));
        }
        Ok(value)
    }

    /// `params` with the named values applied, checked by the validator.
    fn propose(&mut self, changes: &[(String, ParameterValue)]) -> Result<(Parameters, T), String> {
        let mut candidate = self.params.clone();
        for (name, value) in changes {
            let yaml = value_to_yaml(value).ok_or_else(|| format!("{name}: no value"))?;
            candidate
                .set_value(name, yaml, SET_ORIGIN)
                .map_err(|e| e.to_string())?;
        }
        let typed = (self.validate)(&candidate).map_err(|e| e.to_string())?;
        Ok((candidate, typed))
    }

    fn commit(&mut self, params: Parameters) {
        self.values = flatten(&params);
        self.params = params;
    }

    /// Whether `value` is what `name` already holds: such a set succeeds and changes
    /// nothing (no change, no event), so a client that resends a request it had no answer to
    /// does not apply it twice.
    fn unchanged(&self, name: &str, value: &ParameterValue) -> bool {
        self.values.get(name) == Some(value)
    }

    /// `set_parameters`: each parameter on its own, in order; one result each, and the
    /// accepted change if any was accepted (the validator's value after the last). A value
    /// equal to the current one succeeds without a change.
    pub fn set(
        &mut self,
        request: Vec<raw::Parameter>,
    ) -> (Vec<raw::SetParametersResult>, Option<Change<T>>) {
        let mut results = Vec::new();
        let mut accepted: Option<Change<T>> = None;
        for p in request {
            let admitted = self.admissible(&p.name, p.value.into());
            if matches!(&admitted, Ok(v) if self.unchanged(&p.name, v)) {
                results.push(raw::SetParametersResult {
                    successful: true,
                    reason: String::new(),
                });
                continue;
            }
            let outcome = admitted.and_then(|v| self.propose(&[(p.name.clone(), v)]));
            results.push(match outcome {
                Ok((params, typed)) => {
                    self.commit(params.clone());
                    let mut names = accepted.take().map(|c| c.names).unwrap_or_default();
                    names.push(p.name);
                    accepted = Some(Change {
                        names,
                        value: typed,
                        parameters: params,
                    });
                    raw::SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    }
                }
                Err(reason) => raw::SetParametersResult {
                    successful: false,
                    reason,
                },
            });
        }
        (results, accepted)
    }

    /// `set_parameters_atomically`: all of them or none; values equal to the current ones
    /// change nothing.
    pub fn set_atomically(
        &mut self,
        request: Vec<raw::Parameter>,
    ) -> (raw::SetParametersResult, Option<Change<T>>) {
        let mut changes = Vec::new();
        for p in request {
            match self.admissible(&p.name, p.value.into()) {
                Ok(v) if self.unchanged(&p.name, &v) => {}
                Ok(v) => changes.push((p.name, v)),
                Err(reason) => {
                    return (
                        raw::SetParametersResult {
                            successful: false,
                            reason,
                        },
                        None,
                    )
                }
            }
        }
        if changes.is_empty() {
            return (
                raw::SetParametersResult {
                    successful: true,
                    reason: String::new(),
                },
                None,
            );
        }
        match self.propose(&changes) {
            Ok((params, typed)) => {
                self.commit(params.clone());
                (
                    raw::SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    },
                    Some(Change {
                        names: changes.into_iter().map(|(n, _)| n).collect(),
                        value: typed,
                        parameters: params,
                    }),
                )
            }
            Err(reason) => (
                raw::SetParametersResult {
                    successful: false,
                    reason,
                },
                None,
            ),
        }
    }
}

/// ROS 2's `rmw_qos_profile_services_default`: reliable, volatile, keep last 10.
pub const fn service_qos() -> QosProfile {
    qos::reliable(10)
}

/// `rmw_qos_profile_parameter_events`: reliable, volatile, keep last 1000.
pub const fn parameter_events_qos() -> QosProfile {
    qos::reliable(1000)
}

struct Servers {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

fn service_type(service: &str) -> ServiceTypeName {
    let t = match service {
        "list_parameters" => "ListParameters",
        "get_parameters" => "GetParameters",
        "get_parameter_types" => "GetParameterTypes",
        "set_parameters" => "SetParameters",
        "set_parameters_atomically" => "SetParametersAtomically",
        _ => "DescribeParameters",
    };
    ServiceTypeName::new("rcl_interfaces", t)
}

fn service_name(fqn: &str, service: &str) -> Result<Name, NodeError> {
    Name::new(fqn, service).map_err(|e| NodeError::Dds(format!("service {fqn}/{service}: {e}")))
}

/// The parameter services of one node, on a thread of their own (see the module docs).
pub struct ParamServer<'n, T> {
    changes: mpsc::Receiver<Change<T>>,
    stop: Arc<AtomicBool>,
    waker: Arc<mio1::Waker>,
    thread: Option<JoinHandle<()>>,
    mapping: ServiceMapping,
    _node: PhantomData<&'n Node>,
}

impl<'n, T: Send + 'static> ParamServer<'n, T> {
    /// Serves `node`'s parameters in `mapping`, with `rules` and the node's `validate`.
    pub fn start(
        node: &'n Node,
        mapping: ServiceMapping,
        rules: ParamRules,
        validate: Validator<T>,
    ) -> Result<ParamServer<'n, T>, NodeError> {
        let fqn = node.fully_qualified_name();
        let q = service_qos();
        let dds = |what: &str, e: &dyn std::fmt::Display| {
            NodeError::Dds(format!("parameter service {fqn}/{what}: {e}"))
        };
        let (servers, events) = {
            let mut inner = node.lock();
            macro_rules! server {
                ($s:expr) => {
                    inner
                        .create_server(
                            mapping,
                            &service_name(&fqn, $s)?,
                            &service_type($s),
                            q.clone(),
                            q.clone(),
                        )
                        .map_err(|e| dds($s, &e))?
                };
            }
            let servers = Servers {
                list: server!("list_parameters"),
                get: server!("get_parameters"),
                types: server!("get_parameter_types"),
                set: server!("set_parameters"),
                set_atomically: server!("set_parameters_atomically"),
                describe: server!("describe_parameters"),
            };
            let events_qos = parameter_events_qos();
            let topic = inner
                .create_topic(
                    &Name::new("/", "parameter_events").expect("a valid name"),
                    MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
                    &events_qos,
                )
                .map_err(|e| dds("/parameter_events", &e))?;
            let events = inner
                .create_publisher::<raw::ParameterEvent>(&topic, Some(events_qos))
                .map_err(|e| dds("/parameter_events", &e))?;
            (servers, events)
        };
        let table = ParamTable::new(node.parameters().clone(), rules, validate);
        let poll = mio1::Poll::new().map_err(|e| dds("poll", &e))?;
        let waker = Arc::new(
            mio1::Waker::new(poll.registry(), mio1::Token(usize::MAX))
                .map_err(|e| dds("waker", &e))?,
        );
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let worker = Worker {
            poll,
            servers,
            events,
            table,
            changes: tx,
            fqn: fqn.clone(),
        };
        let stop_flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("param_services".to_string())
            .spawn(move || worker.run(&stop_flag))
            .map_err(|e| dds("thread", &e))?;
        log::debug!("{fqn}: parameter services up ({mapping:?} mapping)");
        Ok(ParamServer {
            changes: rx,
            stop,
            waker,
            thread: Some(thread),
            mapping,
            _node: PhantomData,
        })
    }
}

impl<T> ParamServer<'_, T> {
    /// The newest accepted change not yet taken (older ones are superseded: each carries the
    /// whole parameter set), with the names of every change since the last take. Never
    /// blocks: call it at a period boundary.
    pub fn take_change(&self) -> Option<Change<T>> {
        let mut names = Vec::new();
        let mut last = None;
        while let Ok(c) = self.changes.try_recv() {
            names.extend(c.names.iter().cloned());
            last = Some(c);
        }
        last.map(|mut c| {
            c.names = names;
            c
        })
    }

    /// The service mapping in use.
    pub fn mapping(&self) -> ServiceMapping {
        self.mapping
    }
}

impl<T> Drop for ParamServer<'_, T> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = self.waker.wake();
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                log::error!("the parameter service thread panicked");
            }
        }
    }
}

struct Worker<T> {
    poll: mio1::Poll,
    servers: Servers,
    events: ros2_client::Publisher<raw::ParameterEvent>,
    table: ParamTable<T>,
    changes: mpsc::Sender<Change<T>>,
    fqn: String,
}

impl<T> Worker<T> {
    fn run(mut self, stop: &AtomicBool) {
        let registered = [
            self.register(0, |s| &mut s.list),
            self.register(1, |s| &mut s.get),
            self.register(2, |s| &mut s.types),
            self.register(3, |s| &mut s.set),
            self.register(4, |s| &mut s.set_atomically),
            self.register(5, |s| &mut s.describe),
        ];
        if let Some(Err(e)) = registered.into_iter().find(Result::is_err) {
            log::error!(
                "{}: parameter services: cannot wait for requests: {e}",
                self.fqn
            );
        }
        let mut events = mio1::Events::with_capacity(16);
        while !stop.load(Ordering::SeqCst) {
            // Readiness is edge-triggered: serve everything that is waiting after each wake;
            // the timeout is only a safety net.
            self.serve_all();
            match self
                .poll
                .poll(&mut events, Some(Duration::from_millis(500)))
            {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    log::error!("{}: parameter services: wait failed: {e}", self.fqn);
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        }
        // The servers drop here, on this thread, before the handle's drop returns.
    }

    fn register<S: mio1::event::Source>(
        &mut self,
        token: usize,
        pick: impl Fn(&mut Servers) -> &mut S,
    ) -> io::Result<()> {
        let source = pick(&mut self.servers);
        self.poll
            .registry()
            .register(source, mio1::Token(token), mio1::Interest::READABLE)
    }

    fn serve_all(&mut self) {
        let fqn = self.fqn.clone();
        serve(&fqn, "list_parameters", &self.servers.list, |r| {
            ListParametersResponse {
                result: self.table.list(&r.prefixes, r.depth),
            }
        });
        serve(&fqn, "get_parameters", &self.servers.get, |r| {
            GetParametersResponse {
                values: self.table.get(&r.names),
            }
        });
        serve(&fqn, "get_parameter_types", &self.servers.types, |r| {
            GetParameterTypesResponse {
                values: self.table.types(&r.names),
            }
        });
        serve(&fqn, "describe_parameters", &self.servers.describe, |r| {
            DescribeParametersResponse {
                values: self.table.describe(&r.names),
            }
        });
        let mut accepted = Vec::new();
        serve(&fqn, "set_parameters", &self.servers.set, |r| {
            let (results, change) = self.table.set(r.parameter);
            accepted.extend(change);
            SetParametersResponse { results }
        });
        serve(
            &fqn,
            "set_parameters_atomically",
            &self.servers.set_atomically,
            |r| {
                let (result, change) = self.table.set_atomically(r.parameter);
                accepted.extend(change);
                SetParametersAtomicallyResponse { result }
            },
        );
        for change in accepted {
            self.publish_event(&change);
            log::info!(
                "parameters set: {}",
                change
                    .names
                    .iter()
                    .map(|n| format!(
                        "{n} = {}",
                        self.table
                            .values()
                            .get(n)
                            .map(value_to_text)
                            .unwrap_or_default()
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            // The node may have stopped taking changes (shutting down): nothing to do then.
            let _ = self.changes.send(change);
        }
    }

    fn publish_event(&self, change: &Change<T>) {
        let mut changed = Vec::new();
        for n in &change.names {
            if let Some(v) = self.table.values().get(n) {
                if !changed.iter().any(|p: &raw::Parameter| &p.name == n) {
                    changed.push(raw::Parameter {
                        name: n.clone(),
                        value: v.clone().into(),
                    });
                }
            }
        }
        let event = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            node: self.fqn.clone(),
            new_parameters: Vec::new(),
            changed_parameters: changed,
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(event) {
            log::warn!("{}: /parameter_events not published: {e}", self.fqn);
        }
    }
}

/// Answers every waiting request of one server with `answer`.
fn serve<Req: Message + 'static, Resp: Message + 'static>(
    fqn: &str,
    what: &str,
    server: &Server<Req, Resp>,
    mut answer: impl FnMut(Req) -> Resp,
) {
    loop {
        match server.receive_request() {
            Ok(None) => return,
            Ok(Some((id, req))) => {
                if let Err(e) = server.send_response(id, answer(req)) {
                    log::warn!("{fqn}/{what}: reply not sent: {e}");
                }
            }
            Err(e) => log::warn!("{fqn}/{what}: undecodable request dropped: {e}"),
        }
    }
}

/// A failed parameter call of [`ParamClient`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamClientError {
    /// No answer within the timeout (no such node, another service mapping, or no services).
    #[error("{service}: no answer within {timeout_s} s (is the node running, with the same RMW_IMPLEMENTATION?)")]
    Timeout {
        /// The service, e.g. `/left_arm/sac_controller/get_parameters`.
        service: String,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// DDS refused to send or receive.
    #[error("{service}: {reason}")]
    Dds {
        /// The service.
        service: String,
        /// Why.
        reason: String,
    },
    /// The node does not declare a parameter asked for.
    #[error("{node}: parameter {name} is not declared")]
    NotDeclared {
        /// The node.
        node: String,
        /// The parameter.
        name: String,
    },
}

/// The client end of a remote node's parameter services, for command-line tools
/// (`param list|get|set|describe`). Blocking calls with a timeout; a request not answered
/// within a short interval is sent again (a request written before discovery has matched the
/// server's reader is lost, and there is no spinner here to wait for the match).
pub struct ParamClient<'n> {
    target: String,
    mapping: ServiceMapping,
    timeout: Duration,
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    types: Client<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Client<SetParametersRequest, SetParametersResponse>,
    set_atomically: Client<SetParametersRequest, SetParametersAtomicallyResponse>,
    describe: Client<DescribeParametersRequest, DescribeParametersResponse>,
    _node: PhantomData<&'n Node>,
}

/// How long a [`ParamClient`] waits for one answer before sending the request again.
const RESEND: Duration = Duration::from_millis(400);

impl<'n> ParamClient<'n> {
    /// A client of the node `target` (fully qualified, e.g. `/left_arm/sac_controller`) in
    /// the mapping of [`mapping_from_env`], waiting up to 5 s per call.
    pub fn new(node: &'n Node, target: &str) -> Result<ParamClient<'n>, NodeError> {
        ParamClient::with_mapping(node, target, mapping_from_env())
    }

    /// A client in `mapping`.
    pub fn with_mapping(
        node: &'n Node,
        target: &str,
        mapping: ServiceMapping,
    ) -> Result<ParamClient<'n>, NodeError> {
        let target = if target.starts_with('/') {
            target.to_string()
        } else {
            format!("/{target}")
        };
        let q = service_qos();
        let mut inner = node.lock();
        macro_rules! client {
            ($s:expr) => {
                inner
                    .create_client(
                        mapping,
                        &service_name(&target, $s)?,
                        &service_type($s),
                        q.clone(),
                        q.clone(),
                    )
                    .map_err(|e| NodeError::Dds(format!("client {target}/{}: {e}", $s)))?
            };
        }
        Ok(ParamClient {
            list: client!("list_parameters"),
            get: client!("get_parameters"),
            types: client!("get_parameter_types"),
            set: client!("set_parameters"),
            set_atomically: client!("set_parameters_atomically"),
            describe: client!("describe_parameters"),
            target,
            mapping,
            timeout: Duration::from_secs(5),
            _node: PhantomData,
        })
    }

    /// Waits up to `timeout` for each call (default 5 s).
    pub fn timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// The remote node.
    pub fn target(&self) -> &str {
        &self.target
    }

    /// The service mapping in use.
    pub fn mapping(&self) -> ServiceMapping {
        self.mapping
    }

    fn call<Req: Message + Clone + 'static, Resp: Message + 'static>(
        &self,
        what: &str,
        client: &Client<Req, Resp>,
        request: Req,
    ) -> Result<Resp, ParamClientError> {
        let service = format!("{}/{what}", self.target);
        let start = Instant::now();
        loop {
            let id = client
                .send_request(request.clone())
                .map_err(|e| ParamClientError::Dds {
                    service: service.clone(),
                    reason: format!("request not sent: {e}"),
                })?;
            let sent = Instant::now();
            while sent.elapsed() < RESEND {
                match client.receive_response() {
                    Ok(Some((rid, resp))) if rid == id => return Ok(resp),
                    Ok(Some(_)) => continue, // an answer to an earlier (resent) request
                    Ok(None) => std::thread::sleep(Duration::from_millis(2)),
                    Err(e) => log::debug!("{service}: undecodable reply: {e}"),
                }
                if start.elapsed() >= self.timeout {
                    return Err(ParamClientError::Timeout {
                        service,
                        timeout_s: self.timeout.as_secs_f64(),
                    });
                }
            }
        }
    }

    /// `list_parameters`: names (and their namespaces) under `prefixes` within `depth` levels
    /// (0: all), as `ros2 param list` asks with no prefixes and depth 0.
    pub fn list(
        &self,
        prefixes: &[&str],
        depth: u64,
    ) -> Result<ListParametersResult, ParamClientError> {
        let req = ListParametersRequest {
            prefixes: prefixes.iter().map(|p| p.to_string()).collect(),
            depth,
        };
        Ok(self.call("list_parameters", &self.list, req)?.result)
    }

    /// `get_parameters`: the values of `names`, in order.
    pub fn get(&self, names: &[&str]) -> Result<Vec<ParameterValue>, ParamClientError> {
        let req = GetParametersRequest {
            names: names.iter().map(|n| n.to_string()).collect(),
        };
        let values = self.call("get_parameters", &self.get, req)?.values;
        if values.len() != names.len() {
            // rclcpp answers nothing when one name is not declared: find which.
            let types = self.get_types(names)?;
            let missing = names
                .iter()
                .zip(types)
                .find(|(_, t)| *t == ParameterType::NotSet)
                .map_or(names.first().copied().unwrap_or_default(), |(n, _)| *n);
            return Err(ParamClientError::NotDeclared {
                node: self.target.clone(),
                name: missing.to_string(),
            });
        }
        Ok(values.into_iter().map(ParameterValue::from).collect())
    }

    /// `get_parameter_types`: the type of each of `names` (not set: not declared).
    pub fn get_types(&self, names: &[&str]) -> Result<Vec<ParameterType>, ParamClientError> {
        let req = GetParameterTypesRequest {
            names: names.iter().map(|n| n.to_string()).collect(),
        };
        let values = self.call("get_parameter_types", &self.types, req)?.values;
        Ok(values.into_iter().map(type_from_raw).collect())
    }

    /// `set_parameters`: each on its own; per parameter `Ok` or the node's reason.
    pub fn set(
        &self,
        params: &[(&str, ParameterValue)],
    ) -> Result<Vec<Result<(), String>>, ParamClientError> {
        let req = SetParametersRequest {
            parameter: params
                .iter()
                .map(|(n, v)| raw::Parameter {
                    name: n.to_string(),
                    value: v.clone().into(),
                })
                .collect(),
        };
        let results = self.call("set_parameters", &self.set, req)?.results;
        Ok(results
            .into_iter()
            .map(|r| if r.successful { Ok(()) } else { Err(r.reason) })
            .collect())
    }

    /// `set_parameters_atomically`: all or none; `Ok` or the node's reason.
    pub fn set_atomically(
        &self,
        params: &[(&str, ParameterValue)],
    ) -> Result<Result<(), String>, ParamClientError> {
        let req = SetParametersRequest {
            parameter: params
                .iter()
                .map(|(n, v)| raw::Parameter {
                    name: n.to_string(),
                    value: v.clone().into(),
                })
                .collect(),
        };
        let r = self
            .call("set_parameters_atomically", &self.set_atomically, req)?
            .result;
        Ok(if r.successful { Ok(()) } else { Err(r.reason) })
    }

    /// `describe_parameters`: one descriptor per name.
    pub fn describe(
        &self,
        names: &[&str],
    ) -> Result<Vec<raw::ParameterDescriptor>, ParamClientError> {
        let req = DescribeParametersRequest {
            names: names.iter().map(|n| n.to_string()).collect(),
        };
        let values = self
            .call("describe_parameters", &self.describe, req)?
            .values;
        if values.len() != names.len() {
            let missing = names
                .iter()
                .find(|n| !values.iter().any(|d| d.name == **n))
                .copied()
                .unwrap_or_default();
            return Err(ParamClientError::NotDeclared {
                node: self.target.clone(),
                name: missing.to_string(),
            });
        }
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_follows_rmw_implementation() {
        let with = |v: Option<&str>| {
            mapping_from_lookup(|k| {
                assert_eq!(k, "RMW_IMPLEMENTATION");
                v.map(str::to_string)
            })
        };
        assert_eq!(with(Some("rmw_cyclonedds_cpp")), ServiceMapping::Cyclone);
        assert_eq!(with(Some("rmw_fastrtps_cpp")), ServiceMapping::Enhanced);
        assert_eq!(with(None), ServiceMapping::Enhanced);
        assert_eq!(with(Some("")), ServiceMapping::Enhanced);
    }

    /// What the nodes publish on `/parameter_events` (ros2-client's type) decodes as the
    /// ROS 2 `rcl_interfaces/msg/ParameterEvent` generated from its `.msg` (the schema the
    /// Foxglove bridge advertises), field for field.
    #[test]
    fn parameter_events_decode_as_the_generated_rcl_interfaces_type() {
        use pneumarm_interfaces::rcl_interfaces::ParameterEvent;
        let value = |v: ParameterValue| raw::ParameterValue::from(v);
        let event = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::from_nanos(12_500_000_001),
            node: "/left_arm/sac_controller".into(),
            new_parameters: vec![raw::Parameter {
                name: "new".into(),
                value: value(ParameterValue::StringArray(vec!["a".into(), "bc".into()])),
            }],
            changed_parameters: vec![
                raw::Parameter {
                    name: "s1.sigma_per_s".into(),
                    value: value(ParameterValue::Double(0.25)),
                },
                raw::Parameter {
                    name: "flags".into(),
                    value: value(ParameterValue::BooleanArray(vec![true, false])),
                },
                raw::Parameter {
                    name: "blob".into(),
                    value: value(ParameterValue::ByteArray(vec![0, 200, 7])),
                },
            ],
            deleted_parameters: vec![raw::Parameter {
                name: "old".into(),
                value: value(ParameterValue::Integer(-3)),
            }],
        };
        let mut cdr = vec![0, 1, 0, 0];
        cdr.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&event).unwrap());
        let got: ParameterEvent = pneumarm_interfaces::from_cdr(&cdr).unwrap();
        assert_eq!((got.stamp.sec, got.stamp.nanosec), (12, 500_000_001));
        assert_eq!(got.node, "/left_arm/sac_controller");
        assert_eq!(got.new_parameters[0].value.string_array_value, ["a", "bc"]);
        let changed = &got.changed_parameters;
        assert_eq!(changed.len(), 3);
        assert_eq!(changed[0].name, "s1.sigma_per_s");
        assert_eq!(changed[0].value.r#type, 3, "PARAMETER_DOUBLE");
        assert_eq!(changed[0].value.double_value, 0.25);
        assert_eq!(changed[1].value.bool_array_value, [true, false]);
        assert_eq!(changed[2].value.byte_array_value, [0, 200, 7]);
        assert_eq!(got.deleted_parameters[0].value.integer_value, -3);
        assert_eq!(
            got.deleted_parameters[0].value.r#type, 2,
            "PARAMETER_INTEGER"
        );
    }

    #[test]
    fn read_only_prefixes() {
        let r = ParamRules::read_only(&["arm", "compensator"]);
        assert!(r.is_read_only("arm"));
        assert!(r.is_read_only("compensator.s1.k"));
        assert!(r.is_read_only("use_sim_time"));
        assert!(!r.is_read_only("arms"));
        assert!(!r.is_read_only("left.s1.sigma_per_s"));
        assert!(ParamRules::all_read_only().is_read_only("anything"));
    }

    #[test]
    fn yaml_values_take_ros_types() {
        let v = |t: &str| value_from_text(t).unwrap();
        assert_eq!(v("true"), ParameterValue::Boolean(true));
        assert_eq!(v("3"), ParameterValue::Integer(3));
        assert_eq!(v("3.5"), ParameterValue::Double(3.5));
        assert_eq!(v("left"), ParameterValue::String("left".into()));
        assert_eq!(v("[1, 2]"), ParameterValue::IntegerArray(vec![1, 2]));
        assert_eq!(v("[1, 2.5]"), ParameterValue::DoubleArray(vec![1.0, 2.5]));
        assert_eq!(
            v("[a, b]"),
            ParameterValue::StringArray(vec!["a".into(), "b".into()])
        );
        assert!(value_from_text("[1, a]").is_err());
        assert_eq!(value_to_text(&v("0.01")), "0.01");
        assert_eq!(value_to_text(&v("5.0")), "5.0");
        assert_eq!(value_to_text(&v("[1.0, 0.5]")), "[1.0, 0.5]");
    }
}
