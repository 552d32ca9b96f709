//! The recorded topics (docs/TOPICS.md) and one subscription per topic that writes what it
//! receives into the bag, counting what it can tell was lost.

use std::collections::{HashMap, VecDeque};
use std::marker::PhantomData;

use byteorder::LittleEndian;

use pneumarm_description::Side;
use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{
    AirSupply, BridgeState, ChamberPressures, ImpedanceReference, ImpedanceState, PressureCommand,
    SacState, TaskPhase,
};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_interfaces::topics as table;
use pneumarm_interfaces::{from_cdr, to_cdr, RosMessage};
use pneumarm_node::raw::RawSubscription;
use pneumarm_node::ros2_client::qos::{History, QosProfile};
use pneumarm_node::{qos, Node, NodeError, WaitSet};
use pneumarm_recorder::{BagWriter, OfferedQos, Reliability, Stamped, TopicId, TopicSpec};
use serde_json::{json, Value};

/// The QoS class of a topic in the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosClass {
    /// Reliable, volatile, keep last 10.
    Default,
    /// Reliable, transient local, keep last 1.
    Latched,
    /// Best effort, volatile, keep last 1.
    Clock,
}

impl QosClass {
    /// The topic table's QoS of the class.
    #[cfg(test)]
    pub fn qos(self) -> table::TopicQos {
        match self {
            QosClass::Default => table::TopicQos::DEFAULT,
            QosClass::Latched => table::TopicQos::LATCHED,
            QosClass::Clock => table::TopicQos::CLOCK,
        }
    }

    /// What the publishers offer (stored in the bag).
    pub fn offered(self) -> OfferedQos {
        match self {
            QosClass::Default => OfferedQos::ros_default(),
            QosClass::Latched => OfferedQos::latched(),
            QosClass::Clock => OfferedQos::clock(),
        }
    }

    /// What the recorder asks for: compatible with the publishers (reliable where they are,
    /// transient local for latched topics), with a deep queue so nothing is overwritten.
    pub fn subscription(self, depth: usize) -> QosProfile {
        let history = History::KeepLast { depth };
        match self {
            QosClass::Default => qos::reliable(depth),
            QosClass::Latched => qos::transient_local_latched().history(history),
            QosClass::Clock => qos::clock().history(history),
        }
    }
}

/// The ROS type of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Clock,
    JointState,
    Wrench,
    ChamberPressures,
    AirSupply,
    Pose,
    Tf,
    Description,
    ImpedanceReference,
    TaskPhase,
    ImpedanceState,
    PressureCommand,
    SacState,
    BridgeState,
}

/// Every recorded topic of the topic table (`pneumarm_interfaces::topics`, docs/TOPICS.md):
/// name, type, QoS class (a test checks them against the table). Not `/diagnostics`, nor
/// `/emergency_stop`.
pub const TOPICS: &[(&str, Kind, QosClass)] = &[
    (table::CLOCK.name(), Kind::Clock, QosClass::Clock),
    (
        table::JOINT_STATES.name(),
        Kind::JointState,
        QosClass::Default,
    ),
    (
        table::WRENCH.name(Side::Left),
        Kind::Wrench,
        QosClass::Default,
    ),
    (
        table::WRENCH.name(Side::Right),
        Kind::Wrench,
        QosClass::Default,
    ),
    (
        table::CHAMBER_PRESSURES.name(),
        Kind::ChamberPressures,
        QosClass::Default,
    ),
    (table::AIR_SUPPLY.name(), Kind::AirSupply, QosClass::Default),
    (table::BALL_POSE.name(), Kind::Pose, QosClass::Default),
    (table::TF.name(), Kind::Tf, QosClass::Default),
    (table::TF_STATIC.name(), Kind::Tf, QosClass::Latched),
    (
        table::ROBOT_DESCRIPTION.name(),
        Kind::Description,
        QosClass::Latched,
    ),
    (
        table::IMPEDANCE_REFERENCE.name(Side::Left),
        Kind::ImpedanceReference,
        QosClass::Default,
    ),
    (
        table::IMPEDANCE_REFERENCE.name(Side::Right),
        Kind::ImpedanceReference,
        QosClass::Default,
    ),
    (table::TASK_PHASE.name(), Kind::TaskPhase, QosClass::Default),
    (
        table::IMPEDANCE_STATE.name(Side::Left),
        Kind::ImpedanceState,
        QosClass::Default,
    ),
    (
        table::IMPEDANCE_STATE.name(Side::Right),
        Kind::ImpedanceState,
        QosClass::Default,
    ),
    (
        table::PRESSURE_COMMAND.name(Side::Left),
        Kind::PressureCommand,
        QosClass::Default,
    ),
    (
        table::PRESSURE_COMMAND.name(Side::Right),
        Kind::PressureCommand,
        QosClass::Default,
    ),
    (
        table::SAC_STATE.name(Side::Left),
        Kind::SacState,
        QosClass::Default,
    ),
    (
        table::SAC_STATE.name(Side::Right),
        Kind::SacState,
        QosClass::Default,
    ),
    (
        table::PRESSURE_SETPOINTS.name(),
        Kind::ChamberPressures,
        QosClass::Default,
    ),
    (
        table::BRIDGE_STATE.name(),
        Kind::BridgeState,
        QosClass::Default,
    ),
];

