//! A small logger for the `log` crate, in the ROS 2 console format, on stderr:
//! `[INFO] [1712345678.123456789] [plant]: message`; records of other crates (the DDS layer:
//! `rustdds`, `ros2_client`, …) name their target too:
//! `[WARN] [1712345678.123456789] [plant] [rustdds::network::udp_listener]: message`.
//!
//! **Ours and theirs.** A record is ours when its target is one of our crates (`pneumarm`,
//! `pneumarm_*`, a node binary such as `plant`, or the running program's own name); any other
//! target is another crate's, in practice the DDS layer's.
//!
//! **Where records go** depends on the [`Mode`]:
//!
//! - [`Mode::Node`] ([`init`]): a node process, whose stderr is its log file (the launcher
//!   sends it to `RUN/logs/NAME.log`): every record on stderr.
//! - [`Mode::Console`] ([`init_console`]): a program on the user's terminal (the launcher, the
//!   `pneumarm` tool): our records on stderr; the other crates' records only in the log file
//!   set with [`set_log_file`] (dropped when none is set or it cannot be opened), unless
//!   `verbose` (the programs' `--verbose`) or `RUST_LOG` names them, which brings them to
//!   stderr as well. The log file, once set, gets every record that passes the levels, ours
//!   too.
//!
//! **Levels.** Our records log at `info` and above, other crates' at `warn` and above; a
//! few noisy targets ([`SILENT_TARGETS`]) only at `error`. Two settings change that, the
//! command line's over the environment's:
//!
//! - `RUST_LOG`, comma-separated directives as env_logger reads them: `TARGET=LEVEL`
//!   (e.g. `RUST_LOG=rustdds=debug,ros2_client=info`), a bare `LEVEL` for every target, ours
//!   included, or a bare `TARGET` for all of its levels; levels `off`, `error`, `warn`,
//!   `info`, `debug`, `trace`. In console mode the targets it names (all, for a bare level)
//!   also come to stderr.
//! - `--log-level LEVEL` (the ROS argument) sets the level of our records;
//!   `--log-level NAME:=LEVEL` that of the targets starting with `NAME` (e.g.
//!   `rustdds:=debug`). It sets levels only: in console mode other crates' records still go
//!   to the log file alone unless `verbose`.
//!
//! A target `NAME` covers `NAME` and `NAME::…`; the longest matching name wins, and a name
//! given by the user replaces the built-in levels of the targets under it.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use log::LevelFilter;

use crate::args::LogLevelArg;
use crate::time::wall_now;

/// Targets that log at `error` unless named: ros2-client warns at every start that
/// `ROS_DISTRO` is not set, which is always so without a ROS installation (a mismatch is
/// still an error).
/// RustDDS's writer also warns "No locators for RtpsReaderProxy" for every built-in reader
/// of a peer that advertises only loopback locators (the LOCALHOST mode), several times a
/// second.
pub const SILENT_TARGETS: &[&str] = &["ros2_client::distributions", "rustdds::rtps::writer"];

/// Records of the DDS layer that come again with every message and say nothing new after the
/// first: (target, the message's start). The first of each is logged, saying that its repeats
/// are not, unless the user named a level for its target (`RUST_LOG`, `--log-level`). RustDDS
/// warns of every datagram over 1500 bytes, which the SAC states and the plant's TF are: 9300
/// lines per node and run, each a write to its log.
pub const ONCE: &[(&str, &str)] = &[
    (
        "rustdds::network::udp_sender",
        "send_to_locator: Message size",
    ),
    (
        "rustdds::network::udp_sender",
        "try_send_to_locator: Message size",
    ),
];

/// Which of [`ONCE`] have been logged.
static LOGGED_ONCE: [AtomicBool; ONCE.len()] = [const { AtomicBool::new(false) }; ONCE.len()];

