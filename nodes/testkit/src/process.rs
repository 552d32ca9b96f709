//! A node binary as a child process of the test.
//!
//! [`NodeProcess::command`] starts from the executable; the builder adds the node's own
//! arguments, then `--ros-args` and the ROS arguments, the domain and environment. The child
//! gets `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (DDS stays on this machine) and no
//! `ROS_LOCALHOST_ONLY`, stdin and stdout closed, and its stderr in a log file of its own.
//! Every wait on it is bounded; signals go to its own PID only, and only while it has not
//! been reaped (so the PID cannot be another process's). Dropped, it is killed if still
//! running, reaped, and its log file removed (unless the test chose the log's path).

use std::ffi::{OsStr, OsString};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use crate::Domain;

/// How long [`NodeProcess::terminate`] and [`NodeProcess::interrupt`] wait for the exit.
pub const STOP_WITHIN: Duration = Duration::from_secs(10);

/// How often a wait looks again.
const POLL: Duration = Duration::from_millis(20);

/// The start of a [`NodeProcess`]: its command line, domain and environment.
#[must_use = "nothing starts until `spawn`"]
pub struct NodeCommand {
    exe: PathBuf,
    name: String,
    own: Vec<OsString>,
    ros: Option<Vec<OsString>>,
    cmd: Command,
    log: Option<PathBuf>,
    tag: String,
    stdout_to_log: bool,
    stdout_at: Option<PathBuf>,
    piped: bool,
}

impl NodeCommand {
    /// The node's own arguments (before `--ros-args`); appends.
    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.own
            .extend(args.into_iter().map(|a| a.as_ref().to_os_string()));
        self
    }

    /// One of the node's own arguments; appends.
    pub fn arg(self, arg: impl AsRef<OsStr>) -> Self {
        self.args([arg])
    }

    /// `--ros-args` followed by `args` (after the node's own); further calls append. Called
    /// with no arguments, `--ros-args` alone.
    pub fn ros_args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.ros
            .get_or_insert_with(Vec::new)
            .extend(args.into_iter().map(|a| a.as_ref().to_os_string()));
        self
    }

    /// `ROS_DOMAIN_ID` (a [`Domain`](crate::Domain)'s id, or a fixed one).
    pub fn domain(mut self, domain: impl std::fmt::Display) -> Self {
        self.cmd.env("ROS_DOMAIN_ID", domain.to_string());
        self
    }

    /// Another environment variable.
    pub fn env(mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> Self {
        self.cmd.env(key, value);
        self
    }

    /// An environment variable removed.
    pub fn env_remove(mut self, key: impl AsRef<OsStr>) -> Self {
        self.cmd.env_remove(key);
        self
    }

    /// The working directory.
    pub fn current_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.cmd.current_dir(dir);
        self
    }

    /// A word in the log file's name (which is unique anyway), for whoever reads the file.
    pub fn tag(mut self, tag: &str) -> Self {
        self.tag = tag.to_string();
        self
    }

    /// The log at `path` (the test's own: kept when the process is dropped).
    pub fn log_at(mut self, path: impl Into<PathBuf>) -> Self {
        self.log = Some(path.into());
        self
    }

    /// Stdout into the log as well (for a program that says on stdout what the test waits
    /// for).
    pub fn stdout_to_log(mut self) -> Self {
        self.stdout_to_log = true;
        self
    }

    /// Stdout into the file at `path` (the test's own, kept), apart from the log.
    pub fn stdout_at(mut self, path: impl Into<PathBuf>) -> Self {
        self.stdout_at = Some(path.into());
        self
    }

    /// Stdin and stdout as pipes, to be taken with [`NodeProcess::take_stdin`] and
    /// [`NodeProcess::take_stdout`] (a peer program the test talks to).
    pub fn piped(mut self) -> Self {
        self.piped = true;
        self
    }

    /// Starts the child; panics if it cannot.
    pub fn spawn(mut self) -> NodeProcess {
        static STARTED: AtomicU32 = AtomicU32::new(0);
        let (log, own_log) = match self.log.take() {
            Some(p) => (p, false),
            None => {
                let n = STARTED.fetch_add(1, Ordering::Relaxed);
                let tag = if self.tag.is_empty() {
                    String::new()
                } else {
                    format!("_{}", self.tag)
                };
                let file = format!(
                    "pneumarm_test_{}{tag}_{}_{n}.log",
                    self.name,
                    std::process::id()
                );
                (std::env::temp_dir().join(file), true)
            }
        };
        let stderr = File::create(&log)
            .unwrap_or_else(|e| panic!("cannot create the log {}: {e}", log.display()));
        let stdout = if self.piped {
            Stdio::piped()
        } else if let Some(path) = &self.stdout_at {
            Stdio::from(
                File::create(path)
                    .unwrap_or_else(|e| panic!("cannot create {}: {e}", path.display())),
            )
        } else if self.stdout_to_log {
            Stdio::from(stderr.try_clone().expect("a second handle of the log"))
        } else {
            Stdio::null()
        };
        self.cmd.args(&self.own);
        if let Some(ros) = &self.ros {
            self.cmd.arg("--ros-args").args(ros);
        }
        let child = self
            .cmd
            .stdin(if self.piped {
                Stdio::piped()
            } else {
                Stdio::null()
            })
            .stdout(stdout)
            .stderr(stderr)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", self.exe.display()));
        NodeProcess {
            child,
            name: self.name,
            log,
            own_log,
        }
    }
}

