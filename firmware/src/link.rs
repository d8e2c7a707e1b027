//! The firmware's one boundary to the robot.

use canid_shared::{CommandFrame, SensorFrame};

/// How the firmware reaches the robot: sensors in, motor commands out.
///
/// The simulator implements it in-process; a CAN transport implements it over
/// embedded-can frames. The firmware holds no other handle on the world.
pub trait RobotLink {
    /// The freshest complete sensor sample for this tick, or `None` when no
    /// valid, fresh sample arrived (the firmware then commands its safe state).
    fn receive_sensors(&mut self) -> Option<SensorFrame>;

    /// Sends the motor command of this tick.
    fn send_command(&mut self, command: &CommandFrame);
}
