//! The value parsers of the command lines: each refuses a value out of its
//! range with a message, and clap exits with status 2.

use canid_shared::ControllerSet;

fn parse_number(s: &str) -> Result<f64, String> {
    s.parse().map_err(|_| format!("'{s}': not a number"))
}

/// Starts per transition: 1 to 64.
pub fn parse_samples(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if (1..=64).contains(&v) => Ok(v),
        _ => Err(format!("'{s}': the samples per transition must be 1 to 64")),
    }
}

/// A mesh's node cap: at least 1.
pub fn parse_max_nodes(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(format!(
            "'{s}': the node cap must be a whole number of at least 1"
        )),
    }
}

/// The 4-DOF sweep's w_gap step, m: 0.01 to 0.1.
pub fn parse_width_step(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && (0.01..=0.1).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{v}: the width step must be between 0.01 and 0.1 m"
        ))
    }
}

/// `paper` or `extended`.
pub fn parse_controller_set(s: &str) -> Result<ControllerSet, String> {
    ControllerSet::from_name(s)
        .ok_or_else(|| format!("{s}: the controller set is `paper` or `extended`"))
}

/// d_thr: above 0, at most 100.
pub fn parse_dthr(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && v > 0.0 && v <= 100.0 {
        Ok(v)
    } else {
        Err(format!("{v}: d_thr must be above 0 and at most 100"))
    }
}

/// A sweep's grid step, m: 0.01 to 0.7.
pub fn parse_grid_step(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && (0.01..=0.7).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v}: the grid step must be between 0.01 and 0.7 m"))
    }
}

/// The apex feedback's effort weight: above 0.
pub fn parse_effort(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v}: the effort weight must be above 0"))
    }
}

/// The apex feedback's correction limit, deg: above 0, at most 30.
pub fn parse_limit_deg(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && v > 0.0 && v <= 30.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v}: the correction limit must be above 0 and at most 30 deg"
        ))
    }
}

/// A relative step or a tolerance: above 0, below 1.
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(format!("{v}: must be above 0 and below 1"))
    }
}

/// The 4-DOF controller search's continuation step, cm: 0.1 to 5.
pub fn parse_continuation_cm(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if v.is_finite() && (0.1..=5.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{v}: the continuation step must be between 0.1 and 5 cm"
        ))
    }
}
