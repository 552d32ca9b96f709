//! CDR encoding: round trips of every type, hand-checked byte layouts, and bad input.

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{Point, Pose, PoseStamped, Quaternion, Vector3};
use pneumarm_interfaces::pneumarm_msgs::{ImpedanceState, SacState, SacSubsystemState, TaskPhase};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_interfaces::{
    all_types, from_cdr, to_cdr, type_info, CdrError, RosMessage, Sample, SampleSource,
};

const SEEDS: std::ops::Range<u64> = 0..8;

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.to_string(),
    }
}

#[test]
fn every_type_round_trips_through_cdr_and_json() {
    assert!(all_types().len() >= 25, "only {} types", all_types().len());
    for t in all_types() {
        for seed in SEEDS {
            let cdr = (t.sample_cdr)(seed);
            let json = (t.sample_json)(seed);
            assert_eq!(&cdr[..4], &[0, 1, 0, 0], "{}: encapsulation", t.type_name);
            let decoded = (t.cdr_to_json)(&cdr).unwrap_or_else(|e| {
                panic!("{} seed {seed}: decoding its own CDR: {e}", t.type_name)
            });
            assert_eq!(
                decoded, json,
                "{} seed {seed}: CDR -> value differs",
                t.type_name
            );
            let reencoded = (t.json_to_cdr)(&json)
                .unwrap_or_else(|e| panic!("{} seed {seed}: encoding its JSON: {e}", t.type_name));
            assert_eq!(
                reencoded, cdr,
                "{} seed {seed}: JSON -> CDR differs",
                t.type_name
            );
        }
    }
}

fn typed_round_trip<T: RosMessage + Sample>() {
    for seed in SEEDS {
        let msg = T::sample(&mut SampleSource::new(seed));
        let bytes = to_cdr(&msg).unwrap();
        let back: T = from_cdr(&bytes).unwrap();
        assert_eq!(back, msg, "{} seed {seed}", T::type_name());
    }
}

#[test]
fn typed_round_trips() {
    typed_round_trip::<Time>();
    typed_round_trip::<Header>();
    typed_round_trip::<JointState>();
    typed_round_trip::<PoseStamped>();
    typed_round_trip::<pneumarm_interfaces::tf2_msgs::TFMessage>();
    typed_round_trip::<ImpedanceState>();
    typed_round_trip::<SacState>();
    typed_round_trip::<TaskPhase>();
}