/// DDS on localhost only, as every process of a test: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`,
/// no `ROS_LOCALHOST_ONLY`.
pub fn localhost_only(cmd: &mut Command) -> &mut Command {
    cmd.env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
}

/// `exe` on `domain`, DDS on localhost only ([`localhost_only`]): a plain [`Command`], for a
/// program run to its end (with [`output_within`](crate::output_within)).
pub fn ros_command(exe: impl AsRef<OsStr>, domain: impl std::fmt::Display) -> Command {
    let mut cmd = Command::new(exe);
    localhost_only(&mut cmd).env("ROS_DOMAIN_ID", domain.to_string());
    cmd
}

/// The `[ERROR]` lines of a node's log that are the node's own, not the DDS layer's
/// (`] [rustdds…`).
pub fn own_errors(log: &str) -> Vec<&str> {
    log.lines()
        .filter(|l| l.starts_with("[ERROR]") && !l.contains("] [rustdds"))
        .collect()
}

/// Panics, with them, if a node's log has `[ERROR]` lines of its own ([`own_errors`]).
pub fn assert_no_own_errors(log: &str) {
    let own = own_errors(log);
    assert!(own.is_empty(), "{own:?}");
}

/// A child process of the test: see the [module](self).
pub struct NodeProcess {
    child: Child,
    name: String,
    log: PathBuf,
    own_log: bool,
}

