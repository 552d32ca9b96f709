//! `recorder`: records the pneumarm topics into a rosbag2 bag (MCAP storage).
//!
//! Subscribes every topic of docs/TOPICS.md (or those of `--topics`) with a QoS that
//! matches its publishers (reliable where they are, best effort for `/clock`, transient
//! local for `/robot_description`), takes each sample's CDR bytes as they came, checks that
//! they decode as the topic's type (what does not is counted and dropped) and writes them
//! with [`BagWriter`], the padding after the body cut off (so a message of our nodes is stored
//! as `to_cdr` gives it; a big-endian one is encoded again with `to_cdr`). On SIGINT or SIGTERM
//! it takes what is left, finishes the file, logs the counts per topic and writes
//! `recorder_report.json` into the bag directory. See `--help`.

#[path = "recorder/config.rs"]
mod config;
#[path = "recorder/topics.rs"]
mod topics;

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use config::{OwnArgs, Params};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_interfaces::topics as table;
use pneumarm_node::runtime::{self, Context, Failure, Spec};
use pneumarm_node::{qos, Parameters, WaitSet};
use pneumarm_recorder::{BagWriter, WriterOptions};
use serde_json::json;
use topics::{Recorded, TimeSource, TOPICS};

/// The report written beside the bag's files.
const REPORT_FILE: &str = "recorder_report.json";

/// The recorder's status on `/diagnostics` (not recorded), this often in wall time: per
/// topic the messages recorded and the newest stamp received, which is how the launcher
/// sees how far each node of a lock-step run has come without subscribing to their topics,
/// and, at the end of a run, that the recorder has received everything before a node stops.
const DIAGNOSTICS_PERIOD: Duration = Duration::from_millis(200);

/// The `/diagnostics` message for the topics so far: one status named after the node, level
/// OK (WARN once a message is known lost), with `<topic> messages` and `<topic> newest_stamp`
/// (seconds, 9 decimals; absent before the first stamped message) per topic.
fn diagnostics(node_name: &str, recs: &[Box<dyn Recorded + '_>], stamp: Time) -> DiagnosticArray {
    let mut values = Vec::new();
    let (mut total, mut lost) = (0, 0);
    for r in recs {
        let c = r.counts();
        total += c.recorded;
        lost += c.gaps + c.write_errors;
        values.push(KeyValue {
            key: format!("{} messages", r.topic()),
            value: c.recorded.to_string(),
        });
        if let Some(ns) = c.newest_stamp_ns {
            values.push(KeyValue {
                key: format!("{} newest_stamp", r.topic()),
                value: format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000),
            });
        }
    }
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: if lost > 0 {
                DiagnosticStatus::WARN
            } else {
                DiagnosticStatus::OK
            },
            name: node_name.to_string(),
            message: format!("{total} messages recorded, {lost} known lost"),
            hardware_id: String::new(),
            values,
        }],
    }
}

const SPEC: Spec = Spec {
    name: "recorder",
    usage: config::USAGE,
    defaults: None,
    lock_step: None,
    // /clock is recorded, and followed, by the recorder itself (TimeSource).
    follows_clock: false,
    ends_runs: false,
};

fn main() -> ExitCode {
    runtime::main(&SPEC, OwnArgs::parse, |start| start.run(configure, run))
}

