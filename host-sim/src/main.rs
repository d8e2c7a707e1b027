//! `canid-host-sim`: run the firmware in closed loop with the 8-DOF plant.
//!
//! The commands are in [`cli`]; this file parses the command line and
//! turns each command's outcome into the exit status ([`EXIT_STATUS`]).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

use cli::Outcome;

/// What the exit status says, for `--help`.
const EXIT_STATUS: &str = "\
Exit status:
  0  every step completed (bound); identical frames (replay); done
  1  an input file could not be read or is not valid, an output could not
     be written, the --out folder is in use by another run, or the link to
     the firmware failed
  2  bad arguments
  3  the robot fell (bound; the reason is printed)
  4  the replayed firmware's frames differ from the log's (replay)
  5  no firmware frames in the log: nothing to compare (replay)
  130 interrupted by SIGINT, 143 by SIGTERM (bound stops between steps and
     writes the partial run; a second signal ends it at once)";

#[derive(Parser)]
#[command(
    name = "canid-host-sim",
    version,
    about = "canid: 8-DOF bounding simulator with the firmware in the loop",
    after_help = EXIT_STATUS
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bound in closed loop from the u1 limit cycle; print a table per step and
    /// write trajectory.csv, bus.log, bound.png and the animation bound.gif.
    #[command(after_help = EXIT_STATUS)]
    Bound(Box<cli::bound::BoundArgs>),
    /// Print the bus budget: every message's worst-case frame length with
    /// bit stuffing, frames per control cycle, and the utilisation of a
    /// 1 Mbit/s bus at the 1 kHz control rate.
    BusLoad,
    /// Write the DBC description of the wire protocol (the committed one is
    /// shared/canid.dbc).
    Dbc(cli::bus::DbcArgs),
    /// Replay a bus log (`bound`'s bus.log, a `candump -l` capture, a
    /// board's log) through the firmware node and diff the frames it sends
    /// against the firmware's frames in the log; the first difference is
    /// named. Exit status 0 identical, 4 different, 5 no firmware frames to
    /// compare, 1 unreadable or refused log.
    #[command(after_help = EXIT_STATUS)]
    Replay(cli::replay::ReplayArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Bound(args) => cli::bound::run(*args),
        Command::BusLoad => {
            cli::bus::print_bus_load();
            Ok(Outcome::Completed)
        }
        Command::Dbc(args) => cli::bus::write_dbc(args),
        Command::Replay(args) => cli::replay::run(args),
    };
    match result {
        Ok(Outcome::Completed) => ExitCode::SUCCESS,
        Ok(Outcome::Fell(write_error)) => {
            if let Some(e) = write_error {
                eprintln!("error: {e}");
            }
            ExitCode::from(3)
        }
        Ok(Outcome::Differs) => ExitCode::from(4),
        Ok(Outcome::NothingCompared) => ExitCode::from(5),
        Ok(Outcome::Interrupted(signal, write_error)) => {
            if let Some(e) = write_error {
                eprintln!("error: {e}");
            }
            ExitCode::from(signal.exit_status())
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
