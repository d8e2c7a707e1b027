//! `reach`: what a controller set can cross at all.

use super::arguments::parse_controller_set;
use super::controller_names;
use canid_firmware_host::workspace_file;
use canid_mesh_tables::MeshToolError;
use canid_shared::ControllerSet;
use std::path::PathBuf;

/// What a controller set can cross at all: every sequence of up to
/// --depth controllers, then u1, simulated exactly from the u1 apex (no
/// mesh, no planner). Prints the crossing sequences, the widest
/// clearance first.
#[derive(clap::Args)]
pub struct ReachArgs {
    /// A gap as X_NEAR:WIDTH, m, X_NEAR ahead of the front toe at the
    /// start apex, as in the sweep (repeatable).
    #[arg(long, value_name = "X_NEAR:WIDTH", required = true, value_parser = canid_host_sim::arguments::parse_gap)]
    gap: Vec<(f64, f64)>,
    /// The controllers: `paper` or `extended`.
    #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
    controller_set: ControllerSet,
    /// Maneuver steps searched before u1 takes over (1 to 4: the
    /// search grows as the set's size to this power).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(1..=4))]
    depth: u8,
    /// Sequences printed.
    #[arg(long, default_value_t = 5)]
    show: usize,
    /// The limit-cycle file (the start apex).
    #[arg(long, default_value_os_t = workspace_file(canid_host_sim::cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
}

/// Runs `reach`: prints what crosses (it writes no file).
pub fn run(args: ReachArgs) -> Result<(), MeshToolError> {
    let ReachArgs {
        gap: gaps,
        controller_set: set,
        depth,
        show,
        limit_cycles,
    } = args;
    let depth = depth as usize;
    let start = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    let t0 = std::time::Instant::now();
    let (gaps, reach) = canid_mesh_tables::reach::case(set, &start, &gaps, depth);
    canid_host_sim::say!(
        "{} controllers ({}), up to {depth} maneuver steps then u1, gaps at {}: {} crossing sequences ({} steps simulated in {:.1} s)",
        set.name(),
        controller_names(set),
        gaps.iter()
            .map(|g| format!("{:.3}-{:.3} m", g.start, g.end()))
            .collect::<Vec<_>>()
            .join(", "),
        reach.crossings.len(),
        reach.simulated_steps,
        t0.elapsed().as_secs_f64()
    );
    if reach.ran_out > 0 {
        canid_host_sim::say!(
            "  {} sequences were still short of the last gap {} steps in: a gap that far is beyond this search",
            reach.ran_out,
            depth + 12
        );
    }
    for c in reach.crossings.iter().take(show) {
        canid_host_sim::say!(
            "  clearance {:.3} m: {}",
            c.clearance,
            c.controllers
                .iter()
                .map(|u| u.name())
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    Ok(())
}
