//! `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`.

use pneumarm_node::dds::{DdsConfig, DiscoveryRange};

fn config(vars: &[(&str, &str)]) -> Result<DdsConfig, pneumarm_node::dds::EnvError> {
    DdsConfig::from_lookup(|name| {
        vars.iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v.to_string())
    })
}

#[test]
fn defaults_as_jazzy() {
    assert_eq!(
        config(&[]).unwrap(),
        DdsConfig {
            domain_id: 0,
            range: DiscoveryRange::Subnet
        }
    );
    let c = config(&[("ROS_DOMAIN_ID", ""), ("ROS_AUTOMATIC_DISCOVERY_RANGE", "")]).unwrap();
    assert_eq!(
        c,
        DdsConfig {
            domain_id: 0,
            range: DiscoveryRange::Subnet
        }
    );
}

#[test]
fn values() {
    let c = config(&[
        ("ROS_DOMAIN_ID", "42"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
    ])
    .unwrap();
    assert_eq!(c, DdsConfig::localhost(42));
    assert_eq!(
        c.to_string(),
        "domain 42, discovery LOCALHOST (127.0.0.1 only)"
    );
    assert_eq!(config(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
    for (v, r) in [
        ("SUBNET", DiscoveryRange::Subnet),
        ("OFF", DiscoveryRange::Off),
        ("SYSTEM_DEFAULT", DiscoveryRange::SystemDefault),
    ] {
        assert_eq!(
            config(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", v)])
                .unwrap()
                .range,
            r
        );
    }
    // The deprecated ROS_LOCALHOST_ONLY=1 still means localhost, whatever the range says.
    let c = config(&[
        ("ROS_LOCALHOST_ONLY", "1"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
    ])
    .unwrap();
    assert_eq!(c.range, DiscoveryRange::Localhost);
    assert_eq!(
        config(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().range,
        DiscoveryRange::Subnet
    );
}

#[test]
fn bad_values() {
    for v in ["233", "-1", "x", "1.5", "70000"] {
        let e = config(&[("ROS_DOMAIN_ID", v)]).unwrap_err();
        assert_eq!(e.var, "ROS_DOMAIN_ID");
        assert!(e.to_string().contains(v), "{e}");
    }
    for v in ["localhost", "LAN", "1"] {
        let e = config(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", v)]).unwrap_err();
        assert_eq!(e.var, "ROS_AUTOMATIC_DISCOVERY_RANGE");
    }
}
