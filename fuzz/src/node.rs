//! The firmware as a CAN node.

use crate::input::Bytes;
use canid_firmware::{Firmware, FirmwareConfig, FirmwareNode, Trigger};
use canid_shared::protocol::{CanFrame, Message, MAX_TORQUE, SAFE_STATE_PHASE};
use embedded_can::nb::Can;

/// A bus that keeps what the node transmits.
#[derive(Debug, Default)]
struct Recorder(Vec<CanFrame>);

impl Can for Recorder {
    type Frame = CanFrame;
    type Error = core::convert::Infallible;

    fn transmit(&mut self, f: &CanFrame) -> nb::Result<Option<CanFrame>, Self::Error> {
        self.0.push(*f);
        Ok(None)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, Self::Error> {
        Err(nb::Error::WouldBlock)
    }
}

/// Feeds the frames the bytes give (raw or with a valid CRC) to a firmware
/// node at times the bytes give, with fallback-timer ticks when due. Checks
/// every frame the node sends: it decodes; a MotorCommand's torques are
/// finite and within the actuators' range, and zero in the safe state; the
/// LegTargets are finite. Returns what the node sent.
pub fn firmware_node(data: &[u8]) -> NodeRun {
    let mut run = NodeRun::default();
    let mut input = Bytes(data);
    let mut node = FirmwareNode::new(Firmware::new(&FirmwareConfig::default()));
    let mut bus = Recorder::default();
    let mut now_us = 0u64;
    while let Some(frame) = input.any_frame() {
        now_us += u64::from(input.byte().unwrap_or(0)) * 10;
        if node.timer_due(now_us) {
            node.control_tick(Trigger::Timer, now_us, &mut bus);
        }
        node.handle_frame(&frame, now_us, &mut bus);
        for sent in bus.0.drain(..) {
            let message = match Message::decode(&sent) {
                Ok(r) => r.message,
                Err(e) => panic!("the node sent a frame that does not decode: {e}"),
            };
            match message {
                Message::MotorCommand(c) => {
                    run.commands += 1;
                    if c.phase == SAFE_STATE_PHASE {
                        run.safe_commands += 1;
                    }
                    let torques = [c.rear_hip_torque, c.front_hip_torque, c.spine_torque];
                    for t in torques {
                        assert!(t.is_finite() && t.abs() <= MAX_TORQUE, "{c:?}");
                    }
                    if c.phase == SAFE_STATE_PHASE {
                        assert_eq!(torques, [0.0; 3], "{c:?}");
                    }
                }
                Message::LegTargets(t) => assert!(t.rear.is_finite() && t.front.is_finite()),
                other => panic!("the node sent {other:?}"),
            }
        }
    }
    run
}

/// What a node sent in one harness run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeRun {
    /// MotorCommands.
    pub commands: usize,
    /// Of which in the safe state.
    pub safe_commands: usize,
}
