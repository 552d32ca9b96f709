//! Code generated from the fixture messages in `tests/fixtures/` (by the same build script as
//! the real messages): what the real ones do not exercise, compiled and run.

use pneumarm_interfaces::{from_cdr, to_cdr, CdrError, RosMessage, Sample, SampleSource};

include!(concat!(env!("OUT_DIR"), "/fixtures.rs"));

use fixture_msgs::{Bounded, Covariance, Defaults, Empty, Inner, Keywords};

#[test]
fn fixtures_round_trip() {
    assert_eq!(ALL_TYPES.len(), 6);
    for t in ALL_TYPES {
        for seed in 0..8 {
            let cdr = (t.sample_cdr)(seed);
            let json = (t.sample_json)(seed);
            assert_eq!((t.cdr_to_json)(&cdr).unwrap(), json, "{}", t.type_name);
            assert_eq!((t.json_to_cdr)(&json).unwrap(), cdr, "{}", t.type_name);
        }
    }
}

#[test]
fn the_visitor_is_called_with_the_named_type() {
    struct Name;
    impl pneumarm_interfaces::TypeVisitor for Name {
        type Output = (String, usize);
        fn visit<T: RosMessage>(self) -> (String, usize) {
            (T::type_name(), T::FIELDS.len())
        }
    }
    for t in ALL_TYPES {
        assert_eq!(
            visit_type_name(t.type_name, Name),
            Some((t.type_name.to_string(), t.fields.len()))
        );
    }
    assert_eq!(visit_type_name("fixture_msgs/Inner", Name), None);
    assert_eq!(visit_type_name("fixture_msgs/msg/Nope", Name), None);
}

#[test]
fn bounded_fields_are_checked() {
    let ok = Bounded {
        code: "abcd".into(),
        tags: vec!["xyz".into(), "".into()],
        values: vec![1, 2, 3],
        inners: vec![Inner::default(), Inner::default()],
        inner: Inner {
            label: "12345".into(),
            flag: 1,
        },
    };
    let bytes = to_cdr(&ok).unwrap();
    assert_eq!(from_cdr::<Bounded>(&bytes).unwrap(), ok);

    let cases: Vec<(Bounded, &str)> = vec![
        (
            Bounded {
                code: "abcde".into(),
                ..ok.clone()
            },
            "code: string of 5 bytes exceeds the bound 4",
        ),
        (
            Bounded {
                tags: vec!["a".into(); 3],
                ..ok.clone()
            },
            "tags: 3 elements exceed the bound 2",
        ),
        (
            Bounded {
                tags: vec!["a".into(), "abcd".into()],
                ..ok.clone()
            },
            "tags[1]: string of 4 bytes",
        ),
        (
            Bounded {
                values: vec![0; 4],
                ..ok.clone()
            },
            "values: 4 elements exceed the bound 3",
        ),
        (
            Bounded {
                inners: vec![
                    Inner::default(),
                    Inner {
                        label: "toolong".into(),
                        flag: 0,
                    },
                ],
                ..ok.clone()
            },
            "inners[1].label: string of 7 bytes",
        ),
        (
            Bounded {
                inner: Inner {
                    label: "toolong".into(),
                    flag: 0,
                },
                ..ok.clone()
            },
            "inner.label: string of 7 bytes",
        ),
    ];
    for (msg, expected) in cases {
        match to_cdr(&msg) {
            Err(CdrError::Bounds(text)) => assert!(text.starts_with(expected), "{text}"),
            other => panic!("{msg:?}: {other:?}"),
        }
    }

    // Decoding checks the bounds too: encode an over-long string by hand.
    let mut bytes = to_cdr(&Inner {
        label: "12345".into(),
        flag: 7,
    })
    .unwrap();
    assert_eq!(bytes[4..8], 6u32.to_le_bytes());
    bytes[4..8].copy_from_slice(&8u32.to_le_bytes());
    bytes.splice(13..13, *b"67");
    assert_eq!(
        bytes[4..],
        [8, 0, 0, 0, b'1', b'2', b'3', b'4', b'5', b'6', b'7', 0, 7]
    );
    assert!(matches!(
        from_cdr::<Inner>(&bytes),
        Err(CdrError::Bounds(_))
    ));

    // Samples respect the bounds.
    for seed in 0..16 {
        let s = Bounded::sample(&mut SampleSource::new(seed));
        assert!(s.check_bounds().is_ok(), "{s:?}");
    }
}