/// The binaries of the workspace whose names do not start with `pneumarm` (a binary's log
/// target is its name). A unit test keeps this list in step with the manifests.
pub const OUR_BINARIES: &[&str] = &[
    "arm_model",
    "ball_task",
    "impedance_controller",
    "foxglove_bridge",
    "plant",
    "pressure_bridge",
    "recorder",
    "report",
    "sac_controller",
];

/// The level of our records unless set otherwise.
const OURS_DEFAULT: LevelFilter = LevelFilter::Info;

/// The level of other crates' records unless set otherwise.
const THEIRS_DEFAULT: LevelFilter = LevelFilter::Warn;

/// A log file is renamed to `NAME.old` when it is larger than this as it is opened, so that
/// one appended to by every run (the `pneumarm` tool's) stays small.
pub const ROTATE_BYTES: u64 = 1 << 20;

/// Where the logger sends other crates' records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// A node process, its stderr a log file: every record on stderr.
    Node,
    /// A program on the user's terminal: other crates' records to the log file only, unless
    /// `verbose` or `RUST_LOG` names them.
    Console {
        /// Other crates' records on stderr as well (`--verbose`).
        verbose: bool,
    },
}

/// Where one record goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Route {
    /// To stderr.
    pub terminal: bool,
    /// To the log file, if one is set.
    pub file: bool,
}

/// A target's level, from the built-in list or the user.
#[derive(Debug, Clone)]
struct Rule {
    prefix: String,
    level: LevelFilter,
    /// Named by the user (not [`SILENT_TARGETS`]).
    user: bool,
    /// Named by `RUST_LOG`: to stderr in console mode.
    shown: bool,
}

/// The levels and routes of every target: what [`init`] and [`init_console`] install.
#[derive(Debug, Clone)]
pub struct Filter {
    mode: Mode,
    ours: LevelFilter,
    theirs: LevelFilter,
    /// A bare `RUST_LOG` level: every target to stderr in console mode.
    all_shown: bool,
    /// Longest prefix first.
    rules: Vec<Rule>,
    program: Option<String>,
}

fn covers(prefix: &str, target: &str) -> bool {
    target == prefix
        || target
            .strip_prefix(prefix)
            .is_some_and(|rest| rest.starts_with("::"))
}

fn level_name(s: &str) -> Option<LevelFilter> {
    match s.trim().to_ascii_lowercase().as_str() {
        "off" => Some(LevelFilter::Off),
        "error" | "fatal" => Some(LevelFilter::Error),
        "warn" | "warning" => Some(LevelFilter::Warn),
        "info" => Some(LevelFilter::Info),
        "debug" => Some(LevelFilter::Debug),
        "trace" => Some(LevelFilter::Trace),
        _ => None,
    }
}

/// One `RUST_LOG` directive: a target (`None`: every target) and its level.
type Directive = (Option<String>, LevelFilter);

/// `RUST_LOG`'s directives, and a note for each item that is not one.
fn parse_rust_log(text: &str) -> (Vec<Directive>, Vec<String>) {
    let mut directives = Vec::new();
    let mut notes = Vec::new();
    for item in text.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let (item, filter) = match item.split_once('/') {
            Some((i, f)) => (i.trim(), Some(f)),
            None => (item, None),
        };
        if let Some(f) = filter {
            notes.push(format!(
                "RUST_LOG: message filters (/{f}) are not supported; ignored"
            ));
        }
        if item.is_empty() {
            continue;
        }
        match item.split_once('=') {
            Some((target, level)) => match level_name(level) {
                Some(l) if !target.trim().is_empty() => {
                    directives.push((Some(target.trim().to_string()), l))
                }
                _ => notes.push(format!(
                    "RUST_LOG: {item:?} is not TARGET=LEVEL (levels: off, error, warn, info, \
                     debug, trace); ignored"
                )),
            },
            None => match level_name(item) {
                Some(l) => directives.push((None, l)),
                None => directives.push((Some(item.to_string()), LevelFilter::Trace)),
            },
        }
    }
    (directives, notes)
}

