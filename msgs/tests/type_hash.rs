//! RIHS01 type hashes (REP 2011): SHA-256 against its test vectors, the type description's
//! canonical form written out, and the hash of every standard type the suite uses against
//! the value ROS 2 Jazzy has for it. The suite's own `pneumarm_msgs` types are checked
//! against rosbags' hashes of their `.msg` files by `tests/msgs_rosbags.rs` (repository root).

#[allow(dead_code)]
#[path = "../codegen/mod.rs"]
mod codegen;

use codegen::parse::parse_type;
use codegen::sha256::sha256_hex;
use codegen::type_hash::{field_type_id, type_hash};
use pneumarm_interfaces::std_msgs::{Header, String as RosString};
use pneumarm_interfaces::{all_types, type_info, RosMessage};

/// The RIHS01 hash of every standard type in `ros/` in ROS 2 Jazzy: as rosbags' ROS2_JAZZY
/// store computes them, and, for Time, Header, JointState, Point, Pose, PoseStamped,
/// Quaternion and WrenchStamped, as found in the `*__description.c` files that rosidl
/// generates (`String` is the hash REP 2011 users quote as the standard example).
const JAZZY: &[(&str, &str)] = &[
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42",
    ),
    (
        "builtin_interfaces/msg/Duration",
        "RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
    ),
    (
        "builtin_interfaces/msg/Time",
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    ),
    (
        "geometry_msgs/msg/Point",
        "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    ),
    (
        "geometry_msgs/msg/Pose",
        "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    ),
    (
        "geometry_msgs/msg/Transform",
        "RIHS01_beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
    ),
    (
        "geometry_msgs/msg/Twist",
        "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    ),
    (
        "geometry_msgs/msg/TwistStamped",
        "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    ),
    (
        "geometry_msgs/msg/Vector3",
        "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    ),
    (
        "geometry_msgs/msg/Wrench",
        "RIHS01_018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52",
    ),
    (
        "geometry_msgs/msg/WrenchStamped",
        "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
    ),
    (
        "rosgraph_msgs/msg/Clock",
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    ),
    (
        "rcl_interfaces/msg/Parameter",
        "RIHS01_ddfe6442cffc462317adb5c92536a7b6dd55858c5c3e1e328165a6b73c2831af",
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
    ),
    (
        "rcl_interfaces/msg/ParameterValue",
        "RIHS01_115fc089a387e23c7ecd3525c9189c379109119d6ab82e8dfbde0fdf6a7f9b68",
    ),
    (
        "sensor_msgs/msg/JointState",
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    ),
    (
        "std_msgs/msg/Bool",
        "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
    ),
    (
        "std_msgs/msg/Header",
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    ),
    (
        "std_msgs/msg/String",
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
    ),
    (
        "tf2_msgs/msg/TFMessage",
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    ),
];

#[test]
fn sha256_test_vectors() {
    // FIPS 180-2, appendix B, and the empty message.
    assert_eq!(
        sha256_hex(b""),
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    assert_eq!(
        sha256_hex(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
    );
    assert_eq!(
        sha256_hex(&vec![b'a'; 1_000_000]),
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"
    );
    // Lengths around the padding boundaries (one or two extra blocks), from Python's hashlib.
    let expected = [
        (
            55,
            "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b",
        ),
        (
            56,
            "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27",
        ),
        (
            63,
            "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055",
        ),
        (
            64,
            "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241",
        ),
        (
            65,
            "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e",
        ),
        (
            119,
            "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e",
        ),
        (
            120,
            "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5",
        ),
    ];
    for (n, want) in expected {
        let data: Vec<u8> = (0..n).map(|i| ((i * 7 + 3) % 256) as u8).collect();
        assert_eq!(sha256_hex(&data), want, "{n} bytes");
    }
}

#[test]
fn the_anchor_std_msgs_string() {
    assert_eq!(
        RosString::TYPE_HASH,
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    );
    assert_eq!(
        RosString::TYPE_DESCRIPTION,
        r#"{"type_description": {"type_name": "std_msgs/msg/String", "fields": [{"name": "data", "type": {"type_id": 17, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}]}, "referenced_type_descriptions": []}"#
    );
}

#[test]
fn header_description_written_out() {
    // builtin_interfaces/Time is a referenced type, described in full.
    let want = concat!(
        r#"{"type_description": {"type_name": "std_msgs/msg/Header", "fields": ["#,
        r#"{"name": "stamp", "type": {"type_id": 1, "capacity": 0, "string_capacity": 0, "#,
        r#""nested_type_name": "builtin_interfaces/msg/Time"}}, "#,
        r#"{"name": "frame_id", "type": {"type_id": 17, "capacity": 0, "string_capacity": 0, "#,
        r#""nested_type_name": ""}}]}, "referenced_type_descriptions": ["#,
        r#"{"type_name": "builtin_interfaces/msg/Time", "fields": ["#,
        r#"{"name": "sec", "type": {"type_id": 6, "capacity": 0, "string_capacity": 0, "#,
        r#""nested_type_name": ""}}, "#,
        r#"{"name": "nanosec", "type": {"type_id": 7, "capacity": 0, "string_capacity": 0, "#,
        r#""nested_type_name": ""}}]}]}"#,
    );
    assert_eq!(Header::TYPE_DESCRIPTION, want);
    assert_eq!(Header::TYPE_HASH, type_hash(want));
}

#[test]
fn standard_types_hash_as_in_jazzy() {
    for (name, hash) in JAZZY {
        let t = type_info(name).unwrap_or_else(|| panic!("{name} is not generated"));
        assert_eq!(t.type_hash, *hash, "{name}");
    }
    // Every standard type has its reference value here.
    for t in all_types().iter().filter(|t| t.package != "pneumarm_msgs") {
        assert!(
            JAZZY.iter().any(|(n, _)| *n == t.type_name),
            "{}: add its Jazzy hash to JAZZY",
            t.type_name
        );
    }
}

#[test]
fn every_hash_is_that_of_its_description() {
    for t in all_types() {
        assert_eq!(
            t.type_hash,
            format!("RIHS01_{}", sha256_hex(t.type_description.as_bytes())),
            "{}",
            t.type_name
        );
        let d: serde_json::Value = serde_json::from_str(t.type_description)
            .unwrap_or_else(|e| panic!("{}: not JSON: {e}", t.type_name));
        assert_eq!(d["type_description"]["type_name"], t.type_name);
        let fields = d["type_description"]["fields"].as_array().unwrap();
        let names: Vec<&str> = fields.iter().map(|f| f["name"].as_str().unwrap()).collect();
        let want: Vec<&str> = t.fields.iter().map(|f| f.name).collect();
        assert_eq!(names, want, "{}", t.type_name);
        // The referenced types: sorted, each once, each as its own description has it.
        let refs = d["referenced_type_descriptions"].as_array().unwrap();
        let ref_names: Vec<&str> = refs
            .iter()
            .map(|r| r["type_name"].as_str().unwrap())
            .collect();
        let mut sorted = ref_names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(ref_names, sorted, "{}", t.type_name);
        for r in refs {
            let dep = type_info(r["type_name"].as_str().unwrap()).unwrap();
            let own: serde_json::Value = serde_json::from_str(dep.type_description).unwrap();
            assert_eq!(
                r, &own["type_description"],
                "{} in {}",
                dep.type_name, t.type_name
            );
        }
        // No default values in the hashed form.
        assert!(!t.type_description.contains("default_value"));
    }
    // A type that nests another, which nests a third: all of them are referenced.
    let pose_stamped = type_info("geometry_msgs/msg/PoseStamped").unwrap();
    for dep in [
        "builtin_interfaces/msg/Time",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/Quaternion",
        "std_msgs/msg/Header",
    ] {
        assert!(
            pose_stamped
                .type_description
                .contains(&format!("{{\"type_name\": \"{dep}\"")),
            "{dep}"
        );
    }
}

#[test]
fn field_type_ids() {
    let cases = [
        ("Inner", 1),
        ("int8", 2),
        ("uint8", 3),
        ("char", 3), // rosidl: .msg char is IDL uint8
        ("int16", 4),
        ("uint16", 5),
        ("int32", 6),
        ("uint32", 7),
        ("int64", 8),
        ("uint64", 9),
        ("float32", 10),
        ("float64", 11),
        ("bool", 15),
        ("byte", 16),
        ("string", 17),
        ("string<=5", 21),
        ("Inner[3]", 49),
        ("float64[36]", 59),
        ("byte[40]", 64),
        ("string[2]", 65),
        ("string<=3[2]", 69),
        ("Inner[<=2]", 97),
        ("int16[<=3]", 100),
        ("string[<=2]", 113),
        ("string<=3[<=2]", 117),
        ("geometry_msgs/Pose[]", 145),
        ("int32[]", 150),
        ("bool[]", 159),
        ("string[]", 161),
        ("string<=4[]", 165),
    ];
    for (text, id) in cases {
        let ty = parse_type(text, "test_msgs").unwrap();
        assert_eq!(field_type_id(&ty), id, "{text}");
    }
}
