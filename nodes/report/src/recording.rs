//! The recorded signals the report needs, decoded from CDR into plain time series.
//!
//! Times are header stamps (the time of the plant state a message was computed from, see
//! docs/TOPICS.md), in seconds relative to [`Recording::t0`]; raw stamps are kept in integer
//! nanoseconds where the deadline analysis needs them exact.

use std::collections::BTreeMap;

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::PoseStamped;
use pneumarm_interfaces::pneumarm_msgs::{AirSupply, ChamberPressures, ImpedanceState, TaskPhase};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::{from_cdr, RosMessage};

use crate::bag::RawMessage;
use crate::ReportError;

/// Topic names the report reads (docs/TOPICS.md).
pub mod topics {
    use pneumarm_description::Side;
    use pneumarm_interfaces::topics as table;

    /// Left arm's impedance controller state.
    pub const LEFT_IMPEDANCE_STATE: &str = table::IMPEDANCE_STATE.name(Side::Left);
    /// Right arm's impedance controller state.
    pub const RIGHT_IMPEDANCE_STATE: &str = table::IMPEDANCE_STATE.name(Side::Right);
    /// Measured chamber pressures.
    pub const CHAMBER_PRESSURES: &str = table::CHAMBER_PRESSURES.name();
    /// The bridge's chamber set points.
    pub const PRESSURE_SETPOINTS: &str = table::PRESSURE_SETPOINTS.name();
    /// The ball's pose in base_link.
    pub const BALL_POSE: &str = table::BALL_POSE.name();
    /// The task sequencer's phase.
    pub const TASK_PHASE: &str = table::TASK_PHASE.name();
    /// The plant's joint states: one per plant state, stamped with its time.
    pub const JOINT_STATES: &str = table::JOINT_STATES.name();
    /// The air supply: pressure, air drawn since the start (absent from older bags).
    pub const AIR_SUPPLY: &str = table::AIR_SUPPLY.name();
    /// The simulated clock.
    pub const CLOCK: &str = table::CLOCK.name();
    /// Every topic above.
    pub const ALL: [&str; 9] = [
        LEFT_IMPEDANCE_STATE,
        RIGHT_IMPEDANCE_STATE,
        CHAMBER_PRESSURES,
        PRESSURE_SETPOINTS,
        BALL_POSE,
        TASK_PHASE,
        JOINT_STATES,
        AIR_SUPPLY,
        CLOCK,
    ];
}

/// Which arm (the suite's one left/right type).
pub use pneumarm_description::Side;

/// One arm's impedance controller states over time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ArmSeries {
    /// Stamp, s since [`Recording::t0`].
    pub t: Vec<f64>,
    /// Measured hand pose y (m, rotation vector rad), base frame.
    pub y: Vec<[f64; 6]>,
    /// Impedance model pose y_m (m, rad).
    pub y_m: Vec<[f64; 6]>,
    /// Measured wrench in the base frame (N, N·m): the hand's push on its environment.
    pub force: Vec<[f64; 6]>,
    /// Reference wrench F* (N, N·m).
    pub force_ref: Vec<[f64; 6]>,
    /// Compliant axes (the paper's non-'*' entries), from the last message.
    pub impedance_axis: [bool; 6],
}

/// One segment of constant task phase.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSegment {
    /// `TaskPhase` constant.
    pub phase: u8,
    /// The sequencer's label (or the constant's name when the label is empty).
    pub label: String,
    /// Start, s since t0.
    pub start: f64,
    /// End (the next segment's start, or the last phase message for the last one), s.
    pub end: f64,
}

/// Measured chamber pressures over time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChamberSeries {
    /// Chamber names, in the order of the first message.
    pub names: Vec<String>,
    /// Stamp, s since t0.
    pub t: Vec<f64>,
    /// `pressure_pa[k][i]`: absolute pressure of chamber `names[i]` at `t[k]`, Pa (NaN when a
    /// message lacks that chamber).
    pub pressure_pa: Vec<Vec<f64>>,
}

/// The air supply as one `/air_supply` message gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirSupplyRecord {
    /// Stamp, s since t0.
    pub t: f64,
    /// Supply pressure, absolute, Pa.
    pub supply_pressure_pa: f64,
    /// Air drawn from the supply since the plant's start, normal litres (DIN 1343).
    pub consumed_normal_litres: f64,
    /// Mean flow over the plant's last publication period, normal litres per minute.
    pub flow_normal_litres_per_min: f64,
}

/// A stamped message's header stamp and its log time, for the deadline analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StampRecord {
    /// Header stamp, ns (absolute, as recorded).
    pub stamp_ns: i64,
    /// Position in the log-time order of the whole recording (0, 1, …).
    pub order: usize,
}

