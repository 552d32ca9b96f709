//! The parameter services: the table's answers and rules (no DDS), then a server and a
//! `ParamClient` in this process over DDS (localhost only), in both service mappings.

use std::time::{Duration, Instant};

use pneumarm_node::param_service::{ParamTable, Validator, READ_ONLY_REASON, SET_ORIGIN};
use pneumarm_node::ros2_client::parameters::{raw, ParameterType, ParameterValue};
use pneumarm_node::ros2_client::service::ServiceMapping;
use pneumarm_node::{
    DdsConfig, Node, NodeIdentity, ParamClient, ParamError, ParamRules, ParamServer, Parameters,
    RosArgs,
};
use pneumarm_testkit::domain::PARAM_SERVICE;
use serde::Deserialize;

const DEFAULTS: &str = "
/**:
  ros__parameters:
    gain: 1.5
    mode: fast
    axes: [1, 2, 3]
    enabled: true
    pressure: {tau_s: 0.05, limits: [1.0, 2.5]}
";

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Toy {
    gain: f64,
    mode: String,
    axes: Vec<i64>,
    enabled: bool,
    pressure: Pressure,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Pressure {
    tau_s: f64,
    limits: Vec<f64>,
}

/// The node's typed load: what runs at start-up and on every proposed set.
fn load(p: &Parameters) -> Result<Toy, ParamError> {
    let t: Toy = p.typed()?;
    if !(t.gain > 0.0 && t.gain <= 10.0) {
        return Err(p.error_at("gain", format!("{}: must be in (0, 10]", t.gain)));
    }
    if t.pressure.limits.len() != 2 {
        return Err(p.error_at("pressure.limits", "expected 2 values"));
    }
    Ok(t)
}

fn params(cmdline: &str) -> Parameters {
    let args = RosArgs::parse(cmdline.split_whitespace()).unwrap();
    let id = NodeIdentity::from_args("toy", &args).unwrap();
    Parameters::load_with_defaults(&id, &args, "built-in toy.yaml", DEFAULTS).unwrap()
}

fn table() -> ParamTable<Toy> {
    let v: Validator<Toy> = Box::new(load);
    ParamTable::new(params("--ros-args"), ParamRules::read_only(&["mode"]), v)
}

fn set_one(name: &str, value: ParameterValue) -> raw::Parameter {
    raw::Parameter {
        name: name.to_string(),
        value: value.into(),
    }
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn the_table_lists_gets_and_describes_like_rclcpp() {
    let t = table();
    let all = t.list(&[], 0);
    assert_eq!(
        all.names,
        names(&[
            "axes",
            "enabled",
            "gain",
            "mode",
            "pressure.limits",
            "pressure.tau_s",
            "use_sim_time"
        ])
    );
    assert_eq!(all.prefixes, names(&["pressure"]));
    assert_eq!(t.list(&[], 1).names.len(), 5, "depth 1: no dotted names");
    assert_eq!(
        t.list(&names(&["pressure"]), 0).names,
        names(&["pressure.limits", "pressure.tau_s"])
    );
    let got = t.get(&names(&["gain", "axes", "pressure.limits", "enabled"]));
    let got: Vec<ParameterValue> = got.into_iter().map(Into::into).collect();
    assert_eq!(
        got,
        vec![
            ParameterValue::Double(1.5),
            ParameterValue::IntegerArray(vec![1, 2, 3]),
            ParameterValue::DoubleArray(vec![1.0, 2.5]),
            ParameterValue::Boolean(true),
        ]
    );
    assert!(t.get(&names(&["gain", "nope"])).is_empty(), "as rclcpp");
    assert_eq!(
        t.types(&names(&["mode", "nope"])),
        vec![ParameterType::String as u8, ParameterType::NotSet as u8]
    );
    let d = t.describe(&names(&["mode", "gain"]));
    assert_eq!(d.len(), 2);
    assert!(d[0].read_only && !d[1].read_only);
    assert_eq!(d[1].r#type, ParameterType::Double as u8);
    assert_eq!(d[1].description, "value from built-in toy.yaml");
}

#[test]
fn a_set_is_checked_like_a_start_up_value() {
    let mut t = table();
    // Out of range: the message of the same value given with -p, but for the origin.
    let at_start = load(&params("--ros-args -p gain:=20.0"))
        .unwrap_err()
        .to_string();
    let (results, change) = t.set(vec![set_one("gain", ParameterValue::Double(20.0))]);
    assert!(change.is_none());
    assert!(!results[0].successful);
    assert_eq!(
        results[0].reason,
        at_start.replacen("command line (-p gain:=20.0)", SET_ORIGIN, 1)
    );
    assert_eq!(
        results[0].reason,
        format!("{SET_ORIGIN}: node toy: key gain: 20: must be in (0, 10]")
    );
    // In range, given as an integer: converted to the declared double.
    let (results, change) = t.set(vec![set_one("gain", ParameterValue::Integer(2))]);
    assert!(results[0].successful, "{}", results[0].reason);
    let change = change.unwrap();
    assert_eq!(change.names, names(&["gain"]));
    assert_eq!(change.value.gain, 2.0);
    assert_eq!(
        ParameterValue::from(t.get(&names(&["gain"]))[0].clone()),
        ParameterValue::Double(2.0)
    );
    assert_eq!(
        t.describe(&names(&["gain"]))[0].description,
        format!("value from {SET_ORIGIN}")
    );
    // Each parameter on its own: the good one is taken, the others refused with a reason.
    let (results, change) = t.set(vec![
        set_one("pressure.tau_s", ParameterValue::Double(0.1)),
        set_one("mode", ParameterValue::String("slow".into())),
        set_one("axes", ParameterValue::Double(1.0)),
        set_one("nope", ParameterValue::Integer(1)),
        set_one("pressure.limits", ParameterValue::DoubleArray(vec![1.0])),
        set_one("enabled", ParameterValue::NotSet),
    ]);
    let reasons: Vec<&str> = results.iter().map(|r| r.reason.as_str()).collect();
    assert!(results[0].successful, "{reasons:?}");
    assert_eq!(reasons[1], format!("mode: {READ_ONLY_REASON}"));
    assert_eq!(
        reasons[2],
        "axes: wrong type: it is integer array, got double"
    );
    assert_eq!(reasons[3], "parameter nope is not declared");
    assert!(
        reasons[4].ends_with("key pressure.limits: expected 2 values"),
        "{reasons:?}"
    );
    assert!(reasons[5].contains("cannot be undeclared"), "{reasons:?}");
    let change = change.unwrap();
    assert_eq!(change.names, names(&["pressure.tau_s"]));
    assert_eq!(change.value.pressure.tau_s, 0.1);
    assert_eq!(change.value.gain, 2.0, "earlier changes stay");
    let v = &change.value;
    assert_eq!(
        (v.mode.as_str(), v.axes.len(), v.enabled),
        ("fast", 3, true)
    );
    assert!(ParamRules::read_only(&[]).is_read_only("use_sim_time"));
}

/// Setting the value a parameter already holds succeeds and changes nothing: a client that
/// resends a request it had no answer to does not apply (or announce) it twice.
#[test]
fn a_set_of_the_current_value_is_no_change() {
    let mut t = table();
    let (results, change) = t.set(vec![set_one("gain", ParameterValue::Double(2.0))]);
    assert!(results[0].successful && change.is_some());
    let (results, change) = t.set(vec![set_one("gain", ParameterValue::Double(2.0))]);
    assert!(results[0].successful, "{}", results[0].reason);
    assert!(change.is_none());
    // Given as an integer, the declared double is the same value.
    let (results, change) = t.set(vec![set_one("gain", ParameterValue::Integer(2))]);
    assert!(results[0].successful && change.is_none());
    let (r, change) = t.set_atomically(vec![set_one("gain", ParameterValue::Double(2.0))]);
    assert!(r.successful && change.is_none());
    // Out of range stays refused, also when repeated.
    let (results, _) = t.set(vec![set_one("gain", ParameterValue::Double(20.0))]);
    assert!(!results[0].successful);
}

#[test]
fn an_atomic_set_is_all_or_nothing() {
    let mut t = table();
    let (r, change) = t.set_atomically(vec![
        set_one("gain", ParameterValue::Double(3.0)),
        set_one("pressure.limits", ParameterValue::DoubleArray(vec![0.0])),
    ]);
    assert!(!r.successful && change.is_none());
    assert!(r.reason.contains("pressure.limits"), "{}", r.reason);
    assert_eq!(
        ParameterValue::from(t.get(&names(&["gain"]))[0].clone()),
        ParameterValue::Double(1.5)
    );
    let (r, change) = t.set_atomically(vec![
        set_one("gain", ParameterValue::Double(3.0)),
        set_one("pressure.limits", ParameterValue::IntegerArray(vec![0, 4])),
    ]);
    assert!(r.successful, "{}", r.reason);
    let change = change.unwrap();
    assert_eq!(change.names, names(&["gain", "pressure.limits"]));
    assert_eq!(change.value.pressure.limits, vec![0.0, 4.0]);
}

fn dds_node(name: &str, ros_args: &str, domain: u16) -> Node {
    Node::builder(name)
        .args(RosArgs::parse(ros_args.split_whitespace()).unwrap())
        .dds(DdsConfig::localhost(domain))
        .default_params("built-in toy.yaml", DEFAULTS)
        .build()
        .unwrap()
}

fn round_trip(mapping: ServiceMapping) {
    let claim = PARAM_SERVICE.claim();
    let domain = claim.id();
    let node = dds_node("toy", "--ros-args -r __ns:=/sim", domain);
    let server = ParamServer::start(
        &node,
        mapping,
        ParamRules::read_only(&["mode"]),
        Box::new(load),
    )
    .unwrap();
    let tool = dds_node("param_tool", "--ros-args", domain);
    let client = ParamClient::with_mapping(&tool, "/sim/toy", mapping)
        .unwrap()
        .timeout(Duration::from_secs(10));
    let t0 = Instant::now();
    let list = client.list(&[], 0).unwrap();
    println!(
        "{mapping:?}: first answer after {:.3} s",
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(list.names.len(), 7, "{:?}", list.names);
    assert_eq!(
        client.get(&["gain", "mode"]).unwrap(),
        vec![
            ParameterValue::Double(1.5),
            ParameterValue::String("fast".into())
        ]
    );
    assert!(client.get(&["nope"]).is_err());
    let t1 = Instant::now();
    let r = client
        .set(&[
            ("gain", ParameterValue::Double(4.0)),
            ("gain", ParameterValue::Double(40.0)),
        ])
        .unwrap();
    println!(
        "{mapping:?}: set round trip {:.2} ms",
        t1.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(r[0], Ok(()));
    assert!(r[1].as_ref().unwrap_err().contains("must be in (0, 10]"));
    let r = client
        .set_atomically(&[("mode", ParameterValue::String("x".into()))])
        .unwrap();
    assert!(r.unwrap_err().contains("read-only"));
    let d = client.describe(&["gain", "mode"]).unwrap();
    assert_eq!((d[0].read_only, d[1].read_only), (false, true));
    assert_eq!(
        client.get_types(&["axes"]).unwrap(),
        vec![ParameterType::IntegerArray]
    );
    // The node's loop gets the accepted change.
    let start = Instant::now();
    let change = loop {
        if let Some(c) = server.take_change() {
            break c;
        }
        assert!(start.elapsed() < Duration::from_secs(5), "no change came");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(change.names, vec!["gain".to_string()]);
    assert_eq!(change.value.gain, 4.0);
    assert!(server.take_change().is_none());
    drop(client);
    drop(tool);
    drop(server);
    drop(node);
}

#[test]
fn client_and_server_over_dds_in_the_enhanced_mapping() {
    round_trip(ServiceMapping::Enhanced);
}

#[test]
fn client_and_server_over_dds_in_the_cyclone_mapping() {
    round_trip(ServiceMapping::Cyclone);
}

/// Declared parameters: `describe` gives the declaration's description, unit and range, and a
/// read-only declaration makes the parameter read-only for `set` too.
#[test]
fn declared_parameters_are_described_from_their_declaration() {
    use pneumarm_param::{Kind, Param, Range, Value};
    const DECLARED: &[Param] = &[
        Param {
            name: "gain",
            kind: Kind::Double,
            unit: "1/s",
            default: Value::Double(1.5),
            range: Range::open_closed(0.0, 10.0),
            read_only: false,
            doc: " The gain,\n on two lines. ",
        },
        Param {
            name: "pressure.tau_s",
            kind: Kind::Double,
            unit: "s",
            default: Value::Double(0.05),
            range: Range::positive(),
            read_only: true,
            doc: "The time constant.",
        },
    ];
    let v: Validator<Toy> = Box::new(load);
    let rules = ParamRules::read_only(&["mode"]).declared(&[DECLARED]);
    let mut t = ParamTable::new(params("--ros-args"), rules, v);
    let d = t.describe(&names(&["gain", "pressure.tau_s", "enabled"]));
    assert_eq!(d.len(), 3);
    assert_eq!(
        d[0].description,
        "The gain, on two lines. [1/s]; value from built-in toy.yaml"
    );
    assert!(!d[0].read_only);
    assert_eq!(d[0].floating_point_range.len(), 1);
    let r = &d[0].floating_point_range[0];
    assert_eq!((r.from_value, r.to_value, r.step), (0.0, 10.0, 0.0));
    assert!(d[0].integer_range.is_empty());
    assert!(d[1].read_only, "read-only by its declaration");
    let r = &d[1].floating_point_range[0];
    assert_eq!((r.from_value, r.to_value), (0.0, f64::MAX));
    // Not declared: as before.
    assert_eq!(d[2].description, "value from built-in toy.yaml");
    assert!(d[2].floating_point_range.is_empty() && !d[2].read_only);
    let (r, change) = t.set(vec![set_one("pressure.tau_s", ParameterValue::Double(0.1))]);
    assert!(change.is_none() && !r[0].successful);
    assert!(r[0].reason.contains(READ_ONLY_REASON), "{}", r[0].reason);
}
