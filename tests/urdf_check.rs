//! The shipped URDF: generated from the parameters, accepted by the ROS URDF parser
//! (`check_urdf` of urdfdom) and by urdf-rs, with physically valid mass properties.

use nalgebra::Matrix3;
use pneumarm_testkit::repo;
use std::process::Command;

fn shipped_urdf() -> String {
    std::fs::read_to_string(repo::repo_path("urdf/pneumarm.urdf")).expect("read urdf/pneumarm.urdf")
}

const LINK_SUFFIXES: [&str; 10] = [
    "shoulder",
    "shoulder_gear",
    "upper_arm",
    "elbow_gear",
    "forearm",
    "wrist_gear",
    "hand",
    "ft_sensor",
    "tool",
    "pad",
];

/// `urdf/pneumarm.urdf` is exactly what the generator makes of `params/arm_description.yaml`:
/// nobody edited one without the other.
#[test]
fn committed_urdf_is_the_generators_output() {
    let yaml = std::fs::read_to_string(repo::repo_path("params/arm_description.yaml"))
        .expect("read params");
    let desc = pneumarm_description::Description::from_yaml(&yaml).expect("parameters valid");
    assert!(
        desc.to_urdf() == shipped_urdf(),
        "urdf/pneumarm.urdf is stale: run `cargo run -p pneumarm_description --bin gen_urdf -- \
         params/arm_description.yaml urdf/pneumarm.urdf`"
    );
}

/// The ROS URDF parser reads the file and finds one tree: base_link with the two arms, each a
/// chain of all ten links.
#[test]
fn ros_urdf_parser_accepts_it() {
    // Debian's build of urdfdom where it is installed (tests/setup.sh does), else PATH.
    let debian = std::path::PathBuf::from("/usr/bin/check_urdf");
    let tool = if debian.exists() {
        debian
    } else {
        repo::require_tool("check_urdf", "install Debian's liburdfdom-tools")
    };
    let out = Command::new(&tool)
        .arg(repo::repo_path("urdf/pneumarm.urdf"))
        .output()
        .expect("run check_urdf");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check_urdf failed:\n{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("Successfully Parsed XML"), "{text}");
    assert!(
        text.contains("root Link: base_link has 2 child(ren)"),
        "{text}"
    );
    for side in ["left_", "right_"] {
        for l in LINK_SUFFIXES {
            let line = format!("child(1):  {side}{l}\n");
            let first = format!(
                "child({}):  {side}{l}\n",
                if side == "left_" { 1 } else { 2 }
            );
            assert!(
                text.contains(&line) || (l == "shoulder" && text.contains(&first)),
                "link {side}{l} missing from the tree:\n{text}"
            );
        }
    }
}

/// urdf-rs reads it: 14 revolute joints with finite limits, 6 fixed frames, and every body's
/// mass positive and inertia tensor positive definite and within the triangle inequality
/// (each principal moment at most the sum of the other two), as for any real body.
#[test]
fn urdf_rs_reads_it_and_mass_properties_are_physical() {
    let robot = urdf_rs::read_from_string(&shipped_urdf()).expect("urdf-rs parses it");
    let revolute: Vec<_> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Revolute)
        .collect();
    assert_eq!(revolute.len(), 14);
    for side in pneumarm_description::Side::BOTH {
        for name in side.joint_names() {
            let j = revolute
                .iter()
                .find(|j| j.name == name)
                .unwrap_or_else(|| panic!("joint {name}"));
            assert!(
                j.limit.lower < 0.0
                    && j.limit.upper > 0.0
                    && j.limit.effort > 0.0
                    && j.limit.velocity > 0.0
            );
        }
    }
    assert_eq!(
        robot
            .joints
            .iter()
            .filter(|j| j.joint_type == urdf_rs::JointType::Fixed)
            .count(),
        6
    );
    let mut bodies = 0;
    for link in &robot.links {
        let m = link.inertial.mass.value;
        let i = &link.inertial.inertia;
        let tensor = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        if m == 0.0 {
            assert_eq!(
                tensor,
                Matrix3::zeros(),
                "{}: inertia without mass",
                link.name
            );
            continue;
        }
        bodies += 1;
        // The heaviest body is the shoulder housing with actuator 1's four 63 mm cylinders
        // (about 11 kg, params/arm_description.yaml).
        assert!(m > 0.0 && m < 15.0, "{}: mass {m} kg", link.name);
        let mut e: Vec<f64> = tensor.symmetric_eigenvalues().iter().copied().collect();
        e.sort_by(f64::total_cmp);
        assert!(
            e[0] > 0.0,
            "{}: inertia not positive definite: {e:?}",
            link.name
        );
        assert!(
            e[2] <= e[0] + e[1],
            "{}: triangle inequality fails: {e:?}",
            link.name
        );
    }
    assert_eq!(bodies, 14, "seven bodies per arm carry mass");
}

/// Out-of-range parameters are refused with the key that is wrong.
#[test]
fn bad_parameters_name_their_key() {
    let yaml = std::fs::read_to_string(repo::repo_path("params/arm_description.yaml")).unwrap();
    let cases = [
        ("l15: 517.0", "l15: -517.0", "table1_mm.l15"),
        ("mass_kg: 4.02", "mass_kg: 0.0", "bodies.upper_arm.mass_kg"),
        (
            "bend_rad: [-2.2, 2.2]",
            "bend_rad: [-3.0, 3.0]",
            "limits.bend_rad + limits.roll_rad",
        ),
    ];
    for (from, to, key) in cases {
        assert!(
            yaml.contains(from),
            "fixture text `{from}` still in the file"
        );
        let err =
            pneumarm_description::Description::from_yaml(&yaml.replacen(from, to, 1)).unwrap_err();
        assert!(err.to_string().contains(key), "`{to}`: {err}");
    }
    let err = pneumarm_description::Description::from_yaml(&yaml.replacen("l18:", "l19:", 1))
        .unwrap_err();
    assert!(err.to_string().contains("l19"), "unknown key named: {err}");
}
