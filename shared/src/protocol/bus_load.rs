//! The bus budget (SPEC section 8): every message's worst-case length on the
//! wire and the share of a 1 Mbit/s bus the whole message set takes.

use super::frame::worst_case_bits;
use super::messages::{MessageKind, MessageSpec, CONTROL_PERIOD_US, MESSAGES};

/// The bus bit rate, bit/s.
pub const BIT_RATE: u32 = 1_000_000;

/// The budget: the largest share of the bus the message set may take.
pub const BUDGET: f64 = 0.70;

/// One message's share of the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageLoad {
    /// The message.
    pub spec: &'static MessageSpec,
    /// Worst-case frame length with bit stuffing, bits.
    pub frame_bits: u32,
    /// Frames per control cycle at most (periodic plus budgeted events).
    pub frames_per_cycle: f64,
    /// Bits per second at most.
    pub bits_per_s: f64,
}

/// Every message's load.
pub fn message_loads() -> [MessageLoad; MESSAGES.len()] {
    MESSAGES.each_ref().map(|spec| {
        let frame_bits = worst_case_bits(spec.len as usize);
        let frames_per_s = spec.transmission.max_frames_per_s();
        MessageLoad {
            spec,
            frame_bits,
            frames_per_cycle: frames_per_s * CONTROL_PERIOD_US as f64 / 1e6,
            bits_per_s: frames_per_s * frame_bits as f64,
        }
    })
}

/// The worst-case utilisation of the bus at [`BIT_RATE`] (0..1).
pub fn utilisation() -> f64 {
    message_loads().iter().map(|l| l.bits_per_s).sum::<f64>() / BIT_RATE as f64
}

/// The longest periodic control cycle: the frames due in the busiest cycle
/// of the schedule (slow messages are offset so that they fall in different
/// cycles), bits. It must fit in one control period (1000 bits at 1 Mbit/s)
/// so that every frame of a cycle arrives within it.
pub fn busiest_cycle_bits() -> u32 {
    // Every period divides 100 ms: one hyperperiod covers every pattern.
    let hyperperiod = 100_000 / CONTROL_PERIOD_US as u64;
    (0..hyperperiod)
        .map(|cycle| {
            MESSAGES
                .iter()
                .filter(|m| m.transmission.due_in_cycle(cycle))
                .map(|m| worst_case_bits(m.len as usize))
                .sum::<u32>()
        })
        .max()
        .unwrap_or(0)
}

/// The bits one contact event adds to its cycle: the leg sensors' event
/// frame and the command of the extra control tick it triggers.
pub fn contact_event_bits() -> u32 {
    [MessageKind::LegSensors, MessageKind::MotorCommand]
        .iter()
        .map(|k| worst_case_bits(k.spec().len as usize))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_set_fits_the_budget() {
        let u = utilisation();
        assert!(u <= BUDGET, "utilisation {u}");
        let cycle_bits = BIT_RATE / 1_000_000 * CONTROL_PERIOD_US;
        assert!(busiest_cycle_bits() + contact_event_bits() <= cycle_bits);
        for m in &MESSAGES {
            assert_eq!(m.transmission.period_us() % CONTROL_PERIOD_US, 0);
            assert_eq!(100_000 % m.transmission.period_us(), 0);
        }
    }
}
