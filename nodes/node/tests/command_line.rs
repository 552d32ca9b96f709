//! The ROS 2 command line and name resolution.

use pneumarm_node::args::{ArgsError, LogLevel, RosArgs};
use pneumarm_node::names::{expand_topic_name, NodeIdentity, Resolver};
use serde_norway::Value;

fn parse(s: &str) -> Result<RosArgs, ArgsError> {
    RosArgs::parse(s.split_whitespace())
}

#[test]
fn node_args_and_ros_sections() {
    let a =
        parse("--stepped x --ros-args -r __node:=p2 -p a:=1 -- --duration 5 --ros-args -p b:=2")
            .unwrap();
    assert_eq!(a.node_args, ["--stepped", "x", "--duration", "5"]);
    assert_eq!(a.params.len(), 2);
    assert_eq!(a.node_name("plant"), "p2");
    assert_eq!(a.namespace("plant"), None);

    let a = parse("--ros-args").unwrap();
    assert!(a.node_args.is_empty() && a.remaps.is_empty());
    assert_eq!(a.node_name("plant"), "plant");
}

#[test]
fn remaps_params_files_log_levels() {
    let a = parse(
        "--ros-args --remap plant:__ns:=/sim -r other:__node:=zzz -r __name:=plant2 -r joint_states:=/js \
         --params-file a.yaml --params-file b.yaml -p plant:pressure.tau_s:=0.05 \
         -p list:=[1,2] -p flag:=true -p name:=hello --log-level debug --log-level rustdds:=WARN \
         -e /enclave --disable-rosout-logs",
    )
    .unwrap();
    assert_eq!(a.namespace("plant"), Some("/sim"));
    assert_eq!(a.namespace("other"), None);
    assert_eq!(a.node_name("plant"), "plant2");
    assert_eq!(a.node_name("other"), "zzz");
    assert_eq!(a.topic_remaps().count(), 1);
    assert_eq!(
        a.params_files,
        [std::path::PathBuf::from("a.yaml"), "b.yaml".into()]
    );
    let p = &a.params[0];
    assert_eq!(p.node.as_deref(), Some("plant"));
    assert_eq!(p.name, "pressure.tau_s");
    assert_eq!(p.value, Value::from(0.05));
    assert_eq!(
        a.params[1].value,
        serde_norway::from_str::<Value>("[1, 2]").unwrap()
    );
    assert_eq!(a.params[2].value, Value::Bool(true));
    assert_eq!(a.params[3].value, Value::from("hello"));
    assert_eq!(a.log_levels[0].logger, None);
    assert_eq!(a.log_levels[0].level, LogLevel::Debug);
    assert_eq!(a.log_levels[1].logger.as_deref(), Some("rustdds"));
    assert_eq!(a.log_levels[1].level, LogLevel::Warn);
    assert_eq!(a.enclave.as_deref(), Some("/enclave"));
}

#[test]
fn bad_command_lines() {
    assert!(matches!(parse("--ros-args --bogus"), Err(ArgsError::Unknown(s)) if s == "--bogus"));
    assert!(matches!(
        parse("--ros-args -r"),
        Err(ArgsError::MissingValue(_))
    ));
    assert!(matches!(
        parse("--ros-args --params-file"),
        Err(ArgsError::MissingValue(_))
    ));
    assert!(matches!(
        parse("--ros-args -r a=b"),
        Err(ArgsError::Malformed { .. })
    ));
    assert!(matches!(
        parse("--ros-args -r a:="),
        Err(ArgsError::Malformed { .. })
    ));
    assert!(matches!(
        parse("--ros-args -p a:="),
        Err(ArgsError::Malformed { .. })
    ));
    assert!(matches!(
        parse("--ros-args -p a..b:=1"),
        Err(ArgsError::Malformed { .. })
    ));
    assert!(matches!(
        parse("--ros-args -p 9node:a:=1"),
        Err(ArgsError::Malformed { .. })
    ));
    assert!(matches!(
        parse("--ros-args --log-level loud"),
        Err(ArgsError::Malformed { .. })
    ));
    // Outside --ros-args anything goes: it is the node's.
    assert_eq!(parse("--bogus -r").unwrap().node_args, ["--bogus", "-r"]);
    let e = parse("--ros-args -p x:=[1").unwrap_err().to_string();
    assert!(e.contains("-p") && e.contains("x:=[1"), "{e}");
}