/// The bag's clock: wall time, or simulated time under `use_sim_time`.
#[derive(Debug, Clone, Default)]
pub struct TimeSource {
    /// Whether log times are simulated time.
    pub sim: bool,
    /// The latest `/clock`, ns (0 before the first).
    pub latest_clock_ns: u64,
    /// The recent `/clock`s as they arrived: (wall time received, ns; the time, ns), oldest
    /// first, at most [`CLOCK_HISTORY`].
    clocks: VecDeque<(u64, u64)>,
}

/// How many `/clock`s [`TimeSource`] remembers: some seconds of a lock-step run, far more
/// than arrive between two takes.
const CLOCK_HISTORY: usize = 4096;

impl TimeSource {
    /// Wall or simulated time.
    pub fn new(sim: bool) -> TimeSource {
        TimeSource {
            sim,
            ..TimeSource::default()
        }
    }

    /// A `/clock` of time `ns` received at wall time `received_ns`.
    fn clock(&mut self, ns: u64, received_ns: Option<u64>) {
        self.latest_clock_ns = ns;
        if let Some(r) = received_ns {
            if self.clocks.len() == CLOCK_HISTORY {
                self.clocks.pop_front();
            }
            self.clocks.push_back((r, ns));
        }
    }

    /// The simulated time when a message arrived at wall time `received_ns`: the newest
    /// `/clock` received before it. So it does not depend on how many messages the recorder
    /// takes at once (it takes `/clock` first); the latest `/clock` when that is not known.
    fn clock_at(&self, received_ns: Option<u64>) -> u64 {
        let Some(r) = received_ns else {
            return self.latest_clock_ns;
        };
        let after = self.clocks.partition_point(|&(at, _)| at <= r);
        match after.checked_sub(1) {
            Some(i) => self.clocks[i].1,
            // Before every remembered one: before the first (time 0), or, once some were
            // forgotten, the oldest remembered.
            None if self.clocks.len() == CLOCK_HISTORY => self.clocks[0].1,
            None => 0,
        }
    }

    /// Log and publish time of a message with stamp `stamp` received at wall time
    /// `received_ns`.
    fn times(&self, stamp: Option<u64>, received_ns: Option<u64>) -> (u64, u64) {
        let log = if self.sim {
            // In lock-step every message of step k is stamped t_k and sim time is t_k while
            // it is computed: the stamp is its receive time on the sim clock, and unlike the
            // latest /clock it does not depend on which reader DDS serves first.
            stamp.unwrap_or_else(|| self.clock_at(received_ns))
        } else {
            received_ns.unwrap_or_else(wall_now_ns)
        };
        (log, stamp.unwrap_or(log))
    }
}

