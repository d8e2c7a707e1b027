//! `replay`: a recorded `bus.log` (from `bound`, a vcan capture or a board)
//! through the firmware node, its commands out, and the diff against the
//! commands in the log with the first differing frame named: the
//! regression check of a log from the field. The replay itself is
//! [`canid_firmware::replay`], the code the emulated Cortex-M runs too.

use crate::SimError;
use canid_firmware::replay::{Difference, Produced, Replay, ReplayClock, ReplaySummary};
use canid_firmware::{FirmwareConfig, FirmwareError, FirmwareNode};
use canid_firmware_host::{HostNavigator, HostPlanner};
use canid_shared::protocol::candump::{parse_line, write_line};
use canid_shared::protocol::{CanFrame, Message};
use canid_shared::ControllerId;
use std::io::{BufRead, Write};
use std::path::Path;

/// The longest log line read, bytes (a candump line is about 40).
pub const MAX_LINE: usize = 256;

/// The replayed frames are written in blocks of this many bytes.
const OUT_BLOCK: usize = 1 << 16;

/// The firmware a log is replayed through: as the recording ran it.
pub struct ReplayFirmware {
    /// Controllers of the first steps (`--plan`).
    pub plan: Vec<ControllerId>,
    /// The navigator (mesh table and planner), or none (`--no-mesh`).
    pub navigator: Option<Box<HostNavigator>>,
    /// The node's clock.
    pub clock: ReplayClock,
}

/// The node a replay starts from: the firmware as every host run starts it.
pub fn replay_node(
    firmware: ReplayFirmware,
) -> Result<(FirmwareNode<HostPlanner>, ReplayClock), FirmwareError> {
    let fw = canid_firmware_host::configured_firmware(
        &FirmwareConfig::default(),
        &firmware.plan,
        firmware.navigator,
    )?;
    Ok((FirmwareNode::new(fw), firmware.clock))
}

/// A finished replay: its summary and the node as the log left it.
#[derive(Debug)]
pub struct ReplayOutcome {
    /// What the replay did.
    pub summary: ReplaySummary,
    /// The replayed node (its counters, the navigator's).
    pub node: FirmwareNode<HostPlanner>,
}

/// What a replay found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The replay sent every firmware frame of the log, in order, bit for
    /// bit, and nothing more.
    Identical,
    /// The frames differ ([`ReplaySummary::first_difference`]).
    Differs,
    /// The log has no firmware frame: nothing was compared (an empty log,
    /// or one of frames the firmware never sends, or of its inputs only).
    NothingCompared,
}

impl ReplayOutcome {
    /// What the replay found.
    pub fn verdict(&self) -> Verdict {
        if self.summary.logged == 0 {
            Verdict::NothingCompared
        } else if self.summary.identical() {
            Verdict::Identical
        } else {
            Verdict::Differs
        }
    }
}

/// Replays the log read from `input` (named `path` in errors) through
/// `node`, writing every frame the node sends to `commands` as a `candump
/// -l` line on interface `replay`, stamped with the time of the log frame
/// that caused it.
pub fn replay_log(
    path: &Path,
    input: impl BufRead,
    node: FirmwareNode<HostPlanner>,
    clock: ReplayClock,
    mut commands: Option<&mut dyn Write>,
) -> Result<ReplayOutcome, SimError> {
    let mut replay = Replay::new(node, clock);
    let mut input = input;
    let mut raw = Vec::with_capacity(MAX_LINE + 1);
    let mut number = 0u32;
    let mut out = String::new();
    let mut write_error = None;
    loop {
        raw.clear();
        let n = std::io::Read::take(&mut input, MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut raw)
            .map_err(|source| SimError::Read {
                path: path.into(),
                source,
                hint: "",
            })?;
        if n == 0 {
            break;
        }
        number = number.saturating_add(1);
        let format = |message: String| SimError::Format {
            path: path.into(),
            message: format!("line {number}: {message}"),
        };
        if raw.len() > MAX_LINE && raw.last() != Some(&b'\n') {
            return Err(format(format!("longer than {MAX_LINE} bytes")));
        }
        let text = std::str::from_utf8(&raw)
            .map_err(|e| format(format!("not text ({e})")))?
            .trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            continue;
        }
        let parsed = parse_line(text).map_err(|e| format(e.to_string()))?;
        // The frames go out as they come, in blocks of OUT_BLOCK bytes: one
        // line can run many timer ticks (a silence of up to a minute on the
        // log clock), and memory stays one block whatever it does.
        replay
            .line(number, &parsed, &mut |p: &Produced| {
                if let Some(w) = commands.as_deref_mut() {
                    // Writing to a String cannot fail.
                    let _ = write_line(&mut out, p.time_us, "replay", &p.frame);
                    out.push('\n');
                    if out.len() >= OUT_BLOCK {
                        if write_error.is_none() {
                            write_error = w.write_all(out.as_bytes()).err();
                        }
                        out.clear();
                    }
                }
            })
            .map_err(|e| format(e.to_string()))?;
    }
    if let Some(w) = commands {
        if write_error.is_none() {
            write_error = w.write_all(out.as_bytes()).and_then(|_| w.flush()).err();
        }
    }
    if let Some(source) = write_error {
        return Err(SimError::Write {
            path: "(commands output)".into(),
            source,
        });
    }
    let summary = replay.finish();
    Ok(ReplayOutcome {
        summary,
        node: replay.node,
    })
}

