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

/// A time in milliseconds (`0` to `3600000`, fractions allowed) as µs:
/// the unit of `--fault` and `--estop` windows.
pub fn milliseconds_as_us(s: &str) -> Result<u64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': not a number of ms"))?;
    if v.is_finite() && (0.0..=3.6e6).contains(&v) {
        Ok((v * 1000.0).round() as u64)
    } else {
        Err(format!("{v} ms: must be between 0 and 3600000"))
    }
}

/// A window of simulated time given as `START_MS+DURATION_MS`, as
/// `(start_us, duration_us)` (`bound --estop`).
pub fn parse_window(s: &str) -> Result<(u64, u64), String> {
    let (start, duration) = s
        .split_once('+')
        .ok_or_else(|| format!("'{s}': expected START_MS+DURATION_MS, e.g. 1000+50"))?;
    Ok((milliseconds_as_us(start)?, milliseconds_as_us(duration)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_read_in_ms_and_kept_in_us() {
        assert_eq!(parse_window("1000+50"), Ok((1_000_000, 50_000)));
        assert_eq!(parse_window(" 0.5 + 0.25 "), Ok((500, 250)));
        for bad in ["1000", "a+1", "1+b", "-1+2", "1+4e6", "nan+1"] {
            assert!(parse_window(bad).is_err(), "{bad}");
        }
    }
}
