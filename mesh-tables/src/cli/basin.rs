//! `basin`: what the primary gait recovers from.

use super::arguments::{parse_controller_set, parse_effort, parse_limit_deg};
use super::{feedback_firmware, FEEDBACK_LIMIT_DEG};
use canid_firmware_host::workspace_file;
use canid_mesh_tables::MeshToolError;
use canid_shared::ControllerSet;
use std::path::PathBuf;

/// What the primary gait recovers from: perturbed apex states (speed,
/// height, pitch, pitch rate, spine) and every maneuver sequence of
/// one to three steps from the u1 fixed point, each followed by 20
/// steps of u1; with --feedback, under the step-to-step apex feedback
/// (an LQR designed here). Writes a JSON report.
#[derive(clap::Args)]
pub struct BasinArgs {
    /// Run under the apex feedback (designed on the u1 apex map's
    /// finite-difference Jacobians).
    #[arg(long)]
    feedback: bool,
    /// The feedback design's weight on each controller parameter, per
    /// deg^2 (the state's is 1 per sigma^2 of the mesh).
    #[arg(long, default_value_t = 1.0, value_parser = parse_effort, requires = "feedback")]
    effort: f64,
    /// The feedback's correction limit, deg (`mesh` and `sweep` use 5).
    #[arg(long, default_value_t = FEEDBACK_LIMIT_DEG as f64, value_parser = parse_limit_deg, requires = "feedback")]
    limit_deg: f64,
    /// The controllers of the sequences: `paper` or `extended`.
    #[arg(long, default_value = "extended", value_parser = parse_controller_set)]
    controller_set: ControllerSet,
    /// The mesh table whose sigma and d_thr measure the distance back
    /// to the fixed point.
    #[arg(long, default_value_os_t = workspace_file("mesh-tables/tables/canid8.mesh"))]
    mesh: PathBuf,
    /// The limit-cycle file (the fixed point).
    #[arg(long, default_value_os_t = workspace_file(canid_host_sim::cycles::DEFAULT_PATH))]
    limit_cycles: PathBuf,
    /// Where to write the report [default: results/basin.json, or
    /// results/basin-feedback.json with --feedback].
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `basin`: reports the basin and writes it.
pub fn run(args: BasinArgs) -> Result<(), MeshToolError> {
    use canid_mesh_tables::basin::{measure_with_progress, Basin, DIRECTIONS, STEPS_AFTER};
    let BasinArgs {
        feedback,
        effort,
        limit_deg,
        controller_set: set,
        mesh,
        limit_cycles,
        out,
    } = args;
    // Each report has its own file, so that the README's two commands do
    // not overwrite each other.
    let out = out.unwrap_or_else(|| {
        PathBuf::from(if feedback {
            "results/basin-feedback.json"
        } else {
            "results/basin.json"
        })
    });
    super::check_output_file(&out)?;
    let table = canid_host_sim::files::load_table(&mesh)?;
    let fixed_point = canid_host_sim::cycles::load_fixed_point(&limit_cycles, "u1")?;
    let t0 = std::time::Instant::now();
    let (firmware, design) = if feedback {
        let (firmware, d) = feedback_firmware(&fixed_point, effort, limit_deg as f32)?;
        (firmware, Some(d))
    } else {
        (canid_firmware::FirmwareConfig::default(), None)
    };
    let bar = super::progress_bar(0, "runs")?;
    let report = measure_with_progress(&firmware, &table, &fixed_point, set, 3, &bar);
    bar.finish_and_clear();
    canid_host_sim::say!(
        "{} ({}), then {STEPS_AFTER} steps of u1, {}, in {:.1} s:",
        if design.is_some() {
            "under the apex feedback"
        } else {
            "the paper's controllers as they are"
        },
        set.name(),
        "stood / of those back within d_thr of the fixed point",
        t0.elapsed().as_secs_f64()
    );
    for d in &DIRECTIONS {
        let of_direction = report.in_direction(d.name);
        let (stood, back) = Basin::counts(&of_direction);
        let invalid = of_direction.iter().filter(|o| !o.valid_start).count();
        canid_host_sim::say!(
            "  {:<10} {stood:>2} / {back:>2} of {:>2}; every amount up to +-{} {} stood{}",
            d.name,
            of_direction.len() - invalid,
            report.largest_stood(d),
            d.unit,
            if invalid > 0 {
                format!(" ({invalid} more put a toe below the ground: not run)")
            } else {
                String::new()
            }
        );
    }
    for length in 1..=3 {
        let of_length = report.of_length(length);
        let (stood, back) = Basin::counts(&of_length);
        canid_host_sim::say!(
            "  {length} maneuver step{}: {stood} / {back} of {}",
            if length == 1 { " " } else { "s" },
            of_length.len()
        );
    }
    super::write_json(
        &out,
        &serde_json::json!({ "design": design, "basin": report }),
    )?;
    canid_host_sim::say!("wrote {}", out.display());
    Ok(())
}
