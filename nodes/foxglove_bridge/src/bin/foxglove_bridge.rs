//! `foxglove_bridge`: the suite's ROS 2 graph live in Foxglove or Lichtblick, over the
//! Foxglove WebSocket protocol (`ws://127.0.0.1:8765` by default). See `--help`.
//!
//! Every half second it looks at the graph (DDS discovery, as `ros2 topic list`): each topic
//! with a publisher and a type of `msgs/` is advertised as a `cdr` channel with its `ros2msg`
//! schema; a topic whose publishers are gone is withdrawn. It subscribes in DDS only to the
//! topics some Foxglove client has subscribed to, and forwards each sample's CDR bytes as
//! they came (no decoding). Under `use_sim_time` it follows `/clock`, sends it as the
//! protocol's Time, and stamps the messages with it; it subscribes to nothing else before
//! the first `/clock`, so that a lock-step plant waiting for its subscribers
//! (`--await-subscribers`) never counts the bridge's reader of `/joint_states`.

use std::collections::{BTreeMap, BTreeSet};
use std::net::{IpAddr, SocketAddr, TcpListener};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pneumarm_foxglove::server::{self, lock};
use pneumarm_foxglove::{Hub, DEFAULT_PORT};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::topics as table;
use pneumarm_interfaces::{from_cdr, type_info};
use pneumarm_node::graph::{GraphTopic, GraphWatcher};
use pneumarm_node::qos;
use pneumarm_node::raw::RawSubscription;
use pneumarm_node::ros2_client::qos::{History, QosProfile};
use pneumarm_node::{Node, RosArgs, Shutdown, WaitSet};

const NODE_NAME: &str = "foxglove_bridge";

const USAGE: &str = "\
usage: foxglove_bridge [--port PORT] [--address ADDR] [--ros-args ...]

Serves the ROS 2 graph to Foxglove or Lichtblick over the Foxglove WebSocket protocol
(foxglove.websocket.v1): open ws://ADDR:PORT in Foxglove (\"Open connection\", \"Foxglove
WebSocket\"). Every topic of a known type (msgs/) is advertised with its ros2msg schema and
cdr encoding; the topics a client subscribes to are subscribed in DDS and their samples
forwarded as they came.

  --port PORT       TCP port (default 8765; 0: any free port, logged)
  --address ADDR    the address to listen on (default 127.0.0.1, this host only; 0.0.0.0
                    serves every interface)
  --ros-args ...    -r __node:=, -p use_sim_time:=true (follow /clock and send it as the
                    protocol's time), --log-level LEVEL
";

/// How often the graph is looked at for new and vanished topics.
const GRAPH_PERIOD: Duration = Duration::from_millis(500);

/// Keep-last depth of a volatile topic's reader: the samples between two wake-ups.
const DEPTH: usize = 100;

struct OwnArgs {
    address: IpAddr,
    port: u16,
    help: bool,
}

fn parse(args: &[String]) -> Result<OwnArgs, String> {
    let mut o = OwnArgs {
        address: IpAddr::from([127, 0, 0, 1]),
        port: DEFAULT_PORT,
        help: false,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--port" => {
                let v = it.next().ok_or("--port needs a number")?;
                o.port = v
                    .parse()
                    .map_err(|_| format!("--port {v:?}: expected 0..65535"))?;
            }
            "--address" => {
                let v = it.next().ok_or("--address needs an IP address")?;
                o.address = v
                    .parse()
                    .map_err(|_| format!("--address {v:?}: expected an IP address"))?;
            }
            "-h" | "--help" => o.help = true,
            other => return Err(format!("unknown argument {other:?} (see --help)")),
        }
    }
    Ok(o)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("{NODE_NAME}: error: {message}");
            ExitCode::from(code)
        }
    }
}

type Failure = (u8, String);

/// The DDS reader QoS for a topic: what its publishers offer, as far as matching goes
/// (transient local for latched topics, so that the last sample comes); best effort
/// otherwise, so that a viewer never adds acknowledgements or repeats to the writers of the
/// control loop.
fn reader_qos(t: &GraphTopic) -> QosProfile {
    if t.name == table::CLOCK.name() {
        qos::clock()
    } else if is_latched(t) {
        qos::transient_local_latched()
    } else {
        qos::sensor_data().history(History::KeepLast { depth: DEPTH })
    }
}

