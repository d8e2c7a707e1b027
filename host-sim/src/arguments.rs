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

/// The longest time a `--fault` or `--estop` window takes, ms (an hour).
pub const MAX_MILLISECONDS: u64 = 3_600_000;

/// A time in milliseconds (`0` to `3600000`, up to three decimals: whole
/// µs) as µs: the unit of `--fault` and `--estop` windows. Read exactly,
/// as digits (no sign, exponent or float rounding), and named as given
/// when refused.
pub fn milliseconds_as_us(s: &str) -> Result<u64, String> {
    let text = s.trim();
    let digits = |d: &str| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit());
    let (whole, fraction) = text.split_once('.').unwrap_or((text, ""));
    if !digits(whole) || !(fraction.is_empty() || digits(fraction)) {
        return Err(format!(
            "'{text}': not a number of ms (digits, and up to three decimals)"
        ));
    }
    if fraction.len() > 3 {
        return Err(format!(
            "'{text}': more than three decimals of ms (the resolution is 1 us)"
        ));
    }
    let range = || format!("'{text}' ms: must be between 0 and {MAX_MILLISECONDS}");
    // More digits than any number up to the bound has (leading zeros aside).
    let whole = whole.trim_start_matches('0');
    if whole.len() > 7 {
        return Err(range());
    }
    let ms: u64 = if whole.is_empty() {
        0
    } else {
        whole.parse().map_err(|_| range())?
    };
    let micros: u64 = format!("{fraction:0<3}").parse().map_err(|_| range())?;
    let us = ms * 1000 + micros;
    if us > MAX_MILLISECONDS * 1000 {
        return Err(range());
    }
    Ok(us)
}

/// `us` in ms as [`milliseconds_as_us`] reads it (no trailing zeros).
pub fn format_ms(us: u64) -> String {
    match us % 1000 {
        0 => format!("{}", us / 1000),
        f => format!("{}.{:03}", us / 1000, f)
            .trim_end_matches('0')
            .to_string(),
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
    fn times_are_read_exactly_and_echoed_as_given() {
        // Before, they were read as f64: u64::MAX was echoed rounded.
        assert_eq!(milliseconds_as_us("3600000"), Ok(3_600_000_000));
        assert_eq!(milliseconds_as_us("0.001"), Ok(1));
        assert_eq!(milliseconds_as_us(" 12.5 "), Ok(12_500));
        assert_eq!(milliseconds_as_us("7."), Ok(7_000));
        assert_eq!(milliseconds_as_us("0003600000.000"), Ok(3_600_000_000));
        for us in [0, 1, 10, 1500, 2_250, 100_500, 3_600_000_000] {
            assert_eq!(milliseconds_as_us(&format_ms(us)), Ok(us), "{us}");
        }
        for bad in [
            "18446744073709551615",
            "99999999999999999999999",
            "3600000.001",
            "1e3",
            "0.0001",
            "-0",
            "+1",
            ".5",
            "",
            "1 2",
        ] {
            let e = milliseconds_as_us(bad).unwrap_err();
            assert!(e.contains(&format!("'{}'", bad.trim())), "{bad}: {e}");
            assert!(!e.contains("18446744073709552000"), "{bad}: {e}");
        }
    }

    #[test]
    fn windows_are_read_in_ms_and_kept_in_us() {
        assert_eq!(parse_window("1000+50"), Ok((1_000_000, 50_000)));
        assert_eq!(parse_window(" 0.5 + 0.25 "), Ok((500, 250)));
        for bad in ["1000", "a+1", "1+b", "-1+2", "1+4e6", "nan+1", "1+3600001"] {
            assert!(parse_window(bad).is_err(), "{bad}");
        }
    }
}