/// Everything the report reads from a bag.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// The time origin, s (absolute stamp): the earliest header stamp of any message read.
    pub t0: f64,
    /// Impedance states, `[left, right]`.
    pub arms: [ArmSeries; 2],
    /// Task phase segments in time order.
    pub phases: Vec<PhaseSegment>,
    /// Measured chamber pressures.
    pub chambers: ChamberSeries,
    /// Ball centre (m, base_link) with its stamp (s since t0).
    pub ball: Vec<(f64, [f64; 3])>,
    /// `/pressure_setpoints` stamps, in log order.
    pub setpoints: Vec<StampRecord>,
    /// `/joint_states` stamps (one per plant state), in log order.
    pub plant_states: Vec<StampRecord>,
    /// The last `/air_supply` message (latest stamp); `None` if the bag has none.
    pub air_supply: Option<AirSupplyRecord>,
    /// `/clock` values, ns (absolute), in log order.
    pub clock_ns: Vec<i64>,
    /// Messages read per topic.
    pub counts: BTreeMap<String, usize>,
}

/// Stamp in ns.
pub fn stamp_ns(t: &Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

fn decode<T: RosMessage>(m: &RawMessage) -> Result<T, ReportError> {
    if !m.type_name.is_empty() && m.type_name != T::type_name() {
        return Err(ReportError::Bag(format!(
            "topic {} has type {}, expected {}",
            m.topic,
            m.type_name,
            T::type_name()
        )));
    }
    from_cdr::<T>(&m.data).map_err(|e| ReportError::Bag(format!("topic {}: {e}", m.topic)))
}

/// The name of a `TaskPhase` constant, lower case.
pub fn phase_name(phase: u8) -> &'static str {
    match phase {
        TaskPhase::IDLE => "idle",
        TaskPhase::APPROACH => "approach",
        TaskPhase::GRASP => "grasp",
        TaskPhase::LIFT => "lift",
        TaskPhase::LOWER => "lower",
        TaskPhase::RELEASE => "release",
        TaskPhase::RETRACT => "retract",
        TaskPhase::DONE => "done",
        _ => "unknown",
    }
}

impl Recording {
    /// Decodes the messages (in log-time order, as [`crate::bag::read_messages`] returns
    /// them). Topics the report does not use are ignored.
    pub fn from_messages(messages: &[RawMessage]) -> Result<Self, ReportError> {
        // Absolute stamps first (ns), shifted to t0 at the end.
        let mut arms: [Vec<(i64, ImpedanceState)>; 2] = [Vec::new(), Vec::new()];
        let mut phases: Vec<(i64, TaskPhase)> = Vec::new();
        let mut chambers: Vec<(i64, ChamberPressures)> = Vec::new();
        let mut ball: Vec<(i64, [f64; 3])> = Vec::new();
        // The first stamp and the last message (latest stamp; the later one of equal stamps).
        let mut air: Option<(i64, i64, AirSupply)> = None;
        let mut rec = Recording::default();
        for (order, m) in messages.iter().enumerate() {
            let topic = m.topic.as_str();
            if !topics::ALL.contains(&topic) {
                continue;
            }
            *rec.counts.entry(m.topic.clone()).or_insert(0) += 1;
            match topic {
                topics::LEFT_IMPEDANCE_STATE | topics::RIGHT_IMPEDANCE_STATE => {
                    let s: ImpedanceState = decode(m)?;
                    let i = usize::from(topic == topics::RIGHT_IMPEDANCE_STATE);
                    arms[i].push((stamp_ns(&s.header.stamp), s));
                }
                topics::TASK_PHASE => {
                    let p: TaskPhase = decode(m)?;
                    phases.push((stamp_ns(&p.header.stamp), p));
                }
                topics::CHAMBER_PRESSURES => {
                    let c: ChamberPressures = decode(m)?;
                    chambers.push((stamp_ns(&c.header.stamp), c));
                }
                topics::PRESSURE_SETPOINTS => {
                    let c: ChamberPressures = decode(m)?;
                    rec.setpoints.push(StampRecord {
                        stamp_ns: stamp_ns(&c.header.stamp),
                        order,
                    });
                }
                topics::JOINT_STATES => {
                    let j: JointState = decode(m)?;
                    rec.plant_states.push(StampRecord {
                        stamp_ns: stamp_ns(&j.header.stamp),
                        order,
                    });
                }
                topics::BALL_POSE => {
                    let p: PoseStamped = decode(m)?;
                    let q = &p.pose.position;
                    ball.push((stamp_ns(&p.header.stamp), [q.x, q.y, q.z]));
                }
                topics::CLOCK => {
                    let c: Clock = decode(m)?;
                    rec.clock_ns.push(stamp_ns(&c.clock));
                }
                topics::AIR_SUPPLY => {
                    let a: AirSupply = decode(m)?;
                    let t = stamp_ns(&a.header.stamp);
                    match &mut air {
                        Some((first, last, _)) if t < *last => *first = (*first).min(t),
                        Some((first, _, _)) => air = Some(((*first).min(t), t, a)),
                        None => air = Some((t, t, a)),
                    }
                }
                _ => {}
            }
        }
        for a in &mut arms {
            a.sort_by_key(|(t, _)| *t);
        }
        phases.sort_by_key(|(t, _)| *t);
        chambers.sort_by_key(|(t, _)| *t);
        ball.sort_by_key(|(t, _)| *t);

        // t0: the earliest stamp of anything used.
        let mut t0 = i64::MAX;
        let firsts = [
            arms[0].first().map(|x| x.0),
            arms[1].first().map(|x| x.0),
            phases.first().map(|x| x.0),
            chambers.first().map(|x| x.0),
            ball.first().map(|x| x.0),
            rec.setpoints.iter().map(|s| s.stamp_ns).min(),
            rec.plant_states.iter().map(|s| s.stamp_ns).min(),
            air.as_ref().map(|a| a.0),
        ];
        for t in firsts.into_iter().flatten() {
            t0 = t0.min(t);
        }
        if t0 == i64::MAX {
            t0 = 0;
        }
        // Divided, not multiplied by 1e-9: whole and half seconds come out exact.
        let rel = |t: i64| (t - t0) as f64 / 1e9;
        rec.t0 = t0 as f64 / 1e9;

        for (i, arm) in arms.iter().enumerate() {
            let s = &mut rec.arms[i];
            for (t, m) in arm {
                s.t.push(rel(*t));
                s.y.push(m.y);
                s.y_m.push(m.y_m);
                s.force.push(m.force);
                s.force_ref.push(m.force_ref);
                s.impedance_axis = m.impedance_axis;
            }
        }

        rec.phases = phase_segments(&phases, rel);

        if let Some((_, first)) = chambers.first() {
            rec.chambers.names = first.name.clone();
        }
        for (t, c) in &chambers {
            let mut row = vec![f64::NAN; rec.chambers.names.len()];
            for (name, p) in c.name.iter().zip(&c.pressure_pa) {
                if let Some(i) = rec.chambers.names.iter().position(|n| n == name) {
                    row[i] = *p;
                }
            }
            rec.chambers.t.push(rel(*t));
            rec.chambers.pressure_pa.push(row);
        }
        rec.ball = ball.iter().map(|(t, p)| (rel(*t), *p)).collect();
        rec.air_supply = air.map(|(_, t, a)| AirSupplyRecord {
            t: rel(t),
            supply_pressure_pa: a.supply_pressure_pa,
            consumed_normal_litres: a.consumed_normal_litres,
            flow_normal_litres_per_min: a.flow_normal_litres_per_min,
        });
        Ok(rec)
    }

