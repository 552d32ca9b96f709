//! Two nodes in this process, each with its own DDS participant, localhost only: a
//! `geometry_msgs/WrenchStamped` goes from one to the other; a sample of the wrong shape is
//! counted, not fatal. Bounded in time, so a failure fails instead of hanging.

use std::time::{Duration, Instant};

use pneumarm_interfaces::geometry_msgs::{Vector3, Wrench, WrenchStamped};
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_node::{qos, time, DdsConfig, Node, RosArgs, WaitSet};
use pneumarm_testkit::domain::DDS_ROUNDTRIP;

const TIMEOUT: Duration = Duration::from_secs(10);

fn node(name: &str, ros_args: &str, domain: u16) -> Node {
    Node::builder(name)
        .args(RosArgs::parse(ros_args.split_whitespace()).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

fn wrench(i: u32) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: time::time_from_secs(i as f64 * 0.01),
            frame_id: "left_ft_sensor".into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 1.5,
                y: -2.0,
                z: i as f64,
            },
            torque: Vector3 {
                x: 0.1,
                y: 0.2,
                z: -0.3,
            },
        },
    }
}

#[test]
fn wrench_round_trip_between_two_nodes() {
    let domain = DDS_ROUNDTRIP.claim();
    let talker = node("talker", "--ros-args", domain.id());
    // The listener lives in /left_arm and subscribes to the relative name "wrench".
    let listener = node("listener", "--ros-args -r __ns:=/left_arm", domain.id());
    assert_eq!(
        talker.dds_config().to_string(),
        format!("domain {domain}, discovery LOCALHOST (127.0.0.1 only)")
    );

    let publisher = talker
        .publisher::<WrenchStamped>("/left_arm/wrench", qos::ros_default())
        .unwrap();
    let mut subscription = listener
        .subscription::<WrenchStamped>("wrench", qos::ros_default())
        .unwrap();
    assert_eq!(subscription.topic(), "/left_arm/wrench");
    let mut waitset = WaitSet::new().unwrap();
    waitset.add(&mut subscription).unwrap();

    // Discovery takes a moment: publish until something arrives.
    let start = Instant::now();
    let mut sent = 0;
    let received = loop {
        assert!(
            start.elapsed() < TIMEOUT,
            "nothing received in {TIMEOUT:?} after {sent} messages"
        );
        publisher.publish(wrench(sent)).unwrap();
        sent += 1;
        waitset.wait(Duration::from_millis(50)).unwrap();
        if let Some(m) = subscription.take_latest() {
            break m;
        }
    };
    let i = received.wrench.force.z as u32;
    assert!(i < sent);
    assert_eq!(received, wrench(i));
    assert_eq!(subscription.decode_errors(), 0);
    assert_eq!(publisher.failures(), 0);
    eprintln!(
        "first sample after {:?} and {sent} messages",
        start.elapsed()
    );

    // Once matched, every message arrives, in order (reliable, keep last 10).
    while subscription.take().is_some() {}
    for k in 0..5 {
        publisher.publish(wrench(1000 + k)).unwrap();
    }
    let mut got = Vec::new();
    let start = Instant::now();
    while got.len() < 5 && start.elapsed() < TIMEOUT {
        waitset.wait(Duration::from_millis(100)).unwrap();
        got.extend(subscription.take_all());
    }
    let zs: Vec<u32> = got.iter().map(|m| m.wrench.force.z as u32).collect();
    assert_eq!(zs, [1000, 1001, 1002, 1003, 1004]);
    // Endpoints go before their nodes: the borrow checker sees to it.
}

