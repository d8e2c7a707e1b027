//! The host programs' value parsers for firmware settings (clap
//! `value_parser`s): each refuses what the firmware would not take, with
//! the reason.

use canid_firmware::capacity::PlannerCapacity;
use canid_shared::ControllerId;

/// A planner capacity from a command line (search nodes, one of
/// [`PLANNER_CAPACITIES`](canid_firmware::capacity::PLANNER_CAPACITIES)).
pub fn parse_planner_nodes(s: &str) -> Result<PlannerCapacity, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': not a number"))?;
    PlannerCapacity::from_nodes(n).map_err(|e| e.to_string())
}

/// A controller name from a command line (`u1`, `rl+5`, ...), for the
/// host programs' argument parsers.
pub fn parse_controller(s: &str) -> Result<ControllerId, String> {
    ControllerId::from_name(s.trim()).map_err(|e| format!("'{s}': {e}"))
}

/// A real-time slow-down factor from a command line (0 < S <= 1), shared by
/// the simulator and the firmware host process, which must agree on it.
pub fn parse_time_scale(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}': not a number"))?;
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("{v}: the time scale must be above 0 and at most 1"))
    }
}