/// The topics to record.
type Selected = Vec<(&'static str, topics::Kind, topics::QosClass)>;

/// Everything checked before the node joins DDS: the topics, the parameters and the bag.
fn configure(p: &Parameters, own: &OwnArgs) -> Result<(Selected, Params, BagWriter), Failure> {
    let selected: Selected = match &own.topics {
        None => TOPICS.to_vec(),
        Some(list) => {
            let mut out = Vec::new();
            for name in list {
                match TOPICS.iter().find(|(n, _, _)| n == name) {
                    Some(t) => out.push(*t),
                    None => {
                        let known: Vec<&str> = TOPICS.iter().map(|(n, _, _)| *n).collect();
                        return Err(Failure::config(format!(
                            "--topics: unknown topic {name:?}; the recorded topics are {}",
                            known.join(" ")
                        )));
                    }
                }
            }
            out
        }
    };
    let params = config::load(p)?;
    let options = WriterOptions {
        chunk_size: params.chunk_size_kib * 1024,
        flush_interval: Duration::from_secs_f64(params.flush_period_s),
        compress: true,
    };
    let bag = BagWriter::create(&own.output, options).map_err(Failure::config)?;
    Ok((selected, params, bag))
}

fn run(
    ctx: Context<'_, OwnArgs>,
    (selected, params, mut bag): (Selected, Params, BagWriter),
) -> Result<(), Failure> {
    let (node, output) = (ctx.node, &ctx.own.output);
    let mut time = TimeSource::new(node.use_sim_time());

    let mut recs: Vec<Box<dyn Recorded + '_>> = Vec::new();
    // Under use_sim_time /clock is followed even when it is not recorded, and it is drained
    // first, so that unstamped messages get the newest simulated time.
    let records_clock = selected.iter().any(|(n, _, _)| *n == table::CLOCK.name());
    if time.sim && !records_clock {
        let (n, k, c) = TOPICS[0];
        recs.push(
            topics::subscribe(node, &mut bag, n, k, c, params.queue_depth, false)
                .map_err(Failure::run)?,
        );
    }
    for (name, kind, class) in &selected {
        recs.push(
            topics::subscribe(
                node,
                &mut bag,
                name,
                *kind,
                *class,
                params.queue_depth,
                true,
            )
            .map_err(Failure::run)?,
        );
    }
    recs.sort_by_key(|r| r.topic() != table::CLOCK.name());
    bag.flush().map_err(Failure::run)?;
    let mut waitset = WaitSet::new().map_err(Failure::of("wait set"))?;
    for r in recs.iter_mut() {
        r.watch(&mut waitset).map_err(Failure::of("wait set"))?;
    }
    log::info!(
        "{} on {}; recording {} topics into {} ({} time, chunks of {} KiB, flushed every {} s)",
        node.fully_qualified_name(),
        node.dds_config(),
        selected.len(),
        bag.mcap_path().display(),
        if time.sim { "simulated" } else { "wall" },
        params.chunk_size_kib,
        params.flush_period_s,
    );

    let status = node
        .publisher::<DiagnosticArray>(table::DIAGNOSTICS.name(), qos::reliable(10))
        .map_err(Failure::run)?;
    let name = node.fully_qualified_name();
    let mut last_status = Instant::now();
    let mut result = Ok(());
    // Every subscription at the start (what came before it was watched) and after a wait that
    // timed out; otherwise only those that woke the wait, in the order of `recs` (`/clock`
    // first): the others have nothing new (see `WaitSet::ready`).
    let mut drain_all = true;
    let mut woken = vec![false; recs.len()];
    while !ctx.shutdown.requested() {
        for (r, woken) in recs.iter_mut().zip(woken.iter_mut()) {
            if drain_all || *woken {
                r.drain(&mut bag, &mut time);
            }
            *woken = false;
        }
        if last_status.elapsed() >= DIAGNOSTICS_PERIOD {
            last_status = Instant::now();
            let stamp = if time.sim {
                pneumarm_node::time::time_from_nanos(time.latest_clock_ns as i64)
            } else {
                pneumarm_node::time::wall_now()
            };
            // Counted in the publisher's failures; the recording goes on.
            let _ = status.publish(diagnostics(&name, &recs, stamp));
        }
        if let Err(e) = bag.flush_if_due() {
            result = Err(Failure::run(format!("flush: {e}")));
            break;
        }
        match waitset.wait(Duration::from_millis(100)) {
            Ok(any) => {
                drain_all = !any;
                for i in waitset.ready() {
                    if let Some(w) = woken.get_mut(i) {
                        *w = true;
                    }
                }
            }
            Err(e) => {
                result = Err(Failure::run(format!("wait: {e}")));
                break;
            }
        }
    }
    // What arrived before the signal.
    for r in recs.iter_mut() {
        r.drain(&mut bag, &mut time);
    }

    let report = report(&recs, output, time.sim);
    let summary = bag.finish();
    match &summary {
        Ok(s) => log::info!(
            "stopped: {} messages in {} ({} bytes)",
            s.message_count,
            s.mcap_path.display(),
            s.file_size
        ),
        Err(e) => log::error!("cannot finish the bag: {e}"),
    }
    let path = output.join(REPORT_FILE);
    if let Err(e) = std::fs::write(&path, serde_json::to_string_pretty(&report).unwrap()) {
        log::error!("cannot write {}: {e}", path.display());
    }
    drop(recs);
    summary.map_err(Failure::run)?;
    // Stopped and continued: the bag is closed and whole up to here, but this participant
    // hears nothing any more (pneumarm_node::shutdown); the start-up says so rather than
    // record nothing.
    result
}

/// Logs the counts per topic and returns the JSON report.
fn report(recs: &[Box<dyn Recorded + '_>], output: &Path, sim: bool) -> serde_json::Value {
    let mut total = 0;
    let mut lost = 0;
    for r in recs {
        let c = r.counts();
        total += c.recorded;
        lost += c.gaps + c.write_errors;
        let problems = c.gaps + c.out_of_order + c.write_errors;
        let line = format!(
            "{}: {} recorded, {} lost in sequence gaps, {} out of order, {} published before \
             the first received, {} not written",
            r.topic(),
            c.recorded,
            c.gaps,
            c.out_of_order,
            c.before_first,
            c.write_errors
        );
        if problems > 0 {
            log::warn!("{line}");
        } else {
            log::info!("{line}");
        }
    }
    if lost > 0 {
        log::warn!("{total} messages recorded, {lost} known lost");
    } else {
        log::info!("{total} messages recorded, none known lost");
    }
    json!({
        "bag": output.file_name().map(|n| n.to_string_lossy().into_owned()),
        "use_sim_time": sim,
        "messages": total,
        "known_lost": lost,
        "topics": recs.iter().map(|r| r.report()).collect::<Vec<_>>(),
    })
}