/// Whether a topic is latched: a publisher offers transient local durability.
fn is_latched(t: &GraphTopic) -> bool {
    t.publishers.iter().any(|p| p.transient_local)
}

fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn run() -> Result<(), Failure> {
    let args = RosArgs::from_env().map_err(|e| (2, e.to_string()))?;
    let own = parse(&args.node_args).map_err(|e| (2, e))?;
    if own.help {
        print!("{USAGE}");
        return Ok(());
    }
    let shutdown = Shutdown::install().map_err(|e| (1, format!("signal handlers: {e}")))?;
    pneumarm_node::logging::init(args.node_name(NODE_NAME), &args.log_levels);
    let node = Node::builder(NODE_NAME)
        .args(args)
        .build()
        .map_err(|e| (2, e.to_string()))?;
    let sim = node.use_sim_time();
    let addr = SocketAddr::new(own.address, own.port);
    let listener = TcpListener::bind(addr).map_err(|e| (1, format!("listen on {addr}: {e}")))?;
    let local = listener.local_addr().map_err(|e| (1, e.to_string()))?;
    let hub = Arc::new(Mutex::new(Hub::new(
        &node.fully_qualified_name(),
        sim,
        &wall_ns().to_string(),
    )));
    let stop = Arc::new(AtomicBool::new(false));
    let listen = server::spawn(listener, hub.clone(), stop.clone())
        .map_err(|e| (1, format!("server thread: {e}")))?;
    log::info!(
        "{} on {}; Foxglove WebSocket server on ws://{local} ({} time)",
        node.fully_qualified_name(),
        node.dds_config(),
        if sim { "simulated" } else { "wall" },
    );

    let result = bridge(&node, &hub, sim, &shutdown);
    stop.store(true, Ordering::Relaxed);
    let _ = listen.join();
    result
}

/// One DDS reader of an advertised topic.
struct Reader<'n> {
    sub: RawSubscription<'n>,
    channel: u32,
    /// A transient local topic: its newest message is kept for later subscribers.
    latched: bool,
}