#[test]
fn undecodable_samples_are_counted() {
    let domain = DDS_ROUNDTRIP.claim();
    let listener = node("listener", "--ros-args", domain.id());
    let subscription = listener
        .subscription::<WrenchStamped>("/garbage", qos::ros_default())
        .unwrap();

    // A second participant sends a std_msgs/String body under the WrenchStamped type name:
    // too short to be a WrenchStamped.
    let context = DdsConfig::localhost(domain.id()).context().unwrap();
    let mut raw = context
        .new_node(
            pneumarm_node::ros2_client::NodeName::new("/", "liar").unwrap(),
            pneumarm_node::ros2_client::NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let topic = raw
        .create_topic(
            &pneumarm_node::ros2_client::Name::parse("/garbage").unwrap(),
            pneumarm_node::ros2_client::MessageTypeName::new("geometry_msgs", "WrenchStamped"),
            &qos::ros_default(),
        )
        .unwrap();
    let liar = raw
        .create_publisher::<String>(&topic, Some(qos::ros_default()))
        .unwrap();

    let start = Instant::now();
    while subscription.decode_errors() == 0 {
        assert!(
            start.elapsed() < TIMEOUT,
            "no undecodable sample seen in {TIMEOUT:?}"
        );
        liar.publish("not a wrench".to_string()).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(subscription.take(), None);
    }
    drop(liar);
    drop(raw);
    drop(context);
}

#[test]
fn sim_clock_follows_clock_topic() {
    use pneumarm_interfaces::rosgraph_msgs::Clock as ClockMsg;
    use pneumarm_node::Clock;

    let domain = DDS_ROUNDTRIP.claim();
    // "/clock" is remapped for both, so that this test has a clock of its own.
    let remap = "--ros-args -r /clock:=/sim_clock_test -p use_sim_time:=true";
    let owner = node("owner", remap, domain.id());
    let user = node("user", remap, domain.id());
    assert!(user.use_sim_time());
    let clock = Clock::for_node(&user).unwrap();
    assert!(clock.is_sim());
    assert_eq!(
        clock.now_secs(),
        0.0,
        "sim time is zero before the first /clock"
    );
    assert!(Clock::wall().now_secs() > 1.6e9);

    let publisher = owner.publisher::<ClockMsg>("/clock", qos::clock()).unwrap();
    assert_eq!(publisher.topic(), "/sim_clock_test");
    let start = Instant::now();
    let mut t = 0.0;
    while clock.now_secs() == 0.0 {
        assert!(start.elapsed() < TIMEOUT, "no /clock in {TIMEOUT:?}");
        t += 0.01;
        publisher
            .publish(ClockMsg {
                clock: time::time_from_secs(t),
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let seen = clock.now_secs();
    assert!(seen > 0.0 && seen <= t + 1e-9, "{seen} vs {t}");
}

/// A wait set remembers which subscriptions it reported: one that was not reported since it
/// came up empty returns `None` without asking DDS, and still nothing is lost: a typed and a
/// raw subscription in one wait set get every message of bursts on either topic, in order;
/// once the wait set is gone, takes ask DDS again without any wait.
#[test]
fn a_wait_set_loses_nothing_while_it_skips_the_quiet_subscriptions() {
    let domain = DDS_ROUNDTRIP.claim();
    let talker = node("talker", "--ros-args", domain.id());
    let listener = node("listener", "--ros-args", domain.id());
    let pub_a = talker
        .publisher::<WrenchStamped>("/a", qos::ros_default())
        .unwrap();
    let pub_b = talker
        .publisher::<WrenchStamped>("/b", qos::reliable(100))
        .unwrap();
    let mut sub_a = listener
        .subscription::<WrenchStamped>("/a", qos::ros_default())
        .unwrap();
    let mut sub_b = listener
        .raw_subscription("/b", "geometry_msgs/msg/WrenchStamped", qos::reliable(100))
        .unwrap();
    let mut waitset = WaitSet::new().unwrap();
    waitset.add(&mut sub_a).unwrap();
    waitset.add_raw(&mut sub_b).unwrap();
    let start = Instant::now();
    while talker.discovered_subscriptions("/a").unwrap() < 1
        || talker.discovered_subscriptions("/b").unwrap() < 1
        || listener.discovered_publishers("/a").unwrap() < 1
        || listener.discovered_publishers("/b").unwrap() < 1
    {
        assert!(start.elapsed() < TIMEOUT, "not matched in {TIMEOUT:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Matched on both sides; the writers may still need a moment to learn the readers'
    // locators: the first messages of /a are repeated until one arrives.
    let mut n = 0;
    let start = Instant::now();
    loop {
        assert!(start.elapsed() < TIMEOUT, "nothing on /a in {TIMEOUT:?}");
        pub_a.publish(wrench(n)).unwrap();
        n += 1;
        waitset.wait(Duration::from_millis(50)).unwrap();
        if sub_a.take_latest().is_some() {
            break;
        }
    }
    while sub_a.take().is_some() {}
    let z = |m: &WrenchStamped| m.wrench.force.z as u32;
    let decode = |cdr: &[u8]| pneumarm_interfaces::from_cdr::<WrenchStamped>(cdr).unwrap();
    let (mut got_a, mut got_b) = (Vec::new(), Vec::new());
    for burst in 0..20u32 {
        let on_a = burst % 2 == 0;
        for k in 0..7 {
            let m = wrench(10_000 + burst * 10 + k);
            if on_a {
                pub_a.publish(m).unwrap();
            } else {
                pub_b.publish(m).unwrap();
            }
        }
        let want = |a: &Vec<u32>, b: &Vec<u32>| a.len() + b.len() >= 7 * (burst as usize + 1);
        let start = Instant::now();
        while !want(&got_a, &got_b) {
            assert!(
                start.elapsed() < TIMEOUT,
                "burst {burst}: {} on /a, {} on /b",
                got_a.len(),
                got_b.len()
            );
            waitset.wait(Duration::from_millis(100)).unwrap();
            got_a.extend(std::iter::from_fn(|| sub_a.take()).map(|m| z(&m)));
            got_b.extend(std::iter::from_fn(|| sub_b.take()).map(|s| z(&decode(&s.cdr))));
        }
    }
    let expected = |parity: u32| -> Vec<u32> {
        (0..20u32)
            .filter(|b| b % 2 == parity)
            .flat_map(|b| (0..7).map(move |k| 10_000 + b * 10 + k))
            .collect()
    };
    assert_eq!(got_a, expected(0));
    assert_eq!(got_b, expected(1));
    assert_eq!(pub_a.failures() + pub_b.failures(), 0);

    // Without a wait set every take asks DDS.
    drop(waitset);
    pub_a.publish(wrench(7)).unwrap();
    pub_b.publish(wrench(8)).unwrap();
    let start = Instant::now();
    let (mut a, mut b) = (None, None);
    while a.is_none() || b.is_none() {
        assert!(start.elapsed() < TIMEOUT, "polling: {a:?} {b:?}");
        std::thread::sleep(Duration::from_millis(5));
        a = a.or_else(|| sub_a.take().map(|m| z(&m)));
        b = b.or_else(|| sub_b.take().map(|s| z(&decode(&s.cdr))));
    }
    assert_eq!((a, b), (Some(7), Some(8)));
}
