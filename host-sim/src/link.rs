//! How the closed loop reaches the firmware: one exchange per control tick
//! (the tick's sensor frames out, the firmware's answer back). In-process the
//! firmware runs here over a [`LoopbackBus`]; over SocketCAN it is another
//! process (see `can.rs`). Both carry exactly the same frames.

use crate::loopback::{LoopbackBus, Side};
use crate::panel::{self, HostPanel};
use canid_firmware::{Firmware, FirmwareNode, Trigger};
use canid_firmware_host::HostPlanner;
use canid_shared::protocol::CanFrame;
use embedded_can::nb::Can;

/// Why an exchange failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkError {
    /// The firmware did not answer a sensor cycle in time (lockstep).
    #[error("the firmware did not answer within {waited_ms} ms (is canid-firmware-host running on this interface, in the same timing mode?)")]
    NoAnswer {
        /// How long the simulator waited, ms.
        waited_ms: u64,
    },
    /// The transport failed.
    #[error("CAN transport: {0}")]
    Transport(String),
}

/// What kind of tick an exchange is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickKind {
    /// A periodic sensor cycle.
    Cycle,
    /// The extra tick of a contact change.
    ContactEvent,
}

/// The firmware as the closed loop sees it.
pub trait FirmwareLink {
    /// Sends one tick's sensor frames at simulated time `sim_time_us` and
    /// appends the frames the firmware sent since the last exchange.
    fn exchange(
        &mut self,
        frames: &[CanFrame],
        kind: TickKind,
        sim_time_us: u64,
        answer: &mut Vec<CanFrame>,
    ) -> Result<(), LinkError>;

    /// The firmware, when it runs in this process.
    fn local_firmware(&mut self) -> Option<&mut FirmwareNode<HostPlanner>> {
        None
    }

    /// A line on the link's own figures (timing, injected faults), if any.
    fn report(&self) -> Option<String> {
        None
    }

    /// The in-process firmware's operator panel, if it has one.
    fn panel(&self) -> Option<&HostPanel> {
        None
    }
}

/// The in-process firmware's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirmwareClock {
    /// The lockstep clock: one control period per sensor cycle served, as
    /// `canid-firmware-host --timing lockstep` keeps it (the default: the
    /// in-process run is then the lockstep CAN run, frame for frame).
    Cycles,
    /// Simulated time, with the real-time fallback timer checked at every
    /// exchange: the real-time firmware, deterministic (for fault tests,
    /// where the link may fall silent and cycles stop).
    Simulated,
}

/// The firmware in this process, over a loopback bus.
#[derive(Debug)]
pub struct InProcess {
    /// The firmware node.
    pub node: FirmwareNode<HostPlanner>,
    bus: LoopbackBus,
    clock: FirmwareClock,
    panel: Option<HostPanel>,
}

impl InProcess {
    /// A link to `firmware` on the lockstep clock.
    pub fn new(firmware: Firmware<HostPlanner>) -> InProcess {
        InProcess::with_clock(firmware, FirmwareClock::Cycles)
    }

    /// A link to `firmware` on `clock`.
    pub fn with_clock(firmware: Firmware<HostPlanner>, clock: FirmwareClock) -> InProcess {
        InProcess {
            node: FirmwareNode::new(firmware),
            bus: LoopbackBus::default(),
            clock,
            panel: None,
        }
    }

    /// The same link with the board's operator panel: its emergency stop
    /// is read before each exchange's ticks, its LED set after them, both
    /// at the exchange's simulated time.
    pub fn with_panel(mut self, panel: HostPanel) -> InProcess {
        self.panel = Some(panel);
        self
    }
}

/// Serves every frame waiting at the firmware's end of `bus`, each with the
/// time `now(node)` gives.
fn serve<C: Can>(
    node: &mut FirmwareNode<HostPlanner>,
    bus: &mut C,
    now: impl Fn(&FirmwareNode<HostPlanner>) -> u64,
) {
    while let Ok(frame) = bus.receive() {
        let t = now(node);
        node.handle_frame(&frame, t, bus);
    }
}

impl FirmwareLink for InProcess {
    fn exchange(
        &mut self,
        frames: &[CanFrame],
        _kind: TickKind,
        sim_time_us: u64,
        answer: &mut Vec<CanFrame>,
    ) -> Result<(), LinkError> {
        {
            let mut sim = self.bus.end(Side::Simulator);
            for f in frames {
                // The loopback bus accepts every frame.
                let _ = sim.transmit(f);
            }
        }
        if let Some(p) = self.panel.as_mut() {
            panel::set_time(p, sim_time_us);
            p.before_tick(&mut self.node);
        }
        let mut end = self.bus.end(Side::Firmware);
        match self.clock {
            FirmwareClock::Cycles => serve(&mut self.node, &mut end, |n| n.lockstep_time_us()),
            FirmwareClock::Simulated => {
                // The frames of this exchange arrive at `sim_time_us`; timer
                // ticks that came due while the bus was quiet run first, at
                // their own times (their commands reach the drivers now).
                while self.node.cycles() > 0 {
                    match self.node.timer_due_at() {
                        Some(due) if due <= sim_time_us => {
                            self.node.control_tick(Trigger::Timer, due, &mut end)
                        }
                        _ => break,
                    }
                }
                serve(&mut self.node, &mut end, |_| sim_time_us);
            }
        }
        if let Some(p) = self.panel.as_mut() {
            p.show(&self.node, sim_time_us);
        }
        let mut sim = self.bus.end(Side::Simulator);
        while let Ok(f) = sim.receive() {
            answer.push(f);
        }
        Ok(())
    }

    fn local_firmware(&mut self) -> Option<&mut FirmwareNode<HostPlanner>> {
        Some(&mut self.node)
    }

    fn panel(&self) -> Option<&HostPanel> {
        self.panel.as_ref()
    }
}