fn bridge(node: &Node, hub: &Mutex<Hub>, sim: bool, shutdown: &Shutdown) -> Result<(), Failure> {
    let mut graph = GraphWatcher::new(node).map_err(|e| (1, e.to_string()))?;
    // The topics seen on the graph, with their types' channel.
    let mut topics: BTreeMap<String, (GraphTopic, u32)> = BTreeMap::new();
    let mut readers: BTreeMap<String, Reader<'_>> = BTreeMap::new();
    // Under simulated time /clock is always read (its reader is not forwarded unless wanted).
    let mut clock = if sim {
        Some(
            node.raw_subscription(table::CLOCK.name(), &table::CLOCK.type_name(), qos::clock())
                .map_err(|e| (1, e.to_string()))?,
        )
    } else {
        None
    };
    let mut latest_clock_ns: u64 = 0;
    let mut last_graph: Option<Instant> = None;
    let mut waitset = WaitSet::new().map_err(|e| (1, format!("wait set: {e}")))?;
    if let Some(c) = clock.as_mut() {
        waitset
            .add_raw(c)
            .map_err(|e| (1, format!("wait set: {e}")))?;
    }
    let mut forwarded: u64 = 0;
    while !shutdown.requested() {
        if last_graph.is_none_or(|t| t.elapsed() >= GRAPH_PERIOD) {
            last_graph = Some(Instant::now());
            graph.update();
            update_channels(&graph, &mut topics, &mut readers, hub);
        }

        // The readers follow what the clients want.
        let wanted: BTreeSet<u32> = if sim && latest_clock_ns == 0 {
            BTreeSet::new()
        } else {
            lock(hub).wanted()
        };
        let before = readers.len();
        readers.retain(|name, r| {
            let keep = wanted.contains(&r.channel);
            if !keep {
                log::info!("unsubscribed from {name}");
                if r.latched {
                    lock(hub).forget_latched(r.channel);
                }
            }
            keep
        });
        let mut changed = readers.len() != before;
        for (name, (t, channel)) in &topics {
            if !wanted.contains(channel)
                || readers.contains_key(name)
                || name == table::CLOCK.name() && sim
            {
                continue;
            }
            let ty = &t.types[0];
            match node.raw_subscription(name, ty, reader_qos(t)) {
                Ok(sub) => {
                    let latched = is_latched(t);
                    log::info!(
                        "subscribed to {name} ({ty}{})",
                        if latched { ", transient local" } else { "" }
                    );
                    readers.insert(
                        name.clone(),
                        Reader {
                            sub,
                            channel: *channel,
                            latched,
                        },
                    );
                    changed = true;
                }
                Err(e) => log::warn!("cannot subscribe to {name}: {e}"),
            }
        }
        if changed {
            // A fresh wait set for the readers there are now.
            waitset = WaitSet::new().map_err(|e| (1, format!("wait set: {e}")))?;
            if let Some(c) = clock.as_mut() {
                waitset
                    .add_raw(c)
                    .map_err(|e| (1, format!("wait set: {e}")))?;
            }
            for r in readers.values_mut() {
                waitset
                    .add_raw(&mut r.sub)
                    .map_err(|e| (1, format!("wait set: {e}")))?;
            }
        }

        // Forward what came, /clock first so that the others get its newest time.
        if let Some(c) = clock.as_mut() {
            let clock_channel = topics
                .get(table::CLOCK.name())
                .map(|(_, ch)| *ch)
                .filter(|ch| wanted.contains(ch));
            while let Some(s) = c.take() {
                let Ok(msg) = from_cdr::<Clock>(&s.cdr) else {
                    continue;
                };
                let ns = pneumarm_node::time::nanos_from_time(&msg.clock).max(0) as u64;
                latest_clock_ns = latest_clock_ns.max(ns);
                let mut h = lock(hub);
                h.publish_time(latest_clock_ns);
                if let Some(ch) = clock_channel {
                    h.publish(ch, ns, &s.cdr);
                    forwarded += 1;
                }
            }
        }
        for r in readers.values_mut() {
            let mut h = None;
            while let Some(s) = r.sub.take() {
                let ts = if sim { latest_clock_ns } else { wall_ns() };
                let h = h.get_or_insert_with(|| lock(hub));
                if r.latched {
                    h.publish_latched(r.channel, ts, &s.cdr);
                } else {
                    h.publish(r.channel, ts, &s.cdr);
                }
                forwarded += 1;
            }
        }

        let timeout = if readers.is_empty() && clock.is_none() {
            Duration::from_millis(50)
        } else {
            Duration::from_millis(20)
        };
        waitset
            .wait(timeout)
            .map_err(|e| (1, format!("wait: {e}")))?;
    }
    log::info!("stopped: {forwarded} messages forwarded");
    drop(readers);
    drop(clock);
    Ok(())
}

/// Advertises the topics new on the graph and withdraws those whose publishers are gone.
fn update_channels<'n>(
    graph: &GraphWatcher<'_>,
    topics: &mut BTreeMap<String, (GraphTopic, u32)>,
    readers: &mut BTreeMap<String, Reader<'n>>,
    hub: &Mutex<Hub>,
) {
    let now: BTreeMap<String, GraphTopic> = graph
        .topics()
        .into_iter()
        .filter(|t| !t.publishers.is_empty())
        .map(|t| (t.name.clone(), t))
        .collect();
    let mut h = lock(hub);
    topics.retain(|name, (_, channel)| {
        let keep = now.contains_key(name);
        if !keep {
            log::info!("{name}: no publisher any more; withdrawn");
            h.remove_channel(*channel);
            readers.remove(name);
        }
        keep
    });
    for (name, t) in now {
        // One type per topic (two would be a broken graph); a type of msgs/ only, for the
        // schema.
        let [ty] = t.types.as_slice() else {
            continue;
        };
        let Some(info) = type_info(ty) else {
            if !topics.contains_key(&name) {
                log::debug!("{name}: type {ty} unknown, not advertised");
            }
            continue;
        };
        match topics.get_mut(&name) {
            Some((known, _)) => *known = t,
            None => {
                let channel = h.add_channel(&name, info.type_name, info.schema);
                log::info!("advertised {name} ({ty}) as channel {channel}");
                topics.insert(name, (t, channel));
            }
        }
    }
}
