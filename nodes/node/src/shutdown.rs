//! Ctrl-C and SIGTERM: a flag that the node's loop polls, so that it returns and drops its
//! endpoints, node and context in order. A second signal while the flag is already set ends
//! the process at once (exit status 130).

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};

/// Set when SIGINT or SIGTERM arrived (or [`Shutdown::request`] was called).
#[derive(Debug, Clone)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs the handlers for SIGINT and SIGTERM.
    pub fn install() -> io::Result<Shutdown> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            // Registered first, so it sees the flag as it was before this signal.
            signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag))?;
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(Shutdown { flag })
    }

    /// A flag without signal handlers (for tests and embedded use).
    pub fn manual() -> Shutdown {
        Shutdown {
            flag: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Whether shutdown was asked for.
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// Asks for shutdown.
    pub fn request(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }
}
