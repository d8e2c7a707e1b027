//! Types and model facts that every part of canid agrees on.
//!
//! * [`params`]: the 8-DOF model parameters of SPEC section 2 (paper Fig. 6)
//!   and the low-level control gains of SPEC section 3.
//! * [`kinematics`]: the one description of where the point masses are, generic
//!   over the float type, so the simulator (f64) and the firmware (f32) use the
//!   same geometry.
//! * [`apex`]: the Poincare section: the 15-component apex state
//!   [`ApexState`], generic over the float type, its order and names.
//! * [`controller`]: the controller vector u = [th_rl_TD, th_fl_TD, th_f] (eq. 28),
//!   the seven controllers of paper Sec. IV-D and `fl+10`, and the sets a
//!   mesh is built over.
//! * [`e2e`]: CRC-8 (SAE J1850) and rolling-counter protection for CAN frames.
//! * [`protocol`]: the CAN wire protocol: messages, codec, checked receiving.
//! * [`mesh_table`]: the compact mesh table the planner reads in place.
//! * [`phase`]: the gait phase machine and the apex detector, which the
//!   firmware and the simulators both drive.
//! * [`random`]: the one seeded random number generator (xorshift64).
//! * [`frames`]: what crosses between the robot and the firmware: the
//!   [`SensorFrame`] and the [`CommandFrame`].
#![cfg_attr(not(any(test, feature = "std")), no_std)]

pub mod apex;
pub mod controller;
pub mod e2e;
pub mod error;
pub mod frames;
pub mod kinematics;
pub mod mesh_table;
pub mod params;
pub mod phase;
pub mod protocol;
pub mod random;

pub use apex::{ApexState, APEX_DIM, APEX_NAMES};
pub use controller::{Controller, ControllerId, ControllerSet, CONTROLLERS};
pub use error::SharedError;
pub use frames::{CommandFrame, Contact, SensorFrame, TerrainAhead, GAP_NUMBERS};
pub use kinematics::{Coordinate, Kinematics, DOF};
pub use params::{ControlGains, ModelParams};
pub use phase::{GaitPhase, PhaseMachine};
