//! canid firmware: the low-level bounding controllers of paper Sec. IV-B/C,
//! the gait phase machine and per-step controller switching.
//!
//! `#![no_std]`, f32, no heap. The firmware knows the robot only through a
//! [`SensorFrame`](canid_shared::SensorFrame) in and a
//! [`CommandFrame`](canid_shared::CommandFrame) out, exchanged through the
//! [`RobotLink`] trait; the simulator implements that trait in-process, the
//! CAN transport and a board implement it over their buses.
//!
//! * [`spine`]: feedback linearization + PD of the spine (eq. 24).
//! * [`leg`]: swing-leg PD to the touchdown angle (eq. 26).
//! * [`stance`]: rear-stance ground-force direction control (eq. 27).
//! * [`phase`]: the gait phase machine and the apex (Poincare section)
//!   detector, [`canid_shared::phase`] re-exported (the simulator drives it too).
//! * [`gap_task`]: the gaps a plan crosses (the next, and the one after it).
//! * [`planner`]: A* over the mesh table (Alg. 2, eqs. 29-30; or the 4-DOF eqs. 10-13), bounded memory.
//! * [`plan_graph`]: what A* needs of a mesh (the table implements it).
//! * [`sequences`]: the controller sequences the planner does not plan.
//! * [`capacity`]: the planner's search memory on a host and on the board.
//! * [`navigator`]: table-driven switching: nearest node, plan, queue, replan.
//! * [`schedule`]: which controller runs in each step.
//! * [`feedback`]: the step-to-step apex feedback (beyond the paper; off by default).
//! * [`replay`]: a recorded bus log replayed through the node, compared frame by frame.
//! * [`panel`]: the emergency-stop input and the status LED (embedded-hal pins).
//! * [`bus`]: the firmware as a CAN node: checked frames in, watchdog, commands out.
//! * [`controller`]: the [`Firmware`] that ties them together once per control tick.
#![cfg_attr(not(any(test, feature = "std")), no_std)]

pub mod bus;
pub mod capacity;
pub mod controller;
pub mod error;
pub mod feedback;
pub mod gap_task;
pub mod leg;
pub mod link;
pub mod navigator;
pub mod panel;
pub mod plan_graph;
pub mod planner;
pub mod replay;
pub mod schedule;
pub mod sequences;
pub mod spine;
pub mod stance;

pub use bus::{FirmwareNode, NodeStats, Trigger};
pub use canid_shared::phase;
pub use canid_shared::phase::{GaitPhase, PhaseMachine};
pub use capacity::{BoardNavigator, BoardPlanner, BOARD_PLANNER_NODES, HOST_PLANNER_NODES};
pub use controller::{Firmware, FirmwareConfig, FirmwareStatus};
pub use error::FirmwareError;
pub use feedback::ApexFeedback;
pub use link::RobotLink;
pub use navigator::NavigatorStats;
pub use navigator::{
    ApexObservation, ApexPlanner, Found, Navigator, NavigatorPolicy, NoPlanner, PlanMode,
    ReplanRecovery,
};
pub use plan_graph::PlanGraph;
pub use planner::{
    CostTerms, Gap, GapTask, Goal, NoPlan, Plan, Planner, PlannerConfig, SequenceRule,
    FL5_AFTER_FL10, RECENT_STEPS,
};
pub use schedule::ControllerSchedule;
