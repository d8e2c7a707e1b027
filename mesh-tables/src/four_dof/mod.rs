//! The 4-DOF study of paper Sec. III: the three-link model with massless
//! legs and its body-angle controller (`docs/four-dof-model.md`).
//!
//! * [`model`]: the Lagrangian model, eq. (4) (Fig. 2).
//! * [`control`]: `u = [u1 .. u6]`, Fig. 3's reference and the PD law.
//! * [`simulation`]: the hybrid system: touchdown, liftoff, apex, failures.
//! * [`section`]: the Poincare section and the apex-to-apex map.
//! * [`fixed_point`]: fixed points of the map and their eigenvalues.
//! * [`nominal`]: the nominal bound the search starts from.

pub mod control;
pub mod fixed_point;
pub mod model;
pub mod nominal;
pub mod section;
pub mod simulation;
