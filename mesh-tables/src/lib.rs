//! canid offline tools.
//!
//! * [`limit_cycle`]: fixed points of the apex-to-apex map by Newton-Raphson
//!   and their stability (paper Sec. IV-C, SPEC section 4).
//! * [`mesh`]: the reachable apex states (paper Alg. 1).

pub mod limit_cycle;
pub mod mesh;

pub use limit_cycle::{find_limit_cycle, LimitCycle, NewtonSettings};
