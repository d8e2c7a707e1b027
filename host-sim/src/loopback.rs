//! An in-memory CAN bus between two endpoints, for running the firmware
//! in-process through exactly the frames it would see on a real bus.
//! Each endpoint implements [`embedded_can::nb::Can`], as SocketCAN does.

use canid_shared::protocol::CanFrame;
use std::collections::VecDeque;

/// The two ends of a [`LoopbackBus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The simulator's nodes.
    Simulator,
    /// The firmware.
    Firmware,
}

/// Frames in flight in both directions.
#[derive(Debug, Clone, Default)]
pub struct LoopbackBus {
    to_firmware: VecDeque<CanFrame>,
    to_simulator: VecDeque<CanFrame>,
}

/// One end of the bus; what it transmits the other end receives.
#[derive(Debug)]
pub struct LoopbackEnd<'a> {
    bus: &'a mut LoopbackBus,
    side: Side,
}

/// The loopback bus cannot fail; this type has no values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopbackError {}

impl embedded_can::Error for LoopbackError {
    fn kind(&self) -> embedded_can::ErrorKind {
        match *self {}
    }
}

impl LoopbackBus {
    /// The endpoint of `side`.
    pub fn end(&mut self, side: Side) -> LoopbackEnd<'_> {
        LoopbackEnd { bus: self, side }
    }
}

impl embedded_can::nb::Can for LoopbackEnd<'_> {
    type Frame = CanFrame;
    type Error = LoopbackError;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, LoopbackError> {
        match self.side {
            Side::Simulator => self.bus.to_firmware.push_back(*frame),
            Side::Firmware => self.bus.to_simulator.push_back(*frame),
        }
        Ok(None)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, LoopbackError> {
        let queue = match self.side {
            Side::Simulator => &mut self.bus.to_simulator,
            Side::Firmware => &mut self.bus.to_firmware,
        };
        queue.pop_front().ok_or(nb::Error::WouldBlock)
    }
}
