//! canid plant: the robot the firmware controls, as the simulator and the
//! offline tools integrate it.
//!
//! * [`model`]: the 8-DOF Lagrangian model, `M(q) qddot = Q` (docs/specification.md, section 2).
//! * [`equations`]: its closed-form mass matrix and forces, and their solve.
//! * [`integrator`]: adaptive Dormand-Prince 5(4) with exact guard location.
//! * [`rosenbrock`]: the linearly implicit ROS34PW2 for the stiff toe modes.
//! * [`ledger`]: where the energy goes: the motors' and linkages' work and
//!   the dissipation.
//! * [`simulation`]: the hybrid system: touchdown, liftoff, swing clearance,
//!   Coulomb friction's stick and slip (off by default), apex, failures.
//! * [`apex`]: the Poincare section coordinates.
//! * [`sensing`]: state to sensor frame.
//! * [`terrain`]: flat ground with gaps.
//!
//! The plant knows nothing of the firmware: it takes joint torques
//! ([`Actuation`]) and gives states and sensor frames; the closed loop
//! lives in `canid-host-sim`. The compiler keeps it so: this crate depends
//! on `canid-shared` and nalgebra only.

pub mod apex;
pub mod equations;
pub mod integrator;
pub mod ledger;
pub mod model;
pub mod rosenbrock;
pub mod sensing;
pub mod simulation;
pub mod terrain;

pub use apex::ApexState;
pub use model::{Actuation, Leg, Model, State};
pub use simulation::{Failure, IntegratorKind, Linkages, SimConfig, Simulator};
pub use terrain::{Gap, Terrain};
