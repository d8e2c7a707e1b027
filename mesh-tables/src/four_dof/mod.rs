//! The 4-DOF study of paper Sec. III: the three-link model with massless
//! legs, its body-angle controller, and the Newton-Raphson search for
//! step-length controllers (`docs/four-dof-model.md`).
//!
//! * [`model`]: the Lagrangian model, eq. (4) (Fig. 2).
//! * [`control`]: `u = [u1 .. u6]`, Fig. 3's reference and the PD law.
//! * [`simulation`]: the hybrid system: touchdown, liftoff, apex, failures.
//! * [`section`]: the Poincare section and the apex-to-apex map.
//! * [`fixed_point`]: fixed points of the map and their eigenvalues.
//! * [`nominal`]: the nominal bound the search starts from.
//! * [`sample`]: the random sample it was chosen from.
//! * [`cost`]: the cost of eqs. (6)-(8).
//! * [`search`]: Alg. 3 (Newton-Raphson, Armijo) and Fig. 4's process.
//! * [`study`]: the nine controllers, as in `results/4dof/controllers.json`.
//! * [`report`]: the study as a table.
//! * [`mesh`]: the mesh of Sec. III-C (Alg. 1 over the nine controllers).
//! * [`sweep`]: the A* of eqs. (10-13) over it and Fig. 5's sweep.

pub mod control;
pub mod cost;
pub mod fixed_point;
pub mod mesh;
pub mod model;
pub mod nominal;
pub mod report;
pub mod sample;
pub mod search;
pub mod section;
pub mod simulation;
pub mod study;
pub mod sweep;