impl Filter {
    /// The filter of a program in `mode` with the `--log-level` arguments `levels` and the
    /// `RUST_LOG` value `rust_log`; `program` is the running binary's name, whose records
    /// are ours. Also the notes on what in `RUST_LOG` was ignored.
    pub fn new(
        mode: Mode,
        levels: &[LogLevelArg],
        rust_log: Option<&str>,
        program: Option<&str>,
    ) -> (Filter, Vec<String>) {
        let mut f = Filter {
            mode,
            ours: OURS_DEFAULT,
            theirs: THEIRS_DEFAULT,
            all_shown: false,
            rules: SILENT_TARGETS
                .iter()
                .map(|t| Rule {
                    prefix: t.to_string(),
                    level: LevelFilter::Error,
                    user: false,
                    shown: false,
                })
                .collect(),
            program: program.map(|p| p.replace('-', "_")),
        };
        let (directives, notes) = parse_rust_log(rust_log.unwrap_or_default());
        for (target, level) in directives {
            match target {
                None => {
                    f.ours = level;
                    f.theirs = level;
                    f.all_shown = true;
                    f.rules.retain(|r| r.user);
                }
                Some(t) => f.set(&t, level, true),
            }
        }
        for l in levels {
            match &l.logger {
                None => f.ours = l.level.to_filter(),
                Some(name) => f.set(name, l.level.to_filter(), false),
            }
        }
        f.rules.sort_by_key(|r| std::cmp::Reverse(r.prefix.len()));
        (f, notes)
    }

    /// Sets the level of the targets under `prefix`, replacing the built-in levels there.
    fn set(&mut self, prefix: &str, level: LevelFilter, shown: bool) {
        self.rules.retain(|r| r.user || !covers(prefix, &r.prefix));
        match self.rules.iter_mut().find(|r| r.prefix == prefix) {
            Some(r) => {
                r.level = level;
                r.shown |= shown;
            }
            None => self.rules.push(Rule {
                prefix: prefix.to_string(),
                level,
                user: true,
                shown,
            }),
        }
    }

    fn rule(&self, target: &str) -> Option<&Rule> {
        self.rules.iter().find(|r| covers(&r.prefix, target))
    }

    /// Whether `target` is one of our crates'.
    pub fn is_ours(&self, target: &str) -> bool {
        let top = target.split("::").next().unwrap_or_default();
        top == "pneumarm"
            || top.starts_with("pneumarm_")
            || OUR_BINARIES.contains(&top)
            || self.program.as_deref() == Some(top)
    }

    /// Whether the user named a level for `target` (or a target above it).
    pub fn user_named(&self, target: &str) -> bool {
        self.rule(target).is_some_and(|r| r.user)
    }

    /// The level records of `target` log at.
    pub fn level_for(&self, target: &str) -> LevelFilter {
        match self.rule(target) {
            Some(r) => r.level,
            None if self.is_ours(target) => self.ours,
            None => self.theirs,
        }
    }

    /// Where a record of `level` from `target` goes.
    pub fn route(&self, level: log::Level, target: &str) -> Route {
        if level > self.level_for(target) {
            return Route::default();
        }
        let terminal = match self.mode {
            Mode::Node => true,
            Mode::Console { verbose } => {
                verbose
                    || self.all_shown
                    || self.is_ours(target)
                    || self.rule(target).is_some_and(|r| r.shown)
            }
        };
        Route {
            terminal,
            file: true,
        }
    }

    /// The most verbose level of any target.
    pub fn max_level(&self) -> LevelFilter {
        self.rules
            .iter()
            .map(|r| r.level)
            .chain([self.ours, self.theirs])
            .max()
            .unwrap_or(self.ours)
    }
}

