//! `replay`: a recorded bus log through the firmware node, diffed against
//! the firmware's frames in it.

use super::{usage_error, Outcome, COMMITTED_TABLE};
use canid_firmware::capacity::PlannerCapacity;
use canid_firmware::schedule::SCHEDULE_CAPACITY;
use canid_firmware_host::arguments::{parse_controller, parse_planner_nodes};
use canid_firmware_host::{navigator_with, plan_mode, workspace_file};
use canid_host_sim::files::load_table;
use canid_host_sim::SimError;
use canid_shared::ControllerId;
use std::path::PathBuf;

/// The `replay` command's arguments: the firmware as the recording ran it.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The log, `candump -l` format.
    log: PathBuf,
    /// Write the frames the replayed firmware sends here (`candump -l`,
    /// interface `replay`, stamped with the log frame that caused them).
    #[arg(long)]
    commands: Option<PathBuf>,
    /// The mesh table the recording's firmware planned with.
    #[arg(long, default_value_os_t = workspace_file(COMMITTED_TABLE), conflicts_with = "plan")]
    mesh: PathBuf,
    /// The recording's firmware had no mesh table.
    #[arg(long, conflicts_with = "mesh")]
    no_mesh: bool,
    /// The recording planned once per gap (`--open-loop`).
    #[arg(long, conflicts_with = "plan")]
    open_loop: bool,
    /// The recording's `--plan` (its firmware did not plan, as `bound
    /// --plan`).
    #[arg(long, value_delimiter = ',', value_parser = parse_controller)]
    plan: Vec<ControllerId>,
    /// The recording's planner search memory, nodes.
    #[arg(long, default_value = "16384", value_parser = parse_planner_nodes, conflicts_with = "plan")]
    planner_nodes: PlannerCapacity,
    /// The firmware's clock: lockstep (sensor cycles served: `bound`
    /// in-process or `--timing lockstep`) or log (the log's stamps with the
    /// fallback timer between frames: `--fault` runs, real-time captures;
    /// a stamp earlier than the line before's, or more than 60 s after the
    /// last frame given to the firmware, is refused with its line number).
    #[arg(long, value_enum, default_value_t = ReplayClockArg::Lockstep)]
    clock: ReplayClockArg,
}

/// `--clock`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum ReplayClockArg {
    Lockstep,
    Log,
}

/// Runs `replay`.
pub fn run(a: ReplayArgs) -> Result<Outcome, SimError> {
    use canid_firmware::replay::ReplayClock;
    use canid_host_sim::replay::{
        describe_outcome, replay_file, replay_node, ReplayFirmware, Verdict,
    };
    if a.plan.len() > SCHEDULE_CAPACITY + 1 {
        usage_error(format!(
            "--plan: at most {} controllers",
            SCHEDULE_CAPACITY + 1
        ));
    }
    // With --plan the recording's firmware did not plan (bound --plan).
    let navigator = if a.no_mesh || !a.plan.is_empty() {
        None
    } else {
        Some(navigator_with(
            load_table(&a.mesh)?,
            canid_firmware::NavigatorPolicy::default(),
            plan_mode(a.open_loop),
            a.planner_nodes,
        ))
    };
    let clock = match a.clock {
        ReplayClockArg::Lockstep => ReplayClock::Lockstep,
        ReplayClockArg::Log => ReplayClock::Log,
    };
    let (node, clock) = match replay_node(ReplayFirmware {
        plan: a.plan,
        navigator,
        clock,
    }) {
        Ok(n) => n,
        Err(e) => usage_error(format!("--plan: {e}")),
    };
    let outcome = replay_file(&a.log, node, clock, a.commands.as_deref())?;
    canid_host_sim::say!("{}", describe_outcome(&outcome));
    if let Some(path) = &a.commands {
        canid_host_sim::say!("wrote {}", path.display());
    }
    Ok(match outcome.verdict() {
        Verdict::Identical => Outcome::Completed,
        Verdict::Differs => Outcome::Differs,
        Verdict::NothingCompared => Outcome::NothingCompared,
    })
}
