//! The nominal bound the controller search starts from (Sec. III-B): the
//! paper gives none, so ours is the winner of the random sample of
//! [`super::sample`] (`results/4dof/nominal-sample.json`) by the rule of
//! [`super::sample::is_candidate`] (stable, a true flight apex, 1-3 m/s, the
//! smallest spectral radius), rounded; `docs/four-dof-model.md` tells how
//! the rule came about.

use super::control::{Controller, DEG};
use super::section::Section;

/// The nominal controller: sample #15288, rounded to the printed digits.
pub const NOMINAL: Controller = Controller {
    rear_touchdown: -58.7 * DEG,
    front_touchdown: -69.2 * DEG,
    k1: 3.15,
    k2: 37.6,
    t_switch: 0.011,
    delta_theta: 3.5 * DEG,
};

/// A rough apex to settle the nominal bound from (its fixed point, rounded).
pub const NOMINAL_GUESS: Section = [0.236, 0.043, 0.013, 2.27, -0.004, -0.46, 0.49];
