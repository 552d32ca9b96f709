//! A small logger for the `log` crate, in the ROS 2 console format, on stderr:
//! `[INFO] [1712345678.123456789] [plant]: message`.
//!
//! `--log-level LEVEL` sets the level of the node's own logs (default `info`);
//! `--log-level NAME:=LEVEL` that of the `log` targets starting with `NAME` (e.g.
//! `rustdds:=debug`). The DDS libraries (`rustdds`, `ros2_client`) log at `warn` and above
//! unless named so.

use std::io::Write;

use crate::args::{LogLevel, LogLevelArg};
use crate::time::wall_now;

/// Targets that log at `warn` unless `--log-level NAME:=LEVEL` names them.
const QUIET_TARGETS: &[&str] = &["rustdds", "ros2_client"];

/// Targets that log at `error` unless named: ros2-client warns at every start that
/// `ROS_DISTRO` is not set, which is always so without a ROS installation (a mismatch is
/// still an error).
/// RustDDS's writer also warns "No locators for RtpsReaderProxy" for every built-in reader
/// of a peer that advertises only loopback locators (the LOCALHOST mode), several times a
/// second.
const SILENT_TARGETS: &[&str] = &["ros2_client::distributions", "rustdds::rtps::writer"];

struct Logger {
    node: String,
    default: log::LevelFilter,
    /// (target prefix, level), longest prefix first.
    targets: Vec<(String, log::LevelFilter)>,
}

impl Logger {
    fn level_for(&self, target: &str) -> log::LevelFilter {
        self.targets
            .iter()
            .find(|(prefix, _)| target == prefix || target.starts_with(&format!("{prefix}::")))
            .map(|(_, l)| *l)
            .unwrap_or(self.default)
    }
}

impl log::Log for Logger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= self.level_for(metadata.target())
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let level = match record.level() {
            log::Level::Error => "ERROR",
            log::Level::Warn => "WARN",
            log::Level::Info => "INFO",
            log::Level::Debug | log::Level::Trace => "DEBUG",
        };
        let t = wall_now();
        let target = record.target();
        let ours = !QUIET_TARGETS
            .iter()
            .any(|q| target == *q || target.starts_with(&format!("{q}::")));
        let line = if ours {
            format!(
                "[{level}] [{}.{:09}] [{}]: {}\n",
                t.sec,
                t.nanosec,
                self.node,
                record.args()
            )
        } else {
            format!(
                "[{level}] [{}.{:09}] [{}] [{target}]: {}\n",
                t.sec,
                t.nanosec,
                self.node,
                record.args()
            )
        };
        // One write per line, so lines of several threads do not interleave.
        let _ = std::io::stderr().lock().write_all(line.as_bytes());
    }

    fn flush(&self) {}
}

/// Installs the logger for node `node` with the `--log-level` arguments. A second call (or a
/// logger installed by someone else) leaves the first in place.
pub fn init(node: &str, levels: &[LogLevelArg]) {
    let mut default = LogLevel::Info.to_filter();
    let mut targets: Vec<(String, log::LevelFilter)> = QUIET_TARGETS
        .iter()
        .map(|t| (t.to_string(), log::LevelFilter::Warn))
        .chain(
            SILENT_TARGETS
                .iter()
                .map(|t| (t.to_string(), log::LevelFilter::Error)),
        )
        .collect();
    for l in levels {
        match &l.logger {
            None => default = l.level.to_filter(),
            Some(name) => {
                targets.retain(|(t, _)| t != name);
                targets.push((name.clone(), l.level.to_filter()));
            }
        }
    }
    targets.sort_by_key(|(t, _)| std::cmp::Reverse(t.len()));
    let max = targets
        .iter()
        .map(|(_, l)| *l)
        .chain([default])
        .max()
        .unwrap_or(default);
    let logger = Logger {
        node: node.to_string(),
        default,
        targets,
    };
    if log::set_boxed_logger(Box::new(logger)).is_ok() {
        log::set_max_level(max);
    }
}
