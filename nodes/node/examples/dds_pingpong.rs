//! One DDS hop's latency through the suite's own node layer (ros2-client on RustDDS),
//! localhost only: a `std_msgs/Header` goes to an echo process and back, N times, one at a
//! time, as a lock-step chain passes its messages. Prints the round trip's median and
//! percentiles; half of it is one hop.
//!
//! `cargo run --release -p pneumarm_node --example dds_pingpong -- [--count N] [--best-effort]`
//! starts the echo as a second process of this binary (`--echo`) on a domain of its own (of
//! pneumarm_testkit's table).
use std::time::{Duration, Instant};

use pneumarm_interfaces::std_msgs::Header;
use pneumarm_node::{qos, time, DdsConfig, Node, RosArgs, WaitSet};
use pneumarm_testkit::NodeProcess;

fn node(name: &str, domain: u16) -> Node {
    Node::builder(name)
        .args(RosArgs::parse(Vec::<String>::new()).expect("no arguments"))
        .dds(DdsConfig::localhost(domain))
        .build()
        .expect("node")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let best_effort = args.iter().any(|a| a == "--best-effort");
    let q = if best_effort {
        qos::sensor_data()
    } else {
        qos::reliable(100)
    };
    // The echo is told the parent's domain; the parent claims one of its range in the test
    // kit's table (held until it ends), so that it never shares one with a test.
    let given = value("--domain");
    let claim = given
        .is_none()
        .then(|| pneumarm_testkit::domain::DDS_PINGPONG.claim());
    let domain: u16 = match &claim {
        Some(c) => c.id(),
        None => given.unwrap().parse().expect("--domain N"),
    };
    if args.iter().any(|a| a == "--echo") {
        let n = node("pong", domain);
        let mut sub = n.subscription::<Header>("/ping", q.clone()).expect("sub");
        let publisher = n.publisher::<Header>("/pong", q).expect("pub");
        let mut ws = WaitSet::new().expect("wait set");
        ws.add(&mut sub).expect("wait set");
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(120) {
            ws.wait(Duration::from_millis(100)).expect("wait");
            while let Some(m) = sub.take() {
                if m.frame_id == "stop" {
                    return;
                }
                publisher.publish(m).expect("publish");
            }
        }
        return;
    }
    let count: usize = value("--count").map_or(2000, |c| c.parse().expect("--count N"));
    // Killed and reaped if this process fails before the echo ended.
    let mut echo = NodeProcess::command(std::env::current_exe().expect("own path"))
        .args(["--echo", "--domain", &domain.to_string()])
        .args(best_effort.then_some("--best-effort"))
        .spawn();
    let n = node("ping", domain);
    let publisher = n.publisher::<Header>("/ping", q.clone()).expect("pub");
    let mut sub = n.subscription::<Header>("/pong", q).expect("sub");
    let mut ws = WaitSet::new().expect("wait set");
    ws.add(&mut sub).expect("wait set");
    // Until the echo answers (discovery), then the measured round trips.
    let start = Instant::now();
    loop {
        publisher
            .publish(Header {
                stamp: time::time_from_secs(0.0),
                frame_id: "warm-up".into(),
            })
            .expect("publish");
        ws.wait(Duration::from_millis(100)).expect("wait");
        if sub.take_all().iter().any(|m| m.frame_id == "warm-up") {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "no echo");
    }
    std::thread::sleep(Duration::from_millis(300));
    while sub.take().is_some() {}
    let mut rtt = Vec::with_capacity(count);
    for i in 0..count {
        let t0 = Instant::now();
        let stamp = time::time_from_secs(i as f64);
        publisher
            .publish(Header {
                stamp: stamp.clone(),
                frame_id: "ping".into(),
            })
            .expect("publish");
        'wait: loop {
            ws.wait(Duration::from_secs(1)).expect("wait");
            while let Some(m) = sub.take() {
                if m.stamp == stamp {
                    break 'wait;
                }
            }
            assert!(t0.elapsed() < Duration::from_secs(5), "lost ping {i}");
        }
        rtt.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    let _ = publisher.publish(Header {
        stamp: time::time_from_secs(0.0),
        frame_id: "stop".into(),
    });
    echo.wait_exit(Duration::from_secs(10));
    rtt.sort_by(f64::total_cmp);
    let p = |q: f64| rtt[((rtt.len() - 1) as f64 * q).round() as usize];
    println!(
        "{{\"qos\": \"{}\", \"round_trips\": {count}, \"rtt_us\": {{\"p10\": {:.0}, \"median\": {:.0}, \"p90\": {:.0}, \"p99\": {:.0}, \"max\": {:.0}}}, \"one_hop_median_us\": {:.0}}}",
        if best_effort { "best_effort" } else { "reliable" },
        p(0.1),
        p(0.5),
        p(0.9),
        p(0.99),
        p(1.0),
        p(0.5) / 2.0
    );
}
