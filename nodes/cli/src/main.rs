//! `pneumarm`: the suite's ROS 2 graph and bags from the command line, for people without
//! ROS 2. The thin DDS shell around the `pneumarm_cli` core; `pneumarm --help` lists the
//! commands.
//!
//! The tool is an ordinary node of the suite (hidden: its name starts with `_`), built with
//! `pneumarm_node` from the same environment (`ROS_DOMAIN_ID`,
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`) and `--ros-args` as every node. A topic's type is known
//! at run time only (from discovery or `--type`); [`visit_type`] turns it into the typed
//! subscription or publisher the nodes use.

use std::io::{self, Write};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use pneumarm_cli::args::{self, Command, Echo, Hz, Param, ParamAction, Pub, QosChoice};
use pneumarm_cli::hz::RateWindow;
use pneumarm_cli::yaml;
use pneumarm_interfaces::{type_info, visit_type, RosMessage, TypeVisitor};
use pneumarm_node::graph::{GraphTopic, GraphWatcher};
use pneumarm_node::param_service::{type_name as param_type_name, value_from_text, value_to_text};
use pneumarm_node::ros2_client::qos::{Durability, QosProfile, Reliability};
use pneumarm_node::{qos, Node, NodeError, ParamClient, RosArgs, Shutdown, WaitSet};

mod bag_play;

/// How a command failed: exit status 1 (runtime) or 2 (usage), and what to print.
#[derive(Debug)]
enum Failure {
    Runtime(String),
    Usage(String),
}

type Outcome = Result<(), Failure>;

fn runtime(message: impl Into<String>) -> Failure {
    Failure::Runtime(message.into())
}

fn main() -> ExitCode {
    let mut ros = match RosArgs::from_env() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("pneumarm: error: {e}");
            return ExitCode::from(2);
        }
    };
    let verbose = args::take_verbose(&mut ros.node_args);
    // The sweep runs the cores in process: no DDS, its own arguments.
    if ros.node_args.first().map(String::as_str) == Some("sweep") {
        return match pneumarm_cli::sweep::main(&ros.node_args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err((code, m)) => {
                eprintln!("pneumarm: error: {m}");
                ExitCode::from(code)
            }
        };
    }
    let command = match args::parse(&ros.node_args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("pneumarm: error: {}\n\n{}", e.message, e.usage);
            return ExitCode::from(2);
        }
    };
    // Our messages on stderr; the DDS layer's in the tool's log file unless --verbose or
    // RUST_LOG asks for them here.
    pneumarm_node::logging::init_console(&node_name(), &ros.log_levels, verbose);
    if let Some(path) = pneumarm_cli::log_file_path(|v| std::env::var(v).ok()) {
        pneumarm_node::logging::set_log_file(path);
    }
    match run(command, ros) {
        Ok(()) if pneumarm_node::shutdown::continued() => {
            eprintln!(
                "pneumarm: error: {}",
                pneumarm_node::shutdown::DDS_LOST
                    .replace("exiting to be started again", "run the command again")
            );
            ExitCode::from(1)
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Runtime(m)) => {
            eprintln!("pneumarm: error: {m}");
            ExitCode::from(1)
        }
        Err(Failure::Usage(m)) => {
            eprintln!("pneumarm: error: {m}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Command, ros: RosArgs) -> Outcome {
    match command {
        Command::Help(text) => {
            print!("{text}");
            Ok(())
        }
        Command::BagInfo(path) => {
            let info = pneumarm_recorder::bag_info(&path).map_err(|e| runtime(e.to_string()))?;
            out(format_args!("{info}"))
        }
        Command::BagReindex(path) => {
            let m = pneumarm_recorder::reindex(&path).map_err(|e| runtime(e.to_string()))?;
            let b = &m.rosbag2_bagfile_information;
            out(format_args!(
                "wrote {}: {} messages on {} topics in {} file(s)\n",
                std::path::Path::new(&path).join("metadata.yaml").display(),
                b.message_count,
                b.topics_with_message_count.len(),
                b.files.len()
            ))
        }
        Command::BagPlay(p) => bag_play::bag_play(&p, ros),
        Command::Pub(p) => {
            // The type and the message are checked before joining DDS: a mistyped message
            // never starts (and at once stops) a participant.
            if type_info(&p.type_name).is_none() {
                return Err(Failure::Usage(unknown_type(&p.type_name)));
            }
            visit_type(&p.type_name, CheckMessage(&p))
                .unwrap_or_else(|| Err(Failure::Usage(unknown_type(&p.type_name))))?;
            let shutdown = install_shutdown()?;
            let node = join(ros)?;
            visit_type(
                &p.type_name,
                Publish {
                    node: &node,
                    p: &p,
                    shutdown: &shutdown,
                },
            )
            .unwrap_or_else(|| Err(Failure::Usage(unknown_type(&p.type_name))))
        }
        Command::NodeList { all, spin_time_s } => {
            let node = join(ros)?;
            let mut graph = GraphWatcher::new(&node).map_err(node_failure)?;
            spin(&mut graph, spin_time_s, |_| false);
            for name in graph.node_names() {
                let base = name.rsplit('/').next().unwrap_or_default();
                if all || !base.starts_with('_') {
                    out(format_args!("{name}\n"))?;
                }
            }
            Ok(())
        }
        Command::TopicList {
            show_types,
            spin_time_s,
        } => {
            let node = join(ros)?;
            let mut graph = GraphWatcher::new(&node).map_err(node_failure)?;
            spin(&mut graph, spin_time_s, |_| false);
            for t in graph.topics() {
                if show_types {
                    out(format_args!("{} [{}]\n", t.name, t.types.join(", ")))?;
                } else {
                    out(format_args!("{}\n", t.name))?;
                }
            }
            Ok(())
        }
        Command::Echo(e) => {
            let shutdown = install_shutdown()?;
            let node = join(ros)?;
            let (topic, type_name, qos) = subscribe_plan(
                &node,
                &e.topic,
                e.type_name.as_deref(),
                e.qos,
                e.spin_time_s,
            )?;
            visit_type(
                &type_name,
                EchoTopic {
                    node: &node,
                    topic: &topic,
                    qos,
                    e: &e,
                    shutdown: &shutdown,
                },
            )
            .unwrap_or_else(|| Err(runtime(unknown_type(&type_name))))
        }
        Command::Hz(h) => {
            let shutdown = install_shutdown()?;
            let node = join(ros)?;
            let (topic, type_name, qos) = subscribe_plan(
                &node,
                &h.topic,
                h.type_name.as_deref(),
                h.qos,
                h.spin_time_s,
            )?;
            visit_type(
                &type_name,
                RateOf {
                    node: &node,
                    topic: &topic,
                    qos,
                    h: &h,
                    shutdown: &shutdown,
                },
            )
            .unwrap_or_else(|| Err(runtime(unknown_type(&type_name))))
        }
        Command::Param(p) => {
            let node = join(ros)?;
            param(&node, &p)
        }
    }
}

/// Writes to stdout; a closed pipe (`| head`) ends the command quietly.
fn out(args: std::fmt::Arguments<'_>) -> Outcome {
    let mut stdout = io::stdout().lock();
    match stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(runtime(format!("stdout: {e}"))),
    }
}

fn unknown_type(name: &str) -> String {
    let known: Vec<&str> = pneumarm_interfaces::all_types()
        .iter()
        .map(|t| t.type_name)
        .collect();
    format!(
        "{name:?} is not one of the suite's message types ({})",
        known.join(", ")
    )
}

fn install_shutdown() -> Result<Shutdown, Failure> {
    Shutdown::install().map_err(|e| runtime(format!("signal handlers: {e}")))
}

fn node_failure(e: NodeError) -> Failure {
    match e {
        NodeError::Args(_) | NodeError::Name(_) | NodeError::Param(_) => {
            Failure::Usage(e.to_string())
        }
        NodeError::Env(_) | NodeError::Dds(_) => runtime(e.to_string()),
    }
}

/// The tool's node name: hidden (it starts with `_`, as ros2cli's), unique per process.
fn node_name() -> String {
    format!("_pneumarm_cli_{}", std::process::id())
}

/// The tool's own node, from the environment and `--ros-args` as every node of the suite.
fn join(ros: RosArgs) -> Result<Node, Failure> {
    Node::builder(&node_name())
        .args(ros)
        .build()
        .map_err(node_failure)
}

/// Updates `graph` for `spin_time_s`, or until `done` says so.
fn spin(graph: &mut GraphWatcher<'_>, spin_time_s: f64, done: impl Fn(&GraphWatcher<'_>) -> bool) {
    let end = Instant::now() + Duration::from_secs_f64(spin_time_s);
    loop {
        graph.update();
        if done(graph) || Instant::now() >= end {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The resolved topic, its type and the subscription QoS for `echo` and `hz`: the type from
/// `--type` or from the publishers (waiting up to the spin time for one), the QoS from
/// `--qos` or from what every publisher offers, as `ros2 topic echo` chooses: reliable if all
/// are reliable, transient local if all are.
fn subscribe_plan(
    node: &Node,
    topic: &str,
    type_name: Option<&str>,
    choice: QosChoice,
    spin_time_s: f64,
) -> Result<(String, String, QosProfile), Failure> {
    let resolved = node
        .resolve_topic(topic)
        .map_err(|e| Failure::Usage(e.to_string()))?;
    if let Some(t) = type_name {
        if type_info(t).is_none() {
            return Err(Failure::Usage(unknown_type(t)));
        }
    }
    let mut found: Option<GraphTopic> = None;
    if type_name.is_none() || choice == QosChoice::Auto {
        let mut graph = GraphWatcher::new(node).map_err(node_failure)?;
        spin(&mut graph, spin_time_s, |g| {
            g.topic(&resolved).is_some_and(|t| !t.publishers.is_empty())
        });
        found = graph.topic(&resolved);
    }
    let type_name = match (type_name, &found) {
        (Some(t), _) => type_info(t)
            .map(|i| i.type_name.to_string())
            .unwrap_or_default(),
        (None, Some(t)) if !t.types.is_empty() => {
            let known = t.types.iter().find(|n| type_info(n).is_some());
            match known {
                Some(n) => n.clone(),
                None => {
                    return Err(runtime(format!(
                        "{resolved}: its type {} is not one of the suite's types",
                        t.types.join(", ")
                    )))
                }
            }
        }
        (None, _) => {
            return Err(runtime(format!(
                "{resolved}: no publisher or subscription discovered within {spin_time_s} s, so \
                 its type is unknown (is the topic published? give --type pkg/msg/Type, or a \
                 longer --spin-time)"
            )))
        }
    };
    let publishers = found.map(|t| t.publishers).unwrap_or_default();
    let base = qos::reliable(100);
    let profile = match choice {
        QosChoice::Reliable => base,
        QosChoice::BestEffort => base.reliability(Reliability::BestEffort),
        QosChoice::Auto => {
            let reliable = publishers.iter().all(|p| p.reliable);
            let latched = !publishers.is_empty() && publishers.iter().all(|p| p.transient_local);
            let mut p = if reliable {
                base
            } else {
                base.reliability(Reliability::BestEffort)
            };
            if latched {
                p = p.durability(Durability::TransientLocal);
            }
            p
        }
    };
    Ok((resolved, type_name, profile))
}

/// Waits up to `timeout` on `ws`, in slices short enough to notice Ctrl-C.
fn wait_slice(ws: &mut WaitSet, until: Option<Instant>) -> Outcome {
    let mut slice = Duration::from_millis(100);
    if let Some(u) = until {
        slice = slice.min(u.saturating_duration_since(Instant::now()));
    }
    ws.wait(slice)
        .map(|_| ())
        .map_err(|e| runtime(format!("waiting for data: {e}")))
}

struct EchoTopic<'a> {
    node: &'a Node,
    topic: &'a str,
    qos: QosProfile,
    e: &'a Echo,
    shutdown: &'a Shutdown,
}

impl TypeVisitor for EchoTopic<'_> {
    type Output = Outcome;

    fn visit<T: RosMessage>(self) -> Outcome {
        let mut sub = self
            .node
            .subscription::<T>(self.topic, self.qos)
            .map_err(node_failure)?;
        let mut ws = WaitSet::new().map_err(|e| runtime(format!("wait set: {e}")))?;
        ws.add(&mut sub)
            .map_err(|e| runtime(format!("wait set: {e}")))?;
        let start = Instant::now();
        let deadline = self.e.timeout_s.map(|t| start + Duration::from_secs_f64(t));
        let mut printed: u64 = 0;
        loop {
            while let Some(msg) = sub.take() {
                let text = yaml::message_to_yaml(&msg, self.e.truncate).map_err(runtime)?;
                out(format_args!("{text}---\n"))?;
                printed += 1;
                if self.e.count.is_some_and(|n| printed >= n) {
                    return Ok(());
                }
            }
            if self.shutdown.requested() {
                return Ok(());
            }
            if printed == 0 && deadline.is_some_and(|d| Instant::now() >= d) {
                return Err(runtime(format!(
                    "{}: no message within {} s",
                    self.topic,
                    self.e.timeout_s.unwrap_or_default()
                )));
            }
            wait_slice(&mut ws, deadline.filter(|_| printed == 0))?;
        }
    }
}

struct RateOf<'a> {
    node: &'a Node,
    topic: &'a str,
    qos: QosProfile,
    h: &'a Hz,
    shutdown: &'a Shutdown,
}

impl TypeVisitor for RateOf<'_> {
    type Output = Outcome;

    fn visit<T: RosMessage>(self) -> Outcome {
        let mut sub = self
            .node
            .subscription::<T>(self.topic, self.qos)
            .map_err(node_failure)?;
        let mut ws = WaitSet::new().map_err(|e| runtime(format!("wait set: {e}")))?;
        ws.add(&mut sub)
            .map_err(|e| runtime(format!("wait set: {e}")))?;
        let clock = Instant::now();
        let end = self
            .h
            .duration_s
            .map(|d| clock + Duration::from_secs_f64(d));
        let mut window = RateWindow::new(self.h.window);
        let mut next_report = clock + Duration::from_secs(1);
        let mut last_reported_total = 0;
        loop {
            while let Some((_msg, info)) = sub.take_with_info() {
                // DDS's receive time, when it has one: it does not depend on when this loop
                // takes the sample.
                let now_s = clock.elapsed().as_secs_f64();
                let t = info
                    .received_timestamp()
                    .map(|t| t.to_nanos())
                    .filter(|&ns| ns > 0)
                    .map(|ns| ns as f64 * 1e-9)
                    .unwrap_or_else(|| now_s + wall_offset_s(clock));
                window.add(t);
            }
            let now = Instant::now();
            let finished = self.shutdown.requested() || end.is_some_and(|e| now >= e);
            if now >= next_report || finished {
                next_report += Duration::from_secs(1);
                if window.total() > last_reported_total {
                    if let Some(s) = window.stats() {
                        out(format_args!("{s}\n"))?;
                    }
                    last_reported_total = window.total();
                }
            }
            if finished {
                if end.is_some() && window.stats().is_none() {
                    return Err(runtime(format!(
                        "{}: fewer than 2 messages in {} s",
                        self.topic,
                        self.h.duration_s.unwrap_or_default()
                    )));
                }
                return Ok(());
            }
            let until = end.map_or(next_report, |e| e.min(next_report));
            wait_slice(&mut ws, Some(until))?;
        }
    }
}

/// Wall time minus the elapsed time of `clock`, s: puts `Instant`-based times on the same
/// scale as DDS's receive timestamps (wall clock), should a sample come without one.
fn wall_offset_s(clock: Instant) -> f64 {
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    wall - clock.elapsed().as_secs_f64()
}

/// `topic pub`'s message as a `T`, within its bounds.
fn message_of<T: RosMessage>(p: &Pub) -> Result<T, Failure> {
    let msg: T = yaml::message_from_yaml(&p.yaml).map_err(Failure::Usage)?;
    msg.check_bounds()
        .map_err(|e| Failure::Usage(format!("{}: {e}", T::type_name())))?;
    Ok(msg)
}

/// Checks `topic pub`'s message without DDS.
struct CheckMessage<'a>(&'a Pub);

impl TypeVisitor for CheckMessage<'_> {
    type Output = Outcome;

    fn visit<T: RosMessage>(self) -> Outcome {
        message_of::<T>(self.0).map(|_| ())
    }
}

struct Publish<'a> {
    node: &'a Node,
    p: &'a Pub,
    shutdown: &'a Shutdown,
}

impl TypeVisitor for Publish<'_> {
    type Output = Outcome;

    fn visit<T: RosMessage>(self) -> Outcome {
        let p = self.p;
        let msg: T = message_of(p)?;
        let profile = match p.qos {
            QosChoice::BestEffort => qos::reliable(10).reliability(Reliability::BestEffort),
            QosChoice::Auto | QosChoice::Reliable => qos::ros_default(),
        };
        let publisher = self
            .node
            .publisher::<T>(&p.topic, profile)
            .map_err(node_failure)?;
        let topic = publisher.topic().to_string();
        if p.wait_matching > 0 {
            let mut said = false;
            loop {
                let n = self
                    .node
                    .discovered_subscriptions(&topic)
                    .map_err(|e| Failure::Usage(e.to_string()))?;
                if n >= p.wait_matching {
                    break;
                }
                if !said {
                    out(format_args!(
                        "Waiting for at least {} matching subscription(s)...\n",
                        p.wait_matching
                    ))?;
                    said = true;
                }
                if self.shutdown.requested() {
                    return Ok(());
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        let text = serde_json::to_string(&msg).unwrap_or_default();
        out(format_args!("publisher: beginning loop\n"))?;
        let period = Duration::from_secs_f64(1.0 / p.rate_hz);
        let mut next = Instant::now();
        let mut sent: u64 = 0;
        while !self.shutdown.requested() {
            sent += 1;
            out(format_args!(
                "publishing #{sent}: {} {text}\n",
                T::type_name()
            ))?;
            publisher
                .publish(msg.clone())
                .map_err(|e| runtime(e.to_string()))?;
            if p.times.is_some_and(|n| sent >= n) {
                break;
            }
            next += period;
            while !self.shutdown.requested() && Instant::now() < next {
                std::thread::sleep(
                    next.saturating_duration_since(Instant::now())
                        .min(Duration::from_millis(50)),
                );
            }
        }
        // Reliable readers may still ask for a repeat: stay a moment.
        let stay = Instant::now() + Duration::from_secs_f64(p.keep_alive_s);
        while !self.shutdown.requested() && Instant::now() < stay {
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(())
    }
}

/// `param list|get|set|describe` through the node's parameter services.
fn param(node: &Node, p: &Param) -> Outcome {
    let target = if p.node.starts_with('/') {
        p.node.clone()
    } else {
        format!("/{}", p.node)
    };
    // The client sends a request again until answered (one written before discovery has
    // matched the server is lost): the spin time is part of the first call's timeout.
    let client = ParamClient::new(node, &target)
        .map_err(node_failure)?
        .timeout(Duration::from_secs_f64(p.timeout_s.max(p.spin_time_s)));
    let fail = |e: pneumarm_node::ParamClientError| runtime(e.to_string());
    match &p.action {
        ParamAction::List => {
            let result = client.list(&[], 0).map_err(fail)?;
            let mut names = result.names;
            names.sort();
            for n in names {
                out(format_args!("  {n}\n"))?;
            }
        }
        ParamAction::Get(name) => {
            let types = client.get_types(&[name]).map_err(fail)?;
            let values = client.get(&[name]).map_err(fail)?;
            let (Some(t), Some(v)) = (types.first(), values.first()) else {
                return Err(runtime(format!("{target}: no answer for parameter {name}")));
            };
            let kind = param_type_name(*t);
            let mut kind = kind.to_string();
            if let Some(first) = kind.get(..1) {
                kind = format!("{}{}", first.to_uppercase(), &kind[1..]);
            }
            out(format_args!("{kind} value is: {}\n", value_to_text(v)))?;
        }
        ParamAction::Set(name, text) => {
            let value = value_from_text(text).map_err(Failure::Usage)?;
            let results = client.set(&[(name, value)]).map_err(fail)?;
            match results.into_iter().next() {
                Some(Ok(())) => out(format_args!("Set parameter successful\n"))?,
                Some(Err(reason)) => {
                    return Err(runtime(format!("Setting parameter failed: {reason}")))
                }
                None => return Err(runtime(format!("{target}: empty answer to set_parameters"))),
            }
        }
        ParamAction::Describe(name) => {
            let descriptors = client.describe(&[name]).map_err(fail)?;
            let types = client.get_types(&[name]).map_err(fail)?;
            for (d, t) in descriptors.into_iter().zip(types) {
                let kind = param_type_name(t);
                out(format_args!(
                    "Parameter name: {}\n  Type: {kind}\n  Description: {}\n  Constraints:\n    \
                     Read only: {}\n",
                    d.name, d.description, d.read_only
                ))?;
            }
        }
    }
    Ok(())
}