fn wall_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// What one topic's subscription saw.
#[derive(Debug, Clone, Default)]
pub struct Counts {
    /// Messages written into the bag.
    pub recorded: u64,
    /// Sequence numbers skipped between two samples of one publisher: lost on the way or
    /// overwritten in a queue before the recorder took them.
    pub gaps: u64,
    /// Samples that came with a sequence number at or below one already seen.
    pub out_of_order: u64,
    /// Sum over publishers of (first sequence number seen − 1): published before the recorder
    /// matched them (for a latched topic, all but the ones it keeps).
    pub before_first: u64,
    /// Messages that failed to go into the bag.
    pub write_errors: u64,
    /// The newest header stamp received, ns (messages without a stamp: none).
    pub newest_stamp_ns: Option<u64>,
}

/// One recorded (or only followed, for `/clock`) topic.
pub trait Recorded {
    /// The resolved topic name.
    fn topic(&self) -> &str;
    /// Adds the subscription to the wait set.
    fn watch(&mut self, ws: &mut WaitSet) -> std::io::Result<()>;
    /// Takes everything received and writes it into the bag; how many.
    fn drain(&mut self, bag: &mut BagWriter, time: &mut TimeSource) -> u64;
    /// The counts so far.
    fn counts(&self) -> &Counts;
    /// The report entry.
    fn report(&self) -> Value;
}

struct TopicRecorder<'n, T: RosMessage> {
    sub: RawSubscription<'n>,
    /// `None`: followed for the clock only.
    id: Option<TopicId>,
    class: QosClass,
    is_clock: bool,
    /// Per publisher (its GID), the newest sequence number.
    last_seq: HashMap<[u8; 16], i64>,
    counts: Counts,
    undecodable: u64,
    first_write_error: Option<String>,
    _type: PhantomData<fn() -> T>,
}

/// The encapsulation header [`to_cdr`] writes: CDR_LE, options 0.
const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// At most this much padding may follow a body (as `from_cdr` allows).
const MAX_TRAILING_PADDING: usize = 3;

/// Decodes a received sample as `T`, with the checks of `from_cdr`, and says which of its
/// bytes go into the bag: `Some(len)`, its first `len` bytes, for a little-endian sample with
/// encapsulation options 0 (the body as it came, the padding after it cut off: what
/// [`to_cdr`] gives for a message our nodes published, without encoding it again); `None`
/// for any other (big-endian, or flagged options), which is stored as `to_cdr` of the message.
fn decode<T: RosMessage>(raw: &[u8]) -> Result<(T, Option<usize>), String> {
    if raw.len() >= 4 && raw[..4] == CDR_LE_HEADER {
        let body = &raw[4..];
        let (msg, used) =
            cdr_encoding::from_bytes::<T, LittleEndian>(body).map_err(|e| format!("CDR: {e}"))?;
        let trailing = body.len() - used;
        if trailing > MAX_TRAILING_PADDING {
            return Err(format!("{trailing} bytes left over after the message"));
        }
        msg.check_bounds()
            .map_err(|e| format!("bound exceeded: {e}"))?;
        return Ok((msg, Some(4 + used)));
    }
    let msg: T = from_cdr(raw).map_err(|e| e.to_string())?;
    Ok((msg, None))
}

