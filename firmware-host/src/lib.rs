//! The firmware on a host: what the simulator, the tools and the SocketCAN
//! node process (`canid-firmware-host`) need to run `canid-firmware` under
//! std, and the board does not.
//!
//! * [`navigation`]: the boxed navigator of any planner capacity, and the
//!   firmware as every host run starts it.
//! * [`files`]: input files read within a budget; the mesh table kept for
//!   the process; default paths resolved in the workspace.
//! * [`can`]: opening a SocketCAN interface, with advice that fits the failure.
//! * [`arguments`]: value parsers for the command lines' firmware settings.

pub mod arguments;
pub mod can;
pub mod files;
pub mod navigation;

pub use files::{keep_table, read_bounded, read_table_file, workspace_file};
pub use navigation::{
    configured_firmware, navigator, navigator_with, plan_mode, plan_with, started_firmware,
    HostNavigation, HostNavigator, HostPlanner,
};
