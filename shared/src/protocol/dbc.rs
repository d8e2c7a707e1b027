//! The DBC description of the message set, generated from [`MESSAGES`] so
//! the file and the codec cannot drift apart (`shared/canid.dbc` is this
//! text; a test compares them, another decodes codec frames with an
//! independent DBC reader).

use super::messages::{MessageSpec, Node, Transmission, COUNTER_SIGNAL, CRC_SIGNAL, MESSAGES};
use super::signal::SignalSpec;
use std::fmt::Write;
use std::string::String;

/// A decimal without trailing zeros (DBC readers parse plain decimals).
fn decimal(value: f64) -> String {
    let s = format!("{value:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn receivers(m: &MessageSpec) -> String {
    m.receivers
        .iter()
        .map(|n| n.name())
        .collect::<Vec<_>>()
        .join(",")
}

fn signal_line(out: &mut String, s: &SignalSpec, receivers: &str) {
    let (lo, hi) = s.raw_range();
    // The factor as written in the table (f32 to its shortest decimal), and
    // the range computed from that decimal, not from the f32's binary value.
    let factor_text = format!("{}", s.factor);
    let factor: f64 = factor_text.parse().unwrap_or(f64::from(s.factor));
    let _ = writeln!(
        out,
        " SG_ {} : {}|{}@1{} ({},0) [{}|{}] \"{}\" {}",
        s.name,
        s.start,
        s.bits,
        if s.signed { '-' } else { '+' },
        factor_text,
        decimal(lo as f64 * factor),
        decimal(hi as f64 * factor),
        s.unit,
        receivers
    );
}

/// The DBC text.
pub fn dbc() -> String {
    let mut out = String::new();
    out.push_str("VERSION \"canid 4\"\n\nNS_ :\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\nBS_:\n\n");
    let nodes: Vec<_> = Node::ALL.iter().map(|n| n.name()).collect();
    let _ = writeln!(out, "BU_: {}\n", nodes.join(" "));
    for m in &MESSAGES {
        let _ = writeln!(
            out,
            "BO_ {} {}: {} {}",
            m.id,
            m.name,
            m.len,
            m.sender.name()
        );
        let r = receivers(m);
        signal_line(&mut out, &CRC_SIGNAL, &r);
        signal_line(&mut out, &COUNTER_SIGNAL, &r);
        for s in m.signals {
            signal_line(&mut out, s, &r);
        }
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "CM_ \"canid wire protocol, generated from canid_shared::protocol::MESSAGES. Every frame: byte 0 CRC-8 SAE J1850 over the data id (0xCA00 XOR the CAN id, little-endian) and bytes 1.., bits 8..11 a rolling counter, +1 per period (event frames repeat their period's counter). Numbers reserve a raw value for not available (signed: the most negative, unsigned: the largest); codes beyond their range are refused.\";"
    );
    for m in &MESSAGES {
        let how = match m.transmission {
            Transmission::Periodic {
                period_us,
                offset_us,
            } => format!(
                "every {} ms, offset {} ms",
                period_us / 1000,
                offset_us / 1000
            ),
            Transmission::PeriodicAndEvent {
                period_us, event, ..
            } => format!("every {} ms and at {event}", period_us / 1000),
        };
        let _ = writeln!(
            out,
            "CM_ BO_ {} \"{}; stale after {} us\";",
            m.id, how, m.max_age_us
        );
    }
    out.push_str("BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n");
    out.push_str("BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n");
    for m in &MESSAGES {
        let _ = writeln!(
            out,
            "BA_ \"GenMsgCycleTime\" BO_ {} {};",
            m.id,
            m.transmission.period_us() / 1000
        );
    }
    for m in &MESSAGES {
        for s in m.signals {
            if let Some(na) = s.not_available() {
                let _ = writeln!(out, "VAL_ {} {} {} \"not_available\" ;", m.id, s.name, na);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_committed_dbc_is_the_generated_one() {
        let committed = include_str!("../../canid.dbc");
        assert!(
            committed == super::dbc(),
            "shared/canid.dbc is out of date: run `cargo run -p canid-host-sim -- dbc --out shared/canid.dbc`"
        );
    }
}