impl<T: RosMessage + Stamped> Recorded for TopicRecorder<'_, T> {
    fn topic(&self) -> &str {
        self.sub.topic()
    }

    fn watch(&mut self, ws: &mut WaitSet) -> std::io::Result<()> {
        ws.add_raw(&mut self.sub)
    }

    fn drain(&mut self, bag: &mut BagWriter, time: &mut TimeSource) -> u64 {
        let mut n = 0;
        while let Some(sample) = self.sub.take() {
            let (msg, stored_len) = match decode::<T>(&sample.cdr) {
                Ok(d) => d,
                Err(reason) => {
                    self.undecodable += 1;
                    if self.undecodable == 1 {
                        log::warn!(
                            "{}: dropped a sample that does not decode as {}: {reason}",
                            self.sub.topic(),
                            T::type_name()
                        );
                    }
                    continue;
                }
            };
            n += 1;
            let seq = sample.sequence;
            match self.last_seq.insert(sample.writer, seq) {
                None => self.counts.before_first += (seq - 1).max(0) as u64,
                Some(last) if seq > last => self.counts.gaps += (seq - last - 1) as u64,
                Some(last) => {
                    self.counts.out_of_order += 1;
                    self.last_seq.insert(sample.writer, last);
                }
            }
            let stamp = msg.stamp_ns();
            if let Some(ns) = stamp {
                self.counts.newest_stamp_ns =
                    Some(self.counts.newest_stamp_ns.map_or(ns, |n| n.max(ns)));
            }
            if self.is_clock {
                if let Some(ns) = stamp {
                    time.clock(ns, sample.received_ns);
                }
            }
            let Some(id) = self.id else { continue };
            let (log, publish) = time.times(stamp, sample.received_ns);
            let result = match stored_len {
                Some(len) => bag
                    .write_cdr(id, log, publish, &sample.cdr[..len])
                    .map_err(|e| e.to_string()),
                None => to_cdr(&msg).map_err(|e| e.to_string()).and_then(|cdr| {
                    bag.write_cdr(id, log, publish, &cdr)
                        .map_err(|e| e.to_string())
                }),
            };
            match result {
                Ok(()) => self.counts.recorded += 1,
                Err(e) => {
                    self.counts.write_errors += 1;
                    if self.first_write_error.is_none() {
                        log::error!("{}: cannot write into the bag: {e}", self.sub.topic());
                        self.first_write_error = Some(e);
                    }
                }
            }
        }
        n
    }

    fn counts(&self) -> &Counts {
        &self.counts
    }

    fn report(&self) -> Value {
        let c = &self.counts;
        json!({
            "topic": self.sub.topic(),
            "type": T::type_name(),
            "recorded": self.id.is_some(),
            "reliable": self.class.offered().reliability == Reliability::Reliable,
            "messages": c.recorded,
            "publishers_seen": self.last_seq.len(),
            "lost_in_gaps": c.gaps,
            "out_of_order": c.out_of_order,
            "before_first": c.before_first,
            "undecodable": self.undecodable,
            "read_errors": self.sub.read_errors(),
            "write_errors": c.write_errors,
            "first_write_error": self.first_write_error,
        })
    }
}

fn make<'n, T: RosMessage + Stamped>(
    node: &'n Node,
    bag: &mut BagWriter,
    name: &str,
    class: QosClass,
    depth: usize,
    record: bool,
) -> Result<Box<dyn Recorded + 'n>, String> {
    let sub = node
        .raw_subscription(name, &T::type_name(), class.subscription(depth))
        .map_err(|e: NodeError| e.to_string())?;
    let id = if record {
        let spec = TopicSpec::of::<T>(sub.topic(), &[class.offered()]);
        Some(bag.add_topic(spec).map_err(|e| e.to_string())?)
    } else {
        None
    };
    Ok(Box::new(TopicRecorder::<T> {
        sub,
        id,
        class,
        is_clock: name == table::CLOCK.name(),
        last_seq: HashMap::new(),
        counts: Counts::default(),
        undecodable: 0,
        first_write_error: None,
        _type: PhantomData,
    }))
}