impl NodeProcess {
    /// The start of `exe` (named after its file in messages).
    pub fn command(exe: impl AsRef<Path>) -> NodeCommand {
        let exe = exe.as_ref().to_path_buf();
        let name = exe
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "node".to_string());
        let mut cmd = Command::new(&exe);
        localhost_only(&mut cmd);
        NodeCommand {
            exe,
            name,
            own: Vec::new(),
            ros: None,
            cmd,
            log: None,
            tag: String::new(),
            stdout_to_log: false,
            stdout_at: None,
            piped: false,
        }
    }

    /// `exe own_args --ros-args ros_args` on `domain` (the usual case of
    /// [`command`](Self::command)).
    pub fn start(exe: impl AsRef<Path>, domain: &Domain, own: &[&str], ros: &[&str]) -> Self {
        Self::command(exe)
            .domain(domain)
            .args(own)
            .ros_args(ros)
            .spawn()
    }

    /// Its PID.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Its exit status once it has exited (it is then reaped), else None.
    pub fn exited(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().expect("wait for a child")
    }

    /// Whether it still runs.
    pub fn running(&mut self) -> bool {
        self.exited().is_none()
    }

    /// Waits up to `within` for it to exit by itself: its status and its log. Panics, with
    /// the log, if it does not.
    pub fn wait_exit(&mut self, within: Duration) -> (ExitStatus, String) {
        let start = Instant::now();
        loop {
            if let Some(s) = self.exited() {
                return (s, self.log_text());
            }
            assert!(
                start.elapsed() < within,
                "{} did not exit within {within:?}:\n{}",
                self.name,
                self.log_text()
            );
            std::thread::sleep(POLL);
        }
    }

    /// Sends `signal` (a name as `kill -SIGNAL` takes it: `TERM`, `INT`, `STOP`, …) to its
    /// PID, unless it has exited already; panics if `kill` fails.
    pub fn signal(&mut self, signal: &str) {
        if !self.running() {
            return;
        }
        let pid = self.pid().to_string();
        let ok = Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status()
            .expect("run kill")
            .success();
        assert!(ok, "kill -{signal} {pid} ({}) failed", self.name);
    }

    /// SIGTERM, then [`wait_exit`](Self::wait_exit) within [`STOP_WITHIN`].
    pub fn terminate(&mut self) -> (ExitStatus, String) {
        self.signal("TERM");
        self.wait_exit(STOP_WITHIN)
    }

    /// SIGINT (Ctrl-C), then [`wait_exit`](Self::wait_exit) within [`STOP_WITHIN`].
    pub fn interrupt(&mut self) -> (ExitStatus, String) {
        self.signal("INT");
        self.wait_exit(STOP_WITHIN)
    }

    /// `signal` (none if None) and up to `within` for the exit; SIGKILL after that. Its exit
    /// status, None if it had to be killed.
    pub fn stop(&mut self, signal: Option<&str>, within: Duration) -> Option<ExitStatus> {
        if let Some(sig) = signal {
            self.signal(sig);
        }
        let start = Instant::now();
        while self.running() && start.elapsed() < within {
            std::thread::sleep(POLL);
        }
        match self.exited() {
            Some(s) => Some(s),
            None => {
                self.kill();
                None
            }
        }
    }

    /// SIGKILL (if it still runs) and reaps it.
    pub fn kill(&mut self) {
        if self.running() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    /// Waits up to `within` for a line of its log that contains `needle`: that line. Panics,
    /// with the log, if none comes in time or it exits first.
    pub fn wait_for_log(&mut self, needle: &str, within: Duration) -> String {
        let start = Instant::now();
        loop {
            let log = self.log_text();
            if let Some(line) = log.lines().find(|l| l.contains(needle)) {
                return line.to_string();
            }
            if let Some(s) = self.exited() {
                // It may have written the line just before its exit.
                let log = self.log_text();
                if let Some(line) = log.lines().find(|l| l.contains(needle)) {
                    return line.to_string();
                }
                panic!(
                    "{} exited ({s}) before logging {needle:?}:\n{log}",
                    self.name
                );
            }
            assert!(
                start.elapsed() < within,
                "{} logged no {needle:?} within {within:?}:\n{log}",
                self.name
            );
            std::thread::sleep(POLL);
        }
    }

    /// What it logged so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The log file.
    pub fn log_path(&self) -> &Path {
        &self.log
    }

    /// Its stdin (with [`NodeCommand::piped`]; once).
    pub fn take_stdin(&mut self) -> ChildStdin {
        self.child
            .stdin
            .take()
            .expect("a piped stdin, not taken yet")
    }

    /// Its stdout (with [`NodeCommand::piped`]; once).
    pub fn take_stdout(&mut self) -> ChildStdout {
        self.child
            .stdout
            .take()
            .expect("a piped stdout, not taken yet")
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        self.kill();
        if self.own_log {
            let _ = std::fs::remove_file(&self.log);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(script: &str) -> NodeProcess {
        NodeProcess::command("/bin/sh")
            .args(["-c", script])
            .tag("unit")
            .spawn()
    }

    #[test]
    fn the_child_gets_its_arguments_and_environment_and_logs_stderr() {
        let mut p = NodeProcess::command("/bin/sh")
            .args(["-c", "echo \"$0 $* [$ROS_DOMAIN_ID] [$ROS_AUTOMATIC_DISCOVERY_RANGE] [${ROS_LOCALHOST_ONLY-unset}]\" >&2", "own"])
            .ros_args(["-p", "x:=1"])
            .domain(42)
            .env("ROS_LOCALHOST_ONLY", "1")
            .env_remove("ROS_LOCALHOST_ONLY")
            .spawn();
        let (status, log) = p.wait_exit(Duration::from_secs(10));
        assert!(status.success());
        assert_eq!(log, "own --ros-args -p x:=1 [42] [LOCALHOST] [unset]\n");
        let path = p.log_path().to_path_buf();
        assert!(path.exists());
        drop(p);
        assert!(!path.exists(), "the log is removed with the process");
    }

    #[test]
    fn stdout_goes_to_a_file_of_its_own_when_asked() {
        let dir =
            std::env::temp_dir().join(format!("pneumarm_testkit_unit_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (out, err) = (dir.join("out.txt"), dir.join("err.txt"));
        let mut p = NodeProcess::command("/bin/sh")
            .args(["-c", "echo to-out; echo to-err >&2"])
            .stdout_at(&out)
            .log_at(&err)
            .spawn();
        let (status, log) = p.wait_exit(Duration::from_secs(10));
        assert!(status.success());
        assert_eq!(log, "to-err\n");
        drop(p);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "to-out\n");
        assert!(err.exists(), "a log of the test's own is kept");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn signals_go_to_the_child_and_waits_are_bounded() {
        let mut p = sh(
            "trap 'echo got TERM >&2; exit 3' TERM; echo ready >&2; while :; do sleep 0.05; done",
        );
        assert_eq!(p.wait_for_log("ready", Duration::from_secs(10)), "ready");
        let (status, log) = p.terminate();
        assert_eq!(status.code(), Some(3));
        assert!(log.contains("got TERM"), "{log}");

        let mut p = sh("trap '' INT; sleep 30");
        let t = Instant::now();
        assert_eq!(p.stop(Some("INT"), Duration::from_millis(300)), None);
        assert!(t.elapsed() < Duration::from_secs(5));
        assert!(!p.running());

        let mut p = sh("sleep 30");
        let late = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            p.wait_exit(Duration::from_millis(100))
        }));
        assert!(late.is_err(), "wait_exit is bounded");
        let pid = p.pid();
        drop(p);
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists(),
            "dropped: killed and reaped"
        );
    }

    #[test]
    fn only_the_nodes_own_error_lines_count() {
        let log = "[INFO] x: up\n[ERROR] [rustdds::a] (x) lost\n[ERROR] x: bad input\n";
        assert_eq!(own_errors(log), ["[ERROR] x: bad input"]);
        assert_no_own_errors("[INFO] x\n[ERROR] [rustdds::b] (y) z\n");
        assert!(std::panic::catch_unwind(|| assert_no_own_errors(log)).is_err());
    }

    #[test]
    fn a_child_that_exits_before_the_line_fails_the_wait() {
        let mut p = sh("echo other >&2; exit 1");
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            p.wait_for_log("never", Duration::from_secs(10))
        }));
        let msg = *r.unwrap_err().downcast::<String>().unwrap();
        assert!(msg.contains("exited") && msg.contains("other"), "{msg}");
    }
}
