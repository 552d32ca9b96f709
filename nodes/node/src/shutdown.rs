//! Ctrl-C and SIGTERM: a flag that the node's loop polls, so that it returns and drops its
//! endpoints, node and context in order. A second signal while the flag is already set ends
//! the process at once (exit status 130).
//!
//! SIGCONT (the process was stopped, by SIGSTOP, Ctrl-Z or a debugger, and continued) also
//! ends the loop, and [`Shutdown::take_continued`] says so: RustDDS's event-loop threads end
//! when their `epoll_wait` fails, and Linux fails `epoll_wait` with EINTR in every thread of a
//! process that was stopped and continued (signal(7): it is never restarted after a stop
//! signal). The DDS context is dead after that, and the node must build a new one (the plant
//! does, keeping its state) or exit so that the launcher starts it again
//! ([`EXIT_DDS_LOST`]). Upstream, the fix is for RustDDS's `dp_event_loop` and discovery
//! loops to poll again on `ErrorKind::Interrupted` instead of ending.

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use signal_hook::consts::{SIGCONT, SIGINT, SIGTERM};

/// The exit status of a node that lost its DDS context after a stop (sysexits' EX_TEMPFAIL:
/// starting it again is the remedy).
pub const EXIT_DDS_LOST: u8 = 75;

/// What a node says when it exits with [`EXIT_DDS_LOST`].
pub const DDS_LOST: &str = "stopped and continued: the DDS layer's threads ended on EINTR \
     (RustDDS does not poll again after an interrupted epoll_wait); exiting to be started again";

/// The SIGCONT flag of [`Shutdown::install`], for [`continued`].
static INSTALLED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Whether the process was stopped and continued since a [`Shutdown`] was installed, and
/// no [`Shutdown::take_continued`] has taken it since (for a program that ends after its
/// loop, e.g. a command-line tool, to say why it ended).
pub fn continued() -> bool {
    INSTALLED.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Set when SIGINT or SIGTERM arrived (or [`Shutdown::request`] was called), or SIGCONT.
#[derive(Debug, Clone)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
    continued: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs the handlers for SIGINT, SIGTERM and SIGCONT.
    pub fn install() -> io::Result<Shutdown> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            // Registered first, so it sees the flag as it was before this signal.
            signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag))?;
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        let continued = Arc::clone(INSTALLED.get_or_init(|| Arc::new(AtomicBool::new(false))));
        signal_hook::flag::register(SIGCONT, Arc::clone(&continued))?;
        Ok(Shutdown { flag, continued })
    }

    /// A flag without signal handlers (for tests and embedded use).
    pub fn manual() -> Shutdown {
        Shutdown {
            flag: Arc::new(AtomicBool::new(false)),
            continued: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Whether the loop should end: shutdown was asked for, or the process was stopped and
    /// continued (see [`Shutdown::take_continued`]).
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::SeqCst) || self.continued.load(Ordering::SeqCst)
    }

    /// Whether shutdown itself was asked for (SIGINT, SIGTERM, [`Shutdown::request`]).
    pub fn stop_requested(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// Asks for shutdown.
    pub fn request(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }

    /// Whether the process was stopped and continued since the last call (and the DDS
    /// context with it lost); clears it.
    pub fn take_continued(&self) -> bool {
        self.continued.swap(false, Ordering::SeqCst)
    }

    /// Marks the process as continued, as SIGCONT does (for tests).
    pub fn mark_continued(&self) {
        self.continued.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_continue_ends_the_loop_and_is_told_apart_from_a_stop() {
        let s = Shutdown::manual();
        assert!(!s.requested());
        s.mark_continued();
        assert!(s.requested() && !s.stop_requested());
        assert!(s.take_continued());
        assert!(!s.requested(), "taken");
        s.request();
        assert!(s.requested() && s.stop_requested());
    }
}
