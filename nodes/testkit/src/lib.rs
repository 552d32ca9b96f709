//! What the suite's tests share (a dev-dependency only, nothing but the standard library):
//!
//! - [`process`]: a node binary (or any helper program) started as a child process of the
//!   test, with its own arguments and `--ros-args …`, on a test domain, DDS on localhost only,
//!   its stderr in a log file; bounded waits for its exit or a line of its log; SIGTERM or
//!   SIGINT to its own PID; killed (by its PID) and reaped when dropped.
//! - [`domain`]: the one table of DDS domains the tests use, a range per test binary, and the
//!   claim of a domain that no other test on this machine holds at the same time.
//! - [`run`]: a command run to its end with its output, killed when it takes too long.
//! - [`wait`]: bounded polling.
//! - [`repo`]: the repository, the release node binaries, the Python interpreter that carries
//!   the outside references and the outside command-line tools. A missing one is a test
//!   failure that says how to install it, never a skip.

pub mod domain;
pub mod process;
pub mod repo;
pub mod run;
pub mod wait;

pub use domain::{Domain, Domains};
pub use process::{assert_no_own_errors, own_errors, ros_command, NodeCommand, NodeProcess};
pub use repo::{python, release_bin, release_bin_dir, repo_path, repo_root, require_tool};
pub use run::{output_within, Finished};
pub use wait::{poll_within, within};

/// A fresh scratch directory for `tag` under the calling test's `CARGO_TARGET_TMPDIR`, unique
/// to this process (emptied if it exists).
#[macro_export]
macro_rules! scratch_dir {
    ($tag:expr) => {
        $crate::repo::fresh_dir(
            &::std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
                "{}-{}",
                $tag,
                ::std::process::id()
            )),
        )
    };
}
