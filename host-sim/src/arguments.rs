//! Parsers of the command lines' simulation values (clap value parsers).

/// Parses a gap given as `X_NEAR:WIDTH` (m; `X_NEAR` ahead of the front toe
/// at the start, 0 to 100 m; `WIDTH` above 0, at most 10 m), as `bound
/// --gap` and `sweep --animate` take it.
pub fn parse_gap(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}': expected X_NEAR:WIDTH, e.g. 1.0:0.3"))?;
    let x_near: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("'{a}': X_NEAR is not a number"))?;
    let width: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("'{b}': WIDTH is not a number"))?;
    if !(x_near.is_finite() && (0.0..=100.0).contains(&x_near)) {
        return Err(format!("X_NEAR {x_near}: must be between 0 and 100 m"));
    }
    if !(width.is_finite() && width > 0.0 && width <= 10.0) {
        return Err(format!("WIDTH {width}: must be above 0 and at most 10 m"));
    }
    Ok((x_near, width))
}
