//! `canid-mesh-tables`: offline tools. Each command is a module of
//! [`cli`]; this file is the command tree and the exit status.

use canid_mesh_tables::MeshToolError;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// The exit statuses, as `--help` lists them (`main` and the `say!`
/// macro of canid-host-sim give them).
const EXIT_STATUS: &str = "\
Exit status:
  0    success (and --help, --version)
  1    an input file could not be read or is not what it should be, an
       output could not be written (checked before the work), or the work
       failed: limit-cycle and mesh when u1 did not come out stable, a mesh
       past --max-nodes, a 4-DOF search or a feedback design that fell, a
       robustness distribution file that is not one
  2    bad arguments (a usage error), before any work
  101  a bug (a panic)
  141  the standard output was closed (as by `| head`)";

#[derive(Parser)]
#[command(
    name = "canid-mesh-tables",
    version,
    about = "canid offline tools: limit cycles, meshing, sweeps, the 4-DOF controller search",
    after_help = EXIT_STATUS
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    LimitCycle(cli::limit_cycle::LimitCycleArgs),
    Mesh(cli::mesh::MeshArgs),
    Reach(cli::reach::ReachArgs),
    Basin(cli::basin::BasinArgs),
    Sweep(cli::sweep::SweepArgs),
    Robustness(cli::robustness::RobustnessArgs),
    /// The 4-DOF model of paper Sec. III: its controllers, the sample
    /// its nominal bound came from, its mesh and its gap sweep.
    #[command(subcommand)]
    FourDof(cli::four_dof::FourDofCommand),
}

fn run(cli: Cli) -> Result<(), MeshToolError> {
    match cli.command {
        Command::LimitCycle(args) => cli::limit_cycle::run(args),
        Command::Mesh(args) => cli::mesh::run(args),
        Command::Reach(args) => cli::reach::run(args),
        Command::Basin(args) => cli::basin::run(args),
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Robustness(args) => cli::robustness::run(args),
        Command::FourDof(command) => cli::four_dof::run(command),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ MeshToolError::Argument(_)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
