//! canid offline tools.
//!
//! * [`limit_cycle`]: fixed points of the apex-to-apex map by Newton-Raphson
//!   and their stability (paper Sec. IV-C, SPEC section 4).
//! * [`stability`]: the fixed points' eigenvalues by least squares over
//!   clouds of perturbations, with their spread over the clouds' radii.
//! * [`mesh`]: the reachable apex states (paper Alg. 1).
//! * [`sweep`]: the gap feasibility sweep (paper Fig. 9), open loop and replanning.
//! * [`robustness`]: Monte Carlo over robots unlike the model (latency,
//!   parameters, friction, noise) crossing small gaps.
//! * [`reach`]: what a controller set can cross at all (exhaustive search in
//!   exact simulation, no mesh).
//! * [`basin`]: what the primary gait recovers from (perturbed apexes,
//!   maneuver sequences), and [`apex_feedback`]: the step-to-step
//!   feedback's LQR gain.
//! * [`figures`]: its maps and the guaranteed-width line (Figs. 9, 10).
//! * [`watch`]: a sweep case's runs as animations (`sweep --animate`).
//! * [`error`]: the tools' error type.
//! * [`four_dof`]: the 4-DOF model of Sec. III and its controller search.

pub mod apex_feedback;
pub mod basin;
pub mod error;
pub mod figures;
pub mod four_dof;
pub mod limit_cycle;
pub mod mesh;
pub mod reach;
pub mod robustness;
pub mod stability;
pub mod sweep;
pub mod watch;

pub use error::MeshToolError;
pub use limit_cycle::{find_limit_cycle, LimitCycle, NewtonSettings, StabilitySettings};