/// A log file, opened on its first line (its directory created then), appended to.
#[derive(Debug)]
pub struct LogFile {
    path: PathBuf,
    rotate_bytes: u64,
    file: Option<File>,
    failed: bool,
}

impl LogFile {
    /// The file at `path`, renamed to `NAME.old` first when it holds more than
    /// `rotate_bytes` as it is opened.
    pub fn new(path: impl Into<PathBuf>, rotate_bytes: u64) -> LogFile {
        LogFile {
            path: path.into(),
            rotate_bytes,
            file: None,
            failed: false,
        }
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn open(&self) -> std::io::Result<File> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        if std::fs::metadata(&self.path).is_ok_and(|m| m.len() > self.rotate_bytes) {
            let mut old = self.path.clone().into_os_string();
            old.push(".old");
            let _ = std::fs::rename(&self.path, old);
        }
        OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
    }

    /// Appends `line` (one write). A file that cannot be opened or written is given up:
    /// its lines are dropped. Whether the line was written.
    pub fn write_line(&mut self, line: &str) -> bool {
        if self.failed {
            return false;
        }
        if self.file.is_none() {
            match self.open() {
                Ok(f) => self.file = Some(f),
                Err(_) => {
                    self.failed = true;
                    return false;
                }
            }
        }
        let ok = self
            .file
            .as_mut()
            .is_some_and(|f| f.write_all(line.as_bytes()).is_ok());
        if !ok {
            self.failed = true;
            self.file = None;
        }
        ok
    }
}

static LOG_FILE: Mutex<Option<LogFile>> = Mutex::new(None);
static LOG_FILE_SET: AtomicBool = AtomicBool::new(false);

/// Sends the logger's records to the file at `path` from now on (see the module's text): the
/// file is created with its directory on the first record and appended to; one larger than
/// [`ROTATE_BYTES`] is renamed to `NAME.old` first. When it cannot be opened, the records
/// meant only for it are dropped. A second call replaces the first.
pub fn set_log_file(path: impl Into<PathBuf>) {
    let mut file = LOG_FILE.lock().unwrap_or_else(|p| p.into_inner());
    *file = Some(LogFile::new(path, ROTATE_BYTES));
    LOG_FILE_SET.store(true, Ordering::Release);
}

/// The log file set with [`set_log_file`], if any.
pub fn log_file() -> Option<PathBuf> {
    let file = LOG_FILE.lock().unwrap_or_else(|p| p.into_inner());
    file.as_ref().map(|f| f.path().to_path_buf())
}

struct Logger {
    node: String,
    filter: Filter,
}

impl Logger {
    fn route(&self, metadata: &log::Metadata) -> Route {
        let mut r = self.filter.route(metadata.level(), metadata.target());
        r.file &= LOG_FILE_SET.load(Ordering::Acquire);
        r
    }

    fn line(&self, record: &log::Record) -> String {
        let level = match record.level() {
            log::Level::Error => "ERROR",
            log::Level::Warn => "WARN",
            log::Level::Info => "INFO",
            log::Level::Debug | log::Level::Trace => "DEBUG",
        };
        let t = wall_now();
        let target = record.target();
        if self.filter.is_ours(target) {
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
        }
    }
}

impl log::Log for Logger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        let r = self.route(metadata);
        r.terminal || r.file
    }

    fn log(&self, record: &log::Record) {
        let route = self.route(record.metadata());
        if !(route.terminal || route.file) {
            return;
        }
        let mut line = self.line(record);
        match once_of(record.target(), &line) {
            Some(i) if !self.filter.user_named(record.target()) => {
                if LOGGED_ONCE[i].swap(true, Ordering::AcqRel) {
                    return;
                }
                line.pop();
                line.push_str(" (logged once; its repeats are not)\n");
            }
            _ => {}
        }
        if route.terminal {
            // One write per line, so lines of several threads do not interleave.
            let _ = std::io::stderr().lock().write_all(line.as_bytes());
        }
        if route.file {
            let mut file = LOG_FILE.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(f) = file.as_mut() {
                f.write_line(&line);
            }
        }
    }

    fn flush(&self) {}
}

