//! The generated metadata against the `.msg` files: `FIELDS` against a second, simple parse
//! of each file written here (so a code generator bug shows), `DEFINITION` against the file
//! text, and the format of `SCHEMA`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use pneumarm_interfaces::pneumarm_msgs::TaskPhase;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_interfaces::{all_types, type_info, RosMessage, TypeInfo};

const SEPARATOR_LINE: &str =
    "================================================================================";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string",
];

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.msg` file of the crate as (package, type, path).
fn msg_files() -> Vec<(String, String, PathBuf)> {
    let mut dirs: Vec<(String, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(crate_dir().join("ros")).unwrap() {
        let path = entry.unwrap().path();
        let package = path.file_name().unwrap().to_str().unwrap().to_string();
        dirs.push((package, path.join("msg")));
    }
    dirs.push((
        "pneumarm_msgs".into(),
        crate_dir().join("pneumarm_msgs/msg"),
    ));
    let mut files = Vec::new();
    for (package, dir) in dirs {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            assert_eq!(path.extension().unwrap(), "msg", "{}", path.display());
            let name = path.file_stem().unwrap().to_str().unwrap().to_string();
            files.push((package.clone(), name, path));
        }
    }
    files.sort();
    files
}

/// A deliberately simple `.msg` reader: (name, canonical type) of every field.
fn simple_fields(package: &str, path: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut fields = Vec::new();
    for line in text.lines() {
        // Our .msg files have no '#' inside string constants.
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let ty = parts.next().unwrap();
        let name = parts.next().expect("a name after the type");
        if line[ty.len()..].contains('=') {
            continue; // a constant
        }
        let (base, array) = match ty.find('[') {
            Some(i) => (&ty[..i], &ty[i..]),
            None => (ty, ""),
        };
        let base = if PRIMITIVES.contains(&base) || base.starts_with("string<=") {
            base.to_string()
        } else if let Some((pkg, rest)) = base.split_once('/') {
            format!("{pkg}/{}", rest.trim_start_matches("msg/"))
        } else {
            format!("{package}/{base}")
        };
        fields.push((name.to_string(), format!("{base}{array}")));
    }
    fields
}

#[test]
fn every_msg_file_is_a_type_and_back() {
    let from_files: BTreeSet<String> = msg_files()
        .into_iter()
        .map(|(p, n, _)| format!("{p}/msg/{n}"))
        .collect();
    let from_registry: BTreeSet<String> = all_types()
        .iter()
        .map(|t| t.type_name.to_string())
        .collect();
    assert_eq!(from_files, from_registry);
    // The standard types the suite relies on are all there.
    for name in [
        "builtin_interfaces/msg/Time",
        "builtin_interfaces/msg/Duration",
        "std_msgs/msg/Header",
        "std_msgs/msg/String",
        "std_msgs/msg/Bool",
        "sensor_msgs/msg/JointState",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/Vector3",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/Twist",
        "geometry_msgs/msg/TwistStamped",
        "geometry_msgs/msg/Wrench",
        "geometry_msgs/msg/WrenchStamped",
        "geometry_msgs/msg/Transform",
        "geometry_msgs/msg/TransformStamped",
        "tf2_msgs/msg/TFMessage",
        "rosgraph_msgs/msg/Clock",
    ] {
        assert!(from_registry.contains(name), "{name} missing");
    }
}

#[test]
fn fields_match_an_independent_parse() {
    for (package, name, path) in msg_files() {
        let info = type_info(&format!("{package}/{name}")).unwrap();
        let expected = simple_fields(&package, &path);
        let got: Vec<(String, String)> = info
            .fields
            .iter()
            .map(|f| (f.name.to_string(), f.ros_type.to_string()))
            .collect();
        assert_eq!(got, expected, "{}", info.type_name);
    }
}

#[test]
fn fields_of_a_few_types_written_out() {
    let f = |t: &TypeInfo| -> Vec<String> {
        t.fields
            .iter()
            .map(|f| format!("{} {}", f.ros_type, f.name))
            .collect()
    };
    assert_eq!(
        f(type_info("pneumarm_msgs/msg/ImpedanceState").unwrap()),
        [
            "std_msgs/Header header",
            "float64[6] y_d",
            "float64[6] y_m",
            "float64[6] y_e",
            "float64[6] y",
            "float64[6] force",
            "float64[6] force_ref",
            "bool[6] impedance_axis",
            "string[] joint_names",
            "float64[] theta_m",
            "float64[] theta_m_dot",
            "float64 pinv_damping",
            "float64[] joint_torque_feedforward",
        ]
    );
    assert_eq!(
        f(type_info("tf2_msgs/msg/TFMessage").unwrap()),
        ["geometry_msgs/TransformStamped[] transforms"]
    );
    assert_eq!(
        f(type_info("geometry_msgs/msg/Pose").unwrap()),
        [
            "geometry_msgs/Point position",
            "geometry_msgs/Quaternion orientation"
        ]
    );
}

#[test]
fn definitions_are_the_file_texts() {
    for (package, name, path) in msg_files() {
        let info = type_info(&format!("{package}/{name}")).unwrap();
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("\r\n", "\n");
        assert_eq!(info.definition, text.trim_end(), "{}", info.type_name);
    }
}

/// The nested types of `t`, depth-first in order of first use, each once (computed from FIELDS).
fn expected_dependencies(t: &TypeInfo) -> Vec<String> {
    fn walk(t: &TypeInfo, seen: &mut Vec<String>) {
        for f in t.fields {
            let base = f.ros_type.split('[').next().unwrap();
            if base.contains('/') && !seen.iter().any(|s| s == base) {
                seen.push(base.to_string());
                walk(type_info(base).unwrap(), seen);
            }
        }
    }
    let mut seen = Vec::new();
    walk(t, &mut seen);
    seen
}

#[test]
fn schemas_have_the_ros2msg_format() {
    for t in all_types() {
        let separator = format!("\n{SEPARATOR_LINE}\n");
        let mut parts = t.schema.split(separator.as_str());
        assert_eq!(
            parts.next().unwrap(),
            t.definition,
            "{}: root definition",
            t.type_name
        );
        let mut names = Vec::new();
        for part in parts {
            let (first, rest) = part.split_once('\n').unwrap_or((part, ""));
            let name = first
                .strip_prefix("MSG: ")
                .unwrap_or_else(|| panic!("{}: section starts with {first:?}", t.type_name));
            assert_eq!(name.matches('/').count(), 1, "{}: MSG: {name}", t.type_name);
            let dep = type_info(name).unwrap_or_else(|| panic!("{}: unknown {name}", t.type_name));
            assert_eq!(rest, dep.definition, "{}: section {name}", t.type_name);
            names.push(name.to_string());
        }
        assert_eq!(
            names,
            expected_dependencies(t),
            "{}: nested types",
            t.type_name
        );
        // Separator lines are exactly 80 '='; no other line consists of '=' only.
        for line in t
            .schema
            .lines()
            .filter(|l| !l.is_empty() && l.chars().all(|c| c == '='))
        {
            assert_eq!(line, SEPARATOR_LINE, "{}", t.type_name);
        }
        assert_eq!(t.schema.matches(SEPARATOR_LINE).count(), names.len());
    }
}

#[test]
fn header_users_carry_time() {
    for t in all_types() {
        let deps = expected_dependencies(t);
        if deps.iter().any(|d| d == "std_msgs/Header") {
            assert!(
                t.schema.contains("\nMSG: builtin_interfaces/Time\n"),
                "{}: no Time in its schema",
                t.type_name
            );
        }
    }
    assert_eq!(
        Header::SCHEMA,
        format!(
            "{}\n{SEPARATOR_LINE}\nMSG: builtin_interfaces/Time\n{}",
            Header::DEFINITION,
            { type_info("builtin_interfaces/Time").unwrap().definition }
        )
    );
    // Time is used twice by TaskPhase (in its Header and as phase_start) but appears once.
    assert_eq!(
        TaskPhase::SCHEMA
            .matches("MSG: builtin_interfaces/Time\n")
            .count(),
        1
    );
    let order: Vec<&str> = TFMessage::SCHEMA
        .lines()
        .filter_map(|l| l.strip_prefix("MSG: "))
        .collect();
    assert_eq!(
        order,
        [
            "geometry_msgs/TransformStamped",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Transform",
            "geometry_msgs/Vector3",
            "geometry_msgs/Quaternion",
        ]
    );
}

#[test]
fn standard_copies_have_no_package_xml() {
    for entry in std::fs::read_dir(crate_dir().join("ros")).unwrap() {
        let dir = entry.unwrap().path();
        assert!(!dir.join("package.xml").exists(), "{}", dir.display());
    }
    assert!(crate_dir().join("pneumarm_msgs/package.xml").exists());
}
