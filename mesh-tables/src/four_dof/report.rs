//! The study as a table for the terminal.

use super::study::{ControllerRecord, Study};

fn row(c: &ControllerRecord) -> String {
    let opt = |v: Option<f64>, scale: f64, width: usize, precision: usize| {
        v.map_or_else(
            || format!("{:>width$}", "-"),
            |x| format!("{:>width$.precision$}", x * scale),
        )
    };
    let (rounds, iterations, converged) = c.search.as_ref().map_or((0, 0, true), |s| {
        (s.rounds.len(), s.total_iterations, s.converged)
    });
    format!(
        "{:<8} {:>7.1} {} {} {:>3} {:>4} {:>5} {} {:>6} {}  u=[{:.1}, {:.1}, {:.2}, {:.1}, {:.4}, {:.1}]{}",
        c.name,
        100.0 * c.target_step_length_m,
        opt(c.step_length_m, 100.0, 7, 1),
        opt(c.step_length_error_cm, 1.0, 6, 2),
        rounds,
        iterations,
        converged,
        opt(c.spectral_radius, 1.0, 6, 3),
        c.stable,
        opt(c.step.as_ref().map(|f| f.section_com_velocity_mps[0]), 1.0, 5, 2),
        c.u_angles_deg[0],
        c.u_angles_deg[1],
        c.u.k1,
        c.u.k2,
        c.u.t_switch,
        c.u_angles_deg[2],
        c.failure
            .as_deref()
            .or(c.search.as_ref().and_then(|s| s.failure.as_deref()))
            .map(|f| format!("  ({f})"))
            .unwrap_or_default()
    )
}

/// One header line and a line per controller, the nominal first.
pub fn table(study: &Study) -> Vec<String> {
    let mut lines = vec![format!(
        "{:<8} {:>7} {:>7} {:>6} {:>3} {:>4} {:>5} {:>6} {:>6} {:>5}  u (deg, deg, rad/s, 1/s, s, deg)",
        "name", "L_d cm", "L cm", "err cm", "rnd", "iter", "conv", "|l|max", "stable", "v m/s"
    )];
    lines.push(row(&study.nominal));
    lines.extend(study.controllers.iter().map(row));
    let stable = study.controllers.iter().filter(|c| c.stable).count();
    let within = study
        .controllers
        .iter()
        .filter(|c| c.step_length_error_cm.is_some_and(|e| e <= 2.0))
        .count();
    lines.push(format!(
        "{} controllers: {within} within 2 cm of L_d at their fixed point, {stable} stable",
        study.controllers.len()
    ));
    lines
}