#[test]
fn expansion() {
    let root = NodeIdentity::new("plant", "/").unwrap();
    let ns = NodeIdentity::new("plant", "/sim/a").unwrap();
    assert_eq!(root.fully_qualified_name(), "/plant");
    assert_eq!(ns.fully_qualified_name(), "/sim/a/plant");
    assert_eq!(root.to_string(), "plant");
    assert_eq!(ns.to_string(), "/sim/a/plant");
    for (name, at_root, in_ns) in [
        ("joint_states", "/joint_states", "/sim/a/joint_states"),
        (
            "left_arm/wrench",
            "/left_arm/wrench",
            "/sim/a/left_arm/wrench",
        ),
        ("/tf", "/tf", "/tf"),
        ("~", "/plant", "/sim/a/plant"),
        ("~/state", "/plant/state", "/sim/a/plant/state"),
    ] {
        assert_eq!(expand_topic_name(name, &root).unwrap(), at_root, "{name}");
        assert_eq!(expand_topic_name(name, &ns).unwrap(), in_ns, "{name}");
    }
    for bad in [
        "", "/", "a//b", "a/", "1abc", "a/2b", "~x", "a b", "a__b", "{node}/x", "a/~",
    ] {
        assert!(
            expand_topic_name(bad, &root).is_err(),
            "{bad:?} should be rejected"
        );
    }
}

#[test]
fn identities() {
    assert_eq!(NodeIdentity::new("plant", "").unwrap().namespace(), "/");
    assert_eq!(
        NodeIdentity::new("plant", "sim").unwrap().namespace(),
        "/sim"
    );
    assert_eq!(
        NodeIdentity::new("plant", "/sim/").unwrap().namespace(),
        "/sim"
    );
    assert!(NodeIdentity::new("pl-ant", "/").is_err());
    assert!(NodeIdentity::new("plant", "/s//x").is_err());
    assert!(NodeIdentity::new("plant", "/1x").is_err());
    let a = parse("--ros-args -r __ns:=sim -r __node:=p").unwrap();
    let id = NodeIdentity::from_args("plant", &a).unwrap();
    assert_eq!(id.fully_qualified_name(), "/sim/p");
}

#[test]
fn remapping_after_expansion() {
    let a = parse(
        "--ros-args -r __ns:=/sim -r joint_states:=/robot/joint_states -r /sim/chamber_pressures:=pressures \
         -r other:ball/pose:=/nope -r plant:ball/pose:=~/ball -r ~/state:=/state \
         -r joint_states:=/second_rule_never_used -r bad//name:=/x",
    )
    .unwrap();
    let id = NodeIdentity::from_args("plant", &a).unwrap();
    let r = Resolver::new(id, &a);
    // Left sides are expanded like the name: "joint_states" in /sim matches /sim/joint_states.
    assert_eq!(r.resolve("joint_states").unwrap(), "/robot/joint_states");
    assert_eq!(
        r.resolve("/sim/joint_states").unwrap(),
        "/robot/joint_states"
    );
    // ... and not the root one.
    assert_eq!(r.resolve("/joint_states").unwrap(), "/joint_states");
    // Right sides are expanded too.
    assert_eq!(r.resolve("chamber_pressures").unwrap(), "/sim/pressures");
    // Node-prefixed rules apply only to their node (the node's name is plant here).
    assert_eq!(r.resolve("ball/pose").unwrap(), "/sim/plant/ball");
    assert_eq!(r.resolve("~/state").unwrap(), "/state");
    assert_eq!(r.resolve("/tf").unwrap(), "/tf");
    assert!(r.resolve("x//y").is_err());
}