#[test]
fn samples_are_deterministic_and_vary() {
    for t in all_types() {
        assert_eq!((t.sample_json)(3), (t.sample_json)(3), "{}", t.type_name);
        assert_ne!((t.sample_json)(0), (t.sample_json)(1), "{}", t.type_name);
    }
    // Sequences take every length 0..=3 over the seeds; strings vary in length.
    let mut lengths = std::collections::BTreeSet::new();
    let mut string_lengths = std::collections::BTreeSet::new();
    for seed in SEEDS {
        let js = JointState::sample(&mut SampleSource::new(seed));
        lengths.extend([
            js.name.len(),
            js.position.len(),
            js.velocity.len(),
            js.effort.len(),
        ]);
        string_lengths.insert(js.header.frame_id.len());
        string_lengths.extend(js.name.iter().map(String::len));
        assert!(js.name.iter().all(|s| s.is_ascii()));
    }
    assert_eq!(lengths.into_iter().collect::<Vec<_>>(), vec![0, 1, 2, 3]);
    assert!(
        string_lengths.len() >= 5,
        "string lengths {string_lengths:?}"
    );
    // Fixed arrays are full, ints negative somewhere, floats fractional.
    let s = ImpedanceState::sample(&mut SampleSource::new(0));
    assert!(s.y_d.iter().all(|v| v.fract() != 0.0));
    assert!(s.impedance_axis.contains(&true) && s.impedance_axis.contains(&false));
    let t = Time::sample(&mut SampleSource::new(0));
    let t2 = Time::sample(&mut SampleSource::new(1));
    assert!(t.sec < 0 || t2.sec < 0);
    assert!(t.nanosec > i32::MAX as u32);
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn time_layout() {
    let bytes = to_cdr(&Time {
        sec: -2,
        nanosec: 500,
    })
    .unwrap();
    #[rustfmt::skip]
    let expected = [
        0x00, 0x01, 0x00, 0x00, // CDR_LE, options 0
        0xfe, 0xff, 0xff, 0xff, // sec = -2
        0xf4, 0x01, 0x00, 0x00, // nanosec = 500
    ];
    assert_eq!(hex(&bytes), hex(&expected));
}

#[test]
fn header_layout() {
    let bytes = to_cdr(&header(1, 2, "ab")).unwrap();
    #[rustfmt::skip]
    let expected = [
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00, // stamp.sec
        0x02, 0x00, 0x00, 0x00, // stamp.nanosec
        0x03, 0x00, 0x00, 0x00, // frame_id length, NUL included
        b'a', b'b', 0x00,       // no padding after the end of the message
    ];
    assert_eq!(hex(&bytes), hex(&expected));
}

#[test]
fn vector3_layout() {
    let bytes = to_cdr(&Vector3 {
        x: 1.0,
        y: -2.0,
        z: 0.5,
    })
    .unwrap();
    #[rustfmt::skip]
    let expected = [
        0x00, 0x01, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 1.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, // -2.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 0.5
    ];
    assert_eq!(hex(&bytes), hex(&expected));
}

#[test]
fn pose_stamped_layout_pads_before_float64() {
    let msg = PoseStamped {
        header: header(1, 2, "ab"),
        pose: Pose {
            position: Point {
                x: 1.0,
                y: 0.0,
                z: 0.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    };
    let bytes = to_cdr(&msg).unwrap();
    #[rustfmt::skip]
    let expected = [
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
        0x03, 0x00, 0x00, 0x00, b'a', b'b', 0x00,
        0x00, // body offset 15 -> 16: align the float64
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // position.x
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // orientation x, y, z
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // orientation.w
    ];
    assert_eq!(hex(&bytes), hex(&expected));
    assert_eq!(from_cdr::<PoseStamped>(&bytes).unwrap(), msg);
}

#[test]
fn joint_state_layout_aligns_sequences() {
    let msg = JointState {
        header: header(1, 2, "ab"),
        name: vec!["a".to_string()],
        position: vec![1.5],
        velocity: vec![],
        effort: vec![],
    };
    let bytes = to_cdr(&msg).unwrap();
    #[rustfmt::skip]
    let expected = [
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
        0x03, 0x00, 0x00, 0x00, b'a', b'b', 0x00,
        0x00,                   // align the sequence length
        0x01, 0x00, 0x00, 0x00, // name: 1 element
        0x02, 0x00, 0x00, 0x00, b'a', 0x00,
        0x00, 0x00,             // align the sequence length
        0x01, 0x00, 0x00, 0x00, // position: 1 element, body offset 28 -> the float64 at 32
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, // 1.5
        0x00, 0x00, 0x00, 0x00, // velocity: empty
        0x00, 0x00, 0x00, 0x00, // effort: empty
    ];
    assert_eq!(hex(&bytes), hex(&expected));
}

#[test]
fn big_endian_input_decodes() {
    #[rustfmt::skip]
    let be = [
        0x00, 0x00, 0x00, 0x00, // CDR_BE
        0xff, 0xff, 0xff, 0xfe,
        0x00, 0x00, 0x01, 0xf4,
    ];
    assert_eq!(
        from_cdr::<Time>(&be).unwrap(),
        Time {
            sec: -2,
            nanosec: 500
        }
    );
    #[rustfmt::skip]
    let be_header = [
        0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x02,
        0x00, 0x00, 0x00, 0x03, b'a', b'b', 0x00,
    ];
    assert_eq!(from_cdr::<Header>(&be_header).unwrap(), header(1, 2, "ab"));
}

#[test]
fn trailing_padding_is_accepted_up_to_three_bytes() {
    let mut bytes = to_cdr(&header(1, 2, "ab")).unwrap();
    bytes.push(0);
    assert_eq!(from_cdr::<Header>(&bytes).unwrap(), header(1, 2, "ab"));
    bytes.extend([0, 0]);
    assert!(from_cdr::<Header>(&bytes).is_ok());
    bytes.push(0);
    assert!(matches!(
        from_cdr::<Header>(&bytes),
        Err(CdrError::TrailingBytes(4))
    ));
}

#[test]
fn bad_input_is_an_error() {
    assert!(matches!(from_cdr::<Time>(&[]), Err(CdrError::TooShort(0))));
    assert!(matches!(
        from_cdr::<Time>(&[0, 1, 0]),
        Err(CdrError::TooShort(3))
    ));
    // Only the header: the body is missing.
    assert!(matches!(
        from_cdr::<Time>(&[0, 1, 0, 0]),
        Err(CdrError::Encoding(_))
    ));
    // PL_CDR_LE and CDR2 encapsulations, and garbage.
    for enc in [[0x00, 0x03], [0x00, 0x07], [0x01, 0x00], [0xff, 0xff]] {
        let mut bytes = to_cdr(&Time { sec: 1, nanosec: 2 }).unwrap();
        bytes[..2].copy_from_slice(&enc);
        assert!(
            matches!(
                from_cdr::<Time>(&bytes),
                Err(CdrError::UnsupportedEncapsulation(..))
            ),
            "{enc:?}"
        );
    }
    // A bool that is neither 0 nor 1.
    let s = ImpedanceState::default();
    let mut bytes = to_cdr(&s).unwrap();
    let bool_offset = 4 + 4 + 4 + 4 + 1 + 3 + 6 * 6 * 8; // header (empty frame_id), 6 x float64[6]
    assert_eq!(bytes[bool_offset..bool_offset + 6], [0; 6]);
    bytes[bool_offset] = 2;
    assert!(matches!(
        from_cdr::<ImpedanceState>(&bytes),
        Err(CdrError::Encoding(_))
    ));
    // Invalid UTF-8 in a string.
    let mut bytes = to_cdr(&header(1, 2, "ab")).unwrap();
    bytes[16] = 0xff;
    assert!(from_cdr::<Header>(&bytes).is_err());
    // A string or sequence length far beyond the input.
    let mut bytes = to_cdr(&header(1, 2, "ab")).unwrap();
    bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(from_cdr::<Header>(&bytes).is_err());
    let mut bytes = to_cdr(&SacState::default()).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(from_cdr::<SacState>(&bytes).is_err());
}

#[test]
fn every_truncation_is_an_error() {
    for t in all_types() {
        let bytes = (t.sample_cdr)(2);
        for len in 0..bytes.len() {
            // Our encoding has no trailing padding, so every cut lands inside the body.
            if let Ok(v) = (t.cdr_to_json)(&bytes[..len]) {
                panic!(
                    "{}: {len} of {} bytes decoded to {v}",
                    t.type_name,
                    bytes.len()
                );
            }
        }
    }
}

#[test]
fn corrupted_input_never_panics() {
    // A small deterministic generator, so that a failure is reproducible.
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for t in all_types() {
        for seed in 0..4 {
            let good = (t.sample_cdr)(seed);
            for _ in 0..200 {
                let mut bytes = good.clone();
                for _ in 0..1 + next() % 4 {
                    let i = 4 + (next() as usize) % (bytes.len() - 4);
                    bytes[i] = next() as u8;
                }
                let _ = (t.cdr_to_json)(&bytes);
            }
        }
    }
}

#[test]
fn defaults_follow_the_msg_files() {
    assert_eq!(Quaternion::default().w, 1.0);
    assert_eq!(
        Pose::default().orientation,
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0
        }
    );
    assert_eq!(
        Point::default(),
        Point {
            x: 0.0,
            y: 0.0,
            z: 0.0
        }
    );
    let s = SacSubsystemState::default();
    assert_eq!((s.subsystem, s.gain_rows, s.gain_cols), (0, 0, 0));
}

#[test]
fn constants_and_names() {
    assert_eq!(
        [
            TaskPhase::IDLE,
            TaskPhase::APPROACH,
            TaskPhase::GRASP,
            TaskPhase::LIFT,
            TaskPhase::LOWER,
            TaskPhase::RELEASE,
            TaskPhase::RETRACT,
            TaskPhase::DONE
        ],
        [0, 1, 2, 3, 4, 5, 6, 7]
    );
    use pneumarm_interfaces::pneumarm_msgs::BridgeState;
    assert_eq!(
        [
            BridgeState::ACTIVE,
            BridgeState::HOLDING,
            BridgeState::VENTING,
            BridgeState::STOPPED
        ],
        [0, 1, 2, 3]
    );
    assert!(BridgeState::DEFINITION.contains("uint8 STOPPED=3"));
    // std_msgs/Bool (/emergency_stop): one byte after the encapsulation header.
    use pneumarm_interfaces::std_msgs::Bool;
    assert_eq!(Bool::dds_type_name(), "std_msgs::msg::dds_::Bool_");
    let bytes = pneumarm_interfaces::to_cdr(&Bool { data: true }).unwrap();
    assert_eq!(bytes, [0, 1, 0, 0, 1]);
    assert_eq!(Pose::type_name(), "geometry_msgs/msg/Pose");
    assert_eq!(Pose::dds_type_name(), "geometry_msgs::msg::dds_::Pose_");
    assert_eq!(SacState::type_name(), "pneumarm_msgs/msg/SacState");
    assert_eq!(
        pneumarm_interfaces::std_msgs::String::dds_type_name(),
        "std_msgs::msg::dds_::String_"
    );
    let info = type_info("geometry_msgs/msg/Pose").unwrap();
    assert_eq!(info.fields, Pose::FIELDS);
    assert_eq!(info.schema, Pose::SCHEMA);
    assert_eq!(info.dds_type_name, "geometry_msgs::msg::dds_::Pose_");
    assert_eq!(
        type_info("geometry_msgs/Pose").unwrap().type_name,
        info.type_name
    );
    assert!(type_info("geometry_msgs/msg/Nope").is_none());
    assert!(type_info("Pose").is_none());
}

#[test]
fn registry_is_sorted_and_unique() {
    let names: Vec<&str> = all_types().iter().map(|t| t.type_name).collect();
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(names, sorted);
    for t in all_types() {
        assert_eq!(t.type_name, format!("{}/msg/{}", t.package, t.name));
        assert_eq!(
            t.dds_type_name,
            format!("{}::msg::dds_::{}_", t.package, t.name)
        );
    }
}

#[test]
fn json_with_wrong_fields_is_rejected() {
    let info = type_info("builtin_interfaces/msg/Time").unwrap();
    let ok = serde_json::json!({"sec": -1, "nanosec": 5});
    assert_eq!(
        (info.json_to_cdr)(&ok).unwrap(),
        to_cdr(&Time {
            sec: -1,
            nanosec: 5
        })
        .unwrap()
    );
    for bad in [
        serde_json::json!({"sec": -1}),
        serde_json::json!({"sec": -1, "nanosec": 5, "extra": 0}),
        serde_json::json!({"sec": -1, "nanosec": -5}),
        serde_json::Value::Null,
    ] {
        assert!(
            matches!((info.json_to_cdr)(&bad), Err(CdrError::Json(_))),
            "{bad}"
        );
    }
}