#[test]
fn long_fixed_arrays_are_encoded_without_length() {
    let mut c = Covariance::default();
    assert_eq!(c.covariance, [0.0; 36]);
    c.covariance[0] = 1.0;
    c.covariance[35] = -1.0;
    c.b = true;
    c.raw[39] = 0xab;
    let bytes = to_cdr(&c).unwrap();
    // 36 float64, then bool byte char int8 uint8 (5 bytes), int16 at 294, uint16, int32 at
    // 300, uint32, int64 at 312, uint64, float32 at 328, float64 at 336, byte[40] at 344.
    assert_eq!(bytes.len(), 4 + 344 + 40);
    assert_eq!(bytes[4..12], 1.0f64.to_le_bytes());
    assert_eq!(bytes[4 + 35 * 8..4 + 36 * 8], (-1.0f64).to_le_bytes());
    assert_eq!(bytes[4 + 288], 1);
    assert_eq!(bytes[bytes.len() - 1], 0xab);
    assert_eq!(from_cdr::<Covariance>(&bytes).unwrap(), c);
    let json = serde_json::to_value(&c).unwrap();
    assert_eq!(json["covariance"].as_array().unwrap().len(), 36);
    assert_eq!(serde_json::from_value::<Covariance>(json).unwrap(), c);
    let mut short = serde_json::to_value(&c).unwrap();
    short["covariance"].as_array_mut().unwrap().pop();
    assert!(serde_json::from_value::<Covariance>(short).is_err());
}

#[test]
fn constants_and_defaults() {
    assert_eq!(Defaults::SMALL, i8::MIN);
    assert_eq!(Defaults::BIG, u64::MAX);
    assert_eq!(Defaults::HALF, 0.5f32);
    assert_eq!(Defaults::NEG, -2.5e-3);
    const _: () = assert!(Defaults::YES);
    assert_eq!(Defaults::GREETING, "hello # not a comment");
    assert_eq!(Defaults::PLAIN, "plain text");
    let d = Defaults::default();
    assert!(d.flag);
    assert_eq!(d.count, -42);
    assert_eq!(d.ratio, 0.25);
    assert_eq!(d.gain, 1000.0);
    assert_eq!(d.name, "it's \"quoted\"");
    assert_eq!(d.short, "ab");
    assert_eq!(d.triple, [1.0, -2.0, 3.5]);
    assert_eq!(d.list, vec![1, 2, 3]);
    assert_eq!(d.names, vec!["a,b".to_string(), "c".to_string()]);
    assert_eq!(d.plain, 0);
    assert_eq!(Empty::ONLY_A_CONSTANT, 1);
}

#[test]
fn keyword_fields_keep_their_ros_names() {
    let k = Keywords {
        r#type: 3,
        r#match: "m".into(),
        r#loop: vec![-1],
    };
    let json = serde_json::to_value(&k).unwrap();
    assert_eq!(
        json,
        serde_json::json!({"type": 3, "match": "m", "loop": [-1]})
    );
    let names: Vec<&str> = Keywords::FIELDS.iter().map(|f| f.name).collect();
    assert_eq!(names, ["type", "match", "loop"]);
}

#[test]
fn empty_message_has_the_placeholder() {
    assert_eq!(Empty::FIELDS.len(), 1);
    assert_eq!(Empty::FIELDS[0].name, "structure_needs_at_least_one_member");
    assert_eq!(to_cdr(&Empty::default()).unwrap(), [0, 1, 0, 0, 0]);
}

#[test]
fn nested_fixture_schema() {
    assert_eq!(Bounded::FIELDS[1].ros_type, "string<=3[<=2]");
    assert_eq!(Bounded::FIELDS[3].ros_type, "fixture_msgs/Inner[<=2]");
    assert!(Bounded::SCHEMA.ends_with("MSG: fixture_msgs/Inner\nstring<=5 label\nuint8 flag"));
    assert_eq!(Bounded::SCHEMA.matches("MSG: ").count(), 1);
}