/// Which of [`ONCE`] a record of `target` whose formatted line is `line` is, if any.
fn once_of(target: &str, line: &str) -> Option<usize> {
    ONCE.iter().position(|(t, start)| {
        *t == target
            && line
                .split_once("]: ")
                .is_some_and(|(_, message)| message.starts_with(start))
    })
}

/// The running binary's name (its records' target), from its path.
fn program_name() -> Option<String> {
    let exe = std::env::current_exe().ok()?;
    Some(exe.file_stem()?.to_str()?.to_string())
}

fn install(node: &str, mode: Mode, levels: &[LogLevelArg]) {
    let rust_log = std::env::var("RUST_LOG").ok();
    let program = program_name();
    let (filter, notes) = Filter::new(mode, levels, rust_log.as_deref(), program.as_deref());
    let max = filter.max_level();
    let logger = Logger {
        node: node.to_string(),
        filter,
    };
    if log::set_boxed_logger(Box::new(logger)).is_ok() {
        log::set_max_level(max);
        for n in notes {
            log::warn!("{n}");
        }
    }
}

/// Installs the logger of node `node` (in [`Mode::Node`]: every record on stderr) with the
/// `--log-level` arguments and `RUST_LOG`. A second call (or a logger installed by someone
/// else) leaves the first in place.
pub fn init(node: &str, levels: &[LogLevelArg]) {
    install(node, Mode::Node, levels);
}