    /// The phase in force at `t` (s since t0): the last segment started at or before `t`.
    pub fn phase_at(&self, t: f64) -> Option<u8> {
        let i = self.phases.partition_point(|s| s.start <= t);
        if i == 0 {
            None
        } else {
            Some(self.phases[i - 1].phase)
        }
    }

    /// The last stamp of anything in the recording, s since t0.
    pub fn end_time(&self) -> f64 {
        let mut end: f64 = 0.0;
        for a in &self.arms {
            end = end.max(a.t.last().copied().unwrap_or(0.0));
        }
        end = end.max(self.chambers.t.last().copied().unwrap_or(0.0));
        end = end.max(self.ball.last().map(|b| b.0).unwrap_or(0.0));
        end = end.max(self.phases.last().map(|p| p.end).unwrap_or(0.0));
        end = end.max(self.air_supply.map(|a| a.t).unwrap_or(0.0));
        end
    }
}

/// Groups phase messages into segments of constant phase. The first segment starts at its
/// first message. A later segment starts at the sequencer's `phase_start` when that lies
/// between the previous segment's start and the segment's first message (the sequencer's own
/// account), else at that first message's stamp.
fn phase_segments(phases: &[(i64, TaskPhase)], rel: impl Fn(i64) -> f64) -> Vec<PhaseSegment> {
    let mut segments: Vec<PhaseSegment> = Vec::new();
    let mut prev_start = i64::MIN;
    for (t, p) in phases {
        if segments.last().is_some_and(|s| s.phase == p.phase) {
            continue;
        }
        let claimed = stamp_ns(&p.phase_start);
        let start = if !segments.is_empty() && claimed >= prev_start && claimed <= *t {
            claimed
        } else {
            *t
        };
        prev_start = start;
        if let Some(last) = segments.last_mut() {
            last.end = rel(start);
        }
        let label = if p.label.is_empty() {
            phase_name(p.phase).to_string()
        } else {
            p.label.clone()
        };
        segments.push(PhaseSegment {
            phase: p.phase,
            label,
            start: rel(start),
            end: rel(start),
        });
    }
    if let (Some(last), Some((t, _))) = (segments.last_mut(), phases.last()) {
        last.end = rel(*t).max(last.start);
    }
    segments
}
