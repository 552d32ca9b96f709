//! The `plant` binary as a ROS 2 node: started as a child process, localhost only, on a
//! domain and in a namespace of this test's own; watched over DDS with pneumarm_node; fed
//! bad and good set points; stopped with SIGTERM by its PID. Every wait is bounded.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{AirSupply, ChamberPressures};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::{Header, String as RosString};
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{qos, DdsConfig, Node, RosArgs, Subscription};
use pneumarm_testkit::domain::PLANT_NODE;
use pneumarm_testkit::{assert_no_own_errors, Domain, NodeProcess};

const WAIT: Duration = Duration::from_secs(20);

fn start_plant(domain: &Domain, namespace: &str, own_args: &[&str]) -> NodeProcess {
    let params = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../params/plant.yaml");
    let ns = format!("__ns:={namespace}");
    // --duration: an orphan stops by itself.
    let own = [own_args, &["--duration", "120"]].concat();
    let ros = ["-r", &ns, "--params-file", params.to_str().unwrap()];
    NodeProcess::start(env!("CARGO_BIN_EXE_plant"), domain, &own, &ros)
}

/// Waits (bounded) for the next message on `sub`.
fn next<T: pneumarm_interfaces::RosMessage>(sub: &Subscription<'_, T>, what: &str) -> T {
    let start = Instant::now();
    loop {
        if let Some(m) = sub.take() {
            return m;
        }
        assert!(start.elapsed() < WAIT, "no {what} within {WAIT:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Drains `sub` and waits (bounded) for a fresh message.
fn latest<T: pneumarm_interfaces::RosMessage>(sub: &Subscription<'_, T>, what: &str) -> T {
    while sub.take().is_some() {}
    next(sub, what)
}

/// "names 3" -> 3, from the plant's final report line.
fn count(log: &str, what: &str) -> u64 {
    let line = log
        .lines()
        .find(|l| l.contains("stopping at t ="))
        .unwrap_or_else(|| panic!("no final report in the plant's log:\n{log}"));
    let rest = &line[line
        .find(what)
        .unwrap_or_else(|| panic!("no {what:?} in {line}"))
        + what.len()..];
    rest.trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count after {what:?} in {line}"))
}

fn watcher(domain: u16, namespace: &str) -> Node {
    Node::builder("plant_watcher")
        .args(RosArgs::parse(["--ros-args", "-r", &format!("__ns:={namespace}")]).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

#[test]
fn plant_node_publishes_survives_bad_input_and_stops_cleanly() {
    let domain = PLANT_NODE.claim();
    let namespace = format!("/plant_test_{}", std::process::id());
    let mut plant = start_plant(&domain, &namespace, &[]);

    let node = watcher(domain.id(), &namespace);
    let joints = node
        .subscription::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let wrench = node
        .subscription::<WrenchStamped>("left_arm/wrench", qos::ros_default())
        .unwrap();
    let pressures = node
        .subscription::<ChamberPressures>("chamber_pressures", qos::ros_default())
        .unwrap();
    let description = node
        .subscription::<RosString>("robot_description", qos::transient_local_latched())
        .unwrap();
    let setpoints = node
        .publisher::<ChamberPressures>("pressure_setpoints", qos::reliable(10))
        .unwrap();
    let tf = node
        .subscription::<TFMessage>("/tf", qos::reliable(100))
        .unwrap();
    let tf_static = node
        .subscription::<TFMessage>("/tf_static", qos::transient_local_latched())
        .unwrap();
    let ball = node
        .subscription::<PoseStamped>("ball/pose", qos::ros_default())
        .unwrap();
    let air = node
        .subscription::<AirSupply>("air_supply", qos::ros_default())
        .unwrap();
    assert_eq!(joints.topic(), format!("{namespace}/joint_states"));
    assert_eq!(air.topic(), format!("{namespace}/air_supply"));

    // Joint states: 14 named joints, finite and plausible.
    let js = next(&joints, "joint_states");
    assert_eq!(js.name.len(), 14, "{:?}", js.name);
    let expected: Vec<String> = pneumarm_description::Side::BOTH
        .iter()
        .flat_map(|s| s.joint_names())
        .collect();
    assert_eq!(js.name, expected);
    assert_eq!(
        (js.position.len(), js.velocity.len(), js.effort.len()),
        (14, 14, 14)
    );
    for i in 0..14 {
        assert!(
            js.position[i].is_finite() && js.position[i].abs() < 2.0 * std::f64::consts::PI,
            "{js:?}"
        );
        assert!(
            js.velocity[i].is_finite() && js.velocity[i].abs() < 100.0,
            "{js:?}"
        );
        assert!(
            js.effort[i].is_finite() && js.effort[i].abs() < 1000.0,
            "{js:?}"
        );
    }
    let later = latest(&joints, "joint_states");
    assert!(secs_from_time(&later.header.stamp) > secs_from_time(&js.header.stamp));

    // Wrist wrench in the sensor frame.
    let w = next(&wrench, "left_arm/wrench");
    assert_eq!(w.header.frame_id, "left_ft_sensor");
    let f = &w.wrench.force;
    assert!(
        [f.x, f.y, f.z]
            .iter()
            .all(|v| v.is_finite() && v.abs() < 1000.0),
        "{w:?}"
    );

    // TF as robot_state_publisher sends it: /tf has the 14 moving joints (parent link →
    // child link) and the ball; /tf_static, latched, the 6 fixed ones; together every frame
    // chains to base_link, each frame with one parent.
    let tf = next(&tf, "/tf");
    let statics = next(&tf_static, "/tf_static");
    assert_eq!(tf.transforms.len(), 15, "{:?}", tf.transforms);
    assert_eq!(statics.transforms.len(), 6, "{:?}", statics.transforms);
    let mut parent = std::collections::HashMap::new();
    for t in tf.transforms.iter().chain(&statics.transforms) {
        let q = &t.transform.rotation;
        assert!(((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt() - 1.0).abs() < 1e-9);
        assert!(
            parent
                .insert(t.child_frame_id.as_str(), t.header.frame_id.as_str())
                .is_none(),
            "{} twice",
            t.child_frame_id
        );
    }
    for t in &statics.transforms {
        assert!(
            ["ft_sensor", "tool", "pad"]
                .iter()
                .any(|f| t.child_frame_id.ends_with(f)),
            "{t:?} is not a fixed frame"
        );
    }
    assert_eq!(parent.get("ball"), Some(&"base_link"));
    assert_eq!(parent.get("left_ft_sensor"), Some(&"left_hand"));
    for frame in ["left_pad", "right_pad", "left_tool", "right_hand", "ball"] {
        let mut at = frame;
        let mut hops = 0;
        while at != "base_link" {
            at = parent
                .get(at)
                .unwrap_or_else(|| panic!("{frame}: {at} has no TF parent"));
            hops += 1;
            assert!(hops < 20, "{frame}: a TF loop");
        }
    }
    let ball = next(&ball, "ball/pose");
    assert_eq!(ball.header.frame_id, "base_link");
    assert!(ball.pose.position.z.is_finite());

    // The air supply: params/plant.yaml's supply pressure, air drawn so far, its flow.
    let supply = next(&air, "air_supply");
    assert_eq!(supply.supply_pressure_pa, 801_325.0, "{supply:?}");
    assert!(
        supply.consumed_normal_litres.is_finite() && supply.consumed_normal_litres >= 0.0,
        "{supply:?}"
    );
    assert!(supply.flow_normal_litres_per_min.is_finite(), "{supply:?}");

    // The URDF, latched: it was published before this subscription existed.
    let urdf = next(&description, "robot_description");
    assert!(urdf.data.contains("<robot") && urdf.data.contains("left_shoulder_rot"));

    // Bad set points: the wrong length, and NaN with the right names. Sent a few times, as
    // the plant's subscription may not have matched this publisher yet.
    let measured = next(&pressures, "chamber_pressures");
    assert_eq!(measured.name.len(), 28);
    for _ in 0..10 {
        let now = latest(&joints, "joint_states").header.stamp;
        setpoints
            .publish(ChamberPressures {
                header: Header {
                    stamp: now.clone(),
                    frame_id: String::new(),
                },
                name: vec!["left_s1_p1".into(); 3],
                pressure_pa: vec![3e5; 3],
            })
            .unwrap();
        let mut nan = measured.clone();
        nan.header.stamp = now;
        nan.pressure_pa[5] = f64::NAN;
        setpoints.publish(nan).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    // Still alive and publishing, time still running.
    let before = latest(&joints, "joint_states");
    std::thread::sleep(Duration::from_millis(300));
    let after = latest(&joints, "joint_states");
    assert!(plant.running(), "the plant died on bad set points");
    assert!(secs_from_time(&after.header.stamp) > secs_from_time(&before.header.stamp) + 0.1);
    assert!(after.position.iter().all(|p| p.is_finite()));

    // Good set points, in reverse chamber order (the plant reorders by name), stamped now.
    for _ in 0..10 {
        let mut good = latest(&pressures, "chamber_pressures");
        good.name.reverse();
        good.pressure_pa.reverse();
        setpoints.publish(good).unwrap();
        std::thread::sleep(Duration::from_millis(30));
    }
    std::thread::sleep(Duration::from_millis(200));
    let drawn = latest(&air, "air_supply");
    assert!(
        secs_from_time(&drawn.header.stamp) > secs_from_time(&supply.header.stamp)
            && drawn.consumed_normal_litres >= supply.consumed_normal_litres,
        "{supply:?} then {drawn:?}"
    );
    eprintln!(
        "air drawn after {:.2} s: {:.4} normal litres ({:.3} Nl/min over the last period)",
        secs_from_time(&drawn.header.stamp),
        drawn.consumed_normal_litres,
        drawn.flow_normal_litres_per_min
    );
    assert_eq!(
        joints.decode_errors()
            + wrench.decode_errors()
            + pressures.decode_errors()
            + air.decode_errors(),
        0
    );

    // SIGTERM by PID: a clean exit, with the bad input counted.
    let (status, log) = plant.terminate();
    eprintln!("the plant's log:\n{log}");
    assert!(status.success(), "plant exited with {status}:\n{log}");
    assert!(count(&log, "names") >= 1, "{log}");
    assert!(count(&log, "values") >= 1, "{log}");
    assert!(count(&log, "accepted") >= 1, "{log}");
    // No error of the node's own. (RustDDS logs some of its own where loopback has no
    // multicast flag, e.g. on leaving multicast groups it never joined.)
    assert_no_own_errors(&log);
}

#[test]
fn stepped_plant_advances_one_period_per_set_point() {
    let domain = PLANT_NODE.claim();
    let namespace = format!("/plant_stepped_test_{}", std::process::id());
    let mut plant = start_plant(&domain, &namespace, &["--stepped"]);
    let node = watcher(domain.id(), &namespace);
    let pressures = node
        .subscription::<ChamberPressures>("chamber_pressures", qos::ros_default())
        .unwrap();
    let setpoints = node
        .publisher::<ChamberPressures>("pressure_setpoints", qos::reliable(10))
        .unwrap();
    let air = node
        .subscription::<AirSupply>("air_supply", qos::ros_default())
        .unwrap();
    // The air_supply message of the state stamped `t`, s (bounded wait).
    let air_at = |t: f64| loop {
        let m = next(&air, "air_supply");
        if secs_from_time(&m.header.stamp) >= t {
            assert_eq!(secs_from_time(&m.header.stamp), t, "{m:?}");
            break m;
        }
    };

    // Before the first set point the plant repeats its initial state (t = 0).
    let initial = next(&pressures, "the initial state");
    assert_eq!(secs_from_time(&initial.header.stamp), 0.0);
    // No air drawn at the start.
    let mut drawn = air_at(0.0);
    assert_eq!(
        (
            drawn.consumed_normal_litres,
            drawn.flow_normal_litres_per_min
        ),
        (0.0, 0.0)
    );
    let mut state = initial;
    let mut k = 0;
    let start = Instant::now();
    while k < 5 {
        assert!(start.elapsed() < WAIT, "the plant did not step {k}");
        // Answer the state with its own pressures, stamped with its time.
        setpoints.publish(state.clone()).unwrap();
        let t = secs_from_time(&state.header.stamp);
        let answer = Instant::now();
        let stepped = loop {
            if let Some(m) = pressures.take() {
                if secs_from_time(&m.header.stamp) > t {
                    break Some(m);
                }
                continue;
            }
            // The first set point may go out before the plant's subscription has matched
            // this publisher, and be lost: then send it again.
            if k == 0 && answer.elapsed() > Duration::from_secs(1) {
                break None;
            }
            assert!(answer.elapsed() < WAIT, "no state after set point {k}");
            std::thread::sleep(Duration::from_millis(2));
        };
        let Some(m) = stepped else { continue };
        let dt = secs_from_time(&m.header.stamp) - t;
        assert!((dt - 0.01).abs() < 1e-6, "step {k} advanced {dt} s");
        // The air supply with the same stamp; its flow is the mean over this step.
        let a = air_at(secs_from_time(&m.header.stamp));
        let flow = (a.consumed_normal_litres - drawn.consumed_normal_litres) / dt * 60.0;
        assert!(
            a.consumed_normal_litres >= drawn.consumed_normal_litres
                && (a.flow_normal_litres_per_min - flow).abs() <= 1e-6 * flow.abs().max(1.0),
            "step {k}: {drawn:?} then {a:?}"
        );
        drawn = a;
        state = m;
        k += 1;
    }
    let (status, log) = plant.terminate();
    assert!(status.success(), "plant exited with {status}:\n{log}");
    assert!(count(&log, "accepted") >= 5, "{log}");
}