fn describe_frame(frame: &CanFrame) -> String {
    let mut raw = String::new();
    let _ = write_line(&mut raw, 0, "", frame);
    let raw = raw.rsplit(' ').next().unwrap_or_default().to_string();
    match Message::decode(frame) {
        Ok(r) => format!("{raw} = {:?} (counter {})", r.message, r.counter),
        Err(e) => format!("{raw} ({e})"),
    }
}

/// The first difference in words.
pub fn describe_difference(d: &Difference) -> String {
    let at = |p: &Option<Produced>| match p {
        Some(p) => format!(
            "{:.6} s: {}",
            p.time_us as f64 * 1e-6,
            describe_frame(&p.frame)
        ),
        None => "nothing".into(),
    };
    format!(
        "firmware frame #{} differs{}:\n  log:    {}\n  replay: {}",
        d.index,
        d.log_line
            .map(|l| format!(" (log line {l})"))
            .unwrap_or_else(|| " (after the log's last firmware frame)".into()),
        at(&d.expected),
        at(&d.produced)
    )
}

/// Replays the log file `log` through `node`, writing the node's frames
/// to the file `commands` if given: the `replay` command.
pub fn replay_file(
    log: &Path,
    node: FirmwareNode<HostPlanner>,
    clock: ReplayClock,
    commands: Option<&Path>,
) -> Result<ReplayOutcome, SimError> {
    let input = std::fs::File::open(log).map_err(|source| SimError::Read {
        path: log.into(),
        source,
        hint: "a bus.log written by `bound`, or a `candump -l` capture",
    })?;
    let mut out = match commands {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|source| SimError::Write {
                path: path.into(),
                source,
            })?,
        )),
        None => None,
    };
    let summary = replay_log(
        log,
        std::io::BufReader::new(input),
        node,
        clock,
        out.as_mut().map(|w| w as &mut dyn Write),
    );
    match (summary, commands) {
        (Err(SimError::Write { source, .. }), Some(path)) => Err(SimError::Write {
            path: path.into(),
            source,
        }),
        (result, _) => result,
    }
}

/// The replay's counters, the navigator's and the verdict in words.
pub fn describe_outcome(outcome: &ReplayOutcome) -> String {
    let s = &outcome.summary;
    let mut text = format!(
        "replayed {} log lines: {} frames to the firmware, {} control ticks, {} frames sent; {} firmware frames in the log, {} identical in order; command digest {:016x}",
        s.lines, s.fed, s.ticks, s.produced, s.logged, s.matched, s.command_digest
    );
    if let Some(n) = outcome.node.firmware.planner().0.as_deref() {
        let st = n.stats();
        text.push_str(&format!(
            "\nnavigator: {} plans, {} searches without a plan (planner room {} nodes)",
            st.plans,
            st.no_plans,
            n.capacity()
        ));
    }
    match (outcome.verdict(), &s.first_difference) {
        (Verdict::NothingCompared, _) => text.push_str(&format!(
            "\nno firmware frames in the log: nothing to compare (the replay sent {})",
            s.produced
        )),
        (_, None) => text.push_str("\nidentical: every firmware frame of the log, bit for bit"),
        (_, Some(d)) => {
            text.push('\n');
            text.push_str(&describe_difference(d));
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_line_is_refused_with_its_number() {
        let (node, clock) = replay_node(ReplayFirmware {
            plan: vec![],
            navigator: None,
            clock: ReplayClock::Lockstep,
        })
        .unwrap();
        let log = "(0.000000) loopback 7FF#\nnot a line\n";
        let e = replay_log(Path::new("x.log"), log.as_bytes(), node, clock, None).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
