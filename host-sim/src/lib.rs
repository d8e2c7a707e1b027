//! canid host simulator: the plant ([`canid_plant`]) and the firmware in
//! closed loop, the bus between them, and the files a run writes.
//!
//! * [`arguments`]: command-line value parsers (gaps).
//! * [`plant_spec`]: a plant unlike the firmware's model, from a TOML file and settings.
//! * [`effects`]: latency, sensor noise and motors of a robot unlike the model.
//! * [`closed_loop`]: the firmware in the loop at the 1 kHz control rate.
//! * [`planner_state`]: the in-process planner's state logged at each tick.
//! * [`nodes`]: the sensor nodes and motor drivers on the bus.
//! * [`link`]: how the loop reaches the firmware (in-process or over CAN).
//! * [`can`]: the loop over SocketCAN, lockstep or real time.
//! * [`faults`]: link faults injected between the nodes, for tests.
//! * [`loopback`]: the in-memory CAN bus.
//! * [`cycles`]: the committed limit cycles.
//! * [`files`]: the mesh table file.
//! * [`panel`]: the board's emergency stop and status LED as simulated pins.
//! * [`output`]: trajectory CSV and plot.
//! * [`replay`]: a recorded bus log through the firmware, diffed against its commands.
//! * [`animation`]: the animated side view (`bound.gif`).
//! * [`gif_writer`]: its fixed-palette, changed-area GIF encoder.
//! * [`interrupt`]: SIGINT and SIGTERM, polled between a run's steps.

pub mod animation;
pub mod arguments;
pub mod can;
pub mod closed_loop;
pub mod cycles;
pub mod decimal;
pub mod effects;
pub mod error;
pub mod faults;
pub mod files;
pub mod gif_writer;
pub mod interrupt;
pub mod link;
pub mod loopback;
pub mod nodes;
pub mod output;
pub mod panel;
pub mod planner_state;
pub mod plant_spec;
pub mod replay;
pub mod run_files;

pub use closed_loop::{apex_map, apex_map_on, apex_map_with_linkages, ClosedLoop, StepRecord};
pub use error::SimError;

/// Prints a line to stdout for the command-line tools; a closed stdout
/// (`| head`) ends the program quietly (status 141, as SIGPIPE would)
/// instead of panicking.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(141);
        }
    }};
}