/// The subscription for a topic of [`TOPICS`]; `record: false` follows `/clock` only.
pub fn subscribe<'n>(
    node: &'n Node,
    bag: &mut BagWriter,
    name: &str,
    kind: Kind,
    class: QosClass,
    depth: usize,
    record: bool,
) -> Result<Box<dyn Recorded + 'n>, String> {
    match kind {
        Kind::Clock => make::<Clock>(node, bag, name, class, depth, record),
        Kind::JointState => make::<JointState>(node, bag, name, class, depth, record),
        Kind::Wrench => make::<WrenchStamped>(node, bag, name, class, depth, record),
        Kind::ChamberPressures => make::<ChamberPressures>(node, bag, name, class, depth, record),
        Kind::AirSupply => make::<AirSupply>(node, bag, name, class, depth, record),
        Kind::Pose => make::<PoseStamped>(node, bag, name, class, depth, record),
        Kind::Tf => make::<TFMessage>(node, bag, name, class, depth, record),
        Kind::Description => make::<RosString>(node, bag, name, class, depth, record),
        Kind::ImpedanceReference => {
            make::<ImpedanceReference>(node, bag, name, class, depth, record)
        }
        Kind::TaskPhase => make::<TaskPhase>(node, bag, name, class, depth, record),
        Kind::ImpedanceState => make::<ImpedanceState>(node, bag, name, class, depth, record),
        Kind::PressureCommand => make::<PressureCommand>(node, bag, name, class, depth, record),
        Kind::SacState => make::<SacState>(node, bag, name, class, depth, record),
        Kind::BridgeState => make::<BridgeState>(node, bag, name, class, depth, record),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An unstamped message is logged at the newest `/clock` received before it, however
    /// late the recorder takes it.
    #[test]
    fn unstamped_messages_are_logged_at_the_clock_when_they_arrived() {
        let mut t = TimeSource::new(true);
        assert_eq!(t.times(None, Some(5)), (0, 0));
        t.clock(0, Some(10));
        t.clock(10_000_000, Some(20));
        t.clock(20_000_000, Some(30));
        assert_eq!(t.times(None, Some(5)), (0, 0));
        assert_eq!(t.times(None, Some(25)), (10_000_000, 10_000_000));
        assert_eq!(t.times(None, Some(30)), (20_000_000, 20_000_000));
        assert_eq!(t.times(None, None), (20_000_000, 20_000_000));
        // A stamp is its own log time.
        assert_eq!(t.times(Some(7), Some(25)), (7, 7));
        for i in 0..CLOCK_HISTORY as u64 {
            t.clock(30_000_000 + i, Some(40 + i));
        }
        assert_eq!(t.times(None, Some(1)), (30_000_000, 30_000_000));
        // Wall time: the receive time.
        let w = TimeSource::new(false);
        assert_eq!(w.times(None, Some(25)), (25, 25));
        assert_eq!(w.times(Some(7), Some(25)), (25, 7));
    }
    use pneumarm_interfaces::diagnostic_msgs::DiagnosticArray;
    use pneumarm_interfaces::std_msgs::Bool;

    fn type_name(kind: Kind) -> String {
        match kind {
            Kind::Clock => Clock::type_name(),
            Kind::JointState => JointState::type_name(),
            Kind::Wrench => WrenchStamped::type_name(),
            Kind::ChamberPressures => ChamberPressures::type_name(),
            Kind::AirSupply => AirSupply::type_name(),
            Kind::Pose => PoseStamped::type_name(),
            Kind::Tf => TFMessage::type_name(),
            Kind::Description => RosString::type_name(),
            Kind::ImpedanceReference => ImpedanceReference::type_name(),
            Kind::TaskPhase => TaskPhase::type_name(),
            Kind::ImpedanceState => ImpedanceState::type_name(),
            Kind::PressureCommand => PressureCommand::type_name(),
            Kind::SacState => SacState::type_name(),
            Kind::BridgeState => BridgeState::type_name(),
        }
    }

    /// Every topic of the table is recorded with the table's type and QoS, in the table's
    /// order, but the two that are not state: `/diagnostics` and `/emergency_stop`.
    #[test]
    fn the_recorded_topics_are_the_tables() {
        let expected: Vec<_> = table::all()
            .into_iter()
            .filter(|t| {
                t.name != table::DIAGNOSTICS.name() && t.name != table::EMERGENCY_STOP.name()
            })
            .collect();
        assert_eq!(TOPICS.len(), expected.len());
        for ((name, kind, class), t) in TOPICS.iter().zip(&expected) {
            assert_eq!(*name, t.name);
            assert_eq!(type_name(*kind), t.type_name, "{name}");
            assert_eq!(class.qos(), t.qos, "{name}");
        }
        assert_eq!(DiagnosticArray::type_name(), table::DIAGNOSTICS.type_name());
        assert_eq!(Bool::type_name(), table::EMERGENCY_STOP.type_name());
    }
}
