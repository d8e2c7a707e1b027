//! canid host simulator.
//!
//! * [`model`]: the 8-DOF Lagrangian model, `M(q) qddot = Q` (SPEC section 2).
//! * [`equations`]: its closed-form mass matrix and forces, and their solve.
//! * [`integrator`]: adaptive Dormand-Prince 5(4) with exact guard location.
//! * [`rosenbrock`]: the linearly implicit ROS34PW2 for the stiff toe modes.
//! * [`simulation`]: the hybrid system: touchdown, liftoff, swing clearance,
//!   apex, failures.
//! * [`closed_loop`]: the firmware in the loop at the 1 kHz control rate.
//! * [`planner_state`]: the in-process planner's state logged at each tick.
//! * [`nodes`]: the sensor nodes and motor drivers on the bus.
//! * [`link`]: how the loop reaches the firmware (in-process or over CAN).
//! * [`can`]: the loop over SocketCAN, lockstep or real time.
//! * [`faults`]: link faults injected between the nodes, for tests.
//! * [`loopback`]: the in-memory CAN bus.
//! * [`apex`]: the Poincare section coordinates.
//! * [`sensing`]: state to sensor frame.
//! * [`terrain`]: flat ground with gaps.
//! * [`cycles`]: the committed limit cycles.
//! * [`files`]: the mesh table file.
//! * [`output`]: trajectory CSV and plot.
//! * [`replay`]: a recorded bus log through the firmware, diffed against its commands.
//! * [`animation`]: the animated side view (`bound.gif`).
//! * [`gif_writer`]: its fixed-palette, changed-area GIF encoder.

pub mod animation;
pub mod apex;
pub mod can;
pub mod closed_loop;
pub mod cycles;
pub mod decimal;
pub mod equations;
pub mod error;
pub mod faults;
pub mod files;
pub mod gif_writer;
pub mod integrator;
pub mod link;
pub mod loopback;
pub mod model;
pub mod nodes;
pub mod output;
pub mod planner_state;
pub mod replay;
pub mod rosenbrock;
pub mod run_files;
pub mod sensing;
pub mod simulation;
pub mod terrain;

pub use apex::ApexState;
pub use closed_loop::{apex_map, ClosedLoop, StepRecord};
pub use error::SimError;
pub use model::{Actuation, Leg, Model, State};
pub use simulation::{Failure, IntegratorKind, SimConfig, Simulator};
pub use terrain::{Gap, Terrain};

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
