//! What the tests of the `pneumarm` tool share: running it as a user does (on a domain of the
//! test's own, localhost only, with a state directory of the test's own), bounded in time.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use pneumarm_testkit::{output_within, ros_command, NodeCommand, NodeProcess};

/// The longest any one command may take.
pub const COMMAND_LIMIT: Duration = Duration::from_secs(30);

/// What one run of the tool gave.
pub struct Run {
    /// The exit status (-1: killed by a signal).
    pub code: i32,
    /// What it printed there.
    pub stdout: String,
    /// What it printed there.
    pub stderr: String,
}

/// The state directory the tool's runs here get (`XDG_STATE_HOME`): its log file goes there,
/// not to the user's.
pub fn state_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_state_{}", std::process::id()))
}

/// `pneumarm ARGS` on `domain`, localhost only, `RUST_LOG` unset, the log file in
/// [`state_dir`]: to run to its end.
pub fn command(domain: u16, args: &[&str]) -> Command {
    let mut cmd = ros_command(env!("CARGO_BIN_EXE_pneumarm"), domain);
    cmd.args(args)
        .env_remove("RUST_LOG")
        .env("XDG_STATE_HOME", state_dir());
    cmd
}

/// The same as a process the test stops itself (stderr in its log, stdout closed).
pub fn process(domain: u16, args: &[&str]) -> NodeCommand {
    NodeProcess::command(env!("CARGO_BIN_EXE_pneumarm"))
        .domain(domain)
        .args(args)
        .env_remove("RUST_LOG")
        .env("XDG_STATE_HOME", state_dir())
}

/// Runs `pneumarm ARGS` on `domain`, localhost only, killing it after [`COMMAND_LIMIT`].
pub fn pneumarm(domain: u16, args: &[&str]) -> Run {
    pneumarm_with(domain, args, &[])
}

/// [`pneumarm`] with environment variables `env` (`RUST_LOG` is unset unless given).
pub fn pneumarm_with(domain: u16, args: &[&str], env: &[(&str, &str)]) -> Run {
    let out = output_within(
        command(domain, args).envs(env.iter().copied()),
        COMMAND_LIMIT,
    );
    let Some(status) = out.status else {
        panic!(
            "pneumarm {args:?} did not finish within {COMMAND_LIMIT:?}:\n{}\n{}",
            out.stdout, out.stderr
        );
    };
    Run {
        code: status.code().unwrap_or(-1),
        stdout: out.stdout,
        stderr: out.stderr,
    }
}

/// Runs and asserts exit status 0.
pub fn ok(domain: u16, args: &[&str]) -> String {
    let r = pneumarm(domain, args);
    assert_eq!(
        r.code, 0,
        "pneumarm {args:?} exited {}:\n{}\n{}",
        r.code, r.stdout, r.stderr
    );
    r.stdout
}