/// The type hashes of the fixtures: rosbags' `hash_rihs01` of the same `.msg` files (for
/// `Covariance` with `char ch` written `uint8 ch`: rosidl makes a `.msg` `char` an IDL
/// `uint8`, rosbags keeps it a char, type id 13). They exercise what the real types do not:
/// bounded strings (in sequences too), bounded sequences of nested types, long fixed arrays,
/// every primitive, an empty message, default values (not hashed).
#[test]
fn fixture_type_hashes() {
    let want = [
        (
            "fixture_msgs/msg/Bounded",
            "RIHS01_bd2d7a8665bfc47effcc7fc23686814f32560f05f134de93f28085868be76e43",
        ),
        (
            "fixture_msgs/msg/Covariance",
            "RIHS01_3f75fa5349d66766c6631c2238ac740881a6893938099b0da85062d4829d9f4a",
        ),
        (
            "fixture_msgs/msg/Defaults",
            "RIHS01_301d812085dc1aec95fe89bab09baef89a7fb2eb73fdbf107c36b07790e4011b",
        ),
        (
            "fixture_msgs/msg/Empty",
            "RIHS01_0f793b0fa3a49c20b82a895e3ab83893ba8705bc26f0a99e2bd3c057a127387b",
        ),
        (
            "fixture_msgs/msg/Inner",
            "RIHS01_dbec423da17bdb98b65ca2aa6f8e1ab54d873e1e108863b9f96f22c09f3f9cdb",
        ),
        (
            "fixture_msgs/msg/Keywords",
            "RIHS01_7556b02bc847850c98d91a8bf2d575de984ecfc8b1748a882c87531ef9596d88",
        ),
    ];
    assert_eq!(ALL_TYPES.len(), want.len());
    for (t, (name, hash)) in ALL_TYPES.iter().zip(want) {
        assert_eq!(t.type_name, name);
        assert_eq!(t.type_hash, hash, "{name}");
    }
    assert_eq!(Bounded::TYPE_HASH, want[0].1);
    // The ids and capacities of the bounded forms, and Inner as a referenced type.
    for part in [
        r#"{"name": "code", "type": {"type_id": 21, "capacity": 0, "string_capacity": 4, "nested_type_name": ""}}"#,
        r#"{"name": "tags", "type": {"type_id": 117, "capacity": 2, "string_capacity": 3, "nested_type_name": ""}}"#,
        r#"{"name": "values", "type": {"type_id": 100, "capacity": 3, "string_capacity": 0, "nested_type_name": ""}}"#,
        r#"{"name": "inners", "type": {"type_id": 97, "capacity": 2, "string_capacity": 0, "nested_type_name": "fixture_msgs/msg/Inner"}}"#,
        r#""referenced_type_descriptions": [{"type_name": "fixture_msgs/msg/Inner", "fields": ["#,
    ] {
        assert!(Bounded::TYPE_DESCRIPTION.contains(part), "{part}");
    }
    for part in [
        r#"{"name": "covariance", "type": {"type_id": 59, "capacity": 36,"#,
        r#"{"name": "by", "type": {"type_id": 16,"#,
        r#"{"name": "ch", "type": {"type_id": 3,"#,
        r#"{"name": "raw", "type": {"type_id": 64, "capacity": 40,"#,
    ] {
        assert!(Covariance::TYPE_DESCRIPTION.contains(part), "{part}");
    }
    assert!(Empty::TYPE_DESCRIPTION
        .contains(r#"[{"name": "structure_needs_at_least_one_member", "type": {"type_id": 3,"#));
    assert!(!Defaults::TYPE_DESCRIPTION.contains("default"));
    assert!(Keywords::TYPE_DESCRIPTION.contains(r#"{"name": "type", "type": {"type_id": 3,"#));
    assert!(Inner::TYPE_DESCRIPTION.ends_with(r#""referenced_type_descriptions": []}"#));
}
