//! The nominal bound the controller search starts from (Sec. III-B): the
//! paper gives none, so ours was picked from a random sample of controllers
//! by a rule stated in `docs/four-dof-model.md` (the most stable of the
//! forward bounds with a true flight apex), then rounded.

use super::control::{Controller, DEG};
use super::section::Section;

/// The nominal controller: a bound picked from a random sample of
/// controllers by the smallest spectral radius (see the doc).
pub const NOMINAL: Controller = Controller {
    rear_touchdown: -58.7 * DEG,
    front_touchdown: -69.2 * DEG,
    k1: 3.15,
    k2: 37.6,
    t_switch: 0.011,
    delta_theta: 3.5 * DEG,
};

/// A rough apex to settle the nominal bound from.
pub const NOMINAL_GUESS: Section = [0.236, 0.043, 0.013, 2.27, -0.004, -0.46, 0.49];
