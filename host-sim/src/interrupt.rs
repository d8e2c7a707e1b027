//! SIGINT and SIGTERM as a request to stop, polled between the steps of a
//! run: `bound` then stops at the next step's start, writes the partial
//! run (the CSV and the bus log end on whole lines, the plot and the
//! animation are drawn of what ran) and exits with 128 + the signal's
//! number, as a shell reports a process the signal killed (130 for SIGINT,
//! 143 for SIGTERM). A second signal ends the process at once, with the
//! same status.

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// A signal that asked the run to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    /// Its number.
    pub number: i32,
    /// Its name (`SIGINT`, `SIGTERM`).
    pub name: &'static str,
}

impl Signal {
    /// The exit status that reports it: 128 + its number.
    pub fn exit_status(&self) -> u8 {
        (128 + self.number).clamp(0, 255) as u8
    }
}

/// The signals caught.
const CAUGHT: [(i32, &str); 2] = [(SIGINT, "SIGINT"), (SIGTERM, "SIGTERM")];

/// The handlers of SIGINT and SIGTERM, and what they have seen.
#[derive(Debug)]
pub struct Interrupt {
    stop: Arc<AtomicBool>,
    which: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers for the rest of the process: the first SIGINT
    /// or SIGTERM is noted (see [`Interrupt::received`]); a second one ends
    /// the process at once with 128 + its number.
    pub fn install() -> std::io::Result<Interrupt> {
        let stop = Arc::new(AtomicBool::new(false));
        let which = Arc::new(AtomicUsize::new(0));
        for (number, _) in CAUGHT {
            // Registered first, so it runs before the flag is set: it does
            // nothing at the first signal and exits at the second.
            signal_hook::flag::register_conditional_shutdown(
                number,
                128 + number,
                Arc::clone(&stop),
            )?;
            signal_hook::flag::register_usize(number, Arc::clone(&which), number as usize)?;
            signal_hook::flag::register(number, Arc::clone(&stop))?;
        }
        Ok(Interrupt { stop, which })
    }

    /// The signal received, if one was.
    pub fn received(&self) -> Option<Signal> {
        if !self.stop.load(Ordering::SeqCst) {
            return None;
        }
        let number = self.which.load(Ordering::SeqCst) as i32;
        CAUGHT
            .iter()
            .find(|(n, _)| *n == number)
            .map(|&(number, name)| Signal { number, name })
    }
}