/// Installs the logger of a program on the user's terminal, `name` in its lines
/// ([`Mode::Console`]): other crates' records go to the file of [`set_log_file`] only,
/// unless `verbose` or `RUST_LOG` names them. A second call leaves the first in place.
pub fn init_console(name: &str, levels: &[LogLevelArg], verbose: bool) {
    install(name, Mode::Console { verbose }, levels);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::args::LogLevel;
    use log::Level::{Debug, Error, Info, Trace, Warn};

    /// `LEVEL` (`--log-level LEVEL`) or `NAME:=LEVEL`, as the command line gives them.
    fn arg(text: &str) -> LogLevelArg {
        let (logger, level) = match text.split_once(":=") {
            Some((n, l)) => (Some(n.to_string()), l),
            None => (None, text),
        };
        LogLevelArg {
            logger,
            level: LogLevel::parse(level).expect("a level"),
        }
    }

    const TERMINAL: Route = Route {
        terminal: true,
        file: true,
    };

    /// RustDDS's warning of each datagram over 1500 bytes is one of [`ONCE`]; its other
    /// warnings (a failed send) and ours are not; naming the target brings every repeat back.
    #[test]
    fn the_datagram_size_warning_is_logged_once_unless_its_target_is_named() {
        let t = "rustdds::network::udp_sender";
        let line =
            |target: &str, m: &str| format!("[WARN] [1.000000001] [plant] [{target}]: {m}\n");
        assert_eq!(
            once_of(t, &line(t, "send_to_locator: Message size = 8356")),
            Some(0)
        );
        assert_eq!(
            once_of(t, &line(t, "try_send_to_locator: Message size = 1716")),
            Some(1)
        );
        assert_eq!(
            once_of(t, &line(t, "raw_send: Unicast to 127.0.0.1:7411 : x")),
            None
        );
        assert_eq!(
            once_of(
                "rustdds::rtps::reader",
                &line("rustdds::rtps::reader", "send_to_locator: Message size = 1")
            ),
            None
        );
        assert_eq!(
            once_of(
                "plant",
                "[WARN] [1.0] [plant]: send_to_locator: Message size = 1\n"
            ),
            None
        );
        let quiet = Filter::new(Mode::Node, &[], None, None).0;
        assert!(!quiet.user_named(t));
        let named = Filter::new(Mode::Node, &[], Some("rustdds=warn"), None).0;
        assert!(named.user_named(t));
        let named = Filter::new(Mode::Node, &[arg("rustdds::network:=warn")], None, None).0;
        assert!(named.user_named(t));
    }
    const FILE: Route = Route {
        terminal: false,
        file: true,
    };
    const NOWHERE: Route = Route {
        terminal: false,
        file: false,
    };

    fn filter(mode: Mode, levels: &[&str], rust_log: Option<&str>) -> Filter {
        let levels: Vec<LogLevelArg> = levels.iter().map(|l| arg(l)).collect();
        let (f, notes) = Filter::new(mode, &levels, rust_log, Some("pneumarm-launch"));
        assert!(notes.is_empty(), "{notes:?}");
        f
    }

    const CONSOLE: Mode = Mode::Console { verbose: false };
    const VERBOSE: Mode = Mode::Console { verbose: true };

    #[test]
    fn ours_and_theirs() {
        let f = filter(CONSOLE, &[], None);
        for t in [
            "pneumarm",
            "pneumarm_launch",
            "pneumarm_node::node",
            "plant",
            "sac_controller::x",
        ] {
            assert!(f.is_ours(t), "{t}");
        }
        for t in [
            "rustdds::network::udp_listener",
            "ros2_client::node",
            "mio::poll",
            "plantx",
            "pneumarmx",
        ] {
            assert!(!f.is_ours(t), "{t}");
        }
        // The running program's own name, `-` read as `_` as Cargo names its crate.
        let (own, _) = Filter::new(CONSOLE, &[], None, Some("my-tool"));
        assert!(own.is_ours("my_tool") && own.is_ours("my_tool::sub"));
        assert!(!f.is_ours("my_tool"));
    }

    /// A node's stderr is its log: our records at info and up, the DDS layer's at warn and up
    /// (the noisy targets at error), all on stderr, as before.
    #[test]
    fn a_node_logs_everything_to_stderr() {
        let f = filter(Mode::Node, &[], None);
        assert_eq!(f.route(Info, "plant"), TERMINAL);
        assert_eq!(f.route(Debug, "plant"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::network::udp_sender"), TERMINAL);
        assert_eq!(f.route(Error, "ros2_client::node"), TERMINAL);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), NOWHERE);
        assert_eq!(f.route(Warn, "mio::poll"), TERMINAL);
        assert_eq!(f.route(Info, "mio::poll"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::rtps::writer"), NOWHERE);
        assert_eq!(f.route(Error, "rustdds::rtps::writer"), TERMINAL);
        assert_eq!(f.route(Warn, "ros2_client::distributions"), NOWHERE);
    }

    /// On the terminal: ours on stderr (and in the file), every other crate's only in the
    /// file, at the same levels as in a node.
    #[test]
    fn a_console_keeps_other_crates_in_the_file() {
        let f = filter(CONSOLE, &[], None);
        assert_eq!(f.route(Info, "pneumarm_launch"), TERMINAL);
        assert_eq!(f.route(Error, "pneumarm_node::node"), TERMINAL);
        assert_eq!(f.route(Warn, "pneumarm"), TERMINAL);
        assert_eq!(f.route(Debug, "pneumarm"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::network::udp_listener"), FILE);
        assert_eq!(f.route(Error, "rustdds::rtps::dp_event_loop"), FILE);
        assert_eq!(f.route(Warn, "ros2_client::node"), FILE);
        assert_eq!(f.route(Error, "mio::poll"), FILE);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::rtps::writer"), NOWHERE);
    }

    /// `--verbose`: other crates' records on stderr too, at their usual levels.
    #[test]
    fn verbose_brings_other_crates_to_the_terminal() {
        let f = filter(VERBOSE, &[], None);
        assert_eq!(f.route(Warn, "rustdds::network::udp_sender"), TERMINAL);
        assert_eq!(f.route(Error, "rustdds::rtps::dp_event_loop"), TERMINAL);
        assert_eq!(f.route(Warn, "mio::poll"), TERMINAL);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), NOWHERE);
        assert_eq!(f.route(Info, "pneumarm_launch"), TERMINAL);
    }

    /// `RUST_LOG=TARGET=LEVEL`: that target at that level, and on stderr; others unchanged.
    #[test]
    fn rust_log_names_targets_for_the_terminal() {
        let f = filter(CONSOLE, &[], Some("rustdds=debug"));
        assert_eq!(f.route(Debug, "rustdds::network::udp_listener"), TERMINAL);
        assert_eq!(f.route(Warn, "rustdds"), TERMINAL);
        assert_eq!(f.route(Trace, "rustdds::network::udp_listener"), NOWHERE);
        // The built-in error level under rustdds gives way to the user's.
        assert_eq!(f.route(Debug, "rustdds::rtps::writer"), TERMINAL);
        assert_eq!(f.route(Warn, "ros2_client::node"), FILE);
        assert_eq!(f.route(Warn, "ros2_client::distributions"), NOWHERE);
        assert_eq!(f.route(Info, "pneumarm_launch"), TERMINAL);
        assert_eq!(f.route(Debug, "pneumarm_launch"), NOWHERE);

        let f = filter(
            CONSOLE,
            &[],
            Some(" rustdds::network=trace, ros2_client=info,rustdds=error "),
        );
        assert_eq!(f.route(Trace, "rustdds::network::udp_sender"), TERMINAL);
        assert_eq!(f.route(Warn, "rustdds::discovery"), NOWHERE);
        assert_eq!(f.route(Error, "rustdds::discovery"), TERMINAL);
        assert_eq!(f.route(Info, "ros2_client::node"), TERMINAL);
        assert_eq!(f.route(Warn, "mio::poll"), FILE);
        assert_eq!(f.max_level(), LevelFilter::Trace);

        // A node: the levels apply; everything is on stderr anyway.
        let f = filter(Mode::Node, &[], Some("rustdds=debug"));
        assert_eq!(f.route(Debug, "rustdds::network::udp_listener"), TERMINAL);
        assert_eq!(f.route(Info, "ros2_client::node"), NOWHERE);
    }

    /// A bare `RUST_LOG` level is every target's, ours included, and brings all to stderr;
    /// a bare target is that target at every level; `off` silences.
    #[test]
    fn rust_log_bare_levels_and_targets() {
        let f = filter(CONSOLE, &[], Some("debug"));
        assert_eq!(f.route(Debug, "pneumarm_launch"), TERMINAL);
        assert_eq!(f.route(Debug, "rustdds::network::udp_listener"), TERMINAL);
        assert_eq!(f.route(Debug, "rustdds::rtps::writer"), TERMINAL);
        assert_eq!(f.route(Debug, "mio::poll"), TERMINAL);
        assert_eq!(f.route(Trace, "mio::poll"), NOWHERE);

        let f = filter(CONSOLE, &[], Some("ros2_client"));
        assert_eq!(f.route(Trace, "ros2_client::node"), TERMINAL);
        assert_eq!(f.route(Warn, "rustdds::network"), FILE);

        let f = filter(CONSOLE, &[], Some("rustdds=off"));
        assert_eq!(f.route(Error, "rustdds::network"), NOWHERE);

        // Environment-dependent notes, not failures.
        let (f, notes) = Filter::new(
            CONSOLE,
            &[],
            Some("rustdds=loud,=debug,ros2_client=info/Message"),
            None,
        );
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].contains("\"rustdds=loud\""), "{notes:?}");
        assert_eq!(f.route(Info, "ros2_client::node"), TERMINAL);
        assert_eq!(f.route(Warn, "rustdds::network"), FILE);
    }

    /// `--log-level`: the bare level is our records'; `NAME:=LEVEL` sets NAME's level, over
    /// `RUST_LOG`'s, and in a console leaves its records in the file unless `--verbose` or
    /// `RUST_LOG` names them.
    #[test]
    fn log_level_arguments_set_levels() {
        let f = filter(Mode::Node, &["debug", "rustdds:=info"], None);
        assert_eq!(f.route(Debug, "plant"), TERMINAL);
        assert_eq!(f.route(Debug, "pneumarm_node::node"), TERMINAL);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), TERMINAL);
        assert_eq!(f.route(Debug, "rustdds::dds::participant"), NOWHERE);
        assert_eq!(f.route(Debug, "ros2_client::node"), NOWHERE);
        assert_eq!(f.route(Warn, "ros2_client::node"), TERMINAL);

        let f = filter(Mode::Node, &["error", "rustdds:=error"], None);
        assert_eq!(f.route(Warn, "plant"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::network"), NOWHERE);

        let f = filter(CONSOLE, &["rustdds:=info"], None);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), FILE);
        let f = filter(VERBOSE, &["rustdds:=info"], None);
        assert_eq!(f.route(Info, "rustdds::dds::participant"), TERMINAL);

        let f = filter(CONSOLE, &["rustdds:=warn"], Some("rustdds=debug"));
        assert_eq!(f.route(Debug, "rustdds::network"), NOWHERE);
        assert_eq!(f.route(Warn, "rustdds::network"), TERMINAL);
    }

    #[test]
    fn a_log_file_is_created_appended_to_and_rotated() {
        let dir = std::env::temp_dir().join(format!("pneumarm_log_file_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("state").join("cli.log");
        let mut f = LogFile::new(&path, 40);
        assert!(!path.exists(), "opened on its first line only");
        assert!(f.write_line("[WARN] one\n"));
        assert!(f.write_line("[WARN] two\n"));
        drop(f);
        let mut f = LogFile::new(&path, 40);
        assert!(f.write_line("[WARN] three\n"));
        drop(f);
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "[WARN] one\n[WARN] two\n[WARN] three\n"
        );
        // Over 40 bytes when opened: renamed, a new file begun.
        let mut f = LogFile::new(&path, 20);
        assert!(f.write_line("[WARN] four\n"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "[WARN] four\n");
        let old = dir.join("state").join("cli.log.old");
        assert!(std::fs::read_to_string(old).unwrap().ends_with("three\n"));
        // A file that cannot be opened (its directory is a file): lines dropped.
        let mut f = LogFile::new(path.join("under_a_file.log"), 20);
        assert!(!f.write_line("lost\n"));
        assert!(!f.write_line("lost\n"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Every binary of the workspace is ours: named `pneumarm…` or listed in [`OUR_BINARIES`].
    #[test]
    fn our_binaries_are_listed() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut bins = Vec::new();
        for dir in std::fs::read_dir(root.join("nodes")).unwrap() {
            let dir = dir.unwrap().path();
            if let Ok(entries) = std::fs::read_dir(dir.join("src/bin")) {
                for e in entries {
                    let p = e.unwrap().path();
                    if p.extension().is_some_and(|x| x == "rs") {
                        bins.push(p.file_stem().unwrap().to_string_lossy().into_owned());
                    }
                }
            }
            let Ok(manifest) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
                continue;
            };
            for section in manifest.split("[[bin]]").skip(1) {
                let name = section
                    .lines()
                    .take_while(|l| !l.trim_start().starts_with('['))
                    .find_map(|l| l.trim().strip_prefix("name = "))
                    .map(|n| n.trim_matches('"').to_string());
                bins.extend(name);
            }
        }
        assert!(bins.len() >= 8, "{bins:?}");
        let (f, _) = Filter::new(Mode::Node, &[], None, None);
        for b in &bins {
            assert!(
                f.is_ours(&b.replace('-', "_")),
                "binary {b} is not in OUR_BINARIES"
            );
        }
    }
}
